//! The declaration API: one [`ModelDeclaration`] per FMU yields its [`FmiModelDescription`],
//! value references and ModelStructure included.

use std::collections::{HashMap, HashSet};

use crate::Error;
use crate::guid::{content_guid, generation_date_and_time};
use crate::model::{
    BooleanVariable, Category, Causality, CoSimulation, DefaultExperiment, FmiModelDescription, Initial,
    IntegerVariable, LogCategories, ModelStructure, ModelVariables, RealVariable, ScalarVariable, SimpleType,
    StringVariable, TypeDefinitions, Unit, UnitDefinitions, Unknown, UnknownList, Variability,
    VariableNamingConvention, VariableValue,
};
use crate::units::{robot_types, si_units};

/// What an Unknown of `<ModelStructure>` depends on.
#[derive(Debug, Clone, Default, PartialEq)]
pub enum Dependencies {
    /// Attribute omitted: the standard then assumes a dependency on every Known. Always
    /// truthful, never precise.
    #[default]
    All,
    /// `dependencies=""`: no direct feedthrough (a plant's outputs depend on its state only).
    Nothing,
    /// `dependencies="i j ..."`: the named variables (inputs, or for initial unknowns also
    /// parameters), resolved to 1-based indices at build time.
    On(Vec<String>),
}

/// One variable of a declaration. Start from a causality constructor, then refine.
#[derive(Debug, Clone, PartialEq)]
pub struct VariableDecl {
    pub name: String,
    /// `None`: the variable's 0-based position in the declaration.
    pub value_reference: Option<u32>,
    pub description: Option<String>,
    pub causality: Causality,
    pub variability: Variability,
    /// `None`: the standard's default for the causality/variability pair.
    pub initial: Option<Initial>,
    pub value: VariableValue,
    /// Only for outputs: the `<Outputs>` dependencies.
    pub output_dependencies: Dependencies,
    /// For outputs with initial approx/calculated and calculated parameters: the
    /// `<InitialUnknowns>` dependencies.
    pub initial_dependencies: Dependencies,
}

impl VariableDecl {
    fn new(name: impl Into<String>, causality: Causality, variability: Variability) -> Self {
        Self {
            name: name.into(),
            value_reference: None,
            description: None,
            causality,
            variability,
            initial: None,
            value: VariableValue::Real(RealVariable::default()),
            output_dependencies: Dependencies::All,
            initial_dependencies: Dependencies::All,
        }
    }

    /// A continuous Real input with the given start value (inputs must have one).
    pub fn input(name: impl Into<String>, start: f64) -> Self {
        Self::new(name, Causality::Input, Variability::Continuous).start(start)
    }

    /// A continuous Real output, `initial="calculated"` (no start value).
    pub fn output(name: impl Into<String>) -> Self {
        Self::new(name, Causality::Output, Variability::Continuous)
    }

    /// A Real parameter, variability `fixed` (settable up to the end of initialization,
    /// which is what fmpy batch runs need), `initial="exact"`.
    pub fn parameter(name: impl Into<String>, start: f64) -> Self {
        Self::new(name, Causality::Parameter, Variability::Fixed).start(start)
    }

    /// A Real calculated parameter, variability `fixed`, `initial="calculated"`.
    pub fn calculated_parameter(name: impl Into<String>) -> Self {
        Self::new(name, Causality::CalculatedParameter, Variability::Fixed)
    }

    /// A continuous Real local variable, `initial="calculated"`.
    pub fn local(name: impl Into<String>) -> Self {
        Self::new(name, Causality::Local, Variability::Continuous)
    }

    /// An explicit value reference instead of the declaration position.
    pub fn value_reference(mut self, value_reference: u32) -> Self {
        self.value_reference = Some(value_reference);
        self
    }

    pub fn description(mut self, description: impl Into<String>) -> Self {
        self.description = Some(description.into());
        self
    }

    pub fn variability(mut self, variability: Variability) -> Self {
        self.variability = variability;
        self
    }

    /// Variability `tunable`: may also change between communication points.
    pub fn tunable(self) -> Self {
        self.variability(Variability::Tunable)
    }

    pub fn initial(mut self, initial: Initial) -> Self {
        self.initial = Some(initial);
        self
    }

