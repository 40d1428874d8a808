//! The catalogue of docs/interface.md, in one place: 3 plants, 3 trajectories and 9 laws × 3 arms
//! controllers (laws from [`crate::control::Law`]), 33 FMUs. [`FmuKind::definition`] says which of them exist yet.

use std::fmt;

use super::FmuDefinition;
use super::controller::ControllerFmu;
use super::loaded::LoadedArm;
use super::plant::PlantFmu;
use super::trajectory::TrajectoryFmu;
/// The nine laws: `crate::control` owns their names, so the catalogue cannot disagree.
pub use crate::control::Law;
use crate::dynamics::JointKind;

/// The three arms of the thesis, or an arm loaded from a file (`robofmu build --arm`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Robot {
    Rr,
    Scara,
    Ur10,
    Loaded(&'static LoadedArm),
}

impl Robot {
    pub const ALL: [Robot; 3] = [Robot::Rr, Robot::Scara, Robot::Ur10];

    /// The `<robot>` prefix of model identifiers.
    pub fn name(self) -> &'static str {
        match self {
            Robot::Rr => "rr",
            Robot::Scara => "scara",
            Robot::Ur10 => "ur10",
            Robot::Loaded(arm) => &arm.name,
        }
    }

    /// For documentation and descriptions.
    pub fn title(self) -> &'static str {
        match self {
            Robot::Rr => "RR planar arm (2 revolute joints)",
            Robot::Scara => "SCARA arm (joints 1, 2, 4 revolute, joint 3 prismatic)",
            Robot::Ur10 => "UR10 arm (6 revolute joints)",
            Robot::Loaded(arm) => &arm.title,
        }
    }

    pub fn dof(self) -> usize {
        match self {
            Robot::Rr => 2,
            Robot::Scara => 4,
            Robot::Ur10 => 6,
            Robot::Loaded(arm) => arm.dof(),
        }
    }

    /// The plant's default `internal_step`: 1 ms for the thesis arms, for a loaded arm the
    /// largest 1 ms / k that integrates its viscous damping stably ([`super::loaded::default_internal_step`]).
    pub fn default_internal_step(self) -> f64 {
        match self {
            Robot::Loaded(arm) => arm.internal_step,
            _ => super::loaded::NOMINAL_STEP,
        }
    }

    /// Whether 0-based `joint` slides (unit m, N) instead of turning (rad, N·m).
    pub fn is_prismatic(self, joint: usize) -> bool {
        match self {
            Robot::Loaded(arm) => arm.description.joints[joint].joint.kind() == JointKind::Prismatic,
            _ => matches!((self, joint), (Robot::Scara, 2)),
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
    /// All 33 FMUs of docs/interface.md: per arm its plant, its trajectory, then its controllers.
    pub fn all() -> Vec<FmuKind> {
        let mut kinds = Vec::with_capacity(33);
        for robot in Robot::ALL {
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
