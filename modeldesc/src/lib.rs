//! The FMI 2.0 `modelDescription.xml` of robofmu's FMUs: serde types and a writer.
