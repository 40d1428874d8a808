//! Reading an `.ssp` back and refusing what an importer would trip over, with a message
//! naming the element: a component whose FMU is not in the archive (or has no
//! `modelDescription.xml`), a connector or connection naming a variable its FMU does not
//! declare (or of another type, or the wrong direction), a parameter binding whose `.ssv`
//! is missing, and a parameter that its FMU does not declare or whose type differs from
//! the declared one. `robofmu check-ssp` runs it; it reads any SSP 1.0 package of FMUs,
//! not only ours.

use std::collections::HashMap;
use std::fs::File;
use std::io::{Cursor, Read};
use std::path::Path;

use quick_xml::XmlVersion;
use quick_xml::events::{BytesStart, Event};
use quick_xml::reader::Reader;

use super::xml::ParameterValue;
use super::{SspError, invalid};

/// A connection: (start element, start connector, end element, end connector).
pub type ConnectionNames = (String, String, String, String);

/// A component as checked: its FMU and every parameter bound to it, in binding order.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckedComponent {
    pub name: String,
    pub source: String,
    pub connectors: usize,
    pub parameters: Vec<(String, ParameterValue)>,
}

/// What [`check_ssp`] found valid.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckedSystem {
    pub ssd: String,
    pub components: Vec<CheckedComponent>,
    pub connections: Vec<ConnectionNames>,
}

/// One variable of an FMU's `modelDescription.xml`.
#[derive(Clone, Debug)]
struct FmuVariable {
    causality: String,
    type_name: String,
}

#[derive(Default)]
struct SsdConnector {
    name: String,
    kind: String,
    type_name: Option<String>,
}

#[derive(Default)]
struct SsdComponent {
    name: String,
    source: String,
    connectors: Vec<SsdConnector>,
    bindings: Vec<String>,
}

fn attribute(element: &BytesStart, name: &str) -> Result<Option<String>, SspError> {
    for attribute in element.attributes() {
        let attribute = attribute.map_err(|e| invalid(format!("malformed attribute: {e}")))?;
        if attribute.key.local_name().as_ref() == name {
            let value = attribute
                .normalized_value(XmlVersion::Implicit1_0)
                .map_err(|e| invalid(format!("attribute {name}: {e}")))?;
            return Ok(Some(value.into_owned()));
        }
    }
    Ok(None)
}

fn required(element: &BytesStart, name: &str, what: &str) -> Result<String, SspError> {
    attribute(element, name)?.ok_or_else(|| invalid(format!("{what} lacks the attribute {name}")))
}

fn local(element: &BytesStart) -> String {
    element.local_name().as_ref().to_owned()
}

/// Every start or empty element of `xml` with its depth, in document order.
fn elements(xml: &str, file: &str) -> Result<Vec<(usize, BytesStart<'static>)>, SspError> {
    let mut reader = Reader::from_str(xml);
    let mut depth = 0usize;
    let mut out = Vec::new();
    loop {
        match reader.read_event() {
            Ok(Event::Start(element)) => {
                out.push((depth, element.into_owned()));
                depth += 1;
            }
            Ok(Event::Empty(element)) => out.push((depth, element.into_owned())),
            Ok(Event::End(_)) => depth = depth.saturating_sub(1),
            Ok(Event::Eof) => return Ok(out),
            Ok(_) => {}
            Err(e) => {
                return Err(invalid(format!(
                    "{file}: not well-formed XML at byte {}: {e}",
                    reader.buffer_position()
                )));
            }
        }
    }
}

fn read_entry(archive: &mut zip::ZipArchive<Cursor<Vec<u8>>>, name: &str) -> Option<Vec<u8>> {
    let mut entry = archive.by_name(name).ok()?;
    let mut bytes = Vec::new();
    entry.read_to_end(&mut bytes).ok()?;
    Some(bytes)
}

fn text(bytes: Vec<u8>, file: &str) -> Result<String, SspError> {
    String::from_utf8(bytes).map_err(|_| invalid(format!("{file} is not UTF-8")))
}

/// The variables of the FMU whose bytes are `fmu` (`file` names it in messages).
fn fmu_variables(fmu: Vec<u8>, file: &str) -> Result<HashMap<String, FmuVariable>, SspError> {
    let mut archive =
        zip::ZipArchive::new(Cursor::new(fmu)).map_err(|e| invalid(format!("{file} is not a zip archive: {e}")))?;
    let xml = read_entry(&mut archive, "modelDescription.xml")
        .ok_or_else(|| invalid(format!("{file} has no modelDescription.xml")))?;
    let xml = text(xml, &format!("{file}/modelDescription.xml"))?;
    let mut variables = HashMap::new();
    let mut current: Option<(usize, String, String)> = None;
    for (depth, element) in elements(&xml, &format!("{file}/modelDescription.xml"))? {
        match local(&element).as_str() {
            "ScalarVariable" => {
                let name = required(&element, "name", &format!("{file}: a ScalarVariable"))?;
                let causality = attribute(&element, "causality")?.unwrap_or_else(|| "local".to_owned());
                current = Some((depth, name, causality));
            }
            type_name @ ("Real" | "Integer" | "Boolean" | "String" | "Enumeration") => {
                // The type element right under the ScalarVariable (not one of its annotations).
                if let Some((_, name, causality)) = current.take_if(|(d, ..)| *d + 1 == depth) {
                    variables.insert(
                        name,
                        FmuVariable {
                            causality,
                            type_name: type_name.to_owned(),
                        },
                    );
                }
            }
            _ => {}
        }
    }
    Ok(variables)
}

