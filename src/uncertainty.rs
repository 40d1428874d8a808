//! The plant's side of uncertainty (docs/interface.md): the "true" arm that a plant simulates
//! and the controller never sees, and the external disturbance torque.
//!
//! An [`Uncertainty`] is a plain description (what a plant FMU's parameters hold); its
//! [`Uncertainty::apply`] turns a nominal [`Arm`] into a [`PlantModel`]: the perturbed arm
//! (with payload and friction) plus the disturbance d(t). The plant obeys
//!
//! ```text
//! D(q) q̈ + C(q, q̇) q̇ + F q̇ + g(q) = τ + d(t)          (eq. 4.1 plus d)
//! ```
//!
//! Sign conventions: d(t) is a generalized force *added* to the actuator effort τ, in
//! the same units and with the same sign as τ (N·m for revolute joints, N for prismatic
//! ones); a positive d_i pushes joint i towards positive q_i. Friction F = diag(f) with
//! f_i ≥ 0 opposes the motion.
//!
//! Randomness: the perturbation is drawn from PCG32 (`rand_pcg::Pcg32`, O'Neill's
//! PCG-XSH-RR 64/32: LCG multiplier 6364136223846793005, increment `(stream << 1) | 1`,
//! output `rotr(((s >> 18) ^ s) >> 27, s >> 59)`), seeded by
//! `Pcg32::new(seed, PERTURBATION_STREAM)`. Each uniform number takes one `u64` made of
//! two consecutive 32-bit outputs (first one in the low half) and maps it to
//! `x = 2 · (u64 >> 11) · 2⁻⁵³ − 1 ∈ [−1, 1)`. Integer arithmetic and one exact
//! multiplication: the same seed gives the same arm on every platform.

use nalgebra::{Matrix3, Vector3};
use rand_pcg::Pcg32;
use rand_pcg::rand_core::Rng;

use crate::dynamics::{Arm, ArmState, DynamicsError, JointVector, LinkInertia, Workspace};

/// The PCG32 stream of the perturbation draws (PCG's default stream constant).
pub const PERTURBATION_STREAM: u64 = 0x0a02_bdbf_7bb3_c0a7;

/// Number of uniform draws per link, in this order: mass, centre of mass x, y, z,
/// inertia factors along x, y, z of frame i.
pub const DRAWS_PER_LINK: usize = 7;

/// Why an uncertainty description cannot be applied.
#[derive(Clone, Debug, PartialEq)]
pub enum UncertaintyError {
    /// The relative perturbation size must lie in [0, 1) so that masses stay positive.
    PerturbationSize(f64),
    /// The payload mass must be finite and ≥ 0.
    PayloadMass(f64),
    /// Friction coefficients must be finite and ≥ 0.
    Friction,
    /// Disturbance amplitudes, frequencies and phases must be finite.
    Disturbance,
    /// The resulting arm is not physically meaningful ([`Arm::check`]).
    InvalidArm(String),
}

impl std::fmt::Display for UncertaintyError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::PerturbationSize(p) => write!(f, "relative perturbation size {p} must lie in [0, 1)"),
            Self::PayloadMass(m) => write!(f, "payload mass {m} must be finite and >= 0"),
            Self::Friction => write!(f, "friction coefficients must be finite and >= 0"),
            Self::Disturbance => write!(f, "disturbance parameters must be finite"),
            Self::InvalidArm(why) => write!(f, "perturbed arm is invalid: {why}"),
        }
    }
}

impl std::error::Error for UncertaintyError {}

/// The PRNG of the perturbation, with the documented mapping to uniform numbers.
#[derive(Clone, Debug)]
pub struct PerturbationRng {
    pcg: Pcg32,
}

impl PerturbationRng {
    /// `Pcg32::new(seed, PERTURBATION_STREAM)`.
    pub fn new(seed: u64) -> Self {
        Self {
            pcg: Pcg32::new(seed, PERTURBATION_STREAM),
        }
    }

    /// The next raw 32-bit PCG32 output.
    pub fn next_u32(&mut self) -> u32 {
        self.pcg.next_u32()
    }

    /// A uniform number in [−1, 1) from the next two 32-bit outputs (low half first).
    pub fn next_symmetric(&mut self) -> f64 {
        let low = u64::from(self.pcg.next_u32());
        let high = u64::from(self.pcg.next_u32());
        let bits = ((high << 32) | low) >> 11;
        // 53 random bits scaled by 2⁻⁵³ (exact), then 2u − 1 (exact in binary).
        2.0 * (bits as f64 * (1.0 / 9_007_199_254_740_992.0)) - 1.0
    }
}

/// Seeded random perturbation of every link's mass, centre of mass and inertia.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Perturbation {
    /// Relative size p ∈ [0, 1): every perturbed quantity is multiplied by a factor
    /// drawn uniformly from [1 − p, 1 + p).
    pub relative_size: f64,
    /// PRNG seed.
    pub seed: u64,
}

