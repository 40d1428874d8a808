//! One running FMU, FMI-free: the model plus what co-simulation needs around it — the
//! variable table from the model description, the experiment's time keeping, and the
//! versioned, GUID-tagged FMU-state envelope.

use std::fmt;
use std::path::Path;
use std::sync::OnceLock;

use modeldesc::{Causality, FmiModelDescription, Initial, Variability, VariableValue};

use super::catalogue::FmuKind;
use super::model::{Model, StateError, StepFailure, ValueReference};
use super::noop::{ModelVariant, NoopModel};
use super::state::{StateReader, StateWriter};
use super::{FmuDefinition, runtime_description};

/// The FMI base type of a variable (value references are unique per base type).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BaseType {
    Real,
    Integer,
    Boolean,
    String,
}

impl BaseType {
    pub fn name(self) -> &'static str {
        match self {
            BaseType::Real => "Real",
            BaseType::Integer => "Integer",
            BaseType::Boolean => "Boolean",
            BaseType::String => "String",
        }
    }

    fn of(value: &VariableValue) -> Self {
        match value {
            VariableValue::Real(_) => BaseType::Real,
            VariableValue::Integer(_) => BaseType::Integer,
            VariableValue::Boolean(_) => BaseType::Boolean,
            VariableValue::String(_) => BaseType::String,
        }
    }

    fn slot(self) -> usize {
        self as usize
    }
}

/// What the ABI needs to know of a variable to check an access.
#[derive(Clone, Debug, PartialEq)]
pub struct VariableInfo {
    pub name: String,
    pub value_reference: ValueReference,
    pub causality: Causality,
    pub variability: Variability,
    /// The effective `initial` (the standard's default when the XML omits it).
    pub initial: Option<Initial>,
}

/// Every implemented FMU of the catalogue with its model description, built once per
/// process: a description takes its XML and a SHA-256 to build (the GUID), and finding an
/// FMU by GUID would otherwise build up to 33 of them in every `fmi2Instantiate`. It is
/// immutable once built, so instances still share no mutable state.
fn catalogue_descriptions() -> &'static Result<Vec<(FmuKind, FmiModelDescription)>, InstantiateError> {
    static DESCRIPTIONS: OnceLock<Result<Vec<(FmuKind, FmiModelDescription)>, InstantiateError>> = OnceLock::new();
    DESCRIPTIONS.get_or_init(|| {
        FmuKind::all()
            .into_iter()
            .filter_map(|kind| kind.definition().map(|definition| (kind, definition)))
            .map(|(kind, definition)| {
                runtime_description(definition.as_ref())
                    .map(|description| (kind, description))
                    .map_err(|error| InstantiateError::Broken {
                        model_identifier: kind.model_identifier(),
                        reason: error.to_string(),
                    })
            })
            .collect()
    })
}

/// The `modelIdentifier` of the first `<CoSimulation>` or `<ModelExchange>` element of the
/// model description at `path`, if the file reads (a hint only: the GUID decides).
fn declared_model_identifier(path: &Path) -> Option<String> {
    use quick_xml::events::Event;
    let text = std::fs::read_to_string(path).ok()?;
    let mut reader = quick_xml::Reader::from_str(&text);
    loop {
        match reader.read_event().ok()? {
            Event::Start(element) | Event::Empty(element)
                if matches!(element.name().as_ref(), "CoSimulation" | "ModelExchange") =>
            {
                let attribute = element.try_get_attribute("modelIdentifier").ok()??;
                // A model identifier is a C identifier: nothing to unescape.
                return Some(attribute.value.into_owned());
            }
            Event::Eof => return None,
            _ => {}
        }
    }
}

/// Why no instance could be made.
#[derive(Debug, Clone, PartialEq)]
pub enum InstantiateError {
    UnknownGuid {
        guid: String,
        known: Vec<String>,
    },
    Broken {
        model_identifier: String,
        reason: String,
    },
    /// A loaded arm's resources are unreadable or do not match the GUID.
    Resources(String),
}

