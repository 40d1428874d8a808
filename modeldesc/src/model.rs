//! Serde types for the FMI 2.0 Co-Simulation subset of `modelDescription.xml`.
//!
//! Field order is the attribute/element order of the FMI 2.0 XSD (`fmi2ModelDescription.xsd`,
//! `fmi2ScalarVariable.xsd`, ...): quick-xml writes fields in declaration order. Attribute
//! names use quick-xml's `@` prefix; every optional attribute carries
//! `skip_serializing_if = "Option::is_none"` so that `None` means "absent" (the standard's
//! default applies), never `attr=""`.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The root element `<fmiModelDescription>`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename = "fmiModelDescription")]
pub struct FmiModelDescription {
    /// Always `"2.0"` (FMI 2.0.x revisions all declare "2.0").
    #[serde(rename = "@fmiVersion")]
    pub fmi_version: String,
    #[serde(rename = "@modelName")]
    pub model_name: String,
    /// `{8-4-4-4-12}` fingerprint; see [`crate::content_guid`].
    #[serde(rename = "@guid")]
    pub guid: String,
    #[serde(rename = "@description", skip_serializing_if = "Option::is_none", default)]
    pub description: Option<String>,
    #[serde(rename = "@author", skip_serializing_if = "Option::is_none", default)]
    pub author: Option<String>,
    #[serde(rename = "@version", skip_serializing_if = "Option::is_none", default)]
    pub version: Option<String>,
    #[serde(rename = "@copyright", skip_serializing_if = "Option::is_none", default)]
    pub copyright: Option<String>,
    #[serde(rename = "@license", skip_serializing_if = "Option::is_none", default)]
    pub license: Option<String>,
    #[serde(rename = "@generationTool", skip_serializing_if = "Option::is_none", default)]
    pub generation_tool: Option<String>,
    /// ISO 8601 `YYYY-MM-DDThh:mm:ssZ`; does not feed the GUID.
    #[serde(rename = "@generationDateAndTime", skip_serializing_if = "Option::is_none", default)]
    pub generation_date_and_time: Option<String>,
    #[serde(rename = "@variableNamingConvention")]
    pub variable_naming_convention: VariableNamingConvention,
    /// Ignored for Co-Simulation but written (0) so that no tool has to guess.
    #[serde(rename = "@numberOfEventIndicators")]
    pub number_of_event_indicators: u32,

    #[serde(rename = "CoSimulation")]
    pub co_simulation: CoSimulation,
    #[serde(rename = "UnitDefinitions", skip_serializing_if = "Option::is_none", default)]
    pub unit_definitions: Option<UnitDefinitions>,
    #[serde(rename = "TypeDefinitions", skip_serializing_if = "Option::is_none", default)]
    pub type_definitions: Option<TypeDefinitions>,
    #[serde(rename = "LogCategories", skip_serializing_if = "Option::is_none", default)]
    pub log_categories: Option<LogCategories>,
    #[serde(rename = "DefaultExperiment", skip_serializing_if = "Option::is_none", default)]
    pub default_experiment: Option<DefaultExperiment>,
    #[serde(rename = "ModelVariables")]
    pub model_variables: ModelVariables,
    #[serde(rename = "ModelStructure")]
    pub model_structure: ModelStructure,
}

/// `variableNamingConvention`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum VariableNamingConvention {
    Flat,
    /// `q[1]`, `a.b`: what robofmu uses (docs/interface.md).
    Structured,
}

/// `<CoSimulation>`. Every capability is a plain field (not `Option`) so that each one is
/// always written explicitly: a reader never has to fall back on the standard's default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CoSimulation {
    #[serde(rename = "@modelIdentifier")]
    pub model_identifier: String,
    // fmi2FmuAttributes group, in XSD order.
    #[serde(rename = "@needsExecutionTool")]
    pub needs_execution_tool: bool,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    pub can_be_instantiated_only_once_per_process: bool,
    #[serde(rename = "@canNotUseMemoryManagementFunctions")]
    pub can_not_use_memory_management_functions: bool,
    #[serde(rename = "@canGetAndSetFMUstate")]
    pub can_get_and_set_fmu_state: bool,
    #[serde(rename = "@canSerializeFMUstate")]
    pub can_serialize_fmu_state: bool,
    #[serde(rename = "@providesDirectionalDerivative")]
    pub provides_directional_derivative: bool,
    // Co-Simulation specific attributes.
    #[serde(rename = "@canHandleVariableCommunicationStepSize")]
    pub can_handle_variable_communication_step_size: bool,
    #[serde(rename = "@canInterpolateInputs")]
    pub can_interpolate_inputs: bool,
    #[serde(rename = "@maxOutputDerivativeOrder")]
    pub max_output_derivative_order: u32,
    /// The standard's own spelling, "Asynchronuously".
    #[serde(rename = "@canRunAsynchronuously")]
    pub can_run_asynchronuously: bool,
}

