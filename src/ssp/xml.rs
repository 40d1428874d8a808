//! SSP 1.0 documents as data, and their XML: `SystemStructure.ssd` (System Structure
//! Description) and `.ssv` parameter sets, written with quick-xml's event writer.
//!
//! Only the subset robofmu writes: one system of FMU components, connectors typed Real
//! (with a unit) or Integer, connections by name, parameter bindings that point at `.ssv`
//! files, a default experiment and the two tool annotations below. Element order follows
//! the XML schemas `SystemStructureDescription.xsd` and `SystemStructureParameterValues.xsd`
//! of SSP 1.0 (tests validate every written file against them).

use std::io;

use modeldesc::{BaseUnit, Unit};
use quick_xml::Writer;
use quick_xml::events::{BytesDecl, Event};

pub const NS_SSD: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
pub const NS_SSC: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
pub const NS_SSV: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";
/// OSP libcosim's annotation namespace (`osp:FixedStepAlgorithm` in the default experiment).
pub const NS_OSP: &str = "http://opensimulationplatform.com/SSP/OSPAnnotations";
/// OpenModelica OMSimulator's annotation namespace, as its own SSD export writes it.
pub const NS_OMS: &str = "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd";

/// The kind of a connector (SSP 1.0 `kind`); FMI causalities map one to one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConnectorKind {
    Input,
    Output,
    Parameter,
    CalculatedParameter,
}

impl ConnectorKind {
    pub fn as_str(self) -> &'static str {
        match self {
            ConnectorKind::Input => "input",
            ConnectorKind::Output => "output",
            ConnectorKind::Parameter => "parameter",
            ConnectorKind::CalculatedParameter => "calculatedParameter",
        }
    }
}

/// The type of a connector or parameter (SSP `ssc:Real`, `ssc:Integer`, …).
#[derive(Clone, Debug, PartialEq)]
pub enum ValueType {
    /// A Real with its unit (`None`: dimensionless, no unit declared).
    Real(Option<String>),
    Integer,
    Boolean,
    String,
}