impl Perturbation {
    pub const fn new(relative_size: f64, seed: u64) -> Self {
        Self { relative_size, seed }
    }

    /// No perturbation at all.
    pub const fn none() -> Self {
        Self::new(0.0, 0)
    }

    /// Applies the perturbation to one link with the next `DRAWS_PER_LINK` draws.
    ///
    /// - mass m' = m (1 + p x₁): positive because p < 1;
    /// - centre of mass c'_k = c_k (1 + p x_{2+k}) per component of frame i (a component
    ///   that is zero, e.g. off the plane of the RR arm, stays zero);
    /// - inertia I' = S I S with S = diag(√(1 + p x_{5+k})): a congruence, so I' stays
    ///   symmetric positive semi-definite; for the diagonal tensors of the thesis' arms it
    ///   scales each principal moment by its own factor in [1 − p, 1 + p). (The triangle
    ///   inequality of a 3-D body is not imposed: the thesis' RR links carry only I_zz.)
    pub fn perturb_link(&self, link: &LinkInertia, rng: &mut PerturbationRng) -> LinkInertia {
        let p = self.relative_size;
        let mut factor = || 1.0 + p * rng.next_symmetric();
        let mass = link.mass * factor();
        let center_of_mass = Vector3::new(
            link.center_of_mass.x * factor(),
            link.center_of_mass.y * factor(),
            link.center_of_mass.z * factor(),
        );
        let scale = Matrix3::from_diagonal(&Vector3::new(factor().sqrt(), factor().sqrt(), factor().sqrt()));
        let inertia = scale * link.inertia * scale;
        // Symmetrize against the last-bit asymmetry of the two products.
        let inertia = (inertia + inertia.transpose()) * 0.5;
        LinkInertia::new(mass, center_of_mass, inertia)
    }
}

/// The external disturbance torque d(t), added to τ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Disturbance<const N: usize> {
    /// d(t) = 0.
    None,
    /// d(t) = d₀.
    Constant { torque: JointVector<N> },
    /// d_i(t) = A_i sin(ω_i t + φ_i).
    Sinusoidal {
        amplitude: JointVector<N>,
        /// rad/s.
        omega: JointVector<N>,
        /// rad.
        phase: JointVector<N>,
    },
}

/// The disturbance kinds of tables 5.3, 5.6 and 5.10 ("No Error", "Constant Error",
/// "Time-varying Error"); the integer codes are the plant FMU's `disturbance_kind`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DisturbanceKind {
    None = 0,
    Constant = 1,
    Sinusoidal = 2,
}

impl DisturbanceKind {
    /// 0 → None, 1 → Constant, 2 → Sinusoidal.
    pub fn from_code(code: i32) -> Option<Self> {
        match code {
            0 => Some(Self::None),
            1 => Some(Self::Constant),
            2 => Some(Self::Sinusoidal),
            _ => None,
        }
    }
}

impl<const N: usize> Disturbance<N> {
    /// The disturbance of a kind from flat per-joint parameters (as a plant FMU holds
    /// them): `omega` and `phase` matter only for the sinusoidal kind.
    pub fn from_parameters(
        kind: DisturbanceKind,
        amplitude: JointVector<N>,
        omega: JointVector<N>,
        phase: JointVector<N>,
    ) -> Self {
        match kind {
            DisturbanceKind::None => Self::None,
            DisturbanceKind::Constant => Self::Constant { torque: amplitude },
            DisturbanceKind::Sinusoidal => Self::Sinusoidal {
                amplitude,
                omega,
                phase,
            },
        }
    }

    pub fn kind(&self) -> DisturbanceKind {
        match self {
            Self::None => DisturbanceKind::None,
            Self::Constant { .. } => DisturbanceKind::Constant,
            Self::Sinusoidal { .. } => DisturbanceKind::Sinusoidal,
        }
    }

    /// d(t).
    #[inline]
    pub fn at(&self, t: f64) -> JointVector<N> {
        match self {
            Self::None => JointVector::zeros(),
            Self::Constant { torque } => *torque,
            Self::Sinusoidal {
                amplitude,
                omega,
                phase,
            } => JointVector::from_fn(|i, _| amplitude[i] * libm::sin(omega[i] * t + phase[i])),
        }
    }

    fn is_finite(&self) -> bool {
        match self {
            Self::None => true,
            Self::Constant { torque } => torque.iter().all(|v| v.is_finite()),
            Self::Sinusoidal {
                amplitude,
                omega,
                phase,
            } => amplitude
                .iter()
                .chain(omega.iter())
                .chain(phase.iter())
                .all(|v| v.is_finite()),
        }
    }
}

/// Everything in which the true plant differs from the nominal arm. The default is the
/// nominal arm itself (docs/interface.md: every such parameter defaults to nominal).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Uncertainty<const N: usize> {
    /// Seeded perturbation of every link (applied first).
    pub perturbation: Perturbation,
    /// A point mass (kg) at the end effector, the origin of frame N, rigidly added to link
    /// N after the perturbation (it is not perturbed itself).
    pub payload_mass: f64,
    /// Viscous friction per joint, added to the nominal arm's (N·m·s/rad or N·s/m).
    pub friction: JointVector<N>,
    /// External disturbance d(t), added to τ.
    pub disturbance: Disturbance<N>,
}

