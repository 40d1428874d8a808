//! `robofmu`: build, list and describe the FMUs.
//!
//! ```text
//! cargo run --release --bin robofmu -- build [--library PATH] [--out DIR] [--noop]
//! cargo run --release --bin robofmu -- list
//! cargo run --release --bin robofmu -- info <modelIdentifier> [--xml]
//! cargo run --release --bin robofmu -- check-ssp <file.ssp> [--ssd NAME.ssd]
//! ```
//!
//! `build` (real FMUs only) also writes one SSP 1.0 package per closed loop into
//! `DIR/ssp/` (`robofmu::ssp`); `check-ssp` reads a package back and refuses a missing
//! FMU, a connection to an undeclared variable or a mistyped parameter, naming it.
//!
//! `build` packages the library this executable was built with: cargo builds the crate's
//! `cdylib` (`librobofmu.so`) next to the executable (e.g. `target/release/`) whenever it
//! builds the executable, so `cargo run --release --bin robofmu -- build` always ships a
//! fresh, stripped release library. `--library` picks another one.
//!
//! `build --noop` writes the no-op variant of every FMU (default into `fmus/noop/`): the
//! same modelDescription.xml and library plus `resources/noop`, which makes every instance
//! run a model that computes nothing (`robofmu::fmu::noop`); the floor of
//! `scripts/bench_fmpy_master.py`.

use std::path::PathBuf;
use std::process::ExitCode;

use robofmu::fmu::{FmuDefinition, FmuKind, ModelVariant, package, runtime_description};

const USAGE: &str = "usage:
  robofmu build [--library PATH] [--out DIR] [--noop]
                                               write every implemented FMU into DIR (default fmus/);
                                               --noop: their no-op variants (default DIR fmus/noop/)
  robofmu list                                 the 33 FMUs of the catalogue and their GUIDs
  robofmu info <modelIdentifier> [--xml]       variables of one FMU (or its modelDescription.xml)
  robofmu check-ssp <file.ssp> [--ssd NAME]    check an SSP package (default SystemStructure.ssd)";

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

/// `librobofmu.so` beside this executable: where cargo puts the crate's cdylib.
///
/// `cargo run --bin robofmu` compiles the cdylib but only copies it there when the library
/// target is asked for, so under cargo (`CARGO` set) this first runs
/// `cargo build --lib` with the executable's profile: a no-op when it is up to date, and
/// never a stale `.so` in the FMUs.
fn default_library() -> Result<PathBuf, String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot locate myself: {e}"))?;
    let dir = exe.parent().ok_or("the executable has no directory")?;
    if let Some(cargo) = std::env::var_os("CARGO") {
        let manifest = concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.toml");
        let mut command = std::process::Command::new(cargo);
        command.args(["build", "--lib", "--manifest-path", manifest]);
        if dir.file_name().is_some_and(|name| name == "release") {
            command.arg("--release");
        }
        let status = command
            .status()
            .map_err(|e| format!("cannot run cargo to build the library: {e}"))?;
        if !status.success() {
            return Err(format!("building the library failed ({status})"));
        }
    }
    Ok(dir.join("librobofmu.so"))
}

fn option_value<'a>(args: &'a [String], name: &str) -> Result<Option<&'a str>, String> {
    match args.iter().position(|arg| arg == name) {
        None => Ok(None),
        Some(i) => args
            .get(i + 1)
            .map(|value| Some(value.as_str()))
            .ok_or(format!("{name} needs a value")),
    }
}

fn build(args: &[String]) -> Result<(), String> {
    for arg in args.iter().filter(|arg| arg.starts_with("--")) {
        if !matches!(arg.as_str(), "--library" | "--out" | "--noop") {
            return Err(format!("unknown option {arg}\n{USAGE}"));
        }
    }
    let library_path = match option_value(args, "--library")? {
        Some(path) => PathBuf::from(path),
        None => default_library()?,
    };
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
    let library = std::fs::read(&library_path).map_err(|e| {
        format!(
            "cannot read the library {}: {e}\n(build it with `cargo build --release`, or \
             run `cargo run --release --bin robofmu -- build`)",
            library_path.display()
        )
    })?;
    if !library.starts_with(b"\x7fELF") {
        return Err(format!("{} is not an ELF shared library", library_path.display()));
    }
    if library_path.components().any(|c| c.as_os_str() == "debug") {
        eprintln!(
            "robofmu: note: packaging a debug build ({}); use --release for the real FMUs",
            library_path.display()
        );
    }
    std::fs::create_dir_all(&out_dir).map_err(|e| format!("cannot create {}: {e}", out_dir.display()))?;

    let mut written = 0;
    for kind in FmuKind::all() {
        let Some(definition) = kind.definition() else {
            continue;
        };
        let path = package::write_fmu_as(definition.as_ref(), &library, &out_dir, variant)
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
    println!(
        "{written} {what} written to {} ({} KiB library each); {planned} of the catalogue not \
         implemented yet",
        out_dir.display(),
        library.len() / 1024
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
