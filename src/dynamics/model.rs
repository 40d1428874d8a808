//! The description of an arm: joint geometry (DH rows or placed joints), link inertias,
//! gravity, friction.
//!
//! An [`Arm`] is immutable data that a user can inspect, copy and edit; every scratch
//! value of an evaluation lives in a [`Workspace`](super::Workspace), as Pinocchio splits
//! `Model` from `Data`.

use std::borrow::Cow;

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::joint::Joint;

/// A vector with one entry per joint.
pub type JointVector<const N: usize> = SVector<f64, N>;
/// A square matrix over the joints (mass matrix, Coriolis matrix, gains).
pub type JointMatrix<const N: usize> = SMatrix<f64, N, N>;

/// Standard gravity, docs/conventions.md.
pub const STANDARD_GRAVITY: f64 = 9.81;

/// How a joint moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Rotates about its axis (z(i-1) for a DH row, whose θ the joint variable adds to),
    /// rad. URDF's `continuous` joints are revolute joints without position limits.
    Revolute,
    /// Slides along its axis (z(i-1) for a DH row, whose d the joint variable adds to), m.
    Prismatic,
}

/// One row of a standard Denavit–Hartenberg table (eq. 3.1):
/// `T(i-1, i) = Rz(θ) · Tz(d) · Tx(a) · Rx(α)`.
///
/// `theta` and `d` hold the constant parts; the joint variable `q_i` is added to `theta`
/// for a revolute joint and to `d` for a prismatic one. SCARA's joint 3 (`d = q3 − 0.15`,
/// table 5.4) is therefore `DhRow::prismatic(0.0, -0.15, 0.0, 0.0)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DhRow {
    pub kind: JointKind,
    pub theta: f64,
    pub d: f64,
    pub a: f64,
    pub alpha: f64,
}

impl DhRow {
    /// A revolute joint with a constant angle offset `theta`.
    pub const fn revolute(theta: f64, d: f64, a: f64, alpha: f64) -> Self {
        Self {
            kind: JointKind::Revolute,
            theta,
            d,
            a,
            alpha,
        }
    }

    /// A prismatic joint with a constant length offset `d`.
    pub const fn prismatic(theta: f64, d: f64, a: f64, alpha: f64) -> Self {
        Self {
            kind: JointKind::Prismatic,
            theta,
            d,
            a,
            alpha,
        }
    }

    /// θ and d of this row for the joint value `q`.
    #[inline]
    pub fn theta_and_d(&self, q: f64) -> (f64, f64) {
        match self.kind {
            JointKind::Revolute => (self.theta + q, self.d),
            JointKind::Prismatic => (self.theta, self.d + q),
        }
    }
}

/// The inertial data of one link, all in the link's own frame i (DH frame i, or the child
/// frame of a placed joint).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkInertia {
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in frame i, m.
    pub center_of_mass: Vector3<f64>,
    /// Inertia tensor about the centre of mass, axes parallel to frame i, kg·m².
    pub inertia: Matrix3<f64>,
}

impl LinkInertia {
    pub fn new(mass: f64, center_of_mass: Vector3<f64>, inertia: Matrix3<f64>) -> Self {
        Self {
            mass,
            center_of_mass,
            inertia,
        }
    }

    /// A solid cylinder of the given radius and length whose axis is z of frame i, as the
    /// thesis prints it (tables 5.5, 5.8; docs/conventions.md):
    /// `I = diag(m(3r²+l²)/12, m(3r²+l²)/12, m r²/2)`.
    pub fn cylinder(mass: f64, center_of_mass: Vector3<f64>, radius: f64, length: f64) -> Self {
        let transverse = mass * (3.0 * radius * radius + length * length) / 12.0;
        let axial = mass * radius * radius / 2.0;
        Self::new(
            mass,
            center_of_mass,
            Matrix3::from_diagonal(&Vector3::new(transverse, transverse, axial)),
        )
    }

    /// This link with a point mass `mass` rigidly added at `position` (frame i): the
    /// combined mass, centre of mass and inertia about the new centre (parallel axes).
    pub fn with_point_mass(&self, mass: f64, position: Vector3<f64>) -> Self {
        let total = self.mass + mass;
        if total <= 0.0 {
            return *self;
        }
        let com = (self.center_of_mass * self.mass + position * mass) / total;
        let shift = |m: f64, r: Vector3<f64>| m * (Matrix3::identity() * r.dot(&r) - r * r.transpose());
        let inertia = self.inertia + shift(self.mass, self.center_of_mass - com) + shift(mass, position - com);
        Self::new(total, com, inertia)
    }
}

