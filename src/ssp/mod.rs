//! SSP 1.0 packages of every closed loop: `robofmu build` writes
//! `fmus/ssp/<robot>_<law>.ssp` for the 27 arm × law loops, so that SSP importers (fmpy's
//! `simulate_ssp`, OSP libcosim, OMSimulator, SSP editors) run a loop without a master
//! written for it, and users can swap in FMUs of their own.
//!
//! One `.ssp` (a zip) holds:
//! - `resources/<robot>_trajectory.fmu`, `resources/<robot>_<law>.fmu`,
//!   `resources/<robot>_plant.fmu`: copies of the files in `fmus/`, byte for byte;
//! - `SystemStructure.ssd`: components `trajectory`, `controller`, `plant`, each with a
//!   connector per input, output and parameter of its FMU (typed, Reals with their unit);
//!   connections by name (every input from the one output of the same name: trajectory and
//!   plant → controller, controller `tau[i]` → plant); a default experiment 0–10 s with
//!   libcosim's fixed-step annotation (h = 1 ms); OMSimulator's fixed-step master
//!   annotation (h = 1 ms); the nominal parameter set bound to every component;
//! - `<set>.ssd` for the other parameter sets: the same system with that set bound (SSP
//!   variants: an importer that takes an `.ssd` path runs a scenario by name);
//! - `resources/<set>/<component>.ssv`: the parameter set of one component, names relative
//!   to it (what the SSDs bind), and `resources/<set>.ssv`: the same values for the whole
//!   system, names `component.variable` (what `fmpy.ssp.simulate_ssp(parameter_set=…)`
//!   takes).
//!
//! The parameter sets ([`ParameterSetName`]) come from [`crate::scenarios`]: the
//! controller's gains, trajectory, initial state and internal step of the thesis table of
//! the arm (5.3, 5.6, 5.10), the plant's uncertainty of its "No Error", "Constant Error"
//! and "Time-varying Error" rows, and the nominal arm (no uncertainty) with the same
//! controller. Every set lists every parameter of every component (the FMU's start value
//! where the scenario leaves it), so a set applied after another leaves nothing behind.

mod check;
pub mod xml;

use std::fs::File;
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};

use modeldesc::{Causality, FmiModelDescription, Unit, VariableValue};
use zip::CompressionMethod;
use zip::write::{SimpleFileOptions, ZipWriter};

pub use check::{CheckedComponent, CheckedSystem, ConnectionNames, check_ssp};
use xml::{
    Component, Connection, Connector, ConnectorKind, Parameter, ParameterSet, ParameterValue, SystemStructure,
    ValueType,
};

use crate::control::Law;
use crate::dynamics::ArmState;
use crate::fmu::{FmuKind, Robot, package, runtime_description};
use crate::scenarios::{DISTURBANCE_ROWS, PlantUncertainty, Scenario};
use crate::simulate::SimulationConfig;
use crate::trajectory::Trajectory;
use crate::uncertainty::{Disturbance, DisturbanceKind, Uncertainty};

/// Namespace of robofmu's own annotation on the system (`robofmu:Components`, one
/// `robofmu:Fmu component= modelIdentifier= guid=` per component).
pub const NS_ROBOFMU: &str = "urn:robofmu:ssp-annotation:1";

/// The folder of `fmus/` (or `--out`) the packages go to.
pub const SSP_DIR: &str = "ssp";

/// The component names of every package: parameter paths are `plant.seed`, ….
pub const TRAJECTORY: &str = "trajectory";
pub const CONTROLLER: &str = "controller";
pub const PLANT: &str = "plant";

/// The parameter sets of every package, by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ParameterSetName {
    /// The nominal arm: no perturbation, payload, friction or disturbance.
    Nominal,
    /// The thesis' "No Error" row: perturbed plant, payload, friction, no disturbance.
    Perturbed,
    /// "Constant Error": the perturbed plant and a constant disturbance.
    ConstantDisturbance,
    /// "Time-varying Error": the perturbed plant and a sinusoidal disturbance.
    TimeVaryingDisturbance,
}

impl ParameterSetName {
    pub const ALL: [ParameterSetName; 4] = [
        ParameterSetName::Nominal,
        ParameterSetName::Perturbed,
        ParameterSetName::ConstantDisturbance,
        ParameterSetName::TimeVaryingDisturbance,
    ];

