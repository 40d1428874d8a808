//! `robofmu`: build, list and describe the FMUs.
//!
//! ```text
//! cargo run --release --bin robofmu -- build [--platforms linux64,win64] [--library PATH]...
//!                                             [--out DIR] [--noop]
//! cargo run --release --bin robofmu -- list
//! cargo run --release --bin robofmu -- info <modelIdentifier> [--xml]
//! cargo run --release --bin robofmu -- check-ssp <file.ssp> [--ssd NAME.ssd]
//! ```
//!
//! `build` (real FMUs only) also writes one SSP 1.0 package per closed loop into
//! `DIR/ssp/` (`robofmu::ssp`); `check-ssp` reads a package back and refuses a missing
//! FMU, a connection to an undeclared variable or a mistyped parameter, naming it.
//!
//! `build` ships one library per platform in every FMU, built fresh by cargo for the
//! platform's Rust target with this executable's profile (a no-op when up to date):
//! - `linux64`: `cargo zigbuild --lib --target x86_64-unknown-linux-gnu.2.17`, linked by
//!   zig against glibc 2.17's symbol versions (manylinux2014), so that the `.so` loads on
//!   RHEL/Rocky 7 and 8, Ubuntu 18.04 and newer. `cargo-zigbuild` and zig come from the
//!   pinned `requirements.txt` (`source scripts/venv.sh`; found in `.venv/bin` or on PATH).
//! - `win64`: `cargo build --lib --target x86_64-pc-windows-gnu` (`rustup target add
//!   x86_64-pc-windows-gnu`; Debian's `gcc-mingw-w64-x86-64` links it).
//! - `darwin64` is known to the packaging ([`Platform::Darwin64`]) but needs a macOS SDK;
//!   pass a built `.dylib` with `--library` (README, "Platforms").
//!
//! `--library PATH` (repeatable) ships that file instead of building; its platform is read
//! from its header (ELF, PE or Mach-O x86-64). Without `--platforms`, the libraries given
//! are all that is shipped.
//!
//! `generationDateAndTime` is `SOURCE_DATE_EPOCH` when set, else the commit time of the
//! source tree's HEAD (`git log -1 --format=%ct`), so two builds of one commit are
//! byte-identical; outside a git checkout, the time of the build.
//!
//! `build --noop` writes the no-op variant of every FMU (default into `fmus/noop/`): the
//! same modelDescription.xml and libraries plus `resources/noop`, which makes every
//! instance run a model that computes nothing (`robofmu::fmu::noop`); the floor of
//! `scripts/bench_fmpy_master.py`.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

use robofmu::fmu::package::{Contents, Platform};
use robofmu::fmu::{FmuDefinition, FmuKind, ModelVariant, package, runtime_description};

const USAGE: &str = "usage:
  robofmu build [--platforms LIST] [--library PATH]... [--out DIR] [--noop]
                                               write every implemented FMU into DIR (default fmus/),
                                               with a library per platform of LIST (default
                                               linux64,win64), or the given libraries;
                                               --noop: their no-op variants (default DIR fmus/noop/)
  robofmu list                                 the 33 FMUs of the catalogue and their GUIDs
  robofmu info <modelIdentifier> [--xml]       variables of one FMU (or its modelDescription.xml)
  robofmu check-ssp <file.ssp> [--ssd NAME]    check an SSP package (default SystemStructure.ssd)";

/// The platforms `build` ships when neither `--platforms` nor `--library` says otherwise.
const DEFAULT_PLATFORMS: [Platform; 2] = [Platform::Linux64, Platform::Win64];

/// The oldest glibc whose symbol versions the linux64 library may need (manylinux2014).
const LINUX64_GLIBC: &str = "2.17";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("build") => build(&args[1..]),
        Some("list") => list(),
        Some("info") => info(&args[1..]),
        Some("check-ssp") => check_ssp(&args[1..]),
        Some("-h" | "--help" | "help") => {
            println!("{USAGE}");
            Ok(())
        }
        _ => Err(USAGE.to_owned()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("robofmu: {message}");
            ExitCode::FAILURE
        }
    }
}

