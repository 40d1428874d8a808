//! What an FMU is, without C: one declaration per FMU kind, the model trait, the generic
//! co-simulation instance, the catalogue, and packaging into `.fmu` files.
//!
//! Nothing here knows about pointers or status codes; `crate::fmi2` wraps an [`Instance`]
//! in the C ABI. Each FMU kind states its interface once, as a
//! [`modeldesc::ModelDeclaration`]. Both the modelDescription.xml (written by
//! [`package`]) and the value references the ABI checks come from the
//! [`modeldesc::FmiModelDescription`] built from it, and the GUID is a hash of that
//! content, so an `.fmu`'s XML and the binary's idea of it cannot drift apart.
//!
//! # Adding a plant or a controller FMU
//!
//! Two steps, a few dozen lines each; the ABI needs no change.
//!
//! **1. An adapter** (e.g. `src/fmu/controller.rs`), in the image of [`trajectory`]:
//! an [`FmuDefinition`] that declares the interface and builds a [`Model`].
//!
//! ```ignore
//! pub struct ControllerFmu { pub robot: Robot, pub law: Law }
//!
//! impl FmuDefinition for ControllerFmu {
//!     fn model_identifier(&self) -> String { FmuKind::Controller(self.robot, self.law).model_identifier() }
//!     fn summary(&self) -> String { format!("{}: {}", self.robot.title(), self.law.description()) }
//!     fn declaration(&self) -> ModelDeclaration {
//!         let n = self.robot.dof();
//!         let inputs: Vec<String> = ["q", "qd", "q_ref", "qd_ref", "qdd_ref"].iter()
//!             .flat_map(|v| (1..=n).map(move |i| format!("{v}[{i}]"))).collect();
//!         base_declaration(&self.model_identifier(), &self.summary())
//!             .variables(inputs.iter().map(|name| VariableDecl::input(name, 0.0)))   // + declared_type
//!             .variables((1..=n).map(|i| VariableDecl::output(format!("tau[{i}]"))
//!                 .unit("N.m").depends_on(inputs.clone())))                         // direct feedthrough
//!             .variable(VariableDecl::output("rho").depends_on(inputs.clone()))      // V, Vdot, s[i] alike
//!             // one fixed parameter per gain, thesis defaults from the law itself:
//!             .variables(gain_list(self.robot, self.law).into_iter()
//!                 .map(|p| VariableDecl::parameter(p.name, p.default).description(p.description)))
//!     }
//!     fn instantiate(&self, description: &FmiModelDescription) -> Result<Box<dyn Model>, String> {
//!         // one monomorphised model per joint count (`with_joint_count!`, src/fmu/loaded.rs)
//!         Ok(with_joint_count!(self.robot.dof(), N => {
//!             Box::new(ControllerModel::<N>::new(description, self.law, self.robot.arm::<N>()?)?)
//!         }, else return Err("joint count not supported".into())))
//!     }
//! }
//! ```
//!
//! `gain_list` is `self.law.parameters_for(&self.robot.arm::<N>()?)` for the robot's `N`.
//! `ControllerModel::<N>::new` finds its value references by name — `VrBlock::find(description,
//! "q", N)?` for each input vector and `tau`, `description.value_reference("rho")` for a scalar,
//! one per gain — and keeps the gain values in a preallocated `Vec<f64>`. Its [`Model`] impl:
//! - `set_real`: store an input or a gain (the ABI has already checked causality, state and
//!   finiteness); `get_real(tau[i] | rho | …)`: `controller.torque(&input)` at the held inputs
//!   and current time (cache it until an input changes), then `controller.diagnostics()`;
//! - `exit_initialization`: `law.build_from_values(arm, &gains)` — allocation is fine here —
//!   and map a `GainError` to `VariableError::new(vr_of_that_gain, "must be positive")`;
//! - `do_step(t, h)`: `controller.advance(&input, h)`, time = t + h;
//! - `reset`: gains and inputs back to start values, `controller.reset()`;
//! - `save_state`/`restore_state`: inputs, gains, time and every adaptive state, with
//!   [`StateWriter`]/[`StateReader`] (read everything into temporaries, then commit).
//!
//! A plant (`PlantFmu`) is the same with input `tau[i]`, outputs `q[i]`, `qd[i]` declared
//! `.depends_on_nothing()` (state only), fixed parameters `q0[i]`, `qd0[i]`, uncertainty,
//! payload, disturbance, friction and `internal_step`; `do_step` integrates with RK4 over
//! `dynamics::substep_count(h, internal_step)` sub-steps and returns
//! [`StepFailure::Discard`] (with the last good time) if the state stops being finite.
//!
//! **2. A catalogue entry**: in [`catalogue::FmuKind::definition`] replace the `None` arm with
//! `FmuKind::Controller(robot, law) => Some(Box::new(ControllerFmu { robot, law }))`, and
//! `FmuKind::Plant(robot) => Some(Box::new(PlantFmu { robot }))`.
//!
//! Then `robofmu build` packages it, `fmi2Instantiate` finds it by GUID, and the ABI handles
//! the state machine, causality/variability rules, NaN rejection, time keeping and stop
//! time, FMU-state envelopes (GUID, version) and logging for it. `tests/fmi2_abi.rs`'
//! `Instance` helper drives any catalogue FMU by model identifier.