impl CoSimulation {
    /// The capabilities of a robofmu FMU: variable step size yes (each `fmi2DoStep` splits
    /// its step into RK4 sub-steps), inputs held constant over a step (docs/conventions.md, so no
    /// interpolation and no output derivatives), no execution tool, any number of instances
    /// per process, Rust's allocator instead of the environment's callbacks, no FMU state
    /// save/restore and no directional derivatives. The FMU layer must flip a flag here if
    /// it implements the corresponding function.
    pub fn robofmu(model_identifier: impl Into<String>) -> Self {
        Self {
            model_identifier: model_identifier.into(),
            needs_execution_tool: false,
            can_be_instantiated_only_once_per_process: false,
            can_not_use_memory_management_functions: true,
            can_get_and_set_fmu_state: false,
            can_serialize_fmu_state: false,
            provides_directional_derivative: false,
            can_handle_variable_communication_step_size: true,
            can_interpolate_inputs: false,
            max_output_derivative_order: 0,
            can_run_asynchronuously: false,
        }
    }
}

/// `<UnitDefinitions>`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UnitDefinitions {
    #[serde(rename = "Unit", default)]
    pub units: Vec<Unit>,
}

/// `<Unit name="...">` with its SI decomposition and display units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Unit {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "BaseUnit", skip_serializing_if = "Option::is_none", default)]
    pub base_unit: Option<BaseUnit>,
    #[serde(rename = "DisplayUnit", default)]
    pub display_units: Vec<DisplayUnit>,
}

/// `<BaseUnit>`: exponents of the SI base units (plus `rad`), `value_SI = factor*value + offset`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct BaseUnit {
    #[serde(rename = "@kg", skip_serializing_if = "Option::is_none", default)]
    pub kg: Option<i32>,
    #[serde(rename = "@m", skip_serializing_if = "Option::is_none", default)]
    pub m: Option<i32>,
    #[serde(rename = "@s", skip_serializing_if = "Option::is_none", default)]
    pub s: Option<i32>,
    #[serde(rename = "@A", skip_serializing_if = "Option::is_none", default)]
    pub ampere: Option<i32>,
    #[serde(rename = "@K", skip_serializing_if = "Option::is_none", default)]
    pub kelvin: Option<i32>,
    #[serde(rename = "@mol", skip_serializing_if = "Option::is_none", default)]
    pub mol: Option<i32>,
    #[serde(rename = "@cd", skip_serializing_if = "Option::is_none", default)]
    pub cd: Option<i32>,
    #[serde(rename = "@rad", skip_serializing_if = "Option::is_none", default)]
    pub rad: Option<i32>,
    #[serde(rename = "@factor", skip_serializing_if = "Option::is_none", default)]
    pub factor: Option<f64>,
    #[serde(rename = "@offset", skip_serializing_if = "Option::is_none", default)]
    pub offset: Option<f64>,
}

/// `<DisplayUnit>`: `value_display = factor*value_unit + offset`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DisplayUnit {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "@factor", skip_serializing_if = "Option::is_none", default)]
    pub factor: Option<f64>,
    #[serde(rename = "@offset", skip_serializing_if = "Option::is_none", default)]
    pub offset: Option<f64>,
}

/// `<TypeDefinitions>`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TypeDefinitions {
    #[serde(rename = "SimpleType", default)]
    pub simple_types: Vec<SimpleType>,
}

/// `<SimpleType>`; robofmu only defines Real types.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimpleType {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "@description", skip_serializing_if = "Option::is_none", default)]
    pub description: Option<String>,
    #[serde(rename = "Real")]
    pub real: RealType,
}

/// `<Real>` inside a `<SimpleType>`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RealType {
    #[serde(rename = "@quantity", skip_serializing_if = "Option::is_none", default)]
    pub quantity: Option<String>,
    #[serde(rename = "@unit", skip_serializing_if = "Option::is_none", default)]
    pub unit: Option<String>,
    #[serde(rename = "@displayUnit", skip_serializing_if = "Option::is_none", default)]
    pub display_unit: Option<String>,
    #[serde(rename = "@relativeQuantity", skip_serializing_if = "Option::is_none", default)]
    pub relative_quantity: Option<bool>,
    #[serde(rename = "@min", skip_serializing_if = "Option::is_none", default)]
    pub min: Option<f64>,
    #[serde(rename = "@max", skip_serializing_if = "Option::is_none", default)]
    pub max: Option<f64>,
    #[serde(rename = "@nominal", skip_serializing_if = "Option::is_none", default)]
    pub nominal: Option<f64>,
    #[serde(rename = "@unbounded", skip_serializing_if = "Option::is_none", default)]
    pub unbounded: Option<bool>,
}

