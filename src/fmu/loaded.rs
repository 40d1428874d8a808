//! Arms brought by the user (`robofmu build --arm FILE`): their FMUs carry the arm in
//! `resources/`, and the same library serves them (docs/interface.md, "Bring your own arm").
//!
//! A loaded-arm FMU holds two resource files, written by [`LoadedArm::resources`]:
//! - [`ARM_RESOURCE`]: the arm as an arm file of ours (JSON, [`crate::arm_file::arm_to_json`]);
//! - [`KIND_RESOURCE`]: which FMU it is, `{"name": "ur5", "kind": "plant" | "trajectory" | <law>}`.
//!
//! The SHA-256 of the arm file enters every description of the arm's FMUs, so the GUID
//! follows from the FMU kind and the arm data. `fmi2Instantiate` reads both files from the
//! resource location when the GUID is not a built-in one ([`super::Instance::from_guid_in`]),
//! rebuilds the model description and refuses the instance if its GUID differs (an edited
//! resource). The models are the built-in arms' generic ones, monomorphised for every
//! joint count 1 ..= [`MAX_JOINTS`] ([`crate::with_joint_count`]), so `fmi2DoStep`
//! allocates no more than for a built-in arm.

use std::path::Path;
use std::sync::{Mutex, OnceLock};

use sha2::{Digest, Sha256};

use super::catalogue::{FmuKind, Law, Robot};
use crate::arm_file::{ArmFormat, arm_from_text, arm_to_json};
use crate::control::gain_rule::{SAMPLE_CONFIGURATIONS, sample_configuration};
use crate::dynamics::damping_stable_step;
use crate::dynamics::description::{ArmDescription, MAX_JOINTS};
use crate::dynamics::{Arm, JointKind, JointVector};
use crate::trajectory::{Sinusoid, Trajectory};

/// `resources/` file with the arm (an arm file of ours, JSON).
pub const ARM_RESOURCE: &str = "robofmu_arm.json";
/// `resources/` file naming the FMU kind.
pub const KIND_RESOURCE: &str = "robofmu_fmu.json";

/// `match` on a joint count `1 ..= MAX_JOINTS`, with `$n` a `const usize` in each arm:
/// `with_joint_count!(dof, N => expression using N, else fallback)`.
#[macro_export]
macro_rules! with_joint_count {
    ($dof:expr, $n:ident => $body:expr, else $fallback:expr) => {
        match $dof {
            1 => {
                const $n: usize = 1;
                $body
            }
            2 => {
                const $n: usize = 2;
                $body
            }
            3 => {
                const $n: usize = 3;
                $body
            }
            4 => {
                const $n: usize = 4;
                $body
            }
            5 => {
                const $n: usize = 5;
                $body
            }
            6 => {
                const $n: usize = 6;
                $body
            }
            7 => {
                const $n: usize = 7;
                $body
            }
            8 => {
                const $n: usize = 8;
                $body
            }
            9 => {
                const $n: usize = 9;
                $body
            }
            10 => {
                const $n: usize = 10;
                $body
            }
            11 => {
                const $n: usize = 11;
                $body
            }
            12 => {
                const $n: usize = 12;
                $body
            }
            _ => $fallback,
        }
    };
}

// The macro's arms and the loaders' limit must agree.
const _: () = assert!(MAX_JOINTS == 12);

/// An arm loaded from a file, under the name its FMUs carry.
#[derive(Debug)]
pub struct LoadedArm {
    /// The `<arm>` prefix of the model identifiers.
    pub name: String,
    /// One line for the descriptions, with the arm data's digest.
    pub title: String,
    /// The arm as read back from [`LoadedArm::arm_json`].
    pub description: ArmDescription,
    /// The canonical arm file (JSON).
    pub arm_json: String,
    /// SHA-256 of `arm_json`, hex.
    pub digest: String,
    /// The plant's default `internal_step` ([`default_internal_step`]).
    pub internal_step: f64,
}

impl PartialEq for LoadedArm {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name && self.arm_json == other.arm_json
    }
}

impl Eq for LoadedArm {}

impl std::hash::Hash for LoadedArm {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        self.name.hash(state);
        self.arm_json.hash(state);
    }
}

/// Whether `name` can prefix a model identifier: ASCII letters, digits and `_`, not
/// starting with a digit, and not the name of a built-in arm.
pub fn check_arm_name(name: &str) -> Result<(), String> {
    let valid = name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && name.chars().next().is_some_and(|c| !c.is_ascii_digit());
    if !valid {
        return Err(format!(
            "arm name {name:?} cannot prefix a model identifier: use ASCII letters, digits and _, \
             not starting with a digit (--name)"
        ));
    }
    if Robot::builtin(name).is_some() {
        return Err(format!(
            "arm name {name:?} is a built-in arm's: choose another with --name"
        ));
    }
    Ok(())
}

