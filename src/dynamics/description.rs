//! A runtime-sized arm description: what the URDF loader ([`crate::urdf`]) and the arm
//! files ([`crate::arm_file`]) produce, converted into the compile-time sized [`Arm`] that
//! the dynamics run on.

use std::borrow::Cow;
use std::fmt;

use nalgebra::{Matrix3, Vector3};

use super::joint::Joint;
use super::model::{Arm, JointVector, LinkInertia};

/// The most joints a loaded arm may have.
pub const MAX_JOINTS: usize = 12;

/// Limits of one joint, from URDF's `<limit>` or an arm file's `limits`. A limit that is
/// not given is infinite (a continuous joint has no position limits).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lowest position, rad or m.
    pub lower: f64,
    /// Highest position, rad or m.
    pub upper: f64,
    /// Largest speed, rad/s or m/s.
    pub velocity: f64,
    /// Largest effort, N·m or N.
    pub effort: f64,
}

impl JointLimits {
    /// No limit at all.
    pub const UNLIMITED: JointLimits = JointLimits {
        lower: f64::NEG_INFINITY,
        upper: f64::INFINITY,
        velocity: f64::INFINITY,
        effort: f64::INFINITY,
    };
}

impl Default for JointLimits {
    fn default() -> Self {
        Self::UNLIMITED
    }
}

/// One actuated joint and the rigid body it moves.
#[derive(Clone, Debug, PartialEq)]
pub struct JointDescription {
    /// The joint's name (URDF `<joint name>`, or the arm file's).
    pub name: String,
    pub joint: Joint,
    /// The body the joint moves, in the joint's link frame; for a URDF, every link fixed to
    /// it (and, for the tip, everything beyond it) lumped in.
    pub link: LinkInertia,
    pub limits: JointLimits,
    /// Viscous friction coefficient (URDF `<dynamics damping>`), N·m·s/rad or N·s/m.
    pub friction: f64,
    /// Coulomb friction (URDF `<dynamics friction>`), N·m or N; see [`Arm::friction_effort`].
    pub coulomb_friction: f64,
}

/// A serial arm whose joint count is known at run time only.
#[derive(Clone, Debug, PartialEq)]
pub struct ArmDescription {
    pub name: String,
    /// Gravitational acceleration in the base frame, m/s².
    pub gravity: Vector3<f64>,
    pub joints: Vec<JointDescription>,
}

impl ArmDescription {
    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The arm with `N` joints; an error when the description has another count or is not
    /// a valid arm (see [`Arm::check`]).
    pub fn to_arm<const N: usize>(&self) -> Result<Arm<N>, ArmError> {
        if self.joints.len() != N {
            return Err(ArmError::new(
                ArmErrorKind::JointCountMismatch,
                format!("arm {:?}", self.name),
                format!("has {} joints, {N} were asked for", self.joints.len()),
            ));
        }
        let arm = Arm {
            name: Cow::Owned(self.name.clone()),
            joints: std::array::from_fn(|i| self.joints[i].joint),
            links: std::array::from_fn(|i| self.joints[i].link),
            gravity: self.gravity,
            friction: JointVector::<N>::from_fn(|i, _| self.joints[i].friction),
            coulomb_friction: JointVector::<N>::from_fn(|i, _| self.joints[i].coulomb_friction),
        };
        arm.check()
            .map_err(|problem| ArmError::new(ArmErrorKind::Invalid, format!("arm {:?}", self.name), problem))?;
        Ok(arm)
    }

    /// The description of a built-in arm (joints named `joint1` …, no limits).
    pub fn from_arm<const N: usize>(arm: &Arm<N>) -> Self {
        Self {
            name: arm.name.to_string(),
            gravity: arm.gravity,
            joints: (0..N)
                .map(|i| JointDescription {
                    name: format!("joint{}", i + 1),
                    joint: arm.joints[i],
                    link: arm.links[i],
                    limits: JointLimits::UNLIMITED,
                    friction: arm.friction[i],
                    coulomb_friction: arm.coulomb_friction[i],
                })
                .collect(),
        }
    }
}