    fn real_mut(&mut self) -> &mut RealVariable {
        if !matches!(self.value, VariableValue::Real(_)) {
            self.value = VariableValue::Real(RealVariable::default());
        }
        match &mut self.value {
            VariableValue::Real(real) => real,
            _ => unreachable!("just made Real"),
        }
    }

    /// Real start value (makes the variable Real if it was not).
    pub fn start(mut self, start: f64) -> Self {
        self.real_mut().start = Some(start);
        self
    }

    /// Unit of a Real variable; must be in the declaration's unit catalogue.
    pub fn unit(mut self, unit: impl Into<String>) -> Self {
        self.real_mut().unit = Some(unit.into());
        self
    }

    /// Display unit of a Real variable; must be a display unit of its unit.
    pub fn display_unit(mut self, display_unit: impl Into<String>) -> Self {
        self.real_mut().display_unit = Some(display_unit.into());
        self
    }

    /// Declared type (a SimpleType of the catalogue) of a Real variable; it supplies the
    /// unit, so [`Self::unit`] is then usually unnecessary.
    pub fn declared_type(mut self, type_name: impl Into<String>) -> Self {
        self.real_mut().declared_type = Some(type_name.into());
        self
    }

    pub fn min(mut self, min: f64) -> Self {
        self.real_mut().min = Some(min);
        self
    }

    pub fn max(mut self, max: f64) -> Self {
        self.real_mut().max = Some(max);
        self
    }

    pub fn nominal(mut self, nominal: f64) -> Self {
        self.real_mut().nominal = Some(nominal);
        self
    }

    /// Make the variable an Integer with optional start and bounds. Integers cannot be
    /// continuous: an input/output/local becomes `discrete`.
    pub fn integer(mut self, start: Option<i32>, min: Option<i32>, max: Option<i32>) -> Self {
        self.value = VariableValue::Integer(IntegerVariable {
            start,
            min,
            max,
            ..IntegerVariable::default()
        });
        self.make_discrete_if_continuous();
        self
    }

    /// Make the variable a Boolean with an optional start value.
    pub fn boolean(mut self, start: Option<bool>) -> Self {
        self.value = VariableValue::Boolean(BooleanVariable {
            start,
            ..BooleanVariable::default()
        });
        self.make_discrete_if_continuous();
        self
    }

    /// Make the variable a String with an optional start value.
    pub fn string(mut self, start: Option<String>) -> Self {
        self.value = VariableValue::String(StringVariable {
            start,
            ..StringVariable::default()
        });
        self.make_discrete_if_continuous();
        self
    }

    fn make_discrete_if_continuous(&mut self) {
        if self.variability == Variability::Continuous {
            self.variability = Variability::Discrete;
        }
    }

    /// `<Outputs>`: depends on the named inputs only (direct feedthrough).
    pub fn depends_on<I, S>(mut self, knowns: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        self.output_dependencies = Dependencies::On(knowns.into_iter().map(Into::into).collect());
        self
    }

    /// `<Outputs>`: `dependencies=""`, no direct feedthrough.
    pub fn depends_on_nothing(mut self) -> Self {
        self.output_dependencies = Dependencies::Nothing;
        self
    }

    /// `<InitialUnknowns>` dependencies of this variable.
    pub fn initial_dependencies(mut self, dependencies: Dependencies) -> Self {
        self.initial_dependencies = dependencies;
        self
    }
}

/// Everything one FMU declares. [`Self::build`] checks it against the FMI 2.0 rules and
/// returns the model description; the FMU's ABI takes its value references from the same
/// result ([`FmiModelDescription::value_reference`]), so XML and binary cannot drift.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelDeclaration {
    pub model_name: String,
    pub description: Option<String>,
    pub author: Option<String>,
    pub version: Option<String>,
    pub license: Option<String>,
    pub copyright: Option<String>,
    pub generation_tool: Option<String>,
    /// `None`: [`generation_date_and_time`] (from `SOURCE_DATE_EPOCH`) at build time.
    pub generation_date_and_time: Option<String>,
    pub co_simulation: CoSimulation,
    pub log_categories: Vec<Category>,
    pub default_experiment: Option<DefaultExperiment>,
    /// Units variables may use; only those used are written.
    pub unit_catalogue: Vec<Unit>,
    /// Simple types variables may use; only those used are written.
    pub type_catalogue: Vec<SimpleType>,
    pub variables: Vec<VariableDecl>,
}

