//! The written file: header, well-formedness, attribute omission, and a serde round trip.

mod common;

use modeldesc::{VariableDecl, VariableValue};
use quick_xml::events::Event;

fn plant_xml() -> String {
    common::rr_plant().build().unwrap().to_xml().unwrap()
}

#[test]
fn starts_with_the_utf8_header_and_the_root_element() {
    let xml = plant_xml();
    let mut lines = xml.lines();
    assert_eq!(lines.next(), Some(r#"<?xml version="1.0" encoding="UTF-8"?>"#));
    assert!(
        lines
            .next()
            .unwrap()
            .starts_with(r#"<fmiModelDescription fmiVersion="2.0""#)
    );
    assert!(xml.ends_with("</fmiModelDescription>\n"));
    assert!(xml.contains("\n  <CoSimulation "), "indented two spaces");
}

#[test]
fn is_well_formed() {
    for xml in [plant_xml(), common::rr_fbl().build().unwrap().to_xml().unwrap()] {
        let mut reader = quick_xml::Reader::from_str(&xml);
        reader.config_mut().check_end_names = true;
        let (mut depth, mut roots) = (0i32, 0);
        loop {
            match reader.read_event().expect("well-formed XML") {
                Event::Start(_) => {
                    if depth == 0 {
                        roots += 1;
                    }
                    depth += 1;
                }
                Event::End(_) => depth -= 1,
                Event::Empty(element) => {
                    for attribute in element.attributes() {
                        attribute.expect("well-formed attribute");
                    }
                }
                Event::Eof => break,
                _ => {}
            }
        }
        assert_eq!((depth, roots), (0, 1));
    }
}

#[test]
fn optional_attributes_are_omitted_not_emptied() {
    let xml = plant_xml();
    // The only empty attribute value allowed is `dependencies=""` (depends on nothing).
    let empties = xml.matches(r#"="""#).count();
    let dependencies = xml.matches(r#"dependencies="""#).count();
    assert_eq!(empties, dependencies);
    assert_eq!(dependencies, 4);
    // Inputs and the independent variable never carry `initial`.
    for line in xml.lines().filter(|l| l.contains(r#"causality="input""#)) {
        assert!(!line.contains("initial="), "{line}");
    }
    assert!(!xml.contains("copyright="));
    assert!(!xml.contains("tolerance="));
}

#[test]
fn round_trips_through_serde() {
    for declaration in [common::rr_plant(), common::rr_fbl()] {
        let built = declaration.build().unwrap();
        let parsed = modeldesc::from_xml(&built.to_xml().unwrap()).unwrap();
        assert_eq!(parsed, built);
        let plant_like = parsed
            .model_structure
            .outputs
            .as_ref()
            .unwrap()
            .unknowns
            .iter()
            .filter(|unknown| unknown.dependencies == Some(vec![]))
            .count();
        let expected = if built.model_name == "rr_plant" { 4 } else { 0 };
        assert_eq!(plant_like, expected);
    }
}

/// The robofmu FMUs declare no Boolean or String variable: this pins how those two are
/// written (attribute order, escaping) and read back.
#[test]
fn writes_boolean_and_string_variables() {
    let mut built = common::rr_plant()
        .variable(VariableDecl::parameter("enabled", 0.0).boolean(Some(true)))
        .variable(VariableDecl::parameter("label", 0.0).string(Some("a < b".into())))
        .build()
        .unwrap();
    // The builder has no declaredType for these types: set it on the model.
    for variable in &mut built.model_variables.variables {
        match &mut variable.value {
            VariableValue::Boolean(boolean) => boolean.declared_type = Some("Switch".into()),
            VariableValue::String(string) => string.declared_type = Some("Label".into()),
            _ => {}
        }
    }
    let xml = built.to_xml().unwrap();
    for element in [
        r#"<Boolean declaredType="Switch" start="true"/>"#,
        r#"<String declaredType="Label" start="a &lt; b"/>"#,
    ] {
        assert!(xml.contains(element), "{element} not in\n{xml}");
    }
    assert_eq!(modeldesc::from_xml(&xml).unwrap(), built);
}

#[test]
fn escapes_markup_in_text() {
    let declaration = common::rr_plant().description(r#"a < b & "c" > d"#);
    let xml = declaration.build().unwrap().to_xml().unwrap();
    assert!(xml.contains("&lt;") && xml.contains("&amp;") && xml.contains("&quot;"));
    let parsed = modeldesc::from_xml(&xml).unwrap();
    assert_eq!(parsed.description.as_deref(), Some(r#"a < b & "c" > d"#));
}

/// Leaves the samples in cargo's test scratch directory (`target/tmp/`), so that external
/// validators (fmpy's XSD check) can be pointed at them.
#[test]
fn writes_samples_for_external_validators() {
    let directory = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("modeldesc-samples");
    for declaration in [common::rr_plant(), common::rr_fbl()] {
        let built = declaration.build().unwrap();
        let folder = directory.join(&built.co_simulation.model_identifier);
        std::fs::create_dir_all(&folder).unwrap();
        let path = folder.join("modelDescription.xml");
        std::fs::write(&path, built.to_xml().unwrap()).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), built.to_xml().unwrap());
    }
}