/// `name` made into a valid arm name: every other character becomes `_`.
pub fn sanitized_arm_name(name: &str) -> String {
    let mut out: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() || c == '_' { c } else { '_' })
        .collect();
    if out.is_empty() || out.starts_with(|c: char| c.is_ascii_digit()) {
        out.insert(0, '_');
    }
    out
}

impl LoadedArm {
    /// `description` under `name`, canonicalised (written as an arm file and read back, so
    /// that building and instantiating see the same numbers) and interned: one allocation
    /// per distinct arm and process, which [`Robot::Loaded`] refers to.
    pub fn new(name: &str, description: &ArmDescription) -> Result<&'static LoadedArm, String> {
        // Reading may round (a placed joint's axis is normalised again): write what was read
        // once more, so that the text shipped reads back to the very arm written.
        let first = arm_from_text(&arm_to_json(description), ArmFormat::Json).map_err(|error| error.to_string())?;
        Self::from_json(name, &arm_to_json(&first))
    }

    /// The arm of an arm file's JSON text (a resource) under `name`; the text, as given, is
    /// what the digest covers.
    pub fn from_json(name: &str, json: &str) -> Result<&'static LoadedArm, String> {
        check_arm_name(name)?;
        static INTERNED: OnceLock<Mutex<Vec<&'static LoadedArm>>> = OnceLock::new();
        let interned = INTERNED.get_or_init(|| Mutex::new(Vec::new()));
        if let Some(&known) = interned
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
            .iter()
            .find(|arm| arm.name == name && arm.arm_json == json)
        {
            return Ok(known);
        }
        let description = arm_from_text(json, ArmFormat::Json).map_err(|error| error.to_string())?;
        let arm_json = json.to_owned();
        let internal_step = stable_internal_step(&description)?;
        let digest: String = Sha256::digest(arm_json.as_bytes())
            .iter()
            .map(|byte| format!("{byte:02x}"))
            .collect();
        let revolute = description
            .joints
            .iter()
            .filter(|joint| joint.joint.kind() == JointKind::Revolute)
            .count();
        let title = format!(
            "{name}: arm {:?} loaded from a file ({} joints, {revolute} revolute; arm data SHA-256 {digest})",
            description.name,
            description.dof()
        );
        let loaded: &'static LoadedArm = Box::leak(Box::new(LoadedArm {
            name: name.to_owned(),
            title,
            description,
            arm_json,
            digest,
            internal_step,
        }));
        interned
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
            .push(loaded);
        Ok(loaded)
    }

    pub fn dof(&self) -> usize {
        self.description.dof()
    }

    /// The arm with `N` joints (checked when loaded).
    pub fn arm<const N: usize>(&self) -> Result<Arm<N>, String> {
        self.description.to_arm::<N>().map_err(|error| error.to_string())
    }

    /// The reference of the arm's trajectory FMU by default, per joint
    /// ([`crate::trajectory::default_sinusoid`] of its limits).
    pub fn default_trajectory(&self) -> Vec<Sinusoid> {
        crate::arms::default_reference(&self.description)
    }

    /// The limits of the plant's `torque_limit_preset = 1`: the arm file's (URDF's `<limit
    /// effort>`) where every joint has a finite, positive one, the manufacturer's rating;
    /// otherwise the rule of the thesis arms without a rating,
    /// [`crate::scenarios::rated_effort_carrying`] along the default reference with no
    /// payload (a loaded arm has no tables' payload; its name is not looked up, so an arm
    /// called "ur10" does not get the UR10's ratings). An error (an arm that does not have
    /// `N` joints) is returned, never a silent "no limit".
    pub fn rated_effort<const N: usize>(&self) -> Result<JointVector<N>, String> {
        let efforts: Vec<f64> = self
            .description
            .joints
            .iter()
            .map(|joint| joint.limits.effort)
            .collect();
        if efforts.len() == N && efforts.iter().all(|effort| effort.is_finite() && *effort > 0.0) {
            return Ok(JointVector::from_iterator(efforts));
        }
        let arm = self.arm::<N>()?;
        let joints = self.default_trajectory();
        let trajectory = Trajectory::new(std::array::from_fn(|i| joints[i]));
        let rated = crate::scenarios::rated_effort_carrying(&arm, &trajectory, 0.0);
        if rated.iter().all(|effort| effort.is_finite() && *effort >= 0.0) {
            Ok(rated)
        } else {
            Err(format!(
                "the rated effort of arm {:?} along its default reference is not finite: {rated:?}",
                self.name
            ))
        }
    }

    /// The 11 FMUs of this arm: plant, trajectory and the nine laws.
    pub fn kinds(&'static self) -> Vec<FmuKind> {
        let robot = Robot::Loaded(self);
        let mut kinds = vec![FmuKind::Plant(robot), FmuKind::Trajectory(robot)];
        kinds.extend(Law::ALL.map(|law| FmuKind::Controller(robot, law)));
        kinds
    }

    /// The `resources/` files of `kind` (an FMU of this arm): name and contents.
    pub fn resources(&self, kind: FmuKind) -> Vec<(String, Vec<u8>)> {
        let kind_name = match kind {
            FmuKind::Plant(_) => "plant",
            FmuKind::Trajectory(_) => "trajectory",
            FmuKind::Controller(_, law) => law.name(),
        };
        let marker = serde_json::json!({ "name": self.name, "kind": kind_name });
        vec![
            (ARM_RESOURCE.to_owned(), self.arm_json.clone().into_bytes()),
            (KIND_RESOURCE.to_owned(), format!("{marker}\n").into_bytes()),
        ]
    }
}