impl fmt::Display for InstantiateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            InstantiateError::UnknownGuid { guid, known } => write!(
                f,
                "GUID {guid:?} belongs to no FMU in this binary (its modelDescription.xml \
                 does not match this library; known: {})",
                known.join(", ")
            ),
            InstantiateError::Broken {
                model_identifier,
                reason,
            } => write!(f, "{model_identifier}: internal error: {reason}"),
            InstantiateError::Resources(reason) => f.write_str(reason),
        }
    }
}

/// Why `do_step` refused or failed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepRejection {
    StepSize(f64),
    NotFinite(f64),
    EndNotFinite { current: f64, h: f64 },
    TimeMismatch { expected: f64, given: f64 },
    PastStopTime { end: f64, stop: f64 },
    Model(StepFailure),
}

impl fmt::Display for StepRejection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            StepRejection::StepSize(h) => {
                write!(f, "communicationStepSize = {h} must be finite and > 0")
            }
            StepRejection::NotFinite(t) => {
                write!(f, "currentCommunicationPoint = {t} is not finite")
            }
            StepRejection::EndNotFinite { current, h } => write!(
                f,
                "currentCommunicationPoint + communicationStepSize = {current} + {h} overflows"
            ),
            StepRejection::TimeMismatch { expected, given } => write!(
                f,
                "currentCommunicationPoint = {given} does not match the FMU's time {expected}"
            ),
            StepRejection::PastStopTime { end, stop } => write!(
                f,
                "a step to t = {end} would pass the stopTime {stop} set in fmi2SetupExperiment"
            ),
            StepRejection::Model(StepFailure::Discard {
                reason,
                last_successful_time,
            }) => write!(
                f,
                "step discarded: {reason} (last successful time {last_successful_time})"
            ),
            StepRejection::Model(StepFailure::Error { reason }) => f.write_str(reason),
        }
    }
}

/// Relative tolerance between the importer's communication point and the FMU's time.
const TIME_TOLERANCE: f64 = 1e-9;

/// First bytes of every saved state, and the encoding's version: bump on any change.
const STATE_MAGIC: &[u8; 8] = b"robofmu\0";
const STATE_FORMAT_VERSION: u32 = 1;

/// One FMU instance: model, variable table, time.
pub struct Instance {
    model_identifier: String,
    description: FmiModelDescription,
    /// Per base type, indexed by value reference.
    variables: [Vec<Option<VariableInfo>>; 4],
    model: Box<dyn Model>,
    variant: ModelVariant,
    start_time: f64,
    stop_time: Option<f64>,
    time: f64,
    last_successful_time: f64,
}

impl Instance {
    /// The instance of the catalogue FMU whose model description has this GUID, running
    /// its real model or the no-op one.
    pub fn from_guid(guid: &str, variant: ModelVariant) -> Result<Self, InstantiateError> {
        let catalogue = catalogue_descriptions().as_ref().map_err(Clone::clone)?;
        match catalogue.iter().find(|(_, description)| description.guid == guid) {
            Some((kind, description)) => {
                let definition = kind.definition().expect("the catalogue holds only implemented FMUs");
                Self::new(definition.as_ref(), description.clone(), variant)
            }
            None => Err(InstantiateError::UnknownGuid {
                guid: guid.to_owned(),
                known: catalogue
                    .iter()
                    .map(|(kind, description)| format!("{} {}", kind.model_identifier(), description.guid))
                    .collect(),
            }),
        }
    }