/// Where this executable's cargo build lives: `target/` and the profile's name.
fn target_dir_and_profile() -> Result<(PathBuf, String), String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot locate myself: {e}"))?;
    let dir = exe.parent().ok_or("the executable has no directory")?;
    let profile = dir
        .file_name()
        .and_then(|name| name.to_str())
        .ok_or("the executable's directory has no name")?
        .to_owned();
    let target = dir.parent().ok_or("the executable's directory has no parent")?;
    Ok((target.to_path_buf(), profile))
}

/// `cargo-zigbuild` (and `python3 -m ziglang`, which it runs to find zig): the repo's
/// `.venv/bin` first, then PATH.
fn path_with_venv() -> std::ffi::OsString {
    let venv_bin = Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin");
    let mut paths = vec![venv_bin];
    if let Some(path) = std::env::var_os("PATH") {
        paths.extend(std::env::split_paths(&path));
    }
    std::env::join_paths(paths).unwrap_or_default()
}

/// Build the cdylib for `platform` with cargo (when run under cargo) and return its path.
fn platform_library(platform: Platform) -> Result<PathBuf, String> {
    let (target_dir, profile) = target_dir_and_profile()?;
    let path = target_dir
        .join(platform.rust_target())
        .join(&profile)
        .join(platform.cdylib_file_name());
    let Some(cargo) = std::env::var_os("CARGO") else {
        // Not under cargo (an installed executable): ship what the last build left there.
        return Ok(path);
    };
    let manifest = concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.toml");
    let mut command = Command::new(&cargo);
    let zig_target = format!("{}.{LINUX64_GLIBC}", platform.rust_target());
    let (subcommand, target, hint) = match platform {
        Platform::Linux64 => (
            "zigbuild",
            zig_target.as_str(),
            "cargo-zigbuild and zig come from requirements.txt: run `source scripts/venv.sh` first",
        ),
        Platform::Win64 => (
            "build",
            platform.rust_target(),
            "needs `rustup target add x86_64-pc-windows-gnu` and a mingw-w64 linker \
             (Debian: apt-get install gcc-mingw-w64-x86-64)",
        ),
        Platform::Darwin64 => {
            return Err(
                "darwin64 cannot be built here (no macOS SDK): build the .dylib on a Mac \
                        and pass it with --library (README, \"Platforms\")"
                    .to_owned(),
            );
        }
    };
    command
        .args([subcommand, "--lib", "--manifest-path", manifest, "--target", target])
        .env("PATH", path_with_venv());
    if profile == "release" {
        command.arg("--release");
    } else if profile != "debug" {
        command.args(["--profile", &profile]);
    }
    let status = command
        .status()
        .map_err(|e| format!("cannot run cargo {subcommand} for {platform}: {e}"))?;
    if !status.success() {
        return Err(format!(
            "building the {platform} library with cargo {subcommand} failed ({status}); {hint}"
        ));
    }
    Ok(path)
}

fn option_values<'a>(args: &'a [String], name: &str) -> Result<Vec<&'a str>, String> {
    let mut values = Vec::new();
    for (i, arg) in args.iter().enumerate() {
        if arg == name {
            let value = args.get(i + 1).ok_or(format!("{name} needs a value"))?;
            values.push(value.as_str());
        }
    }
    Ok(values)
}

fn option_value<'a>(args: &'a [String], name: &str) -> Result<Option<&'a str>, String> {
    let values = option_values(args, name)?;
    match values[..] {
        [] => Ok(None),
        [value] => Ok(Some(value)),
        _ => Err(format!("{name} given more than once")),
    }
}