    /// The set's name: its `.ssv` folder, its variant `.ssd` and the `ParameterSet` name.
    pub fn name(self) -> &'static str {
        match self {
            ParameterSetName::Nominal => "nominal",
            ParameterSetName::Perturbed => "perturbed",
            ParameterSetName::ConstantDisturbance => "constant_disturbance",
            ParameterSetName::TimeVaryingDisturbance => "time_varying_disturbance",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|set| set.name() == name)
    }

    /// The variant `.ssd` that binds this set (the nominal one is the default SSD).
    pub fn ssd_file(self) -> String {
        match self {
            ParameterSetName::Nominal => "SystemStructure.ssd".to_owned(),
            other => format!("{}.ssd", other.name()),
        }
    }

    /// The disturbance row of the thesis tables, or `None` for the nominal arm.
    fn disturbance(self) -> Option<DisturbanceKind> {
        match self {
            ParameterSetName::Nominal => None,
            ParameterSetName::Perturbed => Some(DisturbanceKind::None),
            ParameterSetName::ConstantDisturbance => Some(DisturbanceKind::Constant),
            ParameterSetName::TimeVaryingDisturbance => Some(DisturbanceKind::Sinusoidal),
        }
    }
}

/// Anything that stops a package from being written or read.
#[derive(Debug)]
pub enum SspError {
    Io(io::Error),
    Zip(zip::result::ZipError),
    Description(modeldesc::Error),
    /// A package or its inputs are not what they must be: the message names the culprit.
    Invalid(String),
}

impl std::fmt::Display for SspError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SspError::Io(error) => write!(f, "{error}"),
            SspError::Zip(error) => write!(f, "zip: {error}"),
            SspError::Description(error) => write!(f, "model description: {error}"),
            SspError::Invalid(message) => f.write_str(message),
        }
    }
}

impl std::error::Error for SspError {}

impl From<io::Error> for SspError {
    fn from(error: io::Error) -> Self {
        SspError::Io(error)
    }
}

impl From<zip::result::ZipError> for SspError {
    fn from(error: zip::result::ZipError) -> Self {
        SspError::Zip(error)
    }
}

impl From<modeldesc::Error> for SspError {
    fn from(error: modeldesc::Error) -> Self {
        SspError::Description(error)
    }
}

fn invalid(message: impl Into<String>) -> SspError {
    SspError::Invalid(message.into())
}

/// Parameter values of one loop under one set, by FMU variable name; what a component's
/// FMU declares and the set does not name keeps the FMU's start value.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoopValues {
    pub trajectory: Vec<(String, f64)>,
    pub controller: Vec<(String, f64)>,
    pub plant: Vec<(String, f64)>,
}

/// What one loop runs under one set: the scenario's gain overrides, plant, reference,
/// initial state and step settings.
struct LoopScenario<const N: usize> {
    gains: Vec<(String, f64)>,
    uncertainty: Uncertainty<N>,
    trajectory: Trajectory<N>,
    initial: ArmState<N>,
    config: SimulationConfig,
}

/// The scenario of `law` in `table` for the disturbance row `kind`; for a law the table
/// does not list, the table's plant and trajectory with the law's default gains.
fn table_scenario<const N: usize>(
    table: Vec<Scenario<N>>,
    uncertainty: PlantUncertainty<N>,
    law: Law,
    kind: DisturbanceKind,
) -> Result<LoopScenario<N>, SspError> {
    let row = DISTURBANCE_ROWS
        .iter()
        .find(|(row_kind, _)| *row_kind == kind)
        .map(|(_, label)| *label)
        .ok_or_else(|| invalid(format!("no thesis row for disturbance {kind:?}")))?;
    if let Some(s) = table.iter().find(|s| s.law == law && s.row == row) {
        return Ok(LoopScenario {
            gains: s.gains.iter().map(|(n, v)| ((*n).to_owned(), *v)).collect(),
            uncertainty: s.uncertainty,
            trajectory: s.trajectory,
            initial: s.initial,
            config: s.config,
        });
    }
    let any = table
        .iter()
        .find(|s| s.row == row)
        .ok_or_else(|| invalid(format!("the scenario table has no row {row:?}")))?;
    Ok(LoopScenario {
        gains: Vec::new(),
        uncertainty: uncertainty.with_disturbance(kind),
        trajectory: any.trajectory,
        initial: any.initial,
        config: any.config,
    })
}