pub mod catalogue;
pub mod controller;
pub mod icon;
mod instance;
pub mod loaded;
mod model;
pub mod noop;
pub mod package;
pub mod plant;
mod state;
pub mod trajectory;

pub use catalogue::{FmuKind, Law, Robot};
pub use instance::{BaseType, Instance, InstantiateError, StepRejection, VariableInfo};
pub use loaded::LoadedArm;
pub use model::{Model, StateError, StepFailure, ValueReference, VariableError};
pub use noop::ModelVariant;
pub use state::{StateReader, StateWriter};

use modeldesc::{Category, FmiModelDescription, ModelDeclaration};

/// One FMU kind: its declaration and how to make a model for it.
pub trait FmuDefinition {
    /// The modelIdentifier: the `.fmu` name and the name of its `.so`.
    fn model_identifier(&self) -> String;
    /// One line: what this FMU is (the modelDescription's `description`).
    fn summary(&self) -> String;
    /// The FMU's interface: start from [`base_declaration`].
    fn declaration(&self) -> ModelDeclaration;
    /// A fresh model at its start values. `description` is `declaration()` built; take value
    /// references from it (by name), never from constants.
    fn instantiate(&self, description: &FmiModelDescription) -> Result<Box<dyn Model>, String>;
    /// An HTML fragment for `documentation/index.html`: how to use the FMU.
    fn example_html(&self) -> String {
        String::new()
    }
}

/// The log categories the ABI honours (`fmi2SetDebugLogging`), with their descriptions.
/// `logAll` switches all of them; `logCalls` traces every call into the FMU.
pub const LOG_CATEGORIES: [(&str, &str); 6] = [
    ("logStatusWarning", "Messages with status fmi2Warning"),
    ("logStatusDiscard", "Messages with status fmi2Discard"),
    ("logStatusError", "Messages with status fmi2Error"),
    ("logStatusFatal", "Messages with status fmi2Fatal"),
    ("logAll", "All messages"),
    ("logCalls", "A trace of every FMI function call"),
];

/// `author` of every model description (and the copyright holder).
pub const AUTHOR: &str = "the robofmu contributors";

/// A declaration with what every robofmu FMU shares: the capabilities this ABI really
/// implements, the log categories it really honours, and version, author, license and
/// copyright as tools show them (`fmpy info`). These feed the content GUID like the rest of
/// the written interface; the year is left out of the copyright so that the GUID does not
/// change with the calendar.
pub fn base_declaration(model_identifier: &str, summary: &str) -> ModelDeclaration {
    let mut declaration = ModelDeclaration::new(model_identifier)
        .description(summary)
        .version(env!("CARGO_PKG_VERSION"))
        .author(AUTHOR)
        .license(env!("CARGO_PKG_LICENSE"))
        .copyright(format!(
            "Copyright (c) {AUTHOR}; {} license. Models from the master thesis \"Robotic \
             Manipulator Control in the Presence of Uncertainty\"",
            env!("CARGO_PKG_LICENSE")
        ));
    declaration.co_simulation.can_get_and_set_fmu_state = true;
    declaration.co_simulation.can_serialize_fmu_state = true;
    declaration.co_simulation.provides_directional_derivative = false;
    declaration.co_simulation.max_output_derivative_order = 0;
    declaration.co_simulation.can_run_asynchronuously = false;
    declaration.log_categories = LOG_CATEGORIES
        .iter()
        .map(|&(name, description)| Category {
            name: name.to_owned(),
            description: Some(description.to_owned()),
        })
        .collect();
    declaration
}

/// The value references of `name[1]` … `name[n]`, which must be consecutive (they are when
/// declared in a row with default value references).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VrBlock {
    first: ValueReference,
    len: u32,
}

impl VrBlock {
    pub fn find(description: &FmiModelDescription, name: &str, n: usize) -> Result<Self, String> {
        let vr_of = |i: usize| {
            let full = format!("{name}[{i}]");
            description
                .value_reference(&full)
                .ok_or_else(|| format!("the model description lacks {full}"))
        };
        let first = vr_of(1)?;
        for i in 2..=n {
            if vr_of(i)? != first + (i as u32 - 1) {
                return Err(format!("{name}[1..{n}] have non-consecutive value references"));
            }
        }
        Ok(Self { first, len: n as u32 })
    }

    /// The 0-based joint index of `vr`, if it is in this block.
    #[inline]
    /// `len` consecutive value references from `first` (an empty block when `len` is 0).
    pub fn new(first: ValueReference, len: usize) -> Self {
        Self { first, len: len as u32 }
    }

    pub fn index_of(self, vr: ValueReference) -> Option<usize> {
        let offset = vr.checked_sub(self.first)?;
        (offset < self.len).then_some(offset as usize)
    }

    pub fn get(self, index: usize) -> ValueReference {
        assert!(index < self.len as usize, "joint index out of range");
        self.first + index as u32
    }
}

/// The model description of `definition` as it runs: the generation date is pinned so
/// that no environment variable can make instantiation fail (it does not enter the GUID).
pub fn runtime_description(definition: &dyn FmuDefinition) -> Result<FmiModelDescription, modeldesc::Error> {
    let mut declaration = definition.declaration();
    declaration.generation_date_and_time = Some(modeldesc::FALLBACK_GENERATION_DATE_AND_TIME.to_owned());
    declaration.build()
}