    /// The instance of the FMU with this GUID: a built-in FMU ([`Instance::from_guid`]), or,
    /// for a GUID that is no built-in FMU's, the loaded-arm FMU whose arm and kind are in
    /// `resource_dir` (see [`super::loaded`]) if its model description has this GUID.
    ///
    /// Fast paths, for `fmi2Instantiate` in a freshly loaded library (fmpy unloads the
    /// library in `freeInstance`, so a batch study loads it again for every run): the
    /// `modelDescription.xml` beside `resource_dir` names the model identifier, and a
    /// loaded arm's resources name its kind, so one description is built and its GUID
    /// compared, instead of the whole catalogue's (33 XML documents and SHA-256 GUIDs, tens
    /// of milliseconds). The GUID alone decides: where a fast path finds no match, the
    /// catalogue is searched as without a resource location.
    pub fn from_guid_in(
        guid: &str,
        variant: ModelVariant,
        resource_dir: Option<&Path>,
    ) -> Result<Self, InstantiateError> {
        let mut resources_error = None;
        if let Some(dir) = resource_dir {
            let declared = dir
                .parent()
                .and_then(|root| declared_model_identifier(&root.join("modelDescription.xml")));
            if let Some(kind) = declared.and_then(|id| FmuKind::all().into_iter().find(|k| k.model_identifier() == id))
                && let Some(definition) = kind.definition()
                && let Ok(description) = runtime_description(definition.as_ref())
                && description.guid == guid
            {
                return Self::new(definition.as_ref(), description, variant);
            }
            match super::loaded::kind_from_resources(dir) {
                Ok(Some(kind)) => match Self::loaded(kind, guid, variant) {
                    Ok(instance) => return Ok(instance),
                    Err(error) => resources_error = Some(error),
                },
                Ok(None) => {}
                Err(reason) => resources_error = Some(InstantiateError::Resources(reason)),
            }
        }
        match (Self::from_guid(guid, variant), resources_error) {
            (Err(InstantiateError::UnknownGuid { .. }), Some(error)) => Err(error),
            (builtin, _) => builtin,
        }
    }

    /// The instance of `kind`, a loaded arm's FMU, if its model description has this GUID.
    fn loaded(kind: FmuKind, guid: &str, variant: ModelVariant) -> Result<Self, InstantiateError> {
        let definition = kind
            .definition()
            .ok_or_else(|| InstantiateError::Resources(format!("{kind} is not implemented")))?;
        let description = runtime_description(definition.as_ref()).map_err(|error| InstantiateError::Broken {
            model_identifier: kind.model_identifier(),
            reason: error.to_string(),
        })?;
        if description.guid != guid {
            return Err(InstantiateError::Resources(format!(
                "GUID {guid:?} is not that of the arm in resources/ ({kind}, GUID {:?}): the \
                 resources were edited or belong to another FMU; rebuild it with `robofmu build --arm`",
                description.guid
            )));
        }
        Self::new(definition.as_ref(), description, variant)
    }

    fn new(
        definition: &dyn FmuDefinition,
        description: FmiModelDescription,
        variant: ModelVariant,
    ) -> Result<Self, InstantiateError> {
        let model_identifier = definition.model_identifier();
        let broken = |reason: String| InstantiateError::Broken {
            model_identifier: model_identifier.clone(),
            reason,
        };
        let model = match variant {
            ModelVariant::Real => definition.instantiate(&description).map_err(broken)?,
            ModelVariant::Noop => Box::new(NoopModel::new(&description)),
        };
        let mut variables: [Vec<Option<VariableInfo>>; 4] = Default::default();
        for variable in &description.model_variables.variables {
            let table = &mut variables[BaseType::of(&variable.value).slot()];
            let index = variable.value_reference as usize;
            if table.len() <= index {
                table.resize(index + 1, None);
            }
            table[index] = Some(VariableInfo {
                name: variable.name.clone(),
                value_reference: variable.value_reference,
                causality: variable.causality,
                variability: variable.variability,
                initial: variable.initial,
            });
        }
        Ok(Self {
            model_identifier,
            description,
            variables,
            model,
            variant,
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
            last_successful_time: 0.0,
        })
    }

    pub fn model_identifier(&self) -> &str {
        &self.model_identifier
    }

    pub fn guid(&self) -> &str {
        &self.description.guid
    }