/// The log categories robofmu FMUs offer (the names the FMI 2.0 standard suggests).
pub fn default_log_categories() -> Vec<Category> {
    [
        ("logEvents", "Log events"),
        ("logStatusWarning", "Log messages with status fmi2Warning"),
        ("logStatusDiscard", "Log messages with status fmi2Discard"),
        ("logStatusError", "Log messages with status fmi2Error"),
        ("logStatusFatal", "Log messages with status fmi2Fatal"),
        ("logAll", "Log all messages"),
    ]
    .into_iter()
    .map(|(name, description)| Category {
        name: name.to_owned(),
        description: Some(description.to_owned()),
    })
    .collect()
}

impl ModelDeclaration {
    /// A declaration with robofmu's defaults: modelName = modelIdentifier, the capabilities of
    /// [`CoSimulation::robofmu`], the default log categories, the docs/conventions.md default experiment,
    /// `generationTool = "robofmu modeldesc <version>"`, the SI unit and robot type catalogues.
    pub fn new(model_identifier: impl Into<String>) -> Self {
        let model_identifier = model_identifier.into();
        Self {
            model_name: model_identifier.clone(),
            description: None,
            author: None,
            version: None,
            license: None,
            copyright: None,
            generation_tool: Some(format!("robofmu modeldesc {}", env!("CARGO_PKG_VERSION"))),
            generation_date_and_time: None,
            co_simulation: CoSimulation::robofmu(model_identifier),
            log_categories: default_log_categories(),
            default_experiment: Some(DefaultExperiment::default()),
            unit_catalogue: si_units(),
            type_catalogue: robot_types(),
            variables: Vec::new(),
        }
    }

    pub fn description(mut self, description: impl Into<String>) -> Self {
        self.description = Some(description.into());
        self
    }

    pub fn author(mut self, author: impl Into<String>) -> Self {
        self.author = Some(author.into());
        self
    }

    pub fn version(mut self, version: impl Into<String>) -> Self {
        self.version = Some(version.into());
        self
    }

    pub fn license(mut self, license: impl Into<String>) -> Self {
        self.license = Some(license.into());
        self
    }

    pub fn copyright(mut self, copyright: impl Into<String>) -> Self {
        self.copyright = Some(copyright.into());
        self
    }

    /// Append one variable; declaration order is ModelVariables order.
    pub fn variable(mut self, variable: VariableDecl) -> Self {
        self.variables.push(variable);
        self
    }

    /// Append several variables, e.g. `(1..=n).map(|i| VariableDecl::output(format!("q[{i}]")))`.
    pub fn variables(mut self, variables: impl IntoIterator<Item = VariableDecl>) -> Self {
        self.variables.extend(variables);
        self
    }

    /// Check the declaration and produce the model description, GUID included.
    pub fn build(&self) -> Result<FmiModelDescription, Error> {
        let index_of = self.check_names()?;
        let model_variables = self.model_variables()?;
        let (unit_definitions, type_definitions) = self.used_units_and_types()?;
        let model_structure = self.model_structure(&model_variables, &index_of)?;

        let generation_date_and_time = match &self.generation_date_and_time {
            Some(stamp) => stamp.clone(),
            None => generation_date_and_time()?,
        };
        let mut description = FmiModelDescription {
            fmi_version: "2.0".to_owned(),
            model_name: self.model_name.clone(),
            guid: String::new(),
            description: self.description.clone(),
            author: self.author.clone(),
            version: self.version.clone(),
            copyright: self.copyright.clone(),
            license: self.license.clone(),
            generation_tool: self.generation_tool.clone(),
            generation_date_and_time: Some(generation_date_and_time),
            variable_naming_convention: VariableNamingConvention::Structured,
            number_of_event_indicators: 0,
            co_simulation: self.co_simulation.clone(),
            unit_definitions,
            type_definitions,
            log_categories: (!self.log_categories.is_empty()).then(|| LogCategories {
                categories: self.log_categories.clone(),
            }),
            default_experiment: self.default_experiment.clone(),
            model_variables,
            model_structure,
        };
        description.guid = content_guid(&description)?;
        Ok(description)
    }