fn parse_ssd(xml: &str, file: &str) -> Result<(Vec<SsdComponent>, Vec<ConnectionNames>), SspError> {
    let mut components: Vec<SsdComponent> = Vec::new();
    let mut connections = Vec::new();
    let mut stack: Vec<String> = Vec::new();
    for (depth, element) in elements(xml, file)? {
        stack.truncate(depth);
        let name = local(&element);
        let parent = stack.last().map(String::as_str);
        match (name.as_str(), parent) {
            ("Component", Some("Elements")) => components.push(SsdComponent {
                name: required(&element, "name", &format!("{file}: a Component"))?,
                source: required(&element, "source", &format!("{file}: a Component"))?,
                ..SsdComponent::default()
            }),
            ("Connector", Some("Connectors")) if stack.iter().any(|e| e == "Component") => {
                if let Some(component) = components.last_mut() {
                    let what = format!("{file}: a connector of component {}", component.name);
                    component.connectors.push(SsdConnector {
                        name: required(&element, "name", &what)?,
                        kind: required(&element, "kind", &what)?,
                        type_name: None,
                    });
                }
            }
            (type_name @ ("Real" | "Integer" | "Boolean" | "String" | "Enumeration" | "Binary"), Some("Connector")) => {
                if let Some(connector) = components.last_mut().and_then(|c| c.connectors.last_mut()) {
                    connector.type_name = Some(type_name.to_owned());
                }
            }
            ("ParameterBinding", Some("ParameterBindings")) if stack.iter().any(|e| e == "Component") => {
                if let (Some(component), Some(source)) = (components.last_mut(), attribute(&element, "source")?) {
                    component.bindings.push(source);
                }
            }
            ("Connection", Some("Connections")) => {
                let what = format!("{file}: a Connection");
                connections.push((
                    required(&element, "startElement", &what)?,
                    required(&element, "startConnector", &what)?,
                    required(&element, "endElement", &what)?,
                    required(&element, "endConnector", &what)?,
                ));
            }
            _ => {}
        }
        stack.push(name);
    }
    Ok((components, connections))
}

/// The parameters of an `.ssv`: (name, type element, value text).
fn parse_ssv(xml: &str, file: &str) -> Result<Vec<(String, String, String)>, SspError> {
    let mut parameters: Vec<(String, String, String)> = Vec::new();
    let mut pending: Option<String> = None;
    for (_, element) in elements(xml, file)? {
        match local(&element).as_str() {
            "Parameter" => {
                if let Some(name) = pending.take() {
                    return Err(invalid(format!("{file}, parameter {name}: no value element")));
                }
                pending = Some(required(&element, "name", &format!("{file}: a Parameter"))?);
            }
            type_name @ ("Real" | "Integer" | "Boolean" | "String" | "Enumeration" | "Binary") => {
                if let Some(name) = pending.take() {
                    let value = required(&element, "value", &format!("{file}, parameter {name}"))?;
                    parameters.push((name, type_name.to_owned(), value));
                }
            }
            _ => {}
        }
    }
    if let Some(name) = pending {
        return Err(invalid(format!("{file}, parameter {name}: no value element")));
    }
    Ok(parameters)
}

fn parameter_value(type_name: &str, value: &str) -> Option<ParameterValue> {
    match type_name {
        "Real" => value
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .map(|v| ParameterValue::Real(v, None)),
        "Integer" => value.trim().parse::<i32>().ok().map(ParameterValue::Integer),
        "Boolean" => match value.trim() {
            "true" | "1" => Some(ParameterValue::Boolean(true)),
            "false" | "0" => Some(ParameterValue::Boolean(false)),
            _ => None,
        },
        "String" => Some(ParameterValue::String(value.to_owned())),
        _ => None,
    }
}

