//! What an `fmi2Component` points to, the FMI 2.0 co-simulation state machine, and the
//! rules for which variables may be set in which state.

use std::ffi::CString;
use std::path::PathBuf;

use modeldesc::{Causality, Initial, Variability};

use super::logger::Logger;
use crate::fmu::{Instance, VariableInfo};

/// The states of the FMI 2.0 co-simulation state machine that a synchronous FMU can be in
/// (no stepInProgress / stepCanceled: `fmi2DoStep` never returns `fmi2Pending`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Mode {
    Instantiated,
    Initialization,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
    Fatal,
}

impl Mode {
    pub(crate) const ALL: [Mode; 7] = [
        Mode::Instantiated,
        Mode::Initialization,
        Mode::StepComplete,
        Mode::StepFailed,
        Mode::Terminated,
        Mode::Error,
        Mode::Fatal,
    ];

    /// As in "fmi2DoStep is not allowed in initialization mode".
    pub(crate) fn phrase(self) -> &'static str {
        match self {
            Mode::Instantiated => "the instantiated state",
            Mode::Initialization => "initialization mode",
            Mode::StepComplete => "the stepComplete state",
            Mode::StepFailed => "the stepFailed state (after fmi2Discard)",
            Mode::Terminated => "the terminated state",
            Mode::Error => "the error state (after fmi2Error; use fmi2Reset or fmi2SetFMUstate)",
            Mode::Fatal => "the fatal state",
        }
    }

    /// The byte stored in FMU states.
    pub(crate) fn tag(self) -> u8 {
        self as u8
    }

    pub(crate) fn from_tag(tag: u8) -> Option<Self> {
        Self::ALL.get(tag as usize).copied()
    }
}

/// A set of modes, for "this function may be called in …".
#[derive(Clone, Copy, Debug)]
pub(crate) struct Modes(u8);

impl Modes {
    pub(crate) const fn of(modes: &[Mode]) -> Self {
        let mut bits = 0;
        let mut i = 0;
        while i < modes.len() {
            bits |= 1 << modes[i] as u8;
            i += 1;
        }
        Self(bits)
    }

    pub(crate) fn contains(self, mode: Mode) -> bool {
        self.0 & (1 << mode as u8) != 0
    }
}

use Mode::*;

/// FMI 2.0, section 4.2.4 (co-simulation state machine): where each function may be called.
pub(crate) const ANY_BUT_FATAL: Modes = Modes::of(&[
    Instantiated,
    Initialization,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
]);
pub(crate) const ONLY_INSTANTIATED: Modes = Modes::of(&[Instantiated]);
pub(crate) const ONLY_INITIALIZATION: Modes = Modes::of(&[Initialization]);
pub(crate) const ONLY_STEP_COMPLETE: Modes = Modes::of(&[StepComplete]);
pub(crate) const TERMINATE: Modes = Modes::of(&[StepComplete, StepFailed]);
pub(crate) const GET_VALUES: Modes =
    Modes::of(&[Initialization, StepComplete, StepFailed, Terminated, Error]);
pub(crate) const SET_VALUES: Modes = Modes::of(&[Instantiated, Initialization, StepComplete]);
pub(crate) const STATUS: Modes = Modes::of(&[StepComplete, StepFailed, Terminated]);
pub(crate) const OUTPUT_DERIVATIVES: Modes =
    Modes::of(&[StepComplete, StepFailed, Terminated, Error]);

/// Why `variable` cannot be set in `mode`, or `None` if it can (FMI 2.0 section 4.2.4,
/// footnotes of the fmi2SetXXX row).
pub(crate) fn why_not_settable(mode: Mode, variable: &VariableInfo) -> Option<&'static str> {
    let is_input = variable.causality == Causality::Input;
    if variable.variability == Variability::Constant {
        return Some("is a constant and can never be set");
    }
    if variable.causality == Causality::Output && variable.initial == Some(Initial::Calculated) {
        return Some("is an output and can never be set");
    }
    if variable.causality == Causality::Independent {
        return Some("is the independent variable and can never be set");
    }
    let initial = variable.initial;
    let allowed = match mode {
        // Inputs have start values too: let masters set them before initialization.
        Instantiated => is_input || matches!(initial, Some(Initial::Exact | Initial::Approx)),
        Initialization => is_input || initial == Some(Initial::Exact),
        StepComplete => {
            is_input
                || (variable.causality == Causality::Parameter
                    && variable.variability == Variability::Tunable)
        }
        _ => false,
    };
    if allowed {
        return None;
    }
    Some(match (mode, variable.causality, variable.variability) {
        (StepComplete, Causality::Parameter, Variability::Fixed) => {
            "is a fixed parameter: it can only be set before fmi2ExitInitializationMode"
        }
        (Initialization, _, _) if initial == Some(Initial::Approx) => {
            "has initial = approx: it can only be set before fmi2EnterInitializationMode"
        }
        (_, Causality::CalculatedParameter, _) => "is a calculated parameter and cannot be set",
        (_, Causality::Output | Causality::Local, _) => "is computed by the FMU and cannot be set",
        _ => "cannot be set in this state",
    })
}

/// Marks a live component, so that a stray pointer (e.g. an FMU state passed as a
/// component) is refused instead of used.
pub(crate) const COMPONENT_MAGIC: u64 = 0x726f_626f_666d_7532; // "robofmu2"

/// What an `fmi2Component` points to. `repr(C)` with the magic first, so that the magic of
/// any pointer of ours can be read before anything else is assumed about it.
#[repr(C)]
pub(crate) struct Component {
    pub(crate) magic: u64,
    pub(crate) instance: Instance,
    pub(crate) mode: Mode,
    pub(crate) logger: Logger,
    /// The decoded `fmuResourceLocation`, if the importer gave one.
    pub(crate) resource_dir: Option<PathBuf>,
    /// Keeps the strings returned by `fmi2GetString` alive until the next call.
    pub(crate) returned_strings: Vec<CString>,
}

/// What an `fmi2FMUstate` points to (`repr(C)`, magic first, as [`Component`]).
#[repr(C)]
pub(crate) struct SavedState {
    pub(crate) magic: u64,
    pub(crate) bytes: Vec<u8>,
}

pub(crate) const STATE_MAGIC: u64 = 0x726f_626f_7374_6174; // "robostat"