/// `<LogCategories>`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogCategories {
    #[serde(rename = "Category", default)]
    pub categories: Vec<Category>,
}

/// `<Category name="..." description="..."/>`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Category {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "@description", skip_serializing_if = "Option::is_none", default)]
    pub description: Option<String>,
}

/// `<DefaultExperiment>`; for Co-Simulation `stepSize` is the preferred communication step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DefaultExperiment {
    #[serde(rename = "@startTime", skip_serializing_if = "Option::is_none", default)]
    pub start_time: Option<f64>,
    #[serde(rename = "@stopTime", skip_serializing_if = "Option::is_none", default)]
    pub stop_time: Option<f64>,
    #[serde(rename = "@tolerance", skip_serializing_if = "Option::is_none", default)]
    pub tolerance: Option<f64>,
    #[serde(rename = "@stepSize", skip_serializing_if = "Option::is_none", default)]
    pub step_size: Option<f64>,
}

impl Default for DefaultExperiment {
    /// docs/conventions.md: t ∈ [0, 10] s, communication step 1 ms.
    fn default() -> Self {
        Self {
            start_time: Some(0.0),
            stop_time: Some(10.0),
            tolerance: None,
            step_size: Some(1e-3),
        }
    }
}

/// `<ModelVariables>`; a variable's 1-based position here is its ModelStructure index.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelVariables {
    #[serde(rename = "ScalarVariable", default)]
    pub variables: Vec<ScalarVariable>,
}

/// `causality`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    Input,
    Output,
    Local,
    Independent,
}

/// `variability`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum Variability {
    Constant,
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

/// `initial`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum Initial {
    Exact,
    Approx,
    Calculated,
}

/// `<ScalarVariable>`. Causality and variability are always written explicitly; `initial`
/// is written wherever the standard allows it (not for inputs and the independent variable).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScalarVariable {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "@valueReference")]
    pub value_reference: u32,
    #[serde(rename = "@description", skip_serializing_if = "Option::is_none", default)]
    pub description: Option<String>,
    #[serde(rename = "@causality")]
    pub causality: Causality,
    #[serde(rename = "@variability")]
    pub variability: Variability,
    #[serde(rename = "@initial", skip_serializing_if = "Option::is_none", default)]
    pub initial: Option<Initial>,
    /// The one type element (`<Real>`, `<Integer>`, `<Boolean>` or `<String>`).
    #[serde(rename = "$value")]
    pub value: VariableValue,
}

/// The type child of a `<ScalarVariable>`: exactly one of these.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum VariableValue {
    Real(RealVariable),
    Integer(IntegerVariable),
    Boolean(BooleanVariable),
    String(StringVariable),
}

impl VariableValue {
    /// Base type name as written in XML (`"Real"`, ...); value references are unique per base type.
    pub fn base_type(&self) -> &'static str {
        match self {
            Self::Real(_) => "Real",
            Self::Integer(_) => "Integer",
            Self::Boolean(_) => "Boolean",
            Self::String(_) => "String",
        }
    }

    /// Whether a `start` attribute is present.
    pub fn has_start(&self) -> bool {
        match self {
            Self::Real(r) => r.start.is_some(),
            Self::Integer(i) => i.start.is_some(),
            Self::Boolean(b) => b.start.is_some(),
            Self::String(s) => s.start.is_some(),
        }
    }
}

/// `<Real>` inside a `<ScalarVariable>` (XSD attribute order).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RealVariable {
    #[serde(rename = "@declaredType", skip_serializing_if = "Option::is_none", default)]
    pub declared_type: Option<String>,
    #[serde(rename = "@quantity", skip_serializing_if = "Option::is_none", default)]
    pub quantity: Option<String>,
    #[serde(rename = "@unit", skip_serializing_if = "Option::is_none", default)]
    pub unit: Option<String>,
    #[serde(rename = "@displayUnit", skip_serializing_if = "Option::is_none", default)]
    pub display_unit: Option<String>,
    #[serde(rename = "@min", skip_serializing_if = "Option::is_none", default)]
    pub min: Option<f64>,
    #[serde(rename = "@max", skip_serializing_if = "Option::is_none", default)]
    pub max: Option<f64>,
    #[serde(rename = "@nominal", skip_serializing_if = "Option::is_none", default)]
    pub nominal: Option<f64>,
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none", default)]
    pub start: Option<f64>,
}

