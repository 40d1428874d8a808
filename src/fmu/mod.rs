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
//! 1. Write the adapter, e.g. `src/fmu/plant.rs`, in the image of [`trajectory`]:
//!
//!    ```ignore
//!    pub struct PlantFmu { pub robot: Robot }
//!
//!    impl FmuDefinition for PlantFmu {
//!        fn model_identifier(&self) -> String { FmuKind::Plant(self.robot).model_identifier() }
//!        fn summary(&self) -> String { format!("{}: the arm's dynamics", self.robot.title()) }
//!        fn declaration(&self) -> ModelDeclaration {
//!            let n = self.robot.dof();
//!            base_declaration(&self.model_identifier(), &self.summary())
//!                .variables((1..=n).map(|i| VariableDecl::input(format!("tau[{i}]"), 0.0).unit("N.m")))
//!                .variables((1..=n).map(|i| {
//!                    VariableDecl::output(format!("q[{i}]")).declared_type("Angle").depends_on_nothing()
//!                }))
//!                // … qd[i], q0[i], qd0[i], uncertainty, payload, disturbance, friction,
//!                // internal_step as VariableDecl::parameter(name, start) (fixed, exact)
//!        }
//!        fn instantiate(&self, description: &FmiModelDescription) -> Result<Box<dyn Model>, String> {
//!            Ok(match self.robot {
//!                Robot::Rr => Box::new(PlantModel::<2>::new(description, arms::rr())?),
//!                Robot::Scara => Box::new(PlantModel::<4>::new(description, arms::scara())?),
//!                Robot::Ur10 => Box::new(PlantModel::<6>::new(description, arms::ur10())?),
//!            })
//!        }
//!    }
//!    ```
//!
//!    `PlantModel::new` looks its value references up by name with [`VrBlock::find`]
//!    (`VrBlock::find(description, "tau", N)?`), preallocates its workspace, and implements
//!    [`Model`]: `get_real`/`set_real` dispatch on `block.index_of(vr)`,
//!    `exit_initialization` checks parameters and returns
//!    `VariableError::new(vr, "must be positive")` naming the culprit, `do_step(t, h)`
//!    integrates with RK4 over `ceil(h / internal_step)` sub-steps and returns
//!    [`StepFailure::Discard`] with the last good time if the state stops being finite,
//!    `save_state`/`restore_state` write/read every state and parameter with
//!    [`StateWriter`]/[`StateReader`] (read everything into temporaries, then commit).
//!    A controller is the same with inputs `q, qd, q_ref, qd_ref, qdd_ref`, output `tau[i]`
//!    declared `.depends_on(inputs)` (direct feedthrough; `get_real(tau)` evaluates the law
//!    at the held inputs), diagnostics `rho`, `V`, `Vdot`, `s[i]`, and adaptive states
//!    advanced in `do_step`.
//! 2. In [`catalogue::FmuKind::definition`], replace the `None` arm:
//!    `FmuKind::Plant(robot) => Some(Box::new(PlantFmu { robot }))`, and likewise
//!    `FmuKind::Controller(robot, law) => Some(Box::new(ControllerFmu { robot, law }))`.
//!
//! That is all: `robofmu build` then packages it, `fmi2Instantiate` finds it by GUID, and the
//! ABI enforces causality/variability rules, NaN rejection, state machine, time keeping,
//! FMU-state envelopes and logging for it.

pub mod catalogue;
mod instance;
mod model;
pub mod package;
mod state;
pub mod trajectory;

pub use catalogue::{FmuKind, Law, Robot};
pub use instance::{BaseType, Instance, InstantiateError, StepRejection, VariableInfo};
pub use model::{Model, StateError, StepFailure, ValueReference, VariableError};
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

/// A declaration with what every robofmu FMU shares: the capabilities this ABI really
/// implements and the log categories it really honours.
pub fn base_declaration(model_identifier: &str, summary: &str) -> ModelDeclaration {
    let mut declaration = ModelDeclaration::new(model_identifier).description(summary);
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
                return Err(format!(
                    "{name}[1..{n}] have non-consecutive value references"
                ));
            }
        }
        Ok(Self {
            first,
            len: n as u32,
        })
    }

    /// The 0-based joint index of `vr`, if it is in this block.
    #[inline]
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
pub fn runtime_description(
    definition: &dyn FmuDefinition,
) -> Result<FmiModelDescription, modeldesc::Error> {
    let mut declaration = definition.declaration();
    declaration.generation_date_and_time =
        Some(modeldesc::FALLBACK_GENERATION_DATE_AND_TIME.to_owned());
    declaration.build()
}