    /// Names must be unique and non-empty; returns name → 1-based index.
    fn check_names(&self) -> Result<HashMap<&str, u32>, Error> {
        let mut index_of = HashMap::new();
        for (position, variable) in self.variables.iter().enumerate() {
            if variable.name.trim().is_empty() {
                return Err(Error::Declaration(format!(
                    "variable #{} has an empty name",
                    position + 1
                )));
            }
            let index = u32::try_from(position + 1).map_err(|_| Error::Declaration("too many variables".to_owned()))?;
            if index_of.insert(variable.name.as_str(), index).is_some() {
                return Err(Error::Declaration(format!(
                    "variable name {:?} declared twice",
                    variable.name
                )));
            }
        }
        Ok(index_of)
    }

    fn model_variables(&self) -> Result<ModelVariables, Error> {
        let mut taken: HashSet<(&str, u32)> = HashSet::new();
        let mut variables = Vec::with_capacity(self.variables.len());
        for (position, declared) in self.variables.iter().enumerate() {
            let value_reference = match declared.value_reference {
                Some(value_reference) => value_reference,
                None => u32::try_from(position).map_err(|_| Error::Declaration("too many variables".to_owned()))?,
            };
            // FMI allows aliases (one VR, several names); robofmu has none, so a repeated
            // VR within a base type is a mistake.
            if !taken.insert((declared.value.base_type(), value_reference)) {
                return Err(Error::Declaration(format!(
                    "{}: value reference {value_reference} already used by another {} variable",
                    declared.name,
                    declared.value.base_type()
                )));
            }
            let initial = checked_initial(declared)?;
            check_start(declared, initial)?;
            variables.push(ScalarVariable {
                name: declared.name.clone(),
                value_reference,
                description: declared.description.clone(),
                causality: declared.causality,
                variability: declared.variability,
                initial,
                value: declared.value.clone(),
            });
        }
        Ok(ModelVariables { variables })
    }

