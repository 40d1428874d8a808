//! The built-in arms, one registry entry each ([`BUILTIN_ARMS`]): the arm file of
//! `arms/` (name, joints and links, so joint count and joint kinds), a title, and the
//! hooks of the thesis (its reference trajectory, the pose of the FMU icons, the text of
//! the rated-effort preset, the table behind its SSP parameter sets). Everything that
//! lists or dispatches over arms — [`crate::fmu::Robot`], the catalogue of FMUs, the SSP
//! packages, `robofmu list` — follows from this table.
//!
//! Adding a built-in arm: its arm file `arms/<name>.toml` and one entry
//! `BuiltinArm::new(include_str!("../arms/<name>.toml"), "<title>")` in [`BUILTIN_ARMS`]
//! (optionally with the `with_*` hooks).
//! Without hooks, the arm gets what an arm loaded with `robofmu build --arm` gets: the
//! default reference of its joint limits ([`default_reference`]), icons drawn at the
//! middle of that reference, the rated-effort rule, and no SSP packages.
//!
//! The thesis arms' files load to exactly [`crate::dynamics::rr`], [`crate::dynamics::scara`]
//! and [`crate::dynamics::ur10`] (`tests/arm_files.rs` checks it bit for bit).

use std::fmt;
use std::sync::OnceLock;

use crate::arm_file::{ArmFormat, arm_from_text};
use crate::control::Law;
use crate::dynamics::description::ArmDescription;
use crate::dynamics::{Arm, JointKind};
use crate::scenarios;
use crate::ssp::{self, LoopValues, SspError};
use crate::trajectory::{self, Sinusoid};
use crate::uncertainty::DisturbanceKind;

/// The thesis table an arm's SSP parameter sets follow.
pub struct ThesisTable {
    /// Its number, for the parameter sets' descriptions ("5.3").
    pub label: &'static str,
    /// The values of the `law` loop for the table's row of `kind`; `nominal` takes the
    /// plant's uncertainty away.
    pub loop_values: fn(law: Law, kind: DisturbanceKind, nominal: bool) -> Result<LoopValues, SspError>,
}

/// One built-in arm (see the module docs).
pub struct BuiltinArm {
    /// The arm file (TOML), `include_str!` of `arms/<name>.toml`.
    pub file: &'static str,
    /// One line for documentation and FMU descriptions.
    pub title: &'static str,
    /// The reference of the trajectory FMU by default, per joint ([`default_reference`]
    /// when `None`).
    pub reference: Option<fn() -> Vec<Sinusoid>>,
    /// The pose the icons draw (the middle of the reference when `None`).
    pub icon_pose: Option<&'static [f64]>,
    /// What the plant's `torque_limit_preset = 1` means, when not the rated-effort rule.
    pub rated_effort_text: Option<fn() -> String>,
    /// The table behind the SSP packages of the arm's closed loops (none when `None`).
    pub thesis_table: Option<ThesisTable>,
}

impl BuiltinArm {
    /// An entry without hooks.
    pub const fn new(file: &'static str, title: &'static str) -> Self {
        Self {
            file,
            title,
            reference: None,
            icon_pose: None,
            rated_effort_text: None,
            thesis_table: None,
        }
    }

    /// With its own default reference.
    pub const fn with_reference(mut self, reference: fn() -> Vec<Sinusoid>) -> Self {
        self.reference = Some(reference);
        self
    }

    /// With the pose its icons draw.
    pub const fn with_icon_pose(mut self, pose: &'static [f64]) -> Self {
        self.icon_pose = Some(pose);
        self
    }

    /// With the text of its rated-effort preset.
    pub const fn with_rated_effort_text(mut self, text: fn() -> String) -> Self {
        self.rated_effort_text = Some(text);
        self
    }

    /// With the thesis table behind its SSP packages.
    pub const fn with_thesis_table(mut self, table: ThesisTable) -> Self {
        self.thesis_table = Some(table);
        self
    }

