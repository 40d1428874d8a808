//! The no-op variant of every FMU: the FMU's own model description and the same ABI, with
//! a model that computes nothing. It is the floor of a co-simulation benchmark: a master
//! over no-op FMUs pays for everything (its own loop, the importer, our argument checks,
//! state machine and logging) except the physics and the control laws.
//!
//! # How an FMU becomes a no-op
//!
//! `robofmu build --noop` packages the same library and the same `modelDescription.xml`
//! (so the same GUID, variables and value references), plus the file `resources/noop`.
//! `fmi2Instantiate` looks for that file in the resource directory the importer passes and,
//! if it is there, gives the instance a [`NoopModel`] instead of the catalogue's model
//! ([`ModelVariant::from_resources`]).
//!
//! Why a resource file and not a second library built with a cargo feature: the no-op FMU
//! then runs the very same machine code as the real one for everything but the model (a
//! feature build is another compilation of the ABI layer, with its own inlining), which is
//! what a fair floor needs; and a cargo feature would be unified across the workspace and
//! rebuild (or replace) the real library. The price: anyone can turn a real FMU into a
//! no-op by adding `resources/noop` to it (or the reverse by deleting it). That is
//! documented in the marker file itself and in docs/fmus.md, and it takes unzipping and
//! rezipping the FMU on purpose, so no user meets it by accident. An importer that passes
//! no `fmuResourceLocation` always gets the real model.

use std::path::Path;

use modeldesc::{FmiModelDescription, VariableValue};

use super::model::{Model, StateError, StepFailure, ValueReference, VariableError};
use super::state::{StateReader, StateWriter};

/// The file under `resources/` whose presence selects the no-op model.
pub const NOOP_MARKER: &str = "noop";

/// What `resources/noop` says to whoever opens a no-op FMU.
pub const NOOP_MARKER_TEXT: &str = "This FMU was built by `robofmu build --noop`: its modelDescription.xml and \
     library are those of the real FMU, but because this file exists, fmi2Instantiate gives \
     every instance a model that does nothing (fmi2DoStep checks its arguments and advances \
     time, fmi2GetReal returns the start value or the last value set). It is the floor of \
     scripts/bench_fmpy_master.py. Deleting this file makes it the real FMU again.\n";

/// Which model an instance runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelVariant {
    /// The catalogue's model: the plant, controller or trajectory.
    Real,
    /// [`NoopModel`]: start values in, start values (or what was set) out.
    Noop,
}

impl ModelVariant {
    /// [`ModelVariant::Noop`] if `resource_dir` holds [`NOOP_MARKER`], else the real model.
    pub fn from_resources(resource_dir: Option<&Path>) -> Self {
        match resource_dir {
            Some(dir) if dir.join(NOOP_MARKER).is_file() => ModelVariant::Noop,
            _ => ModelVariant::Real,
        }
    }
}

/// One value per declared variable, indexed by value reference (per base type), at its
/// start value (0, false or "" without one). Gets return what is stored, sets store,
/// `do_step` does nothing: the ABI has already checked its arguments and keeps the time.
pub(crate) struct NoopModel {
    start: Values,
    current: Values,
}

#[derive(Clone, Default)]
struct Values {
    real: Vec<Option<f64>>,
    integer: Vec<Option<i32>>,
    boolean: Vec<Option<bool>>,
    string: Vec<Option<String>>,
}

fn slot<T: Clone>(table: &mut Vec<Option<T>>, vr: ValueReference, value: T) {
    let index = vr as usize;
    if table.len() <= index {
        table.resize(index + 1, None);
    }
    table[index] = Some(value);
}

fn stored<T>(table: &mut [Option<T>], vr: ValueReference) -> Result<&mut T, VariableError> {
    table
        .get_mut(vr as usize)
        .and_then(Option::as_mut)
        .ok_or(VariableError::unknown(vr))
}

impl NoopModel {
    pub(crate) fn new(description: &FmiModelDescription) -> Self {
        let mut start = Values::default();
        for variable in &description.model_variables.variables {
            let vr = variable.value_reference;
            match &variable.value {
                VariableValue::Real(real) => slot(&mut start.real, vr, real.start.unwrap_or(0.0)),
                VariableValue::Integer(integer) => slot(&mut start.integer, vr, integer.start.unwrap_or(0)),
                VariableValue::Boolean(boolean) => slot(&mut start.boolean, vr, boolean.start.unwrap_or(false)),
                VariableValue::String(string) => slot(&mut start.string, vr, string.start.clone().unwrap_or_default()),
            }
        }
        Self {
            current: start.clone(),
            start,
        }
    }
}

impl Model for NoopModel {
    fn get_real(&mut self, vr: ValueReference) -> Result<f64, VariableError> {
        stored(&mut self.current.real, vr).map(|v| *v)
    }

    fn set_real(&mut self, vr: ValueReference, value: f64) -> Result<(), VariableError> {
        *stored(&mut self.current.real, vr)? = value;
        Ok(())
    }

    fn get_integer(&mut self, vr: ValueReference) -> Result<i32, VariableError> {
        stored(&mut self.current.integer, vr).map(|v| *v)
    }

    fn set_integer(&mut self, vr: ValueReference, value: i32) -> Result<(), VariableError> {
        *stored(&mut self.current.integer, vr)? = value;
        Ok(())
    }

