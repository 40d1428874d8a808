//! `robofmu`: build, list and describe the FMUs.
//!
//! ```text
//! cargo run --release --bin robofmu -- build [--platforms linux64,win64] [--library PATH]...
//!                                             [--out DIR] [--noop] [--profile NAME]
//! cargo run --release --bin robofmu -- build --arm FILE [--name NAME] [--tip LINK] [--out DIR]
//!                                             [--platforms LIST]
//! cargo run --release --bin robofmu -- list [--json]
//! cargo run --release --bin robofmu -- info <modelIdentifier | FILE.fmu> [--xml]
//!                                            [--arm FILE [--name NAME] [--tip LINK]]
//! cargo run --release --bin robofmu -- check-ssp <file.ssp> [--ssd NAME.ssd]
//! ```
//!
//! `build` (real FMUs only) also writes one SSP 1.0 package per closed loop into
//! `DIR/ssp/` (`robofmu::ssp`); `check-ssp` reads a package back and refuses a missing
//! FMU, a connection to an undeclared variable or a mistyped parameter, naming it.
//!
//! `build` ships one library per platform in every FMU, built fresh by cargo for the
//! platform's Rust target (a no-op when up to date) with the `fmu` profile of Cargo.toml
//! when this executable is a release build (fat LTO, one codegen unit, stripped), else
//! with this executable's own profile; `--profile NAME` names the profile whatever this
//! executable's (scripts/test.sh builds the shipped libraries from the dev build of this
//! executable, which its tests build anyway, with `--profile fmu`). The libraries are
//! built when this executable runs under cargo (`cargo run`), or with `CARGO` set to the
//! cargo to build them with:
//! - `linux64`: `cargo zigbuild --lib --target x86_64-unknown-linux-gnu.2.17`, linked by
//!   zig against glibc 2.17's symbol versions (manylinux2014), so that the `.so` loads on
//!   RHEL/Rocky 7 and 8, Ubuntu 18.04 and newer. `cargo-zigbuild` and zig come from the
//!   pinned `requirements.txt` (`source scripts/venv.sh`; found in `.venv/bin` or on PATH).
//! - `win64`: `cargo build --lib --target x86_64-pc-windows-gnu --target-dir target/win64`
//!   (`rustup target add x86_64-pc-windows-gnu`; Debian's `gcc-mingw-w64-x86-64` links it).
//! - `darwin64` is known to the packaging ([`Platform::Darwin64`]) but needs a macOS SDK;
//!   pass a built `.dylib` with `--library` (docs/fmus.md, "Platforms").
//!
//! The platforms' builds run at the same time (win64 in its own target folder: cargo locks
//! a target folder for a whole build).
//!
//! `--library PATH` (repeatable) ships that file instead of building; its platform is read
//! from its header (ELF, PE or Mach-O x86-64). Without `--platforms`, the libraries given
//! are all that is shipped.
//!
//! `generationDateAndTime` is `SOURCE_DATE_EPOCH` when set, else the commit time of the
//! source tree's HEAD (`git log -1 --format=%ct`), so two builds of one commit are
//! byte-identical; outside a git checkout, the time of the build.
//!
//! `build --arm FILE` loads a URDF or an arm file of ours (`robofmu::arm_file::load_arm`)
//! and writes only its 11 FMUs, `NAME_plant`, `NAME_trajectory` and `NAME_<law>`, each with
//! the arm in `resources/` (`robofmu::fmu::loaded`); an input that is refused writes nothing.
//!
//! `list --json` prints the catalogue as JSON: the built-in arms (name, title, joint
//! count, which joints are prismatic), the laws (name, description, feedback) and the
//! FMUs with their GUIDs; `python/robofmu` reads its arm and law lists from it.
//!
//! `info` describes an FMU of the catalogue, one of a loaded arm's (`--arm FILE`, with the
//! `--name` and `--tip` of `build --arm`: `info myarm_fbl --arm my.urdf --name myarm`), or
//! the FMU of an `.fmu` file (built-in or a loaded arm's, read from its `resources/`).
//!
//! `build --noop` writes the no-op variant of every FMU (default into `fmus/noop/`): the
//! same modelDescription.xml and libraries plus `resources/noop`, which makes every
//! instance run a model that computes nothing (`robofmu::fmu::noop`); the floor of
//! `scripts/bench_fmpy_master.py`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use robofmu::fmu::package::{Contents, Platform};
use robofmu::fmu::{FmuDefinition, FmuKind, Law, LoadedArm, ModelVariant, Robot, package, runtime_description};

