//! Packaging: one `.fmu` (a zip) per FMU kind, holding `modelDescription.xml`,
//! `model.png` (its icon, [`super::icon`]), one copy of the library per platform
//! (`binaries/linux64/<modelIdentifier>.so`, `binaries/win64/<modelIdentifier>.dll`; the
//! code knows `darwin64/….dylib` too, which is not built here) and
//! `documentation/index.html`; a no-op FMU also `resources/noop`.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use modeldesc::{Causality, FmiModelDescription, ScalarVariable, VariableValue};
use zip::CompressionMethod;
use zip::write::{SimpleFileOptions, ZipWriter};

use super::noop::{ModelVariant, NOOP_MARKER, NOOP_MARKER_TEXT};
use super::{FmuDefinition, FmuKind, icon};

/// A platform folder of `binaries/` (FMI 2.0 section 2.1: `win64`, `linux64`, `darwin64`
/// for 64-bit x86 Windows, Linux and macOS).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Platform {
    Linux64,
    Win64,
    Darwin64,
}

impl Platform {
    pub const ALL: [Platform; 3] = [Platform::Linux64, Platform::Win64, Platform::Darwin64];

    /// The folder name under `binaries/`.
    pub fn folder(self) -> &'static str {
        match self {
            Platform::Linux64 => "linux64",
            Platform::Win64 => "win64",
            Platform::Darwin64 => "darwin64",
        }
    }

    /// The file name extension of a shared library there.
    pub fn library_extension(self) -> &'static str {
        match self {
            Platform::Linux64 => "so",
            Platform::Win64 => "dll",
            Platform::Darwin64 => "dylib",
        }
    }

    /// The Rust target whose `cdylib` goes into this folder.
    pub fn rust_target(self) -> &'static str {
        match self {
            Platform::Linux64 => "x86_64-unknown-linux-gnu",
            Platform::Win64 => "x86_64-pc-windows-gnu",
            Platform::Darwin64 => "x86_64-apple-darwin",
        }
    }

    /// The name cargo gives this crate's `cdylib` on this platform.
    pub fn cdylib_file_name(self) -> &'static str {
        match self {
            Platform::Linux64 => "librobofmu.so",
            Platform::Win64 => "robofmu.dll",
            Platform::Darwin64 => "librobofmu.dylib",
        }
    }

    /// The platform a shared library is for, read from its header: a 64-bit x86-64 ELF,
    /// PE or Mach-O file. `None` for anything else (32-bit, another CPU, not a library).
    pub fn of_library(bytes: &[u8]) -> Option<Platform> {
        let u16_at = |at: usize| Some(u16::from_le_bytes(bytes.get(at..at + 2)?.try_into().ok()?));
        let u32_at = |at: usize| Some(u32::from_le_bytes(bytes.get(at..at + 4)?.try_into().ok()?));
        const ELF_CLASS_64: u8 = 2;
        const ELF_MACHINE_X86_64: u16 = 0x3e;
        const PE_MACHINE_AMD64: u16 = 0x8664;
        const MACH_O_64_MAGIC: u32 = 0xfeed_facf;
        const MACH_O_CPU_X86_64: u32 = 0x0100_0007;
        if bytes.starts_with(b"\x7fELF") {
            return (bytes.get(4) == Some(&ELF_CLASS_64) && u16_at(18)? == ELF_MACHINE_X86_64)
                .then_some(Platform::Linux64);
        }
        if bytes.starts_with(b"MZ") {
            let pe = usize::try_from(u32_at(0x3c)?).ok()?;
            return (bytes.get(pe..pe + 4)? == b"PE\0\0" && u16_at(pe + 4)? == PE_MACHINE_AMD64)
                .then_some(Platform::Win64);
        }
        (u32_at(0)? == MACH_O_64_MAGIC && u32_at(4)? == MACH_O_CPU_X86_64).then_some(Platform::Darwin64)
    }
}

impl std::fmt::Display for Platform {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.folder())
    }
}

/// What a build puts into every FMU besides its own model description: the library for
/// each platform (one per platform, in the order given) and the generation date.
#[derive(Clone, Debug)]
pub struct Contents {
    pub libraries: Vec<(Platform, Vec<u8>)>,
    /// `generationDateAndTime` (ISO 8601 UTC); `None`: what [`modeldesc`] takes by default
    /// (`SOURCE_DATE_EPOCH`, else the Unix epoch).
    pub generation_date_and_time: Option<String>,
}

impl Contents {
    /// One linux64 library, the default date: what the tests of the packaging need.
    pub fn linux64(library: &[u8]) -> Self {
        Self {
            libraries: vec![(Platform::Linux64, library.to_vec())],
            generation_date_and_time: None,
        }
    }
}

/// Anything that stops a `.fmu` from being written.
#[derive(Debug)]
pub enum PackageError {
    Description(modeldesc::Error),
    Io(io::Error),
    Zip(zip::result::ZipError),
}

