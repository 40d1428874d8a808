//! The built-in arms, one registry entry ([`BUILTIN_ARMS`]) per arm file of `arms/`: its
//! name, title, joints and links (so joint count and joint kinds), and for the thesis arms
//! the hooks of [`THESIS_HOOKS`] (their reference trajectory, the pose of the FMU icons,
//! the text of the rated-effort preset, the table behind their SSP parameter sets).
//! Everything that lists or dispatches over arms — [`crate::fmu::Robot`], the catalogue of
//! FMUs, the SSP packages, `robofmu list` — follows from this registry.
//!
//! Adding a built-in arm is one file: drop `arms/<name>.toml` in (the schema of
//! [`crate::arm_file`]; `name` must be `<name>`, `title` is optional and defaults to
//! "<name> (N joints)"). build.rs lists every `arms/*.toml`, sorted by file name, and the
//! catalogue, `robofmu list`, the arm's FMUs (plant, trajectory, nine controllers) and the
//! Python lists follow. An arm gets what an arm loaded with `robofmu build --arm` gets: the
//! default reference of its joint limits ([`default_reference`]), icons drawn at the middle
//! of that reference, the rated-effort rule, and no SSP packages; an entry in
//! [`THESIS_HOOKS`] is only for thesis-specific extras.
//!
//! The thesis arms' files load to exactly [`crate::dynamics::rr`], [`crate::dynamics::scara`]
//! and [`crate::dynamics::ur10`] (`tests/arm_files.rs` checks it bit for bit).

use std::fmt;
use std::sync::LazyLock;

use crate::arm_file::{ArmFormat, arm_file_from_text};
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
    /// The arm file's name in `arms/` ("rr.toml").
    pub file_name: &'static str,
    /// The arm file (TOML), `include_str!` of `arms/<name>.toml`.
    pub file: &'static str,
    /// One line for documentation and FMU descriptions: the file's `title`, by default
    /// "<name> (N joints)".
    pub title: String,
    /// The arm file as read.
    description: ArmDescription,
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
    /// The entry of arm file `file_name` with text `file`, without hooks; why not when the
    /// file does not read or its `name` is not its file name's stem.
    pub fn from_file(file_name: &'static str, file: &'static str) -> Result<Self, String> {
        let contents =
            arm_file_from_text(file, ArmFormat::Toml).map_err(|error| format!("arms/{file_name}: {error}"))?;
        let stem = file_name.strip_suffix(".toml").unwrap_or(file_name);
        let identifier = stem.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            && stem.chars().next().is_some_and(|c| !c.is_ascii_digit());
        if !identifier {
            return Err(format!(
                "arms/{file_name}: {stem:?} cannot prefix a model identifier: name the file with ASCII \
                 letters, digits and _, not starting with a digit"
            ));
        }
        if contents.arm.name != stem {
            return Err(format!(
                "arms/{file_name}: the arm's name {:?} is not the file's name {stem:?}",
                contents.arm.name
            ));
        }
        let title = contents
            .title
            .unwrap_or_else(|| format!("{} ({} joints)", contents.arm.name, contents.arm.dof()));
        Ok(Self {
            file_name,
            file,
            title,
            description: contents.arm,
            reference: None,
            icon_pose: None,
            rated_effort_text: None,
            thesis_table: None,
        })
    }

    /// With its own default reference.
    pub fn with_reference(mut self, reference: fn() -> Vec<Sinusoid>) -> Self {
        self.reference = Some(reference);
        self
    }

    /// With the pose its icons draw.
    pub fn with_icon_pose(mut self, pose: &'static [f64]) -> Self {
        self.icon_pose = Some(pose);
        self
    }

    /// With the text of its rated-effort preset.
    pub fn with_rated_effort_text(mut self, text: fn() -> String) -> Self {
        self.rated_effort_text = Some(text);
        self
    }

    /// With the thesis table behind its SSP packages.
    pub fn with_thesis_table(mut self, table: ThesisTable) -> Self {
        self.thesis_table = Some(table);
        self
    }

    /// The arm file as read.
    pub fn description(&self) -> &ArmDescription {
        &self.description
    }

    /// The `<arm>` prefix of model identifiers: the arm file's `name` (its file name's stem).
    pub fn name(&self) -> &str {
        &self.description.name
    }

    pub fn dof(&self) -> usize {
        self.description.dof()
    }

    /// The arm with `N` joints, or why not (another joint count).
    pub fn arm<const N: usize>(&self) -> Result<Arm<N>, String> {
        self.description.to_arm::<N>().map_err(|error| error.to_string())
    }

    /// The reference of the arm's trajectory FMU by default, per joint.
    pub fn reference(&self) -> Vec<Sinusoid> {
        match self.reference {
            Some(reference) => reference(),
            None => default_reference(&self.description),
        }
    }
}

impl fmt::Debug for BuiltinArm {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "BuiltinArm({:?})", self.name())
    }
}

/// The entries live in [`BUILTIN_ARMS`]: one is equal only to itself.
impl PartialEq for BuiltinArm {
    fn eq(&self, other: &Self) -> bool {
        std::ptr::eq(self, other)
    }
}

impl Eq for BuiltinArm {}