/// `<Integer>` inside a `<ScalarVariable>`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct IntegerVariable {
    #[serde(rename = "@declaredType", skip_serializing_if = "Option::is_none", default)]
    pub declared_type: Option<String>,
    #[serde(rename = "@quantity", skip_serializing_if = "Option::is_none", default)]
    pub quantity: Option<String>,
    #[serde(rename = "@min", skip_serializing_if = "Option::is_none", default)]
    pub min: Option<i32>,
    #[serde(rename = "@max", skip_serializing_if = "Option::is_none", default)]
    pub max: Option<i32>,
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none", default)]
    pub start: Option<i32>,
}

/// `<Boolean>` or `<String>` inside a `<ScalarVariable>`: the two types whose only
/// attributes are `declaredType` and `start` (the XSD gives them no others).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StartOnlyVariable<T> {
    #[serde(rename = "@declaredType", skip_serializing_if = "Option::is_none", default)]
    pub declared_type: Option<String>,
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none", default)]
    pub start: Option<T>,
}

/// `<Boolean>` inside a `<ScalarVariable>`.
pub type BooleanVariable = StartOnlyVariable<bool>;

/// `<String>` inside a `<ScalarVariable>`.
pub type StringVariable = StartOnlyVariable<String>;

/// `<ModelStructure>`. Co-Simulation FMUs of robofmu expose no `<Derivatives>`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ModelStructure {
    #[serde(rename = "Outputs", skip_serializing_if = "Option::is_none", default)]
    pub outputs: Option<UnknownList>,
    #[serde(rename = "InitialUnknowns", skip_serializing_if = "Option::is_none", default)]
    pub initial_unknowns: Option<UnknownList>,
}

/// A list of `<Unknown>` elements (`<Outputs>`, `<InitialUnknowns>`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct UnknownList {
    #[serde(rename = "Unknown", default)]
    pub unknowns: Vec<Unknown>,
}

/// `<Unknown index=".." dependencies=".." dependenciesKind=".."/>`.
///
/// `dependencies`: `None` omits the attribute, which the standard reads as "depends on all
/// Knowns"; `Some(vec![])` writes `dependencies=""`, "depends on none" (a plant's outputs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Unknown {
    /// 1-based position of the variable in `<ModelVariables>`.
    #[serde(rename = "@index")]
    pub index: u32,
    #[serde(
        rename = "@dependencies",
        skip_serializing_if = "Option::is_none",
        serialize_with = "serialize_index_list",
        deserialize_with = "deserialize_index_list",
        default
    )]
    pub dependencies: Option<Vec<u32>>,
    #[serde(
        rename = "@dependenciesKind",
        skip_serializing_if = "Option::is_none",
        serialize_with = "serialize_kind_list",
        deserialize_with = "deserialize_kind_list",
        default
    )]
    pub dependencies_kind: Option<Vec<DependencyKind>>,
}

/// One entry of `dependenciesKind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum DependencyKind {
    Dependent,
    Constant,
    Fixed,
    Tunable,
    Discrete,
}

impl DependencyKind {
    fn as_str(self) -> &'static str {
        match self {
            Self::Dependent => "dependent",
            Self::Constant => "constant",
            Self::Fixed => "fixed",
            Self::Tunable => "tunable",
            Self::Discrete => "discrete",
        }
    }

    fn parse(word: &str) -> Option<Self> {
        [
            Self::Dependent,
            Self::Constant,
            Self::Fixed,
            Self::Tunable,
            Self::Discrete,
        ]
        .into_iter()
        .find(|kind| kind.as_str() == word)
    }
}

// The list attributes are written by hand as one space-separated string: this pins the exact
// text (an empty list must come out as `dependencies=""`), independent of how the XML
// serializer chooses to render sequences.
fn serialize_index_list<S: Serializer>(list: &Option<Vec<u32>>, s: S) -> Result<S::Ok, S::Error> {
    let joined = list.iter().flatten().map(u32::to_string);
    s.serialize_str(&joined.collect::<Vec<_>>().join(" "))
}

fn deserialize_index_list<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Vec<u32>>, D::Error> {
    let text = String::deserialize(d)?;
    text.split_ascii_whitespace()
        .map(|word| word.parse().map_err(serde::de::Error::custom))
        .collect::<Result<Vec<_>, _>>()
        .map(Some)
}

fn serialize_kind_list<S: Serializer>(list: &Option<Vec<DependencyKind>>, s: S) -> Result<S::Ok, S::Error> {
    let joined = list.iter().flatten().map(|kind| kind.as_str());
    s.serialize_str(&joined.collect::<Vec<_>>().join(" "))
}

fn deserialize_kind_list<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Vec<DependencyKind>>, D::Error> {
    let text = String::deserialize(d)?;
    text.split_ascii_whitespace()
        .map(|word| {
            DependencyKind::parse(word)
                .ok_or_else(|| serde::de::Error::custom(format!("bad dependenciesKind {word:?}")))
        })
        .collect::<Result<Vec<_>, _>>()
        .map(Some)
}