/// The communication step the plant's default `internal_step` divides: the 1 ms of the
/// thesis' loop and of the built-in plants.
pub const NOMINAL_STEP: f64 = 1e-3;

/// The plant's default `internal_step` for `description`: [`default_internal_step`] of its
/// [`damping_stable_step`] over the gain rule's sample configurations. An error names a
/// joint count beyond [`MAX_JOINTS`] or a degenerate mass matrix.
pub fn stable_internal_step(description: &ArmDescription) -> Result<f64, String> {
    let damping_limit = with_joint_count!(description.dof(), N => {
            let arm = description.to_arm::<N>().map_err(|e| e.to_string())?;
            let samples = (0..SAMPLE_CONFIGURATIONS).map(|k| sample_configuration(&arm, k));
            damping_stable_step(&arm, samples).map_err(|e| format!("arm {:?}: {e}", description.name))?
        },
        else return Err(format!("arm {:?} has {} joints: 1 to {MAX_JOINTS} are supported", description.name, description.dof())));
    Ok(default_internal_step(damping_limit))
}

/// The plant's default `internal_step` for an arm whose viscous damping RK4 integrates
/// stably up to `damping_limit` ([`damping_stable_step`]): 1 ms when half that limit
/// allows it, otherwise 1 ms / k for the smallest whole k with 1 ms / k ≤ limit / 2, so
/// that a 1 ms communication step is split into equal sub-steps. The margin of 2 covers a
/// perturbed plant: `uncertainty` ≤ 0.5 scales inertias down by at most half, so D⁻¹F up
/// by at most 2. Added `friction` or a larger uncertainty may need a smaller step, which
/// the user sets; a step that diverges is discarded, never returned as NaN.
pub fn default_internal_step(damping_limit: f64) -> f64 {
    let wanted = damping_limit / 2.0;
    if wanted >= NOMINAL_STEP {
        NOMINAL_STEP
    } else {
        NOMINAL_STEP / (NOMINAL_STEP / wanted).ceil()
    }
}

/// The FMU kind whose resources are in `resource_dir`, `Ok(None)` when it holds none
/// (a built-in FMU), or why they cannot be read.
pub fn kind_from_resources(resource_dir: &Path) -> Result<Option<FmuKind>, String> {
    let marker_path = resource_dir.join(KIND_RESOURCE);
    if !marker_path.is_file() {
        return Ok(None);
    }
    let read =
        |path: &Path| std::fs::read_to_string(path).map_err(|error| format!("cannot read {}: {error}", path.display()));
    kind_from_texts(&read(&marker_path)?, &read(&resource_dir.join(ARM_RESOURCE))?).map(Some)
}

/// The FMU kind of a loaded arm's FMU from the texts of its two resource files,
/// [`KIND_RESOURCE`] and [`ARM_RESOURCE`].
pub fn kind_from_texts(marker: &str, arm_json: &str) -> Result<FmuKind, String> {
    let marker: serde_json::Value =
        serde_json::from_str(marker).map_err(|error| format!("resources/{KIND_RESOURCE}: {error}"))?;
    let field = |key: &str| {
        marker
            .get(key)
            .and_then(serde_json::Value::as_str)
            .ok_or(format!("resources/{KIND_RESOURCE} has no string {key:?}"))
    };
    let (name, kind) = (field("name")?, field("kind")?);
    let arm = LoadedArm::from_json(name, arm_json).map_err(|error| format!("resources/{ARM_RESOURCE}: {error}"))?;
    let robot = Robot::Loaded(arm);
    Ok(match kind {
        "plant" => FmuKind::Plant(robot),
        "trajectory" => FmuKind::Trajectory(robot),
        law => FmuKind::Controller(
            robot,
            Law::from_name(law).ok_or(format!("resources/{KIND_RESOURCE}: unknown kind {law:?}"))?,
        ),
    })
}