    pub fn variant(&self) -> ModelVariant {
        self.variant
    }

    pub fn description(&self) -> &FmiModelDescription {
        &self.description
    }

    /// The declared variable of this base type and value reference.
    #[inline]
    pub fn variable(&self, base_type: BaseType, vr: ValueReference) -> Option<&VariableInfo> {
        self.variables[base_type.slot()]
            .get(vr as usize)
            .and_then(Option::as_ref)
    }

    /// The model, for gets and sets the caller has checked against [`Self::variable`].
    pub fn model(&mut self) -> &mut dyn Model {
        self.model.as_mut()
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn last_successful_time(&self) -> f64 {
        self.last_successful_time
    }

    pub fn setup_experiment(&mut self, start_time: f64, stop_time: Option<f64>) -> Result<(), &'static str> {
        if !start_time.is_finite() {
            return Err("startTime must be finite");
        }
        if let Some(stop) = stop_time
            && !(stop.is_finite() && stop >= start_time)
        {
            return Err("stopTime must be finite and not before startTime");
        }
        self.start_time = start_time;
        self.stop_time = stop_time;
        self.time = start_time;
        self.last_successful_time = start_time;
        Ok(())
    }

    pub fn enter_initialization(&mut self) {
        self.time = self.start_time;
        self.last_successful_time = self.start_time;
        self.model.enter_initialization(self.start_time);
    }

    pub fn exit_initialization(&mut self) -> Result<(), super::VariableError> {
        self.model.exit_initialization()
    }

    /// One communication step from `current` (which must be the FMU's time) over `h`.
    ///
    /// The FMU adopts `current + h` as its new time, exactly as the importer computes its
    /// next communication point, so the two clocks cannot drift apart however many steps.
    pub fn do_step(&mut self, current: f64, h: f64) -> Result<(), StepRejection> {
        if !(h.is_finite() && h > 0.0) {
            return Err(StepRejection::StepSize(h));
        }
        if !current.is_finite() {
            return Err(StepRejection::NotFinite(current));
        }
        let tolerance = TIME_TOLERANCE * self.time.abs().max(current.abs()).max(h);
        if (current - self.time).abs() > tolerance {
            return Err(StepRejection::TimeMismatch {
                expected: self.time,
                given: current,
            });
        }
        let end = current + h;
        if !end.is_finite() {
            return Err(StepRejection::EndNotFinite { current, h });
        }
        if let Some(stop) = self.stop_time
            && end > stop + TIME_TOLERANCE * stop.abs().max(h)
        {
            return Err(StepRejection::PastStopTime { end, stop });
        }
        match self.model.do_step(current, h) {
            Ok(()) => {
                self.time = end;
                self.last_successful_time = end;
                Ok(())
            }
            Err(failure) => {
                if let StepFailure::Discard {
                    last_successful_time, ..
                } = failure
                {
                    self.last_successful_time = last_successful_time;
                }
                Err(StepRejection::Model(failure))
            }
        }
    }

    /// The warning of the last successful step, if any (see [`Model::step_warning`]).
    pub fn step_warning(&self) -> Option<&dyn std::fmt::Display> {
        self.model.step_warning()
    }

    pub fn clear_step_warning(&mut self) {
        self.model.clear_step_warning();
    }

    /// Back to the instantiated state: start values, no experiment.
    pub fn reset(&mut self) {
        self.model.reset();
        self.start_time = 0.0;
        self.stop_time = None;
        self.time = 0.0;
        self.last_successful_time = 0.0;
    }