fn indexed(name: &str, values: impl IntoIterator<Item = f64>) -> impl Iterator<Item = (String, f64)> {
    let name = name.to_owned();
    values
        .into_iter()
        .enumerate()
        .map(move |(i, v)| (format!("{name}[{}]", i + 1), v))
}

/// The FMU parameter values of a scenario: the plant's as the plant FMU reads them back
/// into an [`Uncertainty`] (`Disturbance::from_parameters`), the trajectory's per joint.
fn values_of<const N: usize>(scenario: LoopScenario<N>) -> LoopValues {
    let LoopScenario {
        gains,
        uncertainty,
        trajectory,
        initial,
        config,
    } = scenario;
    let j = |f: fn(&crate::trajectory::Sinusoid) -> f64| trajectory.joints.iter().map(f).collect::<Vec<_>>();
    let trajectory_values = indexed("amplitude", j(|s| s.amplitude))
        .chain(indexed("omega", j(|s| s.omega)))
        .chain(indexed("phase", j(|s| s.phase)))
        .chain(indexed("offset", j(|s| s.offset)))
        .collect();
    let zeros = vec![0.0; N];
    let (kind, amplitude, omega, phase) = match uncertainty.disturbance {
        Disturbance::None => (DisturbanceKind::None, zeros.clone(), zeros.clone(), zeros),
        Disturbance::Constant { torque } => (
            DisturbanceKind::Constant,
            torque.iter().copied().collect(),
            zeros.clone(),
            zeros,
        ),
        Disturbance::Sinusoidal {
            amplitude,
            omega,
            phase,
        } => (
            DisturbanceKind::Sinusoidal,
            amplitude.iter().copied().collect(),
            omega.iter().copied().collect(),
            phase.iter().copied().collect(),
        ),
    };
    let plant = indexed("q0", initial.q.iter().copied())
        .chain(indexed("qd0", initial.qd.iter().copied()))
        .chain([
            ("internal_step".to_owned(), config.internal_step),
            ("uncertainty".to_owned(), uncertainty.perturbation.relative_size),
            ("seed".to_owned(), uncertainty.perturbation.seed as f64),
            ("payload_mass".to_owned(), uncertainty.payload_mass),
        ])
        .chain(indexed("friction", uncertainty.friction.iter().copied()))
        .chain([("disturbance_kind".to_owned(), kind as i32 as f64)])
        .chain(indexed("disturbance_amplitude", amplitude))
        .chain(indexed("disturbance_omega", omega))
        .chain(indexed("disturbance_phase", phase))
        .collect();
    LoopValues {
        trajectory: trajectory_values,
        controller: gains,
        plant,
    }
}

/// The values of `set` for the `robot` × `law` loop, from [`crate::scenarios`]: the
/// nominal set is the "No Error" scenario with the plant's uncertainty taken away.
pub fn loop_values(robot: Robot, law: Law, set: ParameterSetName) -> Result<LoopValues, SspError> {
    let kind = set.disturbance().unwrap_or(DisturbanceKind::None);
    let nominal = set == ParameterSetName::Nominal;
    match thesis_table(robot) {
        Some(table) => (table.loop_values)(law, kind, nominal),
        None => Err(SspError::Invalid(format!(
            "arm {:?}: the thesis' parameter sets are for its three arms only",
            robot.name()
        ))),
    }
}

/// The thesis table of a built-in arm's registry entry, if it has one.
fn thesis_table(robot: Robot) -> Option<&'static crate::arms::ThesisTable> {
    match robot {
        Robot::Builtin(arm) => arm.thesis_table.as_ref(),
        Robot::Loaded(_) => None,
    }
}

/// The values of the `law` loop in the row of `kind` of a thesis table (`table`, with the
/// arm's `uncertainty`); `nominal` takes the plant's uncertainty away. The hook of the
/// built-in arms' registry entries ([`crate::arms::ThesisTable`]).
pub(crate) fn thesis_loop_values<const N: usize>(
    table: Vec<Scenario<N>>,
    uncertainty: PlantUncertainty<N>,
    law: Law,
    kind: DisturbanceKind,
    nominal: bool,
) -> Result<LoopValues, SspError> {
    let mut scenario = table_scenario(table, uncertainty, law, kind)?;
    if nominal {
        scenario.uncertainty = Uncertainty::nominal();
    }
    Ok(values_of(scenario))
}