fn parse_platforms(list: &str) -> Result<Vec<Platform>, String> {
    let mut platforms = Vec::new();
    for name in list.split(',').map(str::trim).filter(|name| !name.is_empty()) {
        let platform = Platform::ALL
            .into_iter()
            .find(|platform| platform.folder() == name)
            .ok_or(format!("unknown platform {name:?} (known: linux64, win64, darwin64)"))?;
        if !platforms.contains(&platform) {
            platforms.push(platform);
        }
    }
    if platforms.is_empty() {
        return Err("--platforms names no platform".to_owned());
    }
    Ok(platforms)
}

fn read_library(path: &Path) -> Result<(Platform, Vec<u8>), String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read the library {}: {e}", path.display()))?;
    let platform = Platform::of_library(&bytes).ok_or(format!(
        "{} is not an x86-64 shared library (ELF, PE or Mach-O)",
        path.display()
    ))?;
    Ok((platform, bytes))
}

/// `generationDateAndTime`: `SOURCE_DATE_EPOCH`, else HEAD's commit time, else now.
fn generation_date_and_time() -> Result<String, String> {
    if std::env::var_os("SOURCE_DATE_EPOCH").is_some() {
        return modeldesc::generation_date_and_time().map_err(|e| e.to_string());
    }
    let commit_time = Command::new("git")
        .args(["-C", env!("CARGO_MANIFEST_DIR"), "log", "-1", "--format=%ct"])
        .output()
        .ok()
        .filter(|output| output.status.success())
        .and_then(|output| String::from_utf8(output.stdout).ok()?.trim().parse::<i64>().ok());
    let seconds = match commit_time {
        Some(seconds) => seconds,
        None => std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_err(|e| format!("the clock is before 1970: {e}"))?
            .as_secs() as i64,
    };
    Ok(modeldesc::format_utc(seconds))
}

fn build(args: &[String]) -> Result<(), String> {
    for arg in args.iter().filter(|arg| arg.starts_with("--")) {
        if !matches!(arg.as_str(), "--library" | "--out" | "--noop" | "--platforms") {
            return Err(format!("unknown option {arg}\n{USAGE}"));
        }
    }
    let given = option_values(args, "--library")?;
    let platforms = match option_value(args, "--platforms")? {
        Some(list) => parse_platforms(list)?,
        None if given.is_empty() => DEFAULT_PLATFORMS.to_vec(),
        None => Vec::new(),
    };
    let mut libraries: Vec<(Platform, Vec<u8>)> = Vec::new();
    for path in given.iter().map(PathBuf::from) {
        let (platform, bytes) = read_library(&path)?;
        if libraries.iter().any(|(known, _)| *known == platform) {
            return Err(format!("two {platform} libraries given (--library {})", path.display()));
        }
        if path.components().any(|c| c.as_os_str() == "debug") {
            eprintln!(
                "robofmu: note: packaging a debug build ({}); use --release for the real FMUs",
                path.display()
            );
        }
        libraries.push((platform, bytes));
    }
    for platform in platforms {
        if libraries.iter().any(|(known, _)| *known == platform) {
            continue;
        }
        let path = platform_library(platform)?;
        let (found, bytes) = read_library(&path)
            .map_err(|e| format!("{e}\n(run `cargo run --release --bin robofmu -- build`, which builds it)"))?;
        if found != platform {
            return Err(format!("{} is a {found} library, not {platform}", path.display()));
        }
        libraries.push((platform, bytes));
    }
    let variant = if args.iter().any(|arg| arg == "--noop") {
        ModelVariant::Noop
    } else {
        ModelVariant::Real
    };
    let default_out = match variant {
        ModelVariant::Real => "fmus",
        ModelVariant::Noop => "fmus/noop",
    };
    let out_dir = PathBuf::from(option_value(args, "--out")?.unwrap_or(default_out));
    std::fs::create_dir_all(&out_dir).map_err(|e| format!("cannot create {}: {e}", out_dir.display()))?;
    let contents = Contents {
        libraries,
        generation_date_and_time: Some(generation_date_and_time()?),
    };

    let mut written = 0;
    for kind in FmuKind::all() {
        let Some(definition) = kind.definition() else {
            continue;
        };
        let path = package::write_fmu_as(definition.as_ref(), &contents, &out_dir, variant)
            .map_err(|e| format!("{kind}: {e}"))?;
        println!("{}", path.display());
        written += 1;
    }
    if variant == ModelVariant::Real {
        let packages = robofmu::ssp::write_closed_loops(&out_dir).map_err(|e| format!("SSP packages: {e}"))?;
        println!(
            "{} SSP packages written to {}",
            packages.len(),
            out_dir.join(robofmu::ssp::SSP_DIR).display()
        );
    }
    let planned = FmuKind::all().len() - written;
    let what = match variant {
        ModelVariant::Real => "FMUs",
        ModelVariant::Noop => "no-op FMUs",
    };
    let shipped: Vec<String> = contents
        .libraries
        .iter()
        .map(|(platform, bytes)| format!("{platform} {} KiB", bytes.len() / 1024))
        .collect();
    println!(
        "{written} {what} written to {} (libraries: {}; generated {}); {planned} of the catalogue \
         not implemented yet",
        out_dir.display(),
        shipped.join(", "),
        contents.generation_date_and_time.as_deref().unwrap_or("")
    );
    Ok(())
}