/// A serial chain of `N` revolute or prismatic joints with rigid links.
///
/// Frame 0 is the base; link i is rigidly attached to frame i, the frame that joint i
/// moves (DH frame i for a DH row); the end effector is frame N. The equations of motion are `D(q) q̈ + C(q, q̇) q̇ + F q̇ + g(q) = τ`
/// (eq. 4.1), with `F = diag(friction)`; an arm with Coulomb friction adds
/// `F_c tanh(q̇ / COULOMB_SMOOTHING_SPEED)` to the friction effort `F q̇`.
#[derive(Clone, Debug, PartialEq)]
pub struct Arm<const N: usize> {
    /// A short name ("rr", "scara", "ur10", or a loaded arm's name).
    pub name: Cow<'static, str>,
    pub joints: [Joint; N],
    pub links: [LinkInertia; N],
    /// Gravitational acceleration in the base frame, m/s².
    pub gravity: Vector3<f64>,
    /// Viscous friction coefficient per joint (N·m·s/rad or N·s/m).
    pub friction: JointVector<N>,
    /// Coulomb friction per joint (N·m or N; a URDF's `<dynamics friction>`), zero for the
    /// thesis arms.
    pub coulomb_friction: JointVector<N>,
}

/// The speed (rad/s or m/s) over which Coulomb friction is smoothed: its effort is
/// `F_c tanh(q̇ / v_s)`, 76 % of F_c at v_s and 99.9 % at 4 v_s. A sign function would make
/// the dynamics discontinuous at q̇ = 0, which no fixed-step (or implicit) integrator
/// handles; near rest the law acts as a viscous friction F_c / v_s, and that stiffness is
/// what the integration step must resolve (`damping_stable_step`).
pub const COULOMB_SMOOTHING_SPEED: f64 = 0.1;

impl<const N: usize> Arm<N> {
    /// Number of joints.
    pub const DOF: usize = N;

    /// The friction effort at the joint velocities `qd`: F q̇, plus the smoothed Coulomb
    /// friction where the arm has any (without it, exactly F q̇).
    #[inline(always)]
    pub fn friction_effort(&self, qd: &JointVector<N>) -> JointVector<N> {
        let viscous = self.friction.component_mul(qd);
        if self.coulomb_friction.iter().all(|&c| c == 0.0) {
            return viscous;
        }
        viscous
            + JointVector::<N>::from_fn(|i, _| self.coulomb_friction[i] * libm::tanh(qd[i] / COULOMB_SMOOTHING_SPEED))
    }

    /// The largest slope of the friction effort per unit joint velocity: F + F_c / v_s
    /// (the viscous friction that the integration step must resolve near rest).
    pub fn friction_stiffness(&self) -> JointVector<N> {
        self.friction + self.coulomb_friction / COULOMB_SMOOTHING_SPEED
    }

    /// True when every parameter is finite and every mass and inertia is physically
    /// meaningful (mass ≥ 0, inertia symmetric with non-negative principal moments).
    pub fn check(&self) -> Result<(), String> {
        for (i, joint) in self.joints.iter().enumerate() {
            if !joint.is_valid() {
                return Err(format!(
                    "joint {} geometry is not finite (or its placement not rigid, its axis not of unit length)",
                    i + 1
                ));
            }
        }
        for (i, link) in self.links.iter().enumerate() {
            if !(link.mass.is_finite() && link.mass >= 0.0) {
                return Err(format!("link {} mass {} must be finite and >= 0", i + 1, link.mass));
            }
            if !link.center_of_mass.iter().all(|v| v.is_finite()) || !link.inertia.iter().all(|v| v.is_finite()) {
                return Err(format!("link {} inertial data is not finite", i + 1));
            }
            if (link.inertia - link.inertia.transpose()).abs().max() > 1e-12 * (1.0 + link.inertia.abs().max()) {
                return Err(format!("link {} inertia is not symmetric", i + 1));
            }
            let eigen = link.inertia.symmetric_eigenvalues();
            if eigen.iter().any(|&e| e < -1e-12) {
                return Err(format!("link {} inertia is not positive semi-definite", i + 1));
            }
        }
        if !self.gravity.iter().all(|v| v.is_finite())
            || !self
                .friction
                .iter()
                .chain(self.coulomb_friction.iter())
                .all(|v| v.is_finite())
        {
            return Err("gravity and friction must be finite".into());
        }
        Ok(())
    }
}