impl ValueType {
    /// The FMI / SSP element name of the type.
    pub fn name(&self) -> &'static str {
        match self {
            ValueType::Real(_) => "Real",
            ValueType::Integer => "Integer",
            ValueType::Boolean => "Boolean",
            ValueType::String => "String",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Connector {
    pub name: String,
    pub kind: ConnectorKind,
    pub value_type: ValueType,
}

/// One FMU of the system.
#[derive(Clone, Debug, PartialEq)]
pub struct Component {
    /// The element name connections and parameter paths use ("plant").
    pub name: String,
    /// The FMU inside the archive, relative to the SSD ("resources/rr_plant.fmu").
    pub source: String,
    pub description: String,
    /// The FMU's modelIdentifier and GUID, kept in the system's `org.robofmu` annotation
    /// (`robofmu:Fmu component= modelIdentifier= guid=`) so that a reader can tell which
    /// catalogue entry the component was built from.
    pub model_identifier: String,
    pub guid: String,
    pub connectors: Vec<Connector>,
    /// `.ssv` files bound to this component, applied in order (names relative to it).
    pub parameter_sources: Vec<String>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Connection {
    pub start_element: String,
    pub start_connector: String,
    pub end_element: String,
    pub end_connector: String,
}

/// A whole `.ssd`.
#[derive(Clone, Debug, PartialEq)]
pub struct SystemStructure {
    /// The SSD's `name` (and its system's).
    pub name: String,
    pub description: String,
    pub components: Vec<Component>,
    pub connections: Vec<Connection>,
    /// Every unit a connector names.
    pub units: Vec<Unit>,
    pub start_time: f64,
    pub stop_time: f64,
    /// Fixed communication step of the annotations for libcosim and OMSimulator.
    pub step_size: f64,
    pub generation_tool: String,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ParameterValue {
    /// A value and its unit (which the set's `Units` then defines).
    Real(f64, Option<String>),
    Integer(i32),
    Boolean(bool),
    String(String),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    pub name: String,
    pub value: ParameterValue,
}

/// A whole `.ssv`.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterSet {
    pub name: String,
    pub description: String,
    pub parameters: Vec<Parameter>,
    pub units: Vec<Unit>,
    pub generation_tool: String,
}

/// `xs:double` text of a finite value: Rust's shortest round-trip form, so a reader
/// parses back the same bits.
fn double(value: f64) -> String {
    format!("{value:?}")
}

fn new_writer() -> io::Result<Writer<Vec<u8>>> {
    let mut writer = Writer::new_with_indent(Vec::new(), b' ', 2);
    writer.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))?;
    Ok(writer)
}

fn finish(writer: Writer<Vec<u8>>) -> String {
    let mut text = String::from_utf8(writer.into_inner()).expect("quick-xml writes the UTF-8 it is given");
    text.push('\n');
    text
}

fn write_units(writer: &mut Writer<Vec<u8>>, element: &str, units: &[Unit]) -> io::Result<()> {
    if units.is_empty() {
        return Ok(());
    }
    writer.create_element(element).write_inner_content(|w| {
        for unit in units {
            let base = unit.base_unit.clone().unwrap_or_default();
            w.create_element("ssc:Unit")
                .with_attribute(("name", unit.name.as_str()))
                .write_inner_content(|w| {
                    base_unit(w, &base)?;
                    Ok(())
                })?;
        }
        Ok(())
    })?;
    Ok(())
}

fn base_unit(writer: &mut Writer<Vec<u8>>, base: &BaseUnit) -> io::Result<()> {
    let mut attributes: Vec<(&str, String)> = Vec::new();
    for (name, exponent) in [
        ("kg", base.kg),
        ("m", base.m),
        ("s", base.s),
        ("A", base.ampere),
        ("K", base.kelvin),
        ("mol", base.mol),
        ("cd", base.cd),
        ("rad", base.rad),
    ] {
        if let Some(exponent) = exponent.filter(|&e| e != 0) {
            attributes.push((name, exponent.to_string()));
        }
    }
    if let Some(factor) = base.factor.filter(|&f| f != 1.0) {
        attributes.push(("factor", double(factor)));
    }
    if let Some(offset) = base.offset.filter(|&o| o != 0.0) {
        attributes.push(("offset", double(offset)));
    }
    writer
        .create_element("ssc:BaseUnit")
        .with_attributes(attributes.iter().map(|(k, v)| (*k, v.as_str())))
        .write_empty()?;
    Ok(())
}

fn type_element(writer: &mut Writer<Vec<u8>>, value_type: &ValueType) -> io::Result<()> {
    let element = writer.create_element(format!("ssc:{}", value_type.name()));
    match value_type {
        ValueType::Real(Some(unit)) => element.with_attribute(("unit", unit.as_str())).write_empty()?,
        _ => element.write_empty()?,
    };
    Ok(())
}

impl SystemStructure {
    /// The `.ssd` text.
    pub fn to_xml(&self) -> io::Result<String> {
        let mut writer = new_writer()?;
        writer
            .create_element("ssd:SystemStructureDescription")
            .with_attributes([
                ("xmlns:ssc", NS_SSC),
                ("xmlns:ssd", NS_SSD),
                ("xmlns:ssv", NS_SSV),
                ("xmlns:osp", NS_OSP),
                ("xmlns:oms", NS_OMS),
                ("xmlns:robofmu", super::NS_ROBOFMU),
                ("version", "1.0"),
                ("name", self.name.as_str()),
                ("generationTool", self.generation_tool.as_str()),
            ])
            .write_inner_content(|w| {
                self.write_system(w)?;
                write_units(w, "ssd:Units", &self.units)?;
                self.write_default_experiment(w)
            })?;
        Ok(finish(writer))
    }