    /// Units and simple types that variables reference, in catalogue order; errors on
    /// references the catalogue lacks.
    fn used_units_and_types(&self) -> Result<(Option<UnitDefinitions>, Option<TypeDefinitions>), Error> {
        let mut used_units: HashSet<&str> = HashSet::new();
        let mut used_types: HashSet<&str> = HashSet::new();
        let find_unit = |name: &str| self.unit_catalogue.iter().find(|unit| unit.name == name);
        let check_display = |owner: &str, unit: &str, display: &str| {
            let found = find_unit(unit).is_some_and(|unit| unit.display_units.iter().any(|d| d.name == display));
            if found {
                Ok(())
            } else {
                Err(Error::Declaration(format!(
                    "{owner}: display unit {display:?} is not defined for unit {unit:?}"
                )))
            }
        };

        for declared in &self.variables {
            let VariableValue::Real(real) = &declared.value else {
                continue;
            };
            let mut effective_unit = real.unit.as_deref();
            if let Some(type_name) = real.declared_type.as_deref() {
                let simple_type = self
                    .type_catalogue
                    .iter()
                    .find(|simple_type| simple_type.name == type_name)
                    .ok_or_else(|| {
                        Error::Declaration(format!(
                            "{}: declared type {type_name:?} is not in the type catalogue",
                            declared.name
                        ))
                    })?;
                used_types.insert(type_name);
                if let Some(type_unit) = simple_type.real.unit.as_deref() {
                    used_units.insert(type_unit);
                    effective_unit = effective_unit.or(Some(type_unit));
                }
            }
            if let Some(unit) = real.unit.as_deref() {
                if find_unit(unit).is_none() {
                    return Err(Error::Declaration(format!(
                        "{}: unit {unit:?} is not in the unit catalogue",
                        declared.name
                    )));
                }
                used_units.insert(unit);
            }
            if let Some(display) = real.display_unit.as_deref() {
                let unit = effective_unit.ok_or_else(|| {
                    Error::Declaration(format!("{}: display unit {display:?} without a unit", declared.name))
                })?;
                check_display(&declared.name, unit, display)?;
            }
            // Rust writes non-finite floats as `inf`/`NaN`, which xs:double does not accept
            // (it spells `INF`); no robofmu quantity needs them, so refuse them outright.
            let numbers = [real.start, real.min, real.max, real.nominal];
            if numbers.iter().flatten().any(|number| !number.is_finite()) {
                return Err(Error::Declaration(format!(
                    "{}: start/min/max/nominal must be finite",
                    declared.name
                )));
            }
            if let (Some(min), Some(max)) = (real.min, real.max)
                && min > max
            {
                return Err(Error::Declaration(format!("{}: min {min} > max {max}", declared.name)));
            }
            if let Some(start) = real.start {
                let below = real.min.is_some_and(|min| start < min);
                let above = real.max.is_some_and(|max| start > max);
                if below || above {
                    return Err(Error::Declaration(format!(
                        "{}: start {start} outside [min, max]",
                        declared.name
                    )));
                }
            }
        }

        let types: Vec<SimpleType> = self
            .type_catalogue
            .iter()
            .filter(|simple_type| used_types.contains(simple_type.name.as_str()))
            .cloned()
            .collect();
        for simple_type in &types {
            if let (Some(unit), Some(display)) = (
                simple_type.real.unit.as_deref(),
                simple_type.real.display_unit.as_deref(),
            ) {
                check_display(&simple_type.name, unit, display)?;
            }
            if let Some(unit) = simple_type.real.unit.as_deref()
                && find_unit(unit).is_none()
            {
                return Err(Error::Declaration(format!(
                    "type {}: unit {unit:?} is not in the unit catalogue",
                    simple_type.name
                )));
            }
        }
        let units: Vec<Unit> = self
            .unit_catalogue
            .iter()
            .filter(|unit| used_units.contains(unit.name.as_str()))
            .cloned()
            .collect();
        Ok((
            (!units.is_empty()).then_some(UnitDefinitions { units }),
            (!types.is_empty()).then_some(TypeDefinitions { simple_types: types }),
        ))
    }

    /// FMI 2.0 §2.2.8: `<Outputs>` lists every output; `<InitialUnknowns>` lists the outputs
    /// with initial approx/calculated and every calculated parameter (robofmu's CS FMUs have
    /// no `<Derivatives>`, so no states or derivatives). Both ordered by index.
    fn model_structure(
        &self,
        model_variables: &ModelVariables,
        index_of: &HashMap<&str, u32>,
    ) -> Result<ModelStructure, Error> {
        let mut outputs = Vec::new();
        let mut initial_unknowns = Vec::new();
        for (position, (declared, written)) in self.variables.iter().zip(&model_variables.variables).enumerate() {
            let index = u32::try_from(position + 1).expect("checked in check_names");
            let is_output = declared.causality == Causality::Output;
            if !is_output && declared.output_dependencies != Dependencies::All {
                return Err(Error::Declaration(format!(
                    "{}: only outputs have <Outputs> dependencies",
                    declared.name
                )));
            }
            if is_output {
                // At communication points the Knowns of a CS FMU are its inputs.
                let dependencies = self.resolve(
                    declared,
                    &declared.output_dependencies,
                    index_of,
                    &[Causality::Input, Causality::Independent],
                )?;
                outputs.push(Unknown {
                    index,
                    dependencies,
                    dependencies_kind: None,
                });
            }
            let is_initial_unknown = declared.causality == Causality::CalculatedParameter
                || (is_output && matches!(written.initial, Some(Initial::Approx | Initial::Calculated)));
            if is_initial_unknown {
                // In Initialization Mode the Knowns are inputs, parameters and time.
                let dependencies = self.resolve(
                    declared,
                    &declared.initial_dependencies,
                    index_of,
                    &[Causality::Input, Causality::Parameter, Causality::Independent],
                )?;
                initial_unknowns.push(Unknown {
                    index,
                    dependencies,
                    dependencies_kind: None,
                });
            } else if declared.initial_dependencies != Dependencies::All {
                return Err(Error::Declaration(format!(
                    "{}: not an initial unknown, so it takes no initial dependencies",
                    declared.name
                )));
            }
        }
        let list = |unknowns: Vec<Unknown>| (!unknowns.is_empty()).then_some(UnknownList { unknowns });
        Ok(ModelStructure {
            outputs: list(outputs),
            initial_unknowns: list(initial_unknowns),
        })
    }