/// Build, list and describe the robofmu FMUs.
#[derive(Parser)]
#[command(
    name = "robofmu",
    version,
    about,
    propagate_version = true,
    arg_required_else_help = true
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Write every FMU of the catalogue into DIR (and DIR/ssp/ the SSP packages), or, with
    /// --arm, the 11 FMUs of an arm of yours (NAME_plant, NAME_trajectory, NAME_<law>)
    Build(BuildArgs),
    /// The FMUs of the catalogue (33) and their GUIDs
    List {
        /// Print the catalogue as JSON: arms, laws and FMUs with their GUIDs
        #[arg(long)]
        json: bool,
    },
    /// Variables of one FMU (or its modelDescription.xml): of the catalogue, of an arm
    /// of yours (--arm), or of an .fmu file
    Info {
        /// e.g. ur10_plant, rr_smc_erl; myarm_fbl with --arm; or the path of an .fmu file
        model_identifier: String,
        /// Print the modelDescription.xml instead
        #[arg(long)]
        xml: bool,
        #[command(flatten)]
        arm: ArmArgs,
    },
    /// Check an SSP package: FMUs present, connections and parameters declared
    CheckSsp {
        /// The .ssp file
        file: PathBuf,
        /// The system structure file inside the package [default: SystemStructure.ssd]
        #[arg(long, value_name = "NAME")]
        ssd: Option<String>,
    },
}

#[derive(clap::Args)]
struct BuildArgs {
    /// Platforms to build and ship a library for (linux64, win64, darwin64), comma
    /// separated [default: linux64,win64, or none when --library is given]
    #[arg(long, value_name = "LIST")]
    platforms: Option<String>,
    /// Ship this library instead of building it (repeatable; its platform is read from it)
    #[arg(long, value_name = "PATH")]
    library: Vec<PathBuf>,
    /// Where to write the FMUs [default: fmus/, with --noop fmus/noop/]
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Write the no-op variants (same modelDescription and library, plus resources/noop)
    #[arg(long)]
    noop: bool,
    /// The cargo profile of the libraries built and shipped [default: fmu for a release
    /// build of this executable, else this executable's own profile]
    #[arg(long, value_name = "NAME")]
    profile: Option<String>,
    #[command(flatten)]
    arm: ArmArgs,
}

/// An arm of yours: `build --arm` writes its FMUs, `info --arm` describes them.
#[derive(clap::Args)]
struct ArmArgs {
    /// A URDF (.urdf, .xml) or an arm file of ours (.toml, .json): build writes its 11 FMUs only
    #[arg(long, value_name = "FILE")]
    arm: Option<PathBuf>,
    /// The arm's name, the prefix of its model identifiers [default: the file's robot name]
    #[arg(long, requires = "arm")]
    name: Option<String>,
    /// The URDF link that ends the actuated chain [default: the end of the longest chain]
    #[arg(long, value_name = "LINK", requires = "arm")]
    tip: Option<String>,
}

impl ArmArgs {
    /// The arm of `--arm` under `--name`, cut at `--tip`; `None` without `--arm`.
    fn load(&self) -> Result<Option<(&Path, &'static LoadedArm)>, String> {
        let Some(path) = &self.arm else {
            return Ok(None);
        };
        Ok(Some((path, load_arm(path, self.name.as_deref(), self.tip.as_deref())?)))
    }
}

/// The platforms `build` ships when neither `--platforms` nor `--library` says otherwise.
const DEFAULT_PLATFORMS: [Platform; 2] = [Platform::Linux64, Platform::Win64];

/// The oldest glibc whose symbol versions the linux64 library may need (manylinux2014).
const LINUX64_GLIBC: &str = "2.17";

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Build(args) => build(args),
        Command::List { json } => list(json),
        Command::Info {
            model_identifier,
            xml,
            arm,
        } => info(&model_identifier, xml, &arm),
        Command::CheckSsp { file, ssd } => check_ssp(&file, ssd.as_deref()),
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

/// The cargo profile of the shipped libraries for an executable built with `executable_profile`:
/// a release executable builds them with `fmu` (Cargo.toml), any other with its own (a debug
/// executable makes debug FMUs, quick to build).
fn library_profile(executable_profile: &str) -> &str {
    if executable_profile == "release" {
        "fmu"
    } else {
        executable_profile
    }
}