/// One component of a package: its name, its FMU and that FMU's description.
struct Member {
    name: &'static str,
    kind: FmuKind,
    description: FmiModelDescription,
}

impl Member {
    fn source(&self) -> String {
        format!("resources/{}.fmu", self.kind.model_identifier())
    }
}

fn members(robot: Robot, law: Law) -> Result<Vec<Member>, SspError> {
    [
        (TRAJECTORY, FmuKind::Trajectory(robot)),
        (CONTROLLER, FmuKind::Controller(robot, law)),
        (PLANT, FmuKind::Plant(robot)),
    ]
    .into_iter()
    .map(|(name, kind)| {
        let definition = kind
            .definition()
            .ok_or_else(|| invalid(format!("{kind} is not implemented")))?;
        Ok(Member {
            name,
            kind,
            description: runtime_description(definition.as_ref())?,
        })
    })
    .collect()
}

fn connector_kind(causality: Causality) -> Option<ConnectorKind> {
    match causality {
        Causality::Input => Some(ConnectorKind::Input),
        Causality::Output => Some(ConnectorKind::Output),
        Causality::Parameter => Some(ConnectorKind::Parameter),
        Causality::CalculatedParameter => Some(ConnectorKind::CalculatedParameter),
        _ => None,
    }
}

fn value_type(description: &FmiModelDescription, variable: &modeldesc::ScalarVariable) -> ValueType {
    match &variable.value {
        VariableValue::Real(_) => {
            let unit = package::unit_of(description, variable);
            ValueType::Real((!unit.is_empty()).then(|| unit.to_owned()))
        }
        VariableValue::Integer(_) => ValueType::Integer,
        VariableValue::Boolean(_) => ValueType::Boolean,
        VariableValue::String(_) => ValueType::String,
    }
}

fn connectors(member: &Member) -> Vec<Connector> {
    member
        .description
        .model_variables
        .variables
        .iter()
        .filter_map(|variable| {
            Some(Connector {
                name: variable.name.clone(),
                kind: connector_kind(variable.causality)?,
                value_type: value_type(&member.description, variable),
            })
        })
        .collect()
}

/// Every input from the one output of the same name on another component ("names are
/// the contract"); an input nobody provides, or two providers, is an error.
fn connections(members: &[Member]) -> Result<Vec<Connection>, SspError> {
    let mut connections = Vec::new();
    for end in members {
        for input in end.description.model_variables.variables.iter() {
            if input.causality != Causality::Input {
                continue;
            }
            let providers: Vec<&Member> = members
                .iter()
                .filter(|start| {
                    start.name != end.name
                        && start
                            .description
                            .variable(&input.name)
                            .is_some_and(|v| v.causality == Causality::Output)
                })
                .collect();
            match providers.as_slice() {
                [start] => connections.push(Connection {
                    start_element: start.name.to_owned(),
                    start_connector: input.name.clone(),
                    end_element: end.name.to_owned(),
                    end_connector: input.name.clone(),
                }),
                [] => return Err(invalid(format!("{}.{}: no component outputs it", end.name, input.name))),
                _ => {
                    return Err(invalid(format!(
                        "{}.{}: several components output it",
                        end.name, input.name
                    )));
                }
            }
        }
    }
    Ok(connections)
}

fn units_named<'a>(members: &[Member], names: impl IntoIterator<Item = &'a str>) -> Vec<Unit> {
    let mut units: Vec<Unit> = Vec::new();
    for name in names {
        if units.iter().any(|unit| unit.name == name) {
            continue;
        }
        let definition = members.iter().find_map(|member| {
            member
                .description
                .unit_definitions
                .as_ref()?
                .units
                .iter()
                .find(|unit| unit.name == name)
        });
        units.push(definition.cloned().unwrap_or(Unit {
            name: name.to_owned(),
            base_unit: None,
            display_units: Vec::new(),
        }));
    }
    units
}

fn generation_tool() -> String {
    format!("robofmu {}", env!("CARGO_PKG_VERSION"))
}