impl std::fmt::Display for PackageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PackageError::Description(error) => write!(f, "model description: {error}"),
            PackageError::Io(error) => write!(f, "{error}"),
            PackageError::Zip(error) => write!(f, "zip: {error}"),
        }
    }
}

impl std::error::Error for PackageError {}

impl From<io::Error> for PackageError {
    fn from(error: io::Error) -> Self {
        PackageError::Io(error)
    }
}

impl From<zip::result::ZipError> for PackageError {
    fn from(error: zip::result::ZipError) -> Self {
        PackageError::Zip(error)
    }
}

impl From<modeldesc::Error> for PackageError {
    fn from(error: modeldesc::Error) -> Self {
        PackageError::Description(error)
    }
}

/// Write `<out_dir>/<modelIdentifier>.fmu` with `contents` (the cdylibs' bytes) inside.
pub fn write_fmu(definition: &dyn FmuDefinition, contents: &Contents, out_dir: &Path) -> Result<PathBuf, PackageError> {
    write_fmu_as(definition, contents, out_dir, ModelVariant::Real)
}

/// [`write_fmu`] for either model: a [`ModelVariant::Noop`] FMU has the same
/// `modelDescription.xml` and library, plus `resources/noop` (see [`super::noop`]) and a
/// note saying so at the top of its documentation.
pub fn write_fmu_as(
    definition: &dyn FmuDefinition,
    contents: &Contents,
    out_dir: &Path,
    variant: ModelVariant,
) -> Result<PathBuf, PackageError> {
    let id = definition.model_identifier();
    let kind = FmuKind::all().into_iter().find(|kind| kind.model_identifier() == id);
    write_fmu_with(definition, kind, contents, out_dir, variant, &[])
}

/// The file in `resources/` that says what an FMU is, for tools that read a folder of FMUs
/// (the Python package's catalogue): `{"kind": "plant" | "trajectory" | "controller",
/// "arm", "builtin", "joints", "prismatic": [per joint], "law" (controllers, else null),
/// "feedback", "laws": [every law, in registry order]}`.
pub const CATALOGUE_RESOURCE: &str = "robofmu.json";

/// The [`CATALOGUE_RESOURCE`] of `kind`.
pub fn catalogue_entry(kind: FmuKind) -> String {
    let robot = kind.robot();
    let law = match kind {
        FmuKind::Controller(_, law) => Some(law),
        _ => None,
    };
    let entry = serde_json::json!({
        "kind": match kind {
            FmuKind::Plant(_) => "plant",
            FmuKind::Trajectory(_) => "trajectory",
            FmuKind::Controller(..) => "controller",
        },
        "arm": robot.name(),
        "builtin": matches!(robot, super::Robot::Builtin(_)),
        "joints": robot.dof(),
        "prismatic": (0..robot.dof()).map(|j| robot.is_prismatic(j)).collect::<Vec<bool>>(),
        "law": law.map(|law| law.name()),
        "feedback": law.map(|law| law.is_feedback()),
        "laws": super::Law::ALL.iter().map(|law| law.name()).collect::<Vec<&str>>(),
    });
    format!("{entry}\n")
}

