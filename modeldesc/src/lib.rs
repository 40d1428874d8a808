//! The FMI 2.0 `modelDescription.xml` of robofmu's FMUs: serde types and a writer.
//!
//! # Design
//!
//! * **One declaration per FMU.** An FMU states its interface once, as a
//!   [`ModelDeclaration`] (variables with causality, variability, type, start, unit, bounds,
//!   and the dependencies of its outputs). [`ModelDeclaration::build`] checks it against the
//!   FMI 2.0 rules (causality × variability table, start-value rules, units and display units
//!   that exist, unique names and value references) and returns the complete
//!   [`FmiModelDescription`]: value references, `<ModelStructure>` and GUID included. The ABI
//!   looks its value references up in the same value
//!   ([`FmiModelDescription::value_reference`]), so the XML and the binary cannot drift.
//! * **Serde types, written with quick-xml.** The types in [`model`] mirror the XSD: field
//!   order is the standard's attribute/element order, `@`-prefixed names are attributes, and
//!   `None` always means "attribute absent" (never `attr=""`). Serde keeps the schema in plain
//!   data types that a reader can check against the standard line by line, instead of
//!   hand-written `write!` calls; quick-xml is the maintained XML crate with serde support
//!   and escapes attribute text correctly. The types also derive `Deserialize`, which the
//!   tests use for a round trip.
//! * **`dependencies` is `Option<Vec<u32>>`.** `None` omits the attribute (FMI: depends on
//!   every Known); `Some(vec![])` writes `dependencies=""` (depends on nothing), which is
//!   what a plant's outputs declare. The list is serialized by hand so that this text is
//!   pinned down.
//! * **Content-derived GUID** ([`content_guid`]). The SHA-256 of the XML written with an
//!   empty guid and without `generationDateAndTime`, as `{8-4-4-4-12}`. It is a pure function
//!   of the interface: a rebuild of the same declaration gives the same GUID, any change to
//!   the written interface (a variable, a unit, a flag, a description) gives a new one, so an
//!   importer can never pair an old XML with a new binary unnoticed. No registry of GUIDs to
//!   maintain, no random numbers.
//! * **Reproducible `generationDateAndTime`** ([`generation_date_and_time`]): taken from
//!   `SOURCE_DATE_EPOCH` (the reproducible-builds convention) when set, else the fixed
//!   [`FALLBACK_GENERATION_DATE_AND_TIME`] (the Unix epoch). It never feeds the GUID.
//! * **Only what is used is written.** Units and simple types come from catalogues
//!   ([`units::si_units`], [`units::robot_types`]); a description lists only those its
//!   variables reference, so growing the catalogue changes no existing GUID.
//!
//! # Testing
//!
//! The integration tests read every sample description back with `fmi-schema` 0.8, an
//! independent parser, and with this crate's own `Deserialize` (exact round trip). The
//! optional `tools/fmpy_validate.py` checks the samples against the FMI 2.0 XSD via fmpy.
//!
//! # Example
//!
//! ```
//! use modeldesc::{ModelDeclaration, VariableDecl};
//!
//! let description = ModelDeclaration::new("rr_plant")
//!     .description("RR planar arm")
//!     .variable(VariableDecl::input("tau[1]", 0.0).unit("N.m"))
//!     .variable(VariableDecl::output("q[1]").declared_type("Angle").depends_on_nothing())
//!     .variable(VariableDecl::parameter("q0[1]", 0.0).declared_type("Angle"))
//!     .build()
//!     .unwrap();
//! assert_eq!(description.value_reference("q[1]"), Some(1));
//! let xml = modeldesc::to_xml(&description).unwrap();
//! assert!(xml.starts_with(r#"<?xml version="1.0" encoding="UTF-8"?>"#));
//! ```

mod builder;
mod guid;
pub mod model;
pub mod units;

pub use builder::{Dependencies, ModelDeclaration, VariableDecl, default_log_categories};
pub use guid::{
    FALLBACK_GENERATION_DATE_AND_TIME, content_guid, format_utc, generation_date_and_time,
    generation_date_and_time_from,
};
pub use model::*;

use serde::Serialize;

/// Everything that can go wrong building or writing a model description.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The declaration breaks an FMI 2.0 rule; the message names the variable and the rule.
    #[error("invalid model declaration: {0}")]
    Declaration(String),
    /// `SOURCE_DATE_EPOCH` is set but is not an integer number of seconds.
    #[error("SOURCE_DATE_EPOCH is not an integer: {0:?}")]
    SourceDateEpoch(String),
    #[error("writing XML: {0}")]
    Xml(#[from] quick_xml::SeError),
}

/// The XML declaration every written file starts with.
pub const XML_HEADER: &str = r#"<?xml version="1.0" encoding="UTF-8"?>"#;

/// `description` as a UTF-8 `modelDescription.xml`: the XML header, then the document indented
/// by two spaces, ending in a newline.
pub fn to_xml(description: &FmiModelDescription) -> Result<String, Error> {
    let mut xml = String::from(XML_HEADER);
    xml.push('\n');
    let mut serializer = quick_xml::se::Serializer::new(&mut xml);
    serializer.indent(' ', 2);
    description.serialize(serializer)?;
    xml.push('\n');
    Ok(xml)
}

/// Read a `modelDescription.xml` written by [`to_xml`] (or any file within this subset).
pub fn from_xml(xml: &str) -> Result<FmiModelDescription, quick_xml::DeError> {
    quick_xml::de::from_str(xml)
}

impl FmiModelDescription {
    /// The variable of this name, if declared.
    pub fn variable(&self, name: &str) -> Option<&ScalarVariable> {
        self.model_variables
            .variables
            .iter()
            .find(|variable| variable.name == name)
    }

    /// The value reference of the variable of this name: what the ABI uses for it.
    pub fn value_reference(&self, name: &str) -> Option<u32> {
        self.variable(name).map(|variable| variable.value_reference)
    }

    /// The 1-based ModelStructure index of the variable of this name.
    pub fn index_of(&self, name: &str) -> Option<u32> {
        let position = self
            .model_variables
            .variables
            .iter()
            .position(|variable| variable.name == name)?;
        u32::try_from(position + 1).ok()
    }

    /// This description written as XML; see [`to_xml`].
    pub fn to_xml(&self) -> Result<String, Error> {
        to_xml(self)
    }
}