    /// The complete state as bytes: magic, format version, GUID, `host_tag` (an opaque byte
    /// for the caller, e.g. its FMI state), time keeping, then the model's own payload.
    /// `reuse` is a buffer to write into (its contents are discarded).
    pub fn save_state(&self, host_tag: u8, reuse: Vec<u8>) -> Vec<u8> {
        let mut model_state = StateWriter::new();
        self.model.save_state(&mut model_state);

        let mut out = StateWriter::reusing(reuse);
        for &byte in STATE_MAGIC {
            out.u8(byte);
        }
        out.u32(STATE_FORMAT_VERSION);
        out.bytes(self.guid().as_bytes());
        out.u8(host_tag);
        out.f64(self.start_time);
        out.bool(self.stop_time.is_some());
        out.f64(self.stop_time.unwrap_or(0.0));
        out.f64(self.time);
        out.f64(self.last_successful_time);
        out.bytes(&model_state.into_bytes());
        out.into_bytes()
    }

    /// Check that `bytes` is a state of this FMU without changing anything.
    pub fn check_state(&self, bytes: &[u8]) -> Result<(), StateError> {
        let mut probe = StateReader::new(bytes);
        self.read_header(&mut probe)?;
        probe.finish()
    }

    fn read_header<'a>(&self, input: &mut StateReader<'a>) -> Result<Header<'a>, StateError> {
        for &byte in STATE_MAGIC {
            if input.u8()? != byte {
                return Err(StateError("not an FMU state of robofmu"));
            }
        }
        if input.u32()? != STATE_FORMAT_VERSION {
            return Err(StateError(
                "the FMU state was saved by another version of robofmu's state format",
            ));
        }
        if input.bytes()? != self.guid().as_bytes() {
            return Err(StateError("the FMU state belongs to another FMU (its GUID differs)"));
        }
        let header = Header {
            host_tag: input.u8()?,
            start_time: input.f64()?,
            stop_time: {
                let defined = input.bool()?;
                let stop = input.f64()?;
                defined.then_some(stop)
            },
            time: input.f64()?,
            last_successful_time: input.f64()?,
            model: input.bytes()?,
        };
        Ok(header)
    }

    /// Restore a state written by [`Self::save_state`] of this FMU; returns its `host_tag`.
    /// On error nothing changed.
    pub fn restore_state(&mut self, bytes: &[u8]) -> Result<u8, StateError> {
        let mut input = StateReader::new(bytes);
        let header = self.read_header(&mut input)?;
        input.finish()?;
        // Validate the model payload on a scratch save first, so a bad payload cannot leave
        // the model half-restored.
        let backup = self.save_state(0, Vec::new());
        let mut model_input = StateReader::new(header.model);
        let restored = self
            .model
            .restore_state(&mut model_input)
            .and_then(|()| model_input.finish());
        if let Err(error) = restored {
            let mut backup_input = StateReader::new(&backup);
            let backup_header = self.read_header(&mut backup_input)?;
            let _ = self.model.restore_state(&mut StateReader::new(backup_header.model));
            return Err(error);
        }
        self.start_time = header.start_time;
        self.stop_time = header.stop_time;
        self.time = header.time;
        self.last_successful_time = header.last_successful_time;
        Ok(header.host_tag)
    }
}