    fn write_system(&self, writer: &mut Writer<Vec<u8>>) -> io::Result<()> {
        writer
            .create_element("ssd:System")
            .with_attributes([("name", self.name.as_str()), ("description", self.description.as_str())])
            .write_inner_content(|w| {
                w.create_element("ssd:Elements").write_inner_content(|w| {
                    for component in &self.components {
                        write_component(w, component)?;
                    }
                    Ok(())
                })?;
                write_empty_children(
                    w,
                    "ssd:Connections",
                    "ssd:Connection",
                    self.connections.iter().map(|c| {
                        [
                            ("startElement", c.start_element.as_str()),
                            ("startConnector", c.start_connector.as_str()),
                            ("endElement", c.end_element.as_str()),
                            ("endConnector", c.end_connector.as_str()),
                        ]
                    }),
                )?;
                let step = double(self.step_size);
                w.create_element("ssd:Annotations").write_inner_content(|w| {
                    // OMSimulator builds a system from an SSD only with its own annotation
                    // (a weakly coupled system stepped by its fixed-step master "oms-ma"),
                    // and it reads only the first `ssc:Annotation` here: this one first.
                    write_annotation(
                        w,
                        "org.openmodelica",
                        &["oms:Annotations", "oms:SimulationInformation", "oms:FixedStepMaster"],
                        &[("description", "oms-ma"), ("stepSize", step.as_str())],
                    )?;
                    // Each component's FMU by modelIdentifier and GUID. On the system, not on
                    // each component: OMSimulator refuses `ssd:Annotations` inside
                    // `ssd:Component` (valid SSP) and then aborts.
                    w.create_element("ssc:Annotation")
                        .with_attribute(("type", "org.robofmu"))
                        .write_inner_content(|w| {
                            write_empty_children(
                                w,
                                "robofmu:Components",
                                "robofmu:Fmu",
                                self.components.iter().map(|c| {
                                    [
                                        ("component", c.name.as_str()),
                                        ("modelIdentifier", c.model_identifier.as_str()),
                                        ("guid", c.guid.as_str()),
                                    ]
                                }),
                            )
                        })?;
                    Ok(())
                })?;
                Ok(())
            })?;
        Ok(())
    }

    fn write_default_experiment(&self, writer: &mut Writer<Vec<u8>>) -> io::Result<()> {
        let (start, stop, step) = (double(self.start_time), double(self.stop_time), double(self.step_size));
        writer
            .create_element("ssd:DefaultExperiment")
            .with_attributes([("startTime", start.as_str()), ("stopTime", stop.as_str())])
            .write_inner_content(|w| {
                // libcosim reads its algorithm and base step from this annotation.
                write_tool_annotation(
                    w,
                    "com.opensimulationplatform",
                    &["osp:Algorithm", "osp:FixedStepAlgorithm"],
                    &[("baseStepSize", step.as_str())],
                )
            })?;
        Ok(())
    }
}

/// A tool's annotation: `<ssd:Annotations><ssc:Annotation type="TOOL">` around the
/// `elements`, each one nested in the one before, the last one empty with `attributes`.
fn write_tool_annotation(
    writer: &mut Writer<Vec<u8>>,
    tool: &str,
    elements: &[&str],
    attributes: &[(&str, &str)],
) -> io::Result<()> {
    writer
        .create_element("ssd:Annotations")
        .write_inner_content(|w| write_annotation(w, tool, elements, attributes))?;
    Ok(())
}

/// `<ssc:Annotation type="TOOL">` around the nested `elements` (see [`write_tool_annotation`]).
fn write_annotation(
    writer: &mut Writer<Vec<u8>>,
    tool: &str,
    elements: &[&str],
    attributes: &[(&str, &str)],
) -> io::Result<()> {
    writer
        .create_element("ssc:Annotation")
        .with_attribute(("type", tool))
        .write_inner_content(|w| write_nested(w, elements, attributes))?;
    Ok(())
}

/// `<parent>` holding one empty `<child>` per item of `rows`, with that item's attributes.
fn write_empty_children<'a, A: IntoIterator<Item = (&'a str, &'a str)>>(
    writer: &mut Writer<Vec<u8>>,
    parent: &str,
    child: &str,
    rows: impl IntoIterator<Item = A>,
) -> io::Result<()> {
    writer.create_element(parent).write_inner_content(|w| {
        for attributes in rows {
            w.create_element(child).with_attributes(attributes).write_empty()?;
        }
        Ok(())
    })?;
    Ok(())
}

/// `elements` nested in one another, the innermost one empty with `attributes`.
fn write_nested(writer: &mut Writer<Vec<u8>>, elements: &[&str], attributes: &[(&str, &str)]) -> io::Result<()> {
    match elements {
        [] => {}
        [innermost] => {
            writer
                .create_element(*innermost)
                .with_attributes(attributes.iter().copied())
                .write_empty()?;
        }
        [outer, inner @ ..] => {
            writer
                .create_element(*outer)
                .write_inner_content(|w| write_nested(w, inner, attributes))?;
        }
    }
    Ok(())
}