impl std::hash::Hash for BuiltinArm {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        self.file_name.hash(state);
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

// `BUILTIN_ARM_FILES`: every `arms/*.toml`, sorted by file name (build.rs).
include!(concat!(env!("OUT_DIR"), "/builtin_arm_files.rs"));

/// Adds an arm's hooks to its entry.
type AddHooks = fn(BuiltinArm) -> BuiltinArm;

/// What the thesis adds to its arms, by arm name; an arm without an entry gets the defaults
/// (module docs). Every name must be an arm file's (a unit test checks).
static THESIS_HOOKS: &[(&str, AddHooks)] = &[
    ("rr", |arm| {
        arm.with_reference(|| trajectory::thesis_rr().joints.to_vec())
            .with_icon_pose(&[0.7, 1.1])
            .with_thesis_table(ThesisTable {
                label: "5.3",
                loop_values: |law, kind, nominal| {
                    ssp::thesis_loop_values(scenarios::table_5_3(), scenarios::rr_uncertainty(), law, kind, nominal)
                },
            })
    }),
    ("scara", |arm| {
        arm.with_reference(|| trajectory::thesis_scara().joints.to_vec())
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
            })
    }),
    ("ur10", |arm| {
        arm.with_reference(|| trajectory::thesis_ur10().joints.to_vec())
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
            })
    }),
];

/// The registry of built-in arms, in catalogue order (the arm files' names, sorted): one
/// entry per arm file, each file read once, when first asked for. A built-in file that does
/// not read is a panic naming it (the unit tests read them all).
pub static BUILTIN_ARMS: LazyLock<Vec<BuiltinArm>> = LazyLock::new(|| {
    BUILTIN_ARM_FILES
        .iter()
        .map(|&(file_name, file)| {
            let arm =
                BuiltinArm::from_file(file_name, file).unwrap_or_else(|error| panic!("built-in arm file {error}"));
            match THESIS_HOOKS.iter().find(|(name, _)| *name == arm.name()) {
                Some((_, hooks)) => hooks(arm),
                None => arm,
            }
        })
        .collect()
});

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
        for arm in BUILTIN_ARMS.iter() {
            assert_eq!(arm.reference().len(), arm.dof(), "{}", arm.name());
            if let Some(pose) = arm.icon_pose {
                assert_eq!(pose.len(), arm.dof(), "{}", arm.name());
            }
        }
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), BUILTIN_ARMS.len());
    }

    #[test]
    fn every_thesis_hook_names_an_arm_file() {
        for (name, _) in THESIS_HOOKS {
            assert!(
                builtin(name).is_some(),
                "THESIS_HOOKS names {name:?}, but there is no arms/{name}.toml"
            );
        }
        let mut names: Vec<&str> = THESIS_HOOKS.iter().map(|(name, _)| *name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), THESIS_HOOKS.len(), "an arm named twice in THESIS_HOOKS");
    }

    #[test]
    fn the_registry_is_every_arm_file_sorted_by_file_name() {
        let arms_dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("arms");
        let mut stems: Vec<String> = std::fs::read_dir(&arms_dir)
            .unwrap()
            .map(|entry| entry.unwrap().path())
            .filter(|path| path.is_file() && path.extension().is_some_and(|extension| extension == "toml"))
            .map(|path| path.file_stem().unwrap().to_str().unwrap().to_owned())
            .collect();
        stems.sort_unstable();
        let names: Vec<&str> = BUILTIN_ARMS.iter().map(BuiltinArm::name).collect();
        assert_eq!(names, stems);
        for arm in BUILTIN_ARMS.iter() {
            assert_eq!(
                arm.file,
                std::fs::read_to_string(arms_dir.join(arm.file_name)).unwrap(),
                "{}",
                arm.file_name
            );
        }
    }

    #[test]
    fn titles_come_from_the_files_or_default_to_name_and_joint_count() {
        let titles: Vec<&str> = BUILTIN_ARMS.iter().map(|arm| arm.title.as_str()).collect();
        assert_eq!(
            titles,
            [
                "RR planar arm (2 revolute joints)",
                "SCARA arm (joints 1, 2, 4 revolute, joint 3 prismatic)",
                "UR10 arm (6 revolute joints)",
            ]
        );
        let untitled = BUILTIN_ARMS[0]
            .file
            .replace("title = \"RR planar arm (2 revolute joints)\"\n", "");
        let arm = BuiltinArm::from_file("rr.toml", Box::leak(untitled.into_boxed_str())).unwrap();
        assert_eq!(arm.title, "rr (2 joints)");
    }

    #[test]
    fn an_arm_file_must_be_named_after_its_arm() {
        let error = BuiltinArm::from_file("pendulum.toml", BUILTIN_ARMS[0].file).unwrap_err();
        assert!(
            error.contains("arms/pendulum.toml") && error.contains("\"rr\""),
            "{error}"
        );
        let error = BuiltinArm::from_file("my-arm.toml", BUILTIN_ARMS[0].file).unwrap_err();
        assert!(error.contains("cannot prefix a model identifier"), "{error}");
        let error = BuiltinArm::from_file("broken.toml", "name = \"broken\"\n").unwrap_err();
        assert!(error.starts_with("arms/broken.toml: "), "{error}");
    }
}