struct Header<'a> {
    host_tag: u8,
    start_time: f64,
    stop_time: Option<f64>,
    time: f64,
    last_successful_time: f64,
    model: &'a [u8],
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmu::{VariableError, base_declaration};
    use modeldesc::{ModelDeclaration, VariableDecl};

    /// x(t) = t, diverging (Discard) once t passes `limit`.
    struct Ramp {
        time: f64,
        limit: f64,
    }

    impl Model for Ramp {
        fn get_real(&mut self, vr: ValueReference) -> Result<f64, VariableError> {
            match vr {
                0 => Ok(self.time),
                1 => Ok(self.limit),
                _ => Err(VariableError::unknown(vr)),
            }
        }
        fn set_real(&mut self, vr: ValueReference, value: f64) -> Result<(), VariableError> {
            match vr {
                1 => {
                    self.limit = value;
                    Ok(())
                }
                _ => Err(VariableError::unknown(vr)),
            }
        }
        fn enter_initialization(&mut self, start_time: f64) {
            self.time = start_time;
        }
        fn exit_initialization(&mut self) -> Result<(), VariableError> {
            if self.limit > 0.0 {
                Ok(())
            } else {
                Err(VariableError::new(1, "must be positive"))
            }
        }
        fn do_step(&mut self, t: f64, h: f64) -> Result<(), StepFailure> {
            if t + h > self.limit {
                self.time = self.limit;
                return Err(StepFailure::Discard {
                    reason: "diverged",
                    last_successful_time: self.limit,
                });
            }
            self.time = t + h;
            Ok(())
        }
        fn reset(&mut self) {
            *self = Ramp { time: 0.0, limit: 1.0 };
        }
        fn save_state(&self, out: &mut StateWriter) {
            out.f64(self.time);
            out.f64(self.limit);
        }
        fn restore_state(&mut self, input: &mut StateReader<'_>) -> Result<(), StateError> {
            let (time, limit) = (input.f64()?, input.f64()?);
            (self.time, self.limit) = (time, limit);
            Ok(())
        }
    }

    struct RampFmu;

    impl FmuDefinition for RampFmu {
        fn model_identifier(&self) -> String {
            "ramp".into()
        }
        fn summary(&self) -> String {
            "test ramp".into()
        }
        fn declaration(&self) -> ModelDeclaration {
            base_declaration("ramp", "test ramp")
                .variable(VariableDecl::output("x").depends_on_nothing())
                .variable(VariableDecl::parameter("limit", 1.0))
        }
        fn instantiate(&self, _: &FmiModelDescription) -> Result<Box<dyn Model>, String> {
            Ok(Box::new(Ramp { time: 0.0, limit: 1.0 }))
        }
    }

    fn ramp() -> Instance {
        Instance::new(&RampFmu, runtime_description(&RampFmu).unwrap(), ModelVariant::Real).unwrap()
    }

    #[test]
    fn discard_reports_the_last_successful_time() {
        let mut instance = ramp();
        instance.setup_experiment(0.0, None).unwrap();
        instance.enter_initialization();
        instance.exit_initialization().unwrap();
        instance.do_step(0.0, 0.75).unwrap();
        let failure = instance.do_step(0.75, 0.5).unwrap_err();
        assert!(matches!(failure, StepRejection::Model(StepFailure::Discard { .. })));
        assert_eq!(instance.last_successful_time(), 1.0);
        assert_eq!(instance.time(), 0.75, "the FMU's time stays at the failed step's start");
    }

    #[test]
    fn a_bad_model_payload_changes_nothing() {
        let mut instance = ramp();
        instance.model().set_real(1, 5.0).unwrap();
        let good = instance.save_state(0, Vec::new());
        // Same envelope, a model payload one f64 short.
        let mut short = StateWriter::new();
        for &byte in STATE_MAGIC {
            short.u8(byte);
        }
        short.u32(STATE_FORMAT_VERSION);
        short.bytes(instance.guid().as_bytes());
        short.u8(0);
        short.f64(0.0); // start time
        short.bool(false); // no stop time
        for value in [0.0, 0.0, 0.0] {
            short.f64(value); // its value, time, last successful time
        }
        short.bytes(&7.0f64.to_bits().to_le_bytes());
        let short = short.into_bytes();
        assert!(instance.check_state(&short).is_ok(), "the envelope itself is fine");
        assert_eq!(
            instance.restore_state(&short),
            Err(StateError("the saved state is truncated"))
        );
        assert_eq!(instance.save_state(0, Vec::new()), good);
        assert_eq!(instance.model().get_real(1), Ok(5.0));
    }

    #[test]
    fn parameter_errors_name_the_value_reference() {
        let mut instance = ramp();
        instance.model().set_real(1, -1.0).unwrap();
        instance.enter_initialization();
        assert_eq!(
            instance.exit_initialization(),
            Err(VariableError::new(1, "must be positive"))
        );
        assert_eq!(instance.variable(BaseType::Real, 1).unwrap().name, "limit");
    }
}