/// The parameters of one component under `values`: every parameter its FMU declares, in
/// declaration order, typed as declared.
fn component_parameters(member: &Member, values: &[(String, f64)]) -> Result<Vec<Parameter>, SspError> {
    let id = member.kind.model_identifier();
    for (name, _) in values {
        let declared = member.description.variable(name);
        if !declared.is_some_and(|v| v.causality == Causality::Parameter) {
            return Err(invalid(format!("scenario parameter {name} is not a parameter of {id}")));
        }
    }
    let mut parameters = Vec::new();
    for variable in &member.description.model_variables.variables {
        if variable.causality != Causality::Parameter {
            continue;
        }
        let given = values.iter().find(|(name, _)| *name == variable.name).map(|(_, v)| *v);
        let value = match &variable.value {
            VariableValue::Real(real) => {
                let unit = package::unit_of(&member.description, variable);
                let value = given
                    .or(real.start)
                    .ok_or_else(|| invalid(format!("{id}.{} has no start", variable.name)))?;
                ParameterValue::Real(value, (!unit.is_empty()).then(|| unit.to_owned()))
            }
            VariableValue::Integer(integer) => {
                let value = match given {
                    Some(v) if v.fract() == 0.0 && v.abs() <= i32::MAX as f64 => v as i32,
                    Some(v) => {
                        return Err(invalid(format!(
                            "{id}.{} is an Integer; the scenario gives {v}",
                            variable.name
                        )));
                    }
                    None => integer.start.unwrap_or(0),
                };
                ParameterValue::Integer(value)
            }
            VariableValue::Boolean(boolean) => {
                ParameterValue::Boolean(given.map_or(boolean.start.unwrap_or(false), |v| v != 0.0))
            }
            VariableValue::String(string) => ParameterValue::String(string.start.clone().unwrap_or_default()),
        };
        parameters.push(Parameter {
            name: variable.name.clone(),
            value,
        });
    }
    Ok(parameters)
}

fn set_description(robot: Robot, law: Law, set: ParameterSetName) -> String {
    let table = thesis_table(robot).map_or("-", |table| table.label);
    let what = match set {
        ParameterSetName::Nominal => "nominal arm (no perturbation, payload, friction or disturbance)".to_owned(),
        other => {
            let kind = other.disturbance().unwrap_or(DisturbanceKind::None);
            let row = DISTURBANCE_ROWS
                .iter()
                .find(|(k, _)| *k == kind)
                .map_or("", |(_, label)| *label);
            format!("thesis table {table}, row \"{row}\" (perturbed plant)")
        }
    };
    format!(
        "{} × {}: {what}; gains, trajectory and uncertainty from robofmu::scenarios",
        robot.name(),
        law.name()
    )
}

fn parameter_units(members: &[Member], parameters: &[Parameter]) -> Vec<Unit> {
    units_named(
        members,
        parameters.iter().filter_map(|p| match &p.value {
            ParameterValue::Real(_, Some(unit)) => Some(unit.as_str()),
            _ => None,
        }),
    )
}

/// Every file of the `robot` × `law` package but the FMUs: (path in the archive, text).
pub fn package_documents(robot: Robot, law: Law) -> Result<Vec<(String, String)>, SspError> {
    let members = members(robot, law)?;
    let name = FmuKind::Controller(robot, law).model_identifier();
    let connections = connections(&members)?;
    let mut documents = Vec::new();
    for set in ParameterSetName::ALL {
        let values = loop_values(robot, law, set)?;
        let mut system_parameters = Vec::new();
        for member in &members {
            let given = match member.name {
                TRAJECTORY => &values.trajectory,
                CONTROLLER => &values.controller,
                _ => &values.plant,
            };
            let parameters = component_parameters(member, given)?;
            system_parameters.extend(parameters.iter().map(|p| Parameter {
                name: format!("{}.{}", member.name, p.name),
                value: p.value.clone(),
            }));
            let parameter_set = ParameterSet {
                name: set.name().to_owned(),
                description: format!("{} — component {}", set_description(robot, law, set), member.name),
                units: parameter_units(&members, &parameters),
                parameters,
                generation_tool: generation_tool(),
            };
            documents.push((
                format!("resources/{}/{}.ssv", set.name(), member.name),
                parameter_set.to_xml()?,
            ));
        }
        let system_set = ParameterSet {
            name: set.name().to_owned(),
            description: format!(
                "{} — whole system, names component.variable",
                set_description(robot, law, set)
            ),
            units: parameter_units(&members, &system_parameters),
            parameters: system_parameters,
            generation_tool: generation_tool(),
        };
        documents.push((format!("resources/{}.ssv", set.name()), system_set.to_xml()?));

        let components: Vec<Component> = members
            .iter()
            .map(|member| Component {
                name: member.name.to_owned(),
                source: member.source(),
                description: member.description.description.clone().unwrap_or_default(),
                model_identifier: member.kind.model_identifier(),
                guid: member.description.guid.clone(),
                connectors: connectors(member),
                parameter_sources: vec![format!("resources/{}/{}.ssv", set.name(), member.name)],
            })
            .collect();
        let units = units_named(
            &members,
            components
                .iter()
                .flat_map(|c| &c.connectors)
                .filter_map(|c| match &c.value_type {
                    ValueType::Real(Some(unit)) => Some(unit.as_str()),
                    _ => None,
                }),
        );
        let config = SimulationConfig::default();
        let ssd = SystemStructure {
            name: name.clone(),
            description: format!(
                "Closed loop {name}: trajectory → controller → plant, τ back to the plant; parameter set \"{}\": {}",
                set.name(),
                set_description(robot, law, set)
            ),
            components,
            connections: connections.clone(),
            units,
            start_time: 0.0,
            stop_time: config.duration,
            step_size: config.step,
            generation_tool: generation_tool(),
        };
        documents.push((set.ssd_file(), ssd.to_xml()?));
    }
    Ok(documents)
}

