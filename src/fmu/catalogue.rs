//! The catalogue of docs/interface.md, in one place: per built-in arm (the registry
//! [`crate::arms::BUILTIN_ARMS`]) a plant, a trajectory and one controller per law of the
//! registry of [`crate::control`] ([`Law`]): 3 arms × 11, 33 FMUs. [`FmuKind::definition`]
//! says which of them exist yet.

use std::fmt;

use super::FmuDefinition;
use super::controller::ControllerFmu;
use super::loaded::LoadedArm;
use super::plant::PlantFmu;
use super::trajectory::TrajectoryFmu;
use crate::arms::{BUILTIN_ARMS, BuiltinArm};
/// The laws: `crate::control` owns their names, so the catalogue cannot disagree.
pub use crate::control::Law;
use crate::dynamics::description::ArmDescription;
use crate::dynamics::{Arm, JointKind, JointVector};
use crate::trajectory::{Sinusoid, Trajectory};

/// A built-in arm (an entry of [`crate::arms::BUILTIN_ARMS`], one per arm file of `arms/`), or an
/// arm loaded from a file (`robofmu build --arm`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Robot {
    Builtin(&'static BuiltinArm),
    Loaded(&'static LoadedArm),
}

impl Robot {
    /// The built-in arms, in registry order.
    pub fn all() -> impl Iterator<Item = Robot> {
        BUILTIN_ARMS.iter().map(Robot::Builtin)
    }

    /// The built-in arm called `name` ("rr", "scara", "ur10").
    pub fn builtin(name: &str) -> Option<Robot> {
        crate::arms::builtin(name).map(Robot::Builtin)
    }

    /// The `<robot>` prefix of model identifiers.
    pub fn name(self) -> &'static str {
        match self {
            Robot::Builtin(arm) => arm.name(),
            Robot::Loaded(arm) => &arm.name,
        }
    }

    /// For documentation and descriptions.
    pub fn title(self) -> &'static str {
        match self {
            Robot::Builtin(arm) => &arm.title,
            Robot::Loaded(arm) => &arm.title,
        }
    }

    /// The arm's description (joints, links, limits).
    pub fn description(self) -> &'static ArmDescription {
        match self {
            Robot::Builtin(arm) => arm.description(),
            Robot::Loaded(arm) => &arm.description,
        }
    }

    pub fn dof(self) -> usize {
        self.description().dof()
    }

    /// The plant's default `internal_step`: the largest 1 ms / k that integrates the arm's
    /// viscous damping stably ([`super::loaded::stable_internal_step`]; 1 ms for the thesis
    /// arms, `tests/loaded_internal_step.rs`).
    pub fn default_internal_step(self) -> f64 {
        match self {
            Robot::Loaded(arm) => arm.internal_step,
            // A registered arm's file was checked when the registry was read; were its
            // mass matrix degenerate, its plant could not run at any step.
            Robot::Builtin(arm) => {
                super::loaded::stable_internal_step(arm.description()).unwrap_or(super::loaded::NOMINAL_STEP)
            }
        }
    }

    /// Whether 0-based `joint` slides (unit m, N) instead of turning (rad, N·m).
    pub fn is_prismatic(self, joint: usize) -> bool {
        self.description().joints[joint].joint.kind() == JointKind::Prismatic
    }

    /// The arm with `N` joints (its joint count is checked when loaded).
    pub fn arm<const N: usize>(self) -> Result<Arm<N>, String> {
        match self {
            Robot::Builtin(arm) => arm.arm::<N>(),
            Robot::Loaded(arm) => arm.arm::<N>(),
        }
    }

    /// The reference of the arm's trajectory FMU by default, per joint: the thesis'
    /// sinusoids for its arms, else the default of the joint limits.
    pub fn reference(self) -> Vec<Sinusoid> {
        match self {
            Robot::Builtin(arm) => arm.reference(),
            Robot::Loaded(arm) => arm.default_trajectory(),
        }
    }

    /// The limits of the plant's `torque_limit_preset = 1`
    /// ([`crate::scenarios::rated_effort`] for a built-in arm, [`LoadedArm::rated_effort`]
    /// for a loaded one), or why they cannot be computed.
    pub fn rated_effort<const N: usize>(self) -> Result<JointVector<N>, String> {
        match self {
            Robot::Builtin(_) => {
                let joints = self.reference();
                let arm = self.arm::<N>()?;
                Ok(crate::scenarios::rated_effort(
                    &arm,
                    &Trajectory::new(std::array::from_fn(|i| joints[i])),
                ))
            }
            Robot::Loaded(arm) => arm.rated_effort::<N>(),
        }
    }
}

/// One FMU of the catalogue.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FmuKind {
    Plant(Robot),
    Trajectory(Robot),
    Controller(Robot, Law),
}

impl FmuKind {
    /// All FMUs of docs/interface.md (33: 3 arms × (plant, trajectory, 9 laws)): per
    /// built-in arm its plant, its trajectory, then its controllers.
    pub fn all() -> Vec<FmuKind> {
        let mut kinds = Vec::with_capacity(BUILTIN_ARMS.len() * (2 + Law::COUNT));
        for robot in Robot::all() {
            kinds.push(FmuKind::Plant(robot));
            kinds.push(FmuKind::Trajectory(robot));
            kinds.extend(Law::ALL.map(|law| FmuKind::Controller(robot, law)));
        }
        kinds
    }

    /// The modelIdentifier: also the name of the `.fmu` and of its `.so`.
    pub fn model_identifier(self) -> String {
        match self {
            FmuKind::Plant(robot) => format!("{}_plant", robot.name()),
            FmuKind::Trajectory(robot) => format!("{}_trajectory", robot.name()),
            FmuKind::Controller(robot, law) => format!("{}_{}", robot.name(), law.name()),
        }
    }

    /// The arm of this FMU.
    pub fn robot(self) -> Robot {
        match self {
            FmuKind::Plant(robot) | FmuKind::Trajectory(robot) | FmuKind::Controller(robot, _) => robot,
        }
    }

    /// The implementation, or `None` while it does not exist yet.
    ///
    /// Extension point: when `src/dynamics` and `src/control` land, replace the `None` arms
    /// with `Some(Box::new(PlantFmu { robot }))` and
    /// `Some(Box::new(ControllerFmu { robot, law }))` (see the recipe in `fmu/mod.rs`).
    pub fn definition(self) -> Option<Box<dyn FmuDefinition>> {
        match self {
            FmuKind::Trajectory(robot) => Some(Box::new(TrajectoryFmu { robot })),
            FmuKind::Plant(robot) => Some(Box::new(PlantFmu { robot })),
            FmuKind::Controller(robot, law) => Some(Box::new(ControllerFmu { robot, law })),
        }
    }
}

impl fmt::Display for FmuKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.model_identifier())
    }
}

/// Every FMU that is implemented, in catalogue order.
pub fn implemented() -> Vec<Box<dyn FmuDefinition>> {
    FmuKind::all().into_iter().filter_map(FmuKind::definition).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn thirty_three_distinct_identifiers() {
        let names: HashSet<String> = FmuKind::all().into_iter().map(FmuKind::model_identifier).collect();
        assert_eq!(names.len(), 33);
        assert!(names.contains("ur10_smc_merl"));
        assert!(names.contains("scara_trajectory"));
    }

    #[test]
    fn definitions_carry_their_kind_identifier() {
        for kind in FmuKind::all() {
            if let Some(definition) = kind.definition() {
                assert_eq!(definition.model_identifier(), kind.model_identifier());
            }
        }
    }
}