/// The folder under target/<triple>/ of a cargo profile's output: cargo's built-in `dev`
/// and `test` write to `debug`, `bench` to `release`; every other profile to its own name.
fn profile_folder(profile: &str) -> &str {
    match profile {
        "dev" | "test" => "debug",
        "bench" => "release",
        other => other,
    }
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

/// A platform's library: the cargo build making it (when run under cargo) and where it lands.
struct LibraryBuild {
    platform: Platform,
    path: PathBuf,
    cargo: Option<CargoBuild>,
}

/// A running `cargo build` / `cargo zigbuild` of one platform's library.
struct CargoBuild {
    child: std::process::Child,
    subcommand: &'static str,
    hint: &'static str,
}

/// The target folder of `platform`'s library build: win64 has its own, because cargo locks
/// a target folder's host artifacts (build scripts, proc macros) for the whole of a build,
/// and the two platforms' builds run at the same time (each ends in minutes of fat LTO on
/// one core).
fn library_target_dir(target_dir: &Path, platform: Platform) -> PathBuf {
    match platform {
        Platform::Win64 => target_dir.join(platform.folder()),
        Platform::Linux64 | Platform::Darwin64 => target_dir.to_path_buf(),
    }
}

/// Start cargo building the cdylib for `platform` with cargo profile `profile` (default:
/// [`library_profile`]) when run under cargo (otherwise the file the last build left is
/// shipped); [`LibraryBuild::finish`] waits for it.
fn start_library_build(platform: Platform, profile: Option<&str>) -> Result<LibraryBuild, String> {
    let (target_dir, executable_profile) = target_dir_and_profile()?;
    let profile = profile.unwrap_or_else(|| library_profile(&executable_profile));
    let platform_target_dir = library_target_dir(&target_dir, platform);
    let path = platform_target_dir
        .join(platform.rust_target())
        .join(profile_folder(profile))
        .join(platform.cdylib_file_name());
    let Some(cargo) = std::env::var_os("CARGO") else {
        // Not under cargo (an installed executable): ship what the last build left there.
        return Ok(LibraryBuild {
            platform,
            path,
            cargo: None,
        });
    };
    let manifest = concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.toml");
    let mut command = std::process::Command::new(&cargo);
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
                        and pass it with --library (docs/fmus.md, \"Platforms\")"
                    .to_owned(),
            );
        }
    };
    command
        .args([subcommand, "--lib", "--manifest-path", manifest, "--target", target])
        .arg("--target-dir")
        .arg(&platform_target_dir)
        .env("PATH", path_with_venv());
    // "debug" is the dev profile's folder (an executable's own profile), not a profile name.
    if !matches!(profile, "debug" | "dev") {
        command.args(["--profile", profile]);
    }
    let child = command
        .spawn()
        .map_err(|e| format!("cannot run cargo {subcommand} for {platform}: {e}"))?;
    Ok(LibraryBuild {
        platform,
        path,
        cargo: Some(CargoBuild {
            child,
            subcommand,
            hint,
        }),
    })
}

impl LibraryBuild {
    /// Wait for the build and return the library's path.
    fn finish(self) -> Result<PathBuf, String> {
        let Some(CargoBuild {
            mut child,
            subcommand,
            hint,
        }) = self.cargo
        else {
            return Ok(self.path);
        };
        let platform = self.platform;
        let status = child
            .wait()
            .map_err(|e| format!("cannot wait for cargo {subcommand} of the {platform} library: {e}"))?;
        if !status.success() {
            return Err(format!(
                "building the {platform} library with cargo {subcommand} failed ({status}); {hint}"
            ));
        }
        Ok(self.path)
    }
}

/// Build the libraries of `platforms` at the same time and return each one's path, in order.
/// Every started build is waited for, also when another fails or cannot start.
fn build_libraries(platforms: &[Platform], profile: Option<&str>) -> Result<Vec<(Platform, PathBuf)>, String> {
    let started: Vec<Result<LibraryBuild, String>> = platforms
        .iter()
        .map(|&platform| start_library_build(platform, profile))
        .collect();
    let mut first_error = None;
    let mut built = Vec::new();
    for build in started {
        let platform_and_path = build.and_then(|build| {
            let platform = build.platform;
            build.finish().map(|path| (platform, path))
        });
        match platform_and_path {
            Ok(platform_and_path) => built.push(platform_and_path),
            Err(message) => {
                first_error.get_or_insert(message);
            }
        }
    }
    match first_error {
        Some(message) => Err(message),
        None => Ok(built),
    }
}