fn list() -> Result<(), String> {
    for kind in FmuKind::all() {
        match kind.definition() {
            Some(definition) => {
                let guid = guid_of(definition.as_ref())?;
                println!("{:<24} {guid}", kind.model_identifier());
            }
            None => println!("{:<24} (not implemented yet)", kind.model_identifier()),
        }
    }
    Ok(())
}

fn guid_of(definition: &dyn FmuDefinition) -> Result<String, String> {
    runtime_description(definition)
        .map(|description| description.guid)
        .map_err(|e| format!("{}: {e}", definition.model_identifier()))
}

fn info(args: &[String]) -> Result<(), String> {
    let id = args.first().ok_or(format!("info needs a modelIdentifier\n{USAGE}"))?;
    let kind = FmuKind::all()
        .into_iter()
        .find(|kind| kind.model_identifier() == *id)
        .ok_or(format!("{id} is not in the catalogue (see `robofmu list`)"))?;
    let definition = kind
        .definition()
        .ok_or(format!("{id} is in the catalogue but not implemented yet"))?;
    let description = definition.declaration().build().map_err(|e| format!("{id}: {e}"))?;
    if args.iter().any(|arg| arg == "--xml") {
        print!("{}", description.to_xml().map_err(|e| e.to_string())?);
        return Ok(());
    }
    println!("{id}: {}", definition.summary());
    println!("GUID {}", description.guid);
    println!(
        "{:<16} {:>4}  {:<10} {:<11} {:<8} start",
        "name", "vr", "causality", "variability", "unit"
    );
    for variable in &description.model_variables.variables {
        let start = match &variable.value {
            modeldesc::VariableValue::Real(real) => real.start.map(|v| v.to_string()).unwrap_or_default(),
            _ => String::new(),
        };
        println!(
            "{:<16} {:>4}  {:<10} {:<11} {:<8} {start}",
            variable.name,
            variable.value_reference,
            format!("{:?}", variable.causality),
            format!("{:?}", variable.variability),
            package::unit_of(&description, variable),
        );
    }
    Ok(())
}

fn check_ssp(args: &[String]) -> Result<(), String> {
    let path = args
        .first()
        .filter(|arg| !arg.starts_with("--"))
        .ok_or(format!("check-ssp needs an .ssp file\n{USAGE}"))?;
    let ssd = option_value(args, "--ssd")?;
    let system = robofmu::ssp::check_ssp(std::path::Path::new(path), ssd).map_err(|e| e.to_string())?;
    let parameters: usize = system.components.iter().map(|c| c.parameters.len()).sum();
    println!(
        "{path} ({}): {} components, {} connections, {parameters} parameters: valid",
        system.ssd,
        system.components.len(),
        system.connections.len()
    );
    Ok(())
}