/// Checks the `.ssp` at `path`, reading `ssd` inside it (`None`: `SystemStructure.ssd`).
pub fn check_ssp(path: &Path, ssd: Option<&str>) -> Result<CheckedSystem, SspError> {
    let package = path.display().to_string();
    let mut bytes = Vec::new();
    File::open(path)
        .map_err(|e| invalid(format!("{package}: {e}")))?
        .read_to_end(&mut bytes)?;
    let mut archive = zip::ZipArchive::new(Cursor::new(bytes))
        .map_err(|e| invalid(format!("{package} is not a zip archive: {e}")))?;
    let ssd_file = ssd.unwrap_or("SystemStructure.ssd").to_owned();
    let ssd_xml = read_entry(&mut archive, &ssd_file).ok_or_else(|| invalid(format!("{package} has no {ssd_file}")))?;
    let ssd_xml = text(ssd_xml, &ssd_file)?;
    let (components, connections) = parse_ssd(&ssd_xml, &ssd_file)?;
    if components.is_empty() {
        return Err(invalid(format!("{ssd_file}: the system has no components")));
    }

    let mut fmus: HashMap<String, HashMap<String, FmuVariable>> = HashMap::new();
    let mut checked = Vec::new();
    for component in &components {
        let what = format!("{ssd_file}, component {}", component.name);
        // SSP sources are URIs relative to the SSD, which sits at the archive's root.
        let entry = component.source.trim_start_matches("./");
        let fmu = read_entry(&mut archive, entry)
            .ok_or_else(|| invalid(format!("{what}: its FMU {} is not in {package}", component.source)))?;
        let variables = fmu_variables(fmu, &component.source).map_err(|e| invalid(format!("{what}: {e}")))?;
        for connector in &component.connectors {
            let variable = variables.get(&connector.name).ok_or_else(|| {
                invalid(format!(
                    "{what}, connector {}: {} declares no variable {}",
                    connector.name, component.source, connector.name
                ))
            })?;
            if let Some(type_name) = &connector.type_name
                && *type_name != variable.type_name
            {
                return Err(invalid(format!(
                    "{what}, connector {}: typed {type_name}, but {} declares it {}",
                    connector.name, component.source, variable.type_name
                )));
            }
            if connector.kind != variable.causality {
                return Err(invalid(format!(
                    "{what}, connector {}: kind {}, but {} declares causality {}",
                    connector.name, connector.kind, component.source, variable.causality
                )));
            }
        }
        let mut parameters = Vec::new();
        for source in &component.bindings {
            let binding = format!("{what}, parameter binding {source}");
            let ssv = read_entry(&mut archive, source.trim_start_matches("./"))
                .ok_or_else(|| invalid(format!("{binding}: the file is not in {package}")))?;
            let ssv = text(ssv, source)?;
            for (name, type_name, value) in parse_ssv(&ssv, source)? {
                let at = format!("{source}, parameter {name}");
                let variable = variables
                    .get(&name)
                    .ok_or_else(|| invalid(format!("{at}: {} declares no variable {name}", component.source)))?;
                if !matches!(variable.causality.as_str(), "parameter" | "input") {
                    return Err(invalid(format!(
                        "{at}: {} declares {name} with causality {}, not a parameter",
                        component.source, variable.causality
                    )));
                }
                if type_name != variable.type_name {
                    return Err(invalid(format!(
                        "{at}: given as {type_name}, but {} declares {name} {}",
                        component.source, variable.type_name
                    )));
                }
                let parsed = parameter_value(&type_name, &value)
                    .ok_or_else(|| invalid(format!("{at}: {value:?} is not a valid {type_name}")))?;
                parameters.push((name, parsed));
            }
        }
        checked.push(CheckedComponent {
            name: component.name.clone(),
            source: component.source.clone(),
            connectors: component.connectors.len(),
            parameters,
        });
        fmus.insert(component.name.clone(), variables);
    }

    for (start_element, start_connector, end_element, end_connector) in &connections {
        let what = format!("{ssd_file}, connection {start_element}.{start_connector} → {end_element}.{end_connector}");
        let mut end_type = None;
        for (element, connector, direction) in [
            (start_element, start_connector, "output"),
            (end_element, end_connector, "input"),
        ] {
            let component = components
                .iter()
                .find(|c| c.name == *element)
                .ok_or_else(|| invalid(format!("{what}: there is no component {element}")))?;
            let variable = fmus[element.as_str()]
                .get(connector.as_str())
                .ok_or_else(|| invalid(format!("{what}: {} declares no variable {connector}", component.source)))?;
            if !component.connectors.iter().any(|c| c.name == *connector) {
                return Err(invalid(format!(
                    "{what}: component {element} has no connector {connector}"
                )));
            }
            if variable.causality != direction {
                return Err(invalid(format!(
                    "{what}: {element}.{connector} is an {} of {}, not an {direction}",
                    variable.causality, component.source
                )));
            }
            if let Some(other) = end_type.replace(variable.type_name.clone())
                && other != variable.type_name
            {
                return Err(invalid(format!(
                    "{what}: connects a {other} to a {}",
                    variable.type_name
                )));
            }
        }
    }
    Ok(CheckedSystem {
        ssd: ssd_file,
        components: checked,
        connections: connections.clone(),
    })
}