/// A cargo profile name as cargo accepts one (letters, digits, `-`, `_`), so that a typo
/// fails here, naming the option, and not as a path under target/.
fn check_profile_name(profile: &str) -> Result<(), String> {
    let valid = !profile.is_empty()
        && profile
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if valid {
        Ok(())
    } else {
        Err(format!("--profile {profile:?} is not a cargo profile name"))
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
    let commit_time = std::process::Command::new("git")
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

/// The arm of a URDF or arm file, under `name` (default: its robot name, sanitized).
fn load_arm(path: &Path, name: Option<&str>, tip: Option<&str>) -> Result<&'static LoadedArm, String> {
    let description = robofmu::arm_file::load_arm(path, tip).map_err(|e| e.to_string())?;
    let name = match name {
        Some(name) => name.to_owned(),
        None => robofmu::fmu::loaded::sanitized_arm_name(&description.name),
    };
    LoadedArm::new(&name, &description)
}

/// One FMU of a loaded arm: its kind and definition.
type ArmFmu = (FmuKind, Box<dyn FmuDefinition>);

/// The loaded arm of `build --arm`, its FMU kinds and their definitions, all checked before
/// anything is built or written: a refusal leaves `--out` as it was.
fn load_arm_fmus(args: &BuildArgs) -> Result<Option<Vec<ArmFmu>>, String> {
    if args.arm.arm.is_none() {
        return Ok(None);
    }
    if args.noop {
        return Err("--noop is for the catalogue's FMUs, not with --arm".to_owned());
    }
    let Some((_, arm)) = args.arm.load()? else {
        return Ok(None);
    };
    let mut fmus = Vec::new();
    for kind in arm.kinds() {
        let definition = kind.definition().ok_or(format!("{kind} is not implemented"))?;
        guid_of(definition.as_ref())?;
        fmus.push((kind, definition));
    }
    Ok(Some(fmus))
}

fn build(args: BuildArgs) -> Result<(), String> {
    if let Some(profile) = &args.profile {
        check_profile_name(profile)?;
    }
    let arm_fmus = load_arm_fmus(&args)?;
    let platforms = match &args.platforms {
        Some(list) => parse_platforms(list)?,
        None if args.library.is_empty() => DEFAULT_PLATFORMS.to_vec(),
        None => Vec::new(),
    };
    let mut libraries: Vec<(Platform, Vec<u8>)> = Vec::new();
    for path in &args.library {
        let (platform, bytes) = read_library(path)?;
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
    let to_build: Vec<Platform> = platforms
        .into_iter()
        .filter(|platform| !libraries.iter().any(|(known, _)| known == platform))
        .collect();
    for (platform, path) in build_libraries(&to_build, args.profile.as_deref())? {
        let (found, bytes) = read_library(&path)
            .map_err(|e| format!("{e}\n(run `cargo run --release --bin robofmu -- build`, which builds it)"))?;
        if found != platform {
            return Err(format!("{} is a {found} library, not {platform}", path.display()));
        }
        libraries.push((platform, bytes));
    }
    let variant = if args.noop {
        ModelVariant::Noop
    } else {
        ModelVariant::Real
    };
    let default_out = match variant {
        ModelVariant::Real => "fmus",
        ModelVariant::Noop => "fmus/noop",
    };
    let out_dir = args.out.clone().unwrap_or_else(|| PathBuf::from(default_out));
    let contents = Contents {
        libraries,
        generation_date_and_time: Some(generation_date_and_time()?),
    };
    std::fs::create_dir_all(&out_dir).map_err(|e| format!("cannot create {}: {e}", out_dir.display()))?;

    if let Some(fmus) = arm_fmus {
        for (kind, definition) in &fmus {
            let resources = match kind.robot() {
                robofmu::fmu::Robot::Loaded(arm) => arm.resources(*kind),
                _ => Vec::new(),
            };
            let path = package::write_fmu_with(
                definition.as_ref(),
                Some(*kind),
                &contents,
                &out_dir,
                variant,
                &resources,
            )
            .map_err(|e| format!("{kind}: {e}"))?;
            println!("{}", path.display());
        }
        println!("{} FMUs written to {}", fmus.len(), out_dir.display());
        return Ok(());
    }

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

fn list(json: bool) -> Result<(), String> {
    if json {
        return list_json();
    }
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

/// The catalogue as JSON (see the module docs).
fn list_json() -> Result<(), String> {
    let arms: Vec<serde_json::Value> = Robot::all()
        .map(|robot| {
            serde_json::json!({
                "name": robot.name(),
                "title": robot.title(),
                "joints": robot.dof(),
                "prismatic": (0..robot.dof()).map(|j| robot.is_prismatic(j)).collect::<Vec<bool>>(),
            })
        })
        .collect();
    let laws: Vec<serde_json::Value> = Law::ALL
        .iter()
        .map(|law| {
            serde_json::json!({
                "name": law.name(),
                "description": law.description(),
                "feedback": law.is_feedback(),
            })
        })
        .collect();
    let mut fmus = Vec::new();
    for kind in FmuKind::all() {
        let guid = match kind.definition() {
            Some(definition) => serde_json::Value::from(guid_of(definition.as_ref())?),
            None => serde_json::Value::Null,
        };
        fmus.push(serde_json::json!({
            "model_identifier": kind.model_identifier(),
            "arm": kind.robot().name(),
            "guid": guid,
        }));
    }
    let catalogue = serde_json::json!({ "arms": arms, "laws": laws, "fmus": fmus });
    println!(
        "{}",
        serde_json::to_string_pretty(&catalogue).map_err(|e| e.to_string())?
    );
    Ok(())
}

/// The FMU `info` describes: `id` is a model identifier of the catalogue, of the arm of
/// `arm` (a URDF or arm file, with `build --arm`'s `name` and `tip`), or an `.fmu` file.
fn info_kind(id: &str, arm: &ArmArgs) -> Result<FmuKind, String> {
    if let Some((path, arm)) = arm.load()? {
        return arm
            .kinds()
            .into_iter()
            .find(|kind| kind.model_identifier() == id)
            .ok_or(format!(
                "{id} is not an FMU of the arm {:?} of {} (its FMUs: {0}_plant, {0}_trajectory, {0}_<law>)",
                arm.name,
                path.display()
            ));
    }
    let path = Path::new(id);
    if path.extension().is_some_and(|extension| extension == "fmu") {
        return fmu_file_kind(path);
    }
    catalogue_kind(id).ok_or(format!(
        "{id} is not in the catalogue (see `robofmu list`); for an arm of yours give --arm FILE, or the .fmu file"
    ))
}

fn catalogue_kind(id: &str) -> Option<FmuKind> {
    FmuKind::all().into_iter().find(|kind| kind.model_identifier() == id)
}

/// The FMU kind of an `.fmu` file: a loaded arm's from its `resources/`, a built-in one
/// from its model identifier.
fn fmu_file_kind(path: &Path) -> Result<FmuKind, String> {
    use std::io::Read;
    let file = std::fs::File::open(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| format!("{}: not an FMU ({e})", path.display()))?;
    let mut read = |name: &str| -> Result<Option<String>, String> {
        let mut entry = match zip.by_name(name) {
            Ok(entry) => entry,
            Err(zip::result::ZipError::FileNotFound) => return Ok(None),
            Err(e) => return Err(format!("{}: {name}: {e}", path.display())),
        };
        let mut text = String::new();
        entry
            .read_to_string(&mut text)
            .map_err(|e| format!("{}: {name}: {e}", path.display()))?;
        Ok(Some(text))
    };
    let marker = read(&format!("resources/{}", robofmu::fmu::loaded::KIND_RESOURCE))?;
    let arm_json = read(&format!("resources/{}", robofmu::fmu::loaded::ARM_RESOURCE))?;
    if let (Some(marker), Some(arm_json)) = (marker, arm_json) {
        return robofmu::fmu::loaded::kind_from_texts(&marker, &arm_json)
            .map_err(|e| format!("{}: {e}", path.display()));
    }
    let xml = read("modelDescription.xml")?.ok_or(format!("{} has no modelDescription.xml", path.display()))?;
    let description =
        modeldesc::from_xml(&xml).map_err(|e| format!("{}: modelDescription.xml: {e}", path.display()))?;
    let id = &description.co_simulation.model_identifier;
    catalogue_kind(id).ok_or(format!("{}: {id} is not an FMU of the catalogue", path.display()))
}

fn info(id: &str, xml: bool, arm: &ArmArgs) -> Result<(), String> {
    let kind = info_kind(id, arm)?;
    let id = &kind.model_identifier();
    let definition = kind
        .definition()
        .ok_or(format!("{id} is in the catalogue but not implemented yet"))?;
    let description = definition.declaration().build().map_err(|e| format!("{id}: {e}"))?;
    if xml {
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

fn check_ssp(path: &Path, ssd: Option<&str>) -> Result<(), String> {
    let system = robofmu::ssp::check_ssp(path, ssd).map_err(|e| e.to_string())?;
    let parameters: usize = system.components.iter().map(|c| c.parameters.len()).sum();
    println!(
        "{} ({}): {} components, {} connections, {parameters} parameters: valid",
        path.display(),
        system.ssd,
        system.components.len(),
        system.connections.len()
    );
    Ok(())
}