impl<const N: usize> Default for Uncertainty<N> {
    fn default() -> Self {
        Self::nominal()
    }
}

impl<const N: usize> Uncertainty<N> {
    /// No perturbation, payload, friction or disturbance.
    pub fn nominal() -> Self {
        Self {
            perturbation: Perturbation::none(),
            payload_mass: 0.0,
            friction: JointVector::zeros(),
            disturbance: Disturbance::None,
        }
    }

    /// The true plant: the nominal arm perturbed (links 1..N, draws in link order), then
    /// the payload added to link N, then friction added; and the disturbance.
    pub fn apply(&self, nominal: &Arm<N>) -> Result<PlantModel<N>, UncertaintyError> {
        let p = self.perturbation.relative_size;
        if !(p.is_finite() && (0.0..1.0).contains(&p)) {
            return Err(UncertaintyError::PerturbationSize(p));
        }
        if !(self.payload_mass.is_finite() && self.payload_mass >= 0.0) {
            return Err(UncertaintyError::PayloadMass(self.payload_mass));
        }
        if !self.friction.iter().all(|f| f.is_finite() && *f >= 0.0) {
            return Err(UncertaintyError::Friction);
        }
        if !self.disturbance.is_finite() {
            return Err(UncertaintyError::Disturbance);
        }
        let mut arm = nominal.clone();
        // p = 0 leaves the arm bit-for-bit nominal (no draws at all).
        if p > 0.0 {
            let mut rng = PerturbationRng::new(self.perturbation.seed);
            for link in arm.links.iter_mut() {
                *link = self.perturbation.perturb_link(link, &mut rng);
            }
        }
        if self.payload_mass > 0.0
            && let Some(end_link) = arm.links.last_mut()
        {
            *end_link = end_link.with_point_mass(self.payload_mass, Vector3::zeros());
        }
        arm.friction += self.friction;
        arm.check().map_err(UncertaintyError::InvalidArm)?;
        Ok(PlantModel {
            arm,
            disturbance: self.disturbance,
        })
    }
}

/// The true plant: the arm that is integrated and the disturbance added to τ.
#[derive(Clone, Debug, PartialEq)]
pub struct PlantModel<const N: usize> {
    pub arm: Arm<N>,
    pub disturbance: Disturbance<N>,
}

impl<const N: usize> PlantModel<N> {
    /// The nominal arm without disturbance.
    pub fn nominal(arm: Arm<N>) -> Self {
        Self {
            arm,
            disturbance: Disturbance::None,
        }
    }

    /// The generalized force acting at time t under actuator effort τ: τ + d(t).
    #[inline]
    pub fn effort(&self, t: f64, tau: &JointVector<N>) -> JointVector<N> {
        tau + self.disturbance.at(t)
    }

    /// One communication step of the plant (docs/interface.md): from `state` at `t`, integrate
    /// over [t, t + step] with τ held and d evaluated at every RK4 stage time, in
    /// ceil(step / internal_step) equal RK4 sub-steps. This is the plant FMU's
    /// `fmi2DoStep` and the native simulator's plant step.
    pub fn advance(
        &self,
        t: f64,
        state: &ArmState<N>,
        step: f64,
        internal_step: f64,
        tau: &JointVector<N>,
        ws: &mut Workspace<N>,
    ) -> Result<ArmState<N>, DynamicsError> {
        self.arm
            .integrate(t, state, step, internal_step, |time, _| self.effort(time, tau), ws)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{rr, ur10};

    #[test]
    fn symmetric_draws_lie_in_the_half_open_unit_interval() {
        let mut rng = PerturbationRng::new(7);
        for _ in 0..10_000 {
            let x = rng.next_symmetric();
            assert!((-1.0..1.0).contains(&x));
        }
    }

    #[test]
    fn zero_size_leaves_the_arm_nominal() {
        let nominal = ur10();
        let plant = Uncertainty::nominal().apply(&nominal).unwrap();
        assert_eq!(plant.arm, nominal);
    }

    #[test]
    fn invalid_descriptions_are_rejected() {
        let mut u = Uncertainty::<2>::nominal();
        u.perturbation = Perturbation::new(1.0, 1);
        assert!(matches!(u.apply(&rr()), Err(UncertaintyError::PerturbationSize(_))));
        u.perturbation = Perturbation::none();
        u.payload_mass = -1.0;
        assert!(matches!(u.apply(&rr()), Err(UncertaintyError::PayloadMass(_))));
        u.payload_mass = 0.0;
        u.friction[1] = f64::NAN;
        assert!(matches!(u.apply(&rr()), Err(UncertaintyError::Friction)));
    }
}