fn write_component(writer: &mut Writer<Vec<u8>>, component: &Component) -> io::Result<()> {
    writer
        .create_element("ssd:Component")
        .with_attributes([
            ("name", component.name.as_str()),
            ("description", component.description.as_str()),
            ("type", "application/x-fmu-sharedlibrary"),
            ("source", component.source.as_str()),
        ])
        .write_inner_content(|w| {
            w.create_element("ssd:Connectors").write_inner_content(|w| {
                for connector in &component.connectors {
                    w.create_element("ssd:Connector")
                        .with_attributes([("name", connector.name.as_str()), ("kind", connector.kind.as_str())])
                        .write_inner_content(|w| type_element(w, &connector.value_type))?;
                }
                Ok(())
            })?;
            if !component.parameter_sources.is_empty() {
                w.create_element("ssd:ParameterBindings").write_inner_content(|w| {
                    for source in &component.parameter_sources {
                        w.create_element("ssd:ParameterBinding")
                            .with_attribute(("source", source.as_str()))
                            .write_empty()?;
                    }
                    Ok(())
                })?;
            }
            Ok(())
        })?;
    Ok(())
}

impl ParameterSet {
    /// The `.ssv` text.
    pub fn to_xml(&self) -> io::Result<String> {
        let mut writer = new_writer()?;
        writer
            .create_element("ssv:ParameterSet")
            .with_attributes([
                ("xmlns:ssc", NS_SSC),
                ("xmlns:ssv", NS_SSV),
                ("version", "1.0"),
                ("name", self.name.as_str()),
                ("description", self.description.as_str()),
                ("generationTool", self.generation_tool.as_str()),
            ])
            .write_inner_content(|w| {
                w.create_element("ssv:Parameters").write_inner_content(|w| {
                    for parameter in &self.parameters {
                        w.create_element("ssv:Parameter")
                            .with_attribute(("name", parameter.name.as_str()))
                            .write_inner_content(|w| {
                                let (element, value, unit) = match &parameter.value {
                                    ParameterValue::Real(v, unit) => ("ssv:Real", double(*v), unit.as_deref()),
                                    ParameterValue::Integer(v) => ("ssv:Integer", v.to_string(), None),
                                    ParameterValue::Boolean(v) => ("ssv:Boolean", v.to_string(), None),
                                    ParameterValue::String(v) => ("ssv:String", v.clone(), None),
                                };
                                let mut element = w.create_element(element).with_attribute(("value", value.as_str()));
                                if let Some(unit) = unit {
                                    element = element.with_attribute(("unit", unit));
                                }
                                element.write_empty()?;
                                Ok(())
                            })?;
                    }
                    Ok(())
                })?;
                write_units(w, "ssv:Units", &self.units)
            })?;
        Ok(finish(writer))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ssd_carries_the_libcosim_and_omsimulator_step_annotations() {
        let ssd = SystemStructure {
            name: "loop".into(),
            description: String::new(),
            components: Vec::new(),
            connections: Vec::new(),
            units: Vec::new(),
            start_time: 0.0,
            stop_time: 2.0,
            step_size: 1e-3,
            generation_tool: "robofmu".into(),
        };
        let text = ssd.to_xml().unwrap();
        let flat: String = text.lines().map(str::trim).collect();
        for annotation in [
            // OMSimulator's first: it reads only the first annotation of a system.
            r#"</ssd:Connections><ssd:Annotations><ssc:Annotation type="org.openmodelica"><oms:Annotations><oms:SimulationInformation><oms:FixedStepMaster description="oms-ma" stepSize="0.001"/></oms:SimulationInformation></oms:Annotations></ssc:Annotation><ssc:Annotation type="org.robofmu">"#,
            r#"<ssd:DefaultExperiment startTime="0.0" stopTime="2.0"><ssd:Annotations><ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.001"/></osp:Algorithm></ssc:Annotation></ssd:Annotations></ssd:DefaultExperiment>"#,
        ] {
            assert!(flat.contains(annotation), "{annotation} not in\n{text}");
        }
    }
}