/// What is wrong with an arm's input.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ArmErrorKind {
    /// The file cannot be read.
    Io,
    /// Malformed XML, TOML or JSON, or a URDF that urdf-rs refuses.
    Syntax,
    /// A moving body without any `<inertial>`.
    MissingInertial,
    /// A mass ≤ 0 (or not finite).
    NonPositiveMass,
    /// An inertia tensor that is not positive definite (semi-definite for arm files).
    InertiaNotPositiveDefinite,
    /// A moving joint's axis of zero length.
    ZeroAxis,
    /// A joint `type` that URDF does not define.
    UnknownJointType,
    /// The requested tip is not a link of the URDF.
    UnknownTip,
    /// More actuated joints than [`MAX_JOINTS`].
    TooManyJoints,
    /// Something URDF allows that a serial fixed-base arm cannot be: a mimic, floating,
    /// planar or spherical joint on the chain, a closed loop, several roots.
    Unsupported,
    /// The description has another joint count than the `Arm<N>` asked for.
    JointCountMismatch,
    /// Any other inconsistency (unknown link, non-finite number, missing field).
    Invalid,
}

/// An error naming the element it concerns and, where the parser knows it, its line.
#[derive(Clone, Debug, PartialEq)]
pub struct ArmError {
    pub kind: ArmErrorKind,
    /// The element, e.g. `link "panda_link3"` or `joint "shoulder_pan_joint"`.
    pub element: String,
    /// 1-based line in the input, when known.
    pub line: Option<usize>,
    pub problem: String,
}

impl ArmError {
    pub fn new(kind: ArmErrorKind, element: impl Into<String>, problem: impl Into<String>) -> Self {
        Self {
            kind,
            element: element.into(),
            line: None,
            problem: problem.into(),
        }
    }

    /// This error located at `line`.
    pub fn at(mut self, line: Option<usize>) -> Self {
        self.line = line;
        self
    }
}

impl fmt::Display for ArmError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(f, "{} (line {line}): {}", self.element, self.problem),
            None => write!(f, "{}: {}", self.element, self.problem),
        }
    }
}

impl std::error::Error for ArmError {}

/// Checks one body's inertial data: mass > 0 and finite, centre finite, inertia symmetric
/// and positive definite (`definite`) or semi-definite.
pub(crate) fn check_inertia(
    mass: f64,
    center: &Vector3<f64>,
    inertia: &Matrix3<f64>,
    definite: bool,
) -> Result<(), (ArmErrorKind, String)> {
    if !(mass.is_finite() && mass > 0.0) {
        return Err((
            ArmErrorKind::NonPositiveMass,
            format!("mass {mass} must be finite and > 0"),
        ));
    }
    if !center.iter().chain(inertia.iter()).all(|v| v.is_finite()) {
        return Err((ArmErrorKind::Invalid, "centre of mass or inertia is not finite".into()));
    }
    let scale = inertia.abs().max();
    if (inertia - inertia.transpose()).abs().max() > 1e-12 * (1.0 + scale) {
        return Err((
            ArmErrorKind::InertiaNotPositiveDefinite,
            "inertia is not symmetric".into(),
        ));
    }
    let eigen = inertia.symmetric_eigenvalues();
    let smallest = eigen.min();
    if definite && smallest <= 0.0 {
        return Err((
            ArmErrorKind::InertiaNotPositiveDefinite,
            format!(
                "inertia is not positive definite (principal moments {eigen:?})",
                eigen = eigen.as_slice()
            ),
        ));
    }
    if !definite && smallest < -1e-12 * (1.0 + scale) {
        return Err((
            ArmErrorKind::InertiaNotPositiveDefinite,
            format!(
                "inertia is not positive semi-definite (principal moments {:?})",
                eigen.as_slice()
            ),
        ));
    }
    Ok(())
}
