//! The FMI-free model trait that every plant, controller and trajectory implements, and the
//! errors it reports. The C ABI (`crate::fmi2`) turns these into status codes and log
//! messages; a model never sees a pointer or a status code.

use std::borrow::Cow;
use std::fmt;

use super::state::{StateReader, StateWriter};

/// A value reference, as declared in the modelDescription (`valueReference`).
pub type ValueReference = u32;

/// Why a variable access or a parameter check failed. The ABI prefixes the message with the
/// variable's name and value reference, so `reason` says only what is wrong with it.
///
/// `reason` is usually a literal; a parameter check whose message depends on the values
/// (a controller's gain validation, say) passes an owned string. Errors are rare, so the
/// allocation is off every hot path.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct VariableError {
    pub value_reference: ValueReference,
    pub reason: Cow<'static, str>,
}

impl VariableError {
    pub fn new(value_reference: ValueReference, reason: impl Into<Cow<'static, str>>) -> Self {
        Self {
            value_reference,
            reason: reason.into(),
        }
    }

    /// The model has no variable of this type at this value reference.
    pub fn unknown(value_reference: ValueReference) -> Self {
        Self::new(value_reference, "is not a variable of this type in this FMU")
    }
}

/// Why `do_step` failed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepFailure {
    /// The step cannot be completed (e.g. the integration diverged), but the instance is not
    /// broken: the master may roll back with a saved FMU state and retry (`fmi2Discard`).
    Discard {
        reason: &'static str,
        /// The last time up to which the model integrated successfully.
        last_successful_time: f64,
    },
    /// The model cannot go on (`fmi2Error`).
    Error { reason: &'static str },
}

/// A saved state that this model cannot restore.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StateError(pub &'static str);

impl fmt::Display for StateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.0)
    }
}

/// One FMU's behaviour, free of FMI details.
///
/// Contract (the ABI guarantees the left side, the model the right):
/// - Value references passed in were declared in the modelDescription with the accessor's
///   type, and values set are finite; the ABI checked causality, variability and FMI state
///   first. A model still answers `Err(VariableError::unknown(vr))` for anything it does not
///   know, so a declaration/model mismatch shows up as an error, never as a panic.
/// - Lifecycle: `enter_initialization(t0)` → any gets/sets → `exit_initialization()` (check
///   every parameter, name the culprit) → `do_step(t, h)` repeatedly → … `reset()` returns to
///   start values at any time.
/// - Outputs are computed on `get_*` (a controller's `tau` from its current inputs);
///   `do_step(t, h)` advances the model's own states from `t` to `t + h`.
/// - No heap allocation in `get_*`, `set_*` and `do_step`: allocate in the constructor.
/// - `save_state`/`restore_state` write and read everything that `do_step` and `get_*`
///   depend on (parameters, inputs, states, time), so a restored model continues
///   bit-identically. The framework adds the versioned, GUID-tagged header.
pub trait Model: Send {
    fn get_real(&mut self, vr: ValueReference) -> Result<f64, VariableError>;
    fn set_real(&mut self, vr: ValueReference, value: f64) -> Result<(), VariableError>;

    fn get_integer(&mut self, vr: ValueReference) -> Result<i32, VariableError> {
        Err(VariableError::unknown(vr))
    }
    fn set_integer(&mut self, vr: ValueReference, _value: i32) -> Result<(), VariableError> {
        Err(VariableError::unknown(vr))
    }
    fn get_boolean(&mut self, vr: ValueReference) -> Result<bool, VariableError> {
        Err(VariableError::unknown(vr))
    }
    fn set_boolean(&mut self, vr: ValueReference, _value: bool) -> Result<(), VariableError> {
        Err(VariableError::unknown(vr))
    }
    fn get_string(&mut self, vr: ValueReference) -> Result<&str, VariableError> {
        Err(VariableError::unknown(vr))
    }
    fn set_string(&mut self, vr: ValueReference, _value: &str) -> Result<(), VariableError> {
        Err(VariableError::unknown(vr))
    }

    /// Initialization begins at `start_time`: outputs read now are those at `start_time`.
    fn enter_initialization(&mut self, start_time: f64);
    /// Check every parameter; the error names the first offending variable.
    fn exit_initialization(&mut self) -> Result<(), VariableError>;
    /// Advance from `t` to `t + h` (`h > 0`, inputs held constant).
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), StepFailure>;
    /// What the last successful `do_step` warns about, if anything: logged with status
    /// `fmi2Warning` while the step itself returns `fmi2OK` (the step was carried out as
    /// asked; some masters stop on any status but OK). [`Model::clear_step_warning`] drops
    /// it once logged.
    fn step_warning(&self) -> Option<&dyn fmt::Display> {
        None
    }
    fn clear_step_warning(&mut self) {}
    /// Back to the state right after construction (all start values).
    fn reset(&mut self);

    fn save_state(&self, out: &mut StateWriter);
    fn restore_state(&mut self, input: &mut StateReader<'_>) -> Result<(), StateError>;
}