    /// Names → sorted, deduplicated 1-based indices of allowed Knowns.
    fn resolve(
        &self,
        unknown: &VariableDecl,
        dependencies: &Dependencies,
        index_of: &HashMap<&str, u32>,
        allowed: &[Causality],
    ) -> Result<Option<Vec<u32>>, Error> {
        let names = match dependencies {
            Dependencies::All => return Ok(None),
            Dependencies::Nothing => return Ok(Some(Vec::new())),
            Dependencies::On(names) => names,
        };
        let mut indices = Vec::with_capacity(names.len());
        for name in names {
            let index = *index_of.get(name.as_str()).ok_or_else(|| {
                Error::Declaration(format!("{}: depends on undeclared variable {name:?}", unknown.name))
            })?;
            let known = &self.variables[index as usize - 1];
            if !allowed.contains(&known.causality) {
                return Err(Error::Declaration(format!(
                    "{}: {name:?} (causality {:?}) cannot be a Known here",
                    unknown.name, known.causality
                )));
            }
            indices.push(index);
        }
        indices.sort_unstable();
        indices.dedup();
        Ok(Some(indices))
    }
}

/// The FMI 2.0 causality × variability table (§2.2.7): whether the pair is allowed, which
/// `initial` values it admits, and its default. Returns the `initial` to write.
fn checked_initial(declared: &VariableDecl) -> Result<Option<Initial>, Error> {
    use Causality as C;
    use Initial::{Approx, Calculated, Exact};
    use Variability as V;

    let invalid = || {
        Error::Declaration(format!(
            "{}: causality {:?} with variability {:?} is not allowed by FMI 2.0",
            declared.name, declared.causality, declared.variability
        ))
    };
    if declared.variability == V::Continuous && !matches!(declared.value, VariableValue::Real(_)) {
        return Err(Error::Declaration(format!(
            "{}: only Real variables can be continuous",
            declared.name
        )));
    }
    // (allowed initial values, default); an empty list means `initial` must be absent.
    let (allowed, default): (&[Initial], Option<Initial>) = match (declared.causality, declared.variability) {
        (C::Output | C::Local, V::Constant) => (&[Exact], Some(Exact)),
        (C::Parameter, V::Fixed | V::Tunable) => (&[Exact], Some(Exact)),
        (C::CalculatedParameter | C::Local, V::Fixed | V::Tunable) => (&[Approx, Calculated], Some(Calculated)),
        (C::Input, V::Discrete | V::Continuous) => (&[], None),
        (C::Independent, V::Continuous) => (&[], None),
        (C::Output | C::Local, V::Discrete | V::Continuous) => (&[Exact, Approx, Calculated], Some(Calculated)),
        _ => return Err(invalid()),
    };
    match declared.initial {
        None => Ok(default),
        Some(initial) if allowed.contains(&initial) => Ok(Some(initial)),
        Some(initial) => Err(Error::Declaration(format!(
            "{}: initial {initial:?} is not allowed for causality {:?}, variability {:?}",
            declared.name, declared.causality, declared.variability
        ))),
    }
}

/// Start values: required for inputs and for initial exact/approx, forbidden for calculated
/// values and the independent variable.
fn check_start(declared: &VariableDecl, initial: Option<Initial>) -> Result<(), Error> {
    let has_start = declared.value.has_start();
    let requirement = match (declared.causality, initial) {
        (Causality::Input, _) => Some(true),
        (Causality::Independent, _) => Some(false),
        (_, Some(Initial::Exact | Initial::Approx)) => Some(true),
        (_, Some(Initial::Calculated)) => Some(false),
        (_, None) => None,
    };
    match requirement {
        Some(true) if !has_start => Err(Error::Declaration(format!("{}: needs a start value", declared.name))),
        Some(false) if has_start => Err(Error::Declaration(format!(
            "{}: must not have a start value (it is calculated)",
            declared.name
        ))),
        _ => Ok(()),
    }
}