/// [`write_fmu_as`] with `kind` for the icon (none without) and extra `resources/` files
/// (name, contents): a loaded arm's FMUs carry their arm there (see [`super::loaded`]).
pub fn write_fmu_with(
    definition: &dyn FmuDefinition,
    kind: Option<FmuKind>,
    contents: &Contents,
    out_dir: &Path,
    variant: ModelVariant,
    resources: &[(String, Vec<u8>)],
) -> Result<PathBuf, PackageError> {
    let mut declaration = definition.declaration();
    declaration.generation_date_and_time = contents.generation_date_and_time.clone();
    let description = declaration.build()?;
    let xml = description.to_xml()?;
    let mut html = documentation_html(definition, &description);
    if variant == ModelVariant::Noop {
        let note = format!(
            "<p><strong>No-op FMU.</strong> {}</p>\n",
            escape(NOOP_MARKER_TEXT.trim_end())
        );
        let body = html.find("<body>\n").map_or(0, |at| at + "<body>\n".len());
        html.insert_str(body, &note);
    }
    let id = definition.model_identifier();

    let path = out_dir.join(format!("{id}.fmu"));
    // Write to a temporary name, then rename: a crashed build never leaves half an FMU.
    let partial = out_dir.join(format!(".{id}.fmu.partial"));
    let mut zip = ZipWriter::new(File::create(&partial)?);
    let options = SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        .last_modified_time(zip::DateTime::default());
    zip.start_file("modelDescription.xml", options)?;
    zip.write_all(xml.as_bytes())?;
    if let Some(kind) = kind {
        zip.start_file("model.png", options.compression_method(CompressionMethod::Stored))?;
        zip.write_all(&icon::model_png(kind))?;
    }
    for (platform, library) in &contents.libraries {
        let folder = platform.folder();
        zip.add_directory(format!("binaries/{folder}/"), options)?;
        zip.start_file(
            format!("binaries/{folder}/{id}.{}", platform.library_extension()),
            options,
        )?;
        zip.write_all(library)?;
    }
    let entry = kind.map(catalogue_entry);
    if variant == ModelVariant::Noop || !resources.is_empty() || entry.is_some() {
        zip.add_directory("resources/", options)?;
    }
    if let Some(entry) = &entry {
        zip.start_file(format!("resources/{CATALOGUE_RESOURCE}"), options)?;
        zip.write_all(entry.as_bytes())?;
    }
    if variant == ModelVariant::Noop {
        zip.start_file(format!("resources/{NOOP_MARKER}"), options)?;
        zip.write_all(NOOP_MARKER_TEXT.as_bytes())?;
    }
    for (name, bytes) in resources {
        zip.start_file(format!("resources/{name}"), options)?;
        zip.write_all(bytes)?;
    }
    zip.add_directory("documentation/", options)?;
    zip.start_file("documentation/index.html", options)?;
    zip.write_all(html.as_bytes())?;
    zip.finish()?;
    std::fs::rename(&partial, &path)?;
    Ok(path)
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The unit of a Real variable, directly or through its declared type.
pub fn unit_of<'a>(description: &'a FmiModelDescription, variable: &'a ScalarVariable) -> &'a str {
    let VariableValue::Real(real) = &variable.value else {
        return "";
    };
    if let Some(unit) = real.unit.as_deref() {
        return unit;
    }
    let declared = real.declared_type.as_deref().and_then(|name| {
        description
            .type_definitions
            .as_ref()?
            .simple_types
            .iter()
            .find(|simple_type| simple_type.name == name)
    });
    declared
        .and_then(|simple_type| simple_type.real.unit.as_deref())
        .unwrap_or("")
}

fn start_of(variable: &ScalarVariable) -> String {
    match &variable.value {
        VariableValue::Real(real) => real.start.map(|v| v.to_string()),
        VariableValue::Integer(integer) => integer.start.map(|v| v.to_string()),
        VariableValue::Boolean(boolean) => boolean.start.map(|v| v.to_string()),
        VariableValue::String(string) => string.start.clone(),
    }
    .unwrap_or_default()
}

/// `documentation/index.html`: what the FMU is, its variables with units, an example.
pub fn documentation_html(definition: &dyn FmuDefinition, description: &FmiModelDescription) -> String {
    let id = escape(&definition.model_identifier());
    let mut html = String::new();
    let _ = write!(
        html,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head><meta charset=\"utf-8\"><title>{id}</title>\n\
         <style>body{{font-family:sans-serif;max-width:60em;margin:2em auto}}\
         table{{border-collapse:collapse}}td,th{{border:1px solid #999;padding:2px 6px}}</style>\
         </head>\n<body>\n<h1>{id}</h1>\n<p>{summary}</p>\n\
         <p>FMI 2.0 co-simulation FMU built by robofmu. GUID <code>{guid}</code>. \
         Variable names are 1-based and structured (<code>q[1]</code>); \
         an output connects to the input of the same name of another robofmu FMU. \
         Parameters can be set between fmi2Instantiate and fmi2ExitInitializationMode; \
         they are checked at fmi2ExitInitializationMode.</p>\n",
        summary = escape(&definition.summary()),
        guid = escape(&description.guid),
    );
    for (title, causalities) in [
        ("Inputs", &[Causality::Input][..]),
        ("Outputs", &[Causality::Output][..]),
        (
            "Parameters",
            &[Causality::Parameter, Causality::CalculatedParameter][..],
        ),
        ("Other variables", &[Causality::Local, Causality::Independent][..]),
    ] {
        let variables: Vec<&ScalarVariable> = description
            .model_variables
            .variables
            .iter()
            .filter(|variable| causalities.contains(&variable.causality))
            .collect();
        if variables.is_empty() {
            continue;
        }
        let _ = write!(
            html,
            "<h2>{title}</h2>\n<table>\n<tr><th>name</th><th>unit</th><th>start</th>\
             <th>variability</th><th>description</th></tr>\n"
        );
        for variable in variables {
            let _ = writeln!(
                html,
                "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{:?}</td><td>{}</td></tr>",
                escape(&variable.name),
                escape(unit_of(description, variable)),
                escape(&start_of(variable)),
                variable.variability,
                escape(variable.description.as_deref().unwrap_or("")),
            );
        }
        html.push_str("</table>\n");
    }
    let _ = write!(
        html,
        "<h2>Example</h2>\n{}\n</body>\n</html>\n",
        definition.example_html()
    );
    html
}