    /// The arm file as read (every entry's once per process, when first asked for).
    pub fn description(&self) -> &'static ArmDescription {
        static DESCRIPTIONS: OnceLock<Vec<ArmDescription>> = OnceLock::new();
        let descriptions = DESCRIPTIONS.get_or_init(|| {
            BUILTIN_ARMS
                .iter()
                .map(|arm| {
                    arm_from_text(arm.file, ArmFormat::Toml)
                        .unwrap_or_else(|error| panic!("built-in arm file of {:?}: {error}", arm.title))
                })
                .collect()
        });
        let index = BUILTIN_ARMS
            .iter()
            .position(|arm| std::ptr::eq(arm, self) || arm.file == self.file)
            .unwrap_or_else(|| panic!("{:?} is not an entry of BUILTIN_ARMS", self.title));
        &descriptions[index]
    }

    /// The `<arm>` prefix of model identifiers: the arm file's `name`.
    pub fn name(&self) -> &'static str {
        &self.description().name
    }

    pub fn dof(&self) -> usize {
        self.description().dof()
    }

    /// The arm with `N` joints, or why not (another joint count).
    pub fn arm<const N: usize>(&self) -> Result<Arm<N>, String> {
        self.description().to_arm::<N>().map_err(|error| error.to_string())
    }

    /// The reference of the arm's trajectory FMU by default, per joint.
    pub fn reference(&self) -> Vec<Sinusoid> {
        match self.reference {
            Some(reference) => reference(),
            None => default_reference(self.description()),
        }
    }
}

impl fmt::Debug for BuiltinArm {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "BuiltinArm({:?})", self.name())
    }
}

/// The entries are statics: one is equal only to itself.
impl PartialEq for BuiltinArm {
    fn eq(&self, other: &Self) -> bool {
        std::ptr::eq(self, other)
    }
}

impl Eq for BuiltinArm {}

impl std::hash::Hash for BuiltinArm {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        self.file.hash(state);
    }
}

/// The reference of an arm without one of its own, per joint
/// ([`crate::trajectory::default_sinusoid`] of its limits).
pub fn default_reference(description: &ArmDescription) -> Vec<Sinusoid> {
    description
        .joints
        .iter()
        .map(|joint| {
            let l = &joint.limits;
            trajectory::default_sinusoid(l.lower, l.upper, l.velocity, joint.joint.kind() == JointKind::Prismatic)
        })
        .collect()
}

/// The registry of built-in arms, in catalogue order.
pub static BUILTIN_ARMS: &[BuiltinArm] = &[
    BuiltinArm::new(include_str!("../arms/rr.toml"), "RR planar arm (2 revolute joints)")
        .with_reference(|| trajectory::thesis_rr().joints.to_vec())
        .with_icon_pose(&[0.7, 1.1])
        .with_thesis_table(ThesisTable {
            label: "5.3",
            loop_values: |law, kind, nominal| {
                ssp::thesis_loop_values(scenarios::table_5_3(), scenarios::rr_uncertainty(), law, kind, nominal)
            },
        }),
    BuiltinArm::new(
        include_str!("../arms/scara.toml"),
        "SCARA arm (joints 1, 2, 4 revolute, joint 3 prismatic)",
    )
    .with_reference(|| trajectory::thesis_scara().joints.to_vec())
    .with_icon_pose(&[0.6, 1.2, 0.1, 0.0])
    .with_thesis_table(ThesisTable {
        label: "5.6",
        loop_values: |law, kind, nominal| {
            ssp::thesis_loop_values(
                scenarios::table_5_6(),
                scenarios::scara_uncertainty(),
                law,
                kind,
                nominal,
            )
        },
    }),
    BuiltinArm::new(include_str!("../arms/ur10.toml"), "UR10 arm (6 revolute joints)")
        .with_reference(|| trajectory::thesis_ur10().joints.to_vec())
        .with_icon_pose(&[0.5, -0.9, 1.4, -0.5, 0.5, 0.0])
        .with_rated_effort_text(|| format!("the UR10's rated torques {:?} N.m", scenarios::UR10_RATED_TORQUE))
        .with_thesis_table(ThesisTable {
            label: "5.10",
            loop_values: |law, kind, nominal| {
                ssp::thesis_loop_values(
                    scenarios::table_5_10(),
                    scenarios::ur10_uncertainty(),
                    law,
                    kind,
                    nominal,
                )
            },
        }),
];

/// The built-in arm called `name`.
pub fn builtin(name: &str) -> Option<&'static BuiltinArm> {
    BUILTIN_ARMS.iter().find(|arm| arm.name() == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_entry_loads_and_names_are_distinct() {
        let mut names: Vec<&str> = BUILTIN_ARMS.iter().map(BuiltinArm::name).collect();
        for arm in BUILTIN_ARMS {
            assert_eq!(arm.reference().len(), arm.dof(), "{}", arm.name());
            if let Some(pose) = arm.icon_pose {
                assert_eq!(pose.len(), arm.dof(), "{}", arm.name());
            }
        }
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), BUILTIN_ARMS.len());
    }
}