    fn get_boolean(&mut self, vr: ValueReference) -> Result<bool, VariableError> {
        stored(&mut self.current.boolean, vr).map(|v| *v)
    }

    fn set_boolean(&mut self, vr: ValueReference, value: bool) -> Result<(), VariableError> {
        *stored(&mut self.current.boolean, vr)? = value;
        Ok(())
    }

    fn get_string(&mut self, vr: ValueReference) -> Result<&str, VariableError> {
        stored(&mut self.current.string, vr).map(|v| v.as_str())
    }

    fn set_string(&mut self, vr: ValueReference, value: &str) -> Result<(), VariableError> {
        let text = stored(&mut self.current.string, vr)?;
        text.clear();
        text.push_str(value);
        Ok(())
    }

    fn enter_initialization(&mut self, _start_time: f64) {}

    fn exit_initialization(&mut self) -> Result<(), VariableError> {
        Ok(())
    }

    fn do_step(&mut self, _t: f64, _h: f64) -> Result<(), StepFailure> {
        Ok(())
    }

    fn reset(&mut self) {
        self.current = self.start.clone();
    }

    fn save_state(&self, out: &mut StateWriter) {
        for value in self.current.real.iter().flatten() {
            out.f64(*value);
        }
        for value in self.current.integer.iter().flatten() {
            out.u32(*value as u32);
        }
        for value in self.current.boolean.iter().flatten() {
            out.bool(*value);
        }
        for value in self.current.string.iter().flatten() {
            out.bytes(value.as_bytes());
        }
    }

    fn restore_state(&mut self, input: &mut StateReader<'_>) -> Result<(), StateError> {
        // Read everything into a copy first: a truncated state changes nothing.
        let mut restored = self.current.clone();
        for value in restored.real.iter_mut().flatten() {
            *value = input.f64()?;
        }
        for value in restored.integer.iter_mut().flatten() {
            *value = input.u32()? as i32;
        }
        for value in restored.boolean.iter_mut().flatten() {
            *value = input.bool()?;
        }
        for value in restored.string.iter_mut().flatten() {
            let bytes = input.bytes()?;
            *value = std::str::from_utf8(bytes)
                .map_err(|_| StateError("a saved String value is not UTF-8"))?
                .to_owned();
        }
        self.current = restored;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmu::{FmuKind, Robot, runtime_description};

    fn noop_plant() -> (FmiModelDescription, NoopModel) {
        let definition = FmuKind::Plant(Robot::builtin("rr").unwrap()).definition().unwrap();
        let description = runtime_description(definition.as_ref()).unwrap();
        let model = NoopModel::new(&description);
        (description, model)
    }

    #[test]
    fn start_values_out_sets_stored_steps_change_nothing() {
        let (description, mut model) = noop_plant();
        let vr = |name| description.value_reference(name).unwrap();
        assert_eq!(model.get_real(vr("internal_step")), Ok(1e-3));
        assert_eq!(model.get_real(vr("q[1]")), Ok(0.0), "an output without start reads 0");
        model.set_real(vr("tau[2]"), 4.5).unwrap();
        model.set_integer(vr("seed"), 9).unwrap();
        model.do_step(0.0, 1e-3).unwrap();
        assert_eq!(model.get_real(vr("tau[2]")), Ok(4.5));
        assert_eq!(model.get_integer(vr("seed")), Ok(9));
        assert_eq!(model.get_real(vr("q[1]")), Ok(0.0));
        model.reset();
        assert_eq!(model.get_real(vr("tau[2]")), Ok(0.0));
        assert_eq!(model.get_integer(vr("seed")), Ok(0));
    }

    #[test]
    fn undeclared_references_are_unknown() {
        let (_, mut model) = noop_plant();
        assert_eq!(model.get_real(100_000), Err(VariableError::unknown(100_000)));
        assert_eq!(model.get_boolean(0), Err(VariableError::unknown(0)));
    }

    #[test]
    fn state_round_trip_and_truncated_state_changes_nothing() {
        let (description, mut model) = noop_plant();
        let tau = description.value_reference("tau[1]").unwrap();
        model.set_real(tau, 2.0).unwrap();
        let mut out = StateWriter::new();
        model.save_state(&mut out);
        let saved = out.into_bytes();
        model.set_real(tau, 3.0).unwrap();
        model.restore_state(&mut StateReader::new(&saved)).unwrap();
        assert_eq!(model.get_real(tau), Ok(2.0));
        model.set_real(tau, 3.0).unwrap();
        assert!(model.restore_state(&mut StateReader::new(&saved[..8])).is_err());
        assert_eq!(model.get_real(tau), Ok(3.0));
    }

    #[test]
    fn the_marker_file_selects_the_variant() {
        let dir = std::env::temp_dir().join(format!("robofmu-noop-marker-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        assert_eq!(ModelVariant::from_resources(Some(&dir)), ModelVariant::Real);
        assert_eq!(ModelVariant::from_resources(None), ModelVariant::Real);
        std::fs::write(dir.join(NOOP_MARKER), NOOP_MARKER_TEXT).unwrap();
        assert_eq!(ModelVariant::from_resources(Some(&dir)), ModelVariant::Noop);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