/// The GUID in an `.fmu`'s `modelDescription.xml`.
fn guid_in_fmu(path: &Path) -> Result<String, SspError> {
    let mut archive = zip::ZipArchive::new(File::open(path)?)?;
    let mut xml = String::new();
    archive.by_name("modelDescription.xml")?.read_to_string(&mut xml)?;
    let description = modeldesc::from_xml(&xml)
        .map_err(|e| invalid(format!("{}: unreadable modelDescription.xml: {e}", path.display())))?;
    Ok(description.guid)
}

/// Write `<out_dir>/<robot>_<law>.ssp` with the FMUs of `fmu_dir` inside.
pub fn write_closed_loop(robot: Robot, law: Law, fmu_dir: &Path, out_dir: &Path) -> Result<PathBuf, SspError> {
    let name = FmuKind::Controller(robot, law).model_identifier();
    let documents = package_documents(robot, law)?;
    let path = out_dir.join(format!("{name}.ssp"));
    let partial = out_dir.join(format!(".{name}.ssp.partial"));
    let mut zip = ZipWriter::new(File::create(&partial)?);
    let text = SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        .last_modified_time(zip::DateTime::default());
    // An .fmu is a zip already: stored, so that it comes out as the same bytes cheaply.
    let stored = text.compression_method(CompressionMethod::Stored);
    for member in members(robot, law)? {
        let fmu_path = fmu_dir.join(format!("{}.fmu", member.kind.model_identifier()));
        let found = guid_in_fmu(&fmu_path).map_err(|e| invalid(format!("{}: {e}", fmu_path.display())))?;
        if found != member.description.guid {
            return Err(invalid(format!(
                "{} has GUID {found}, this robofmu builds {}: rebuild the FMUs first",
                fmu_path.display(),
                member.description.guid
            )));
        }
        zip.start_file(member.source(), stored)?;
        zip.write_all(&std::fs::read(&fmu_path)?)?;
    }
    for (file, content) in documents {
        zip.start_file(file, text)?;
        zip.write_all(content.as_bytes())?;
    }
    zip.finish()?;
    std::fs::rename(&partial, &path)?;
    Ok(path)
}

/// Every closed loop of the catalogue into `<fmu_dir>/ssp/` (see the module docs). Each
/// package is read back with [`check_ssp`] under every variant before the next is
/// written, so a package this writes is one `robofmu check-ssp` accepts.
pub fn write_closed_loops(fmu_dir: &Path) -> Result<Vec<PathBuf>, SspError> {
    let out_dir = fmu_dir.join(SSP_DIR);
    std::fs::create_dir_all(&out_dir)?;
    let mut written = Vec::new();
    // The built-in arms with a thesis table (the parameter sets come from it).
    for robot in Robot::all().filter(|robot| thesis_table(*robot).is_some()) {
        for law in Law::ALL {
            let path = write_closed_loop(robot, law, fmu_dir, &out_dir)?;
            for set in ParameterSetName::ALL {
                check_ssp(&path, Some(&set.ssd_file()))
                    .map_err(|e| invalid(format!("{} fails its own check: {e}", path.display())))?;
            }
            written.push(path);
        }
    }
    Ok(written)
}
