//! One gain rule for every law and every arm (docs/control.md derives it).
//!
//! A [`DesignSpec`] — closed-loop bandwidth ω and damping ζ, the declared uncertainty
//! (relative model error m, per-joint disturbance bound d̄, reference-acceleration bound
//! φ_M) and the communication step h the loop runs at — and the nominal arm give every
//! gain of every law ([`GainRule`]):
//!
//! * PD (FBL, robust FBL family): K_P = ω² I, K_D = 2ζω I (ë + K_D ė + K_P e = 0, eq. 4.3).
//! * Surfaces (SMC family): λ = ω, the slope of s = ė + λ e (eq. 4.36), so that e decays
//!   at the same rate on the surface as FBL's dominant mode at ζ = 1; SMC-ERL's reaching
//!   rate K₁ = ω; SMC-MERL's μ₁ = μ₂ = ω/2, its surface slope capped near e = 0 at the part of the
//!   sampled-loop rate the reaching law leaves (`smc_merl::FLOOR_SLOPE_SHARE`).
//! * Switching gains from the declared uncertainty, per joint, at the worst of a fixed set
//!   of sample configurations of the nominal arm ([`ArmScales`]):
//!   effort bound  φ_i = m (|ĝ_i| + D̂_ii φ_M) + d̄_i  (N·m or N),
//!   acceleration bound η_i = |(D̂⁻¹ φ)_i| / (1 − m) + α φ_M, α = m/(1 − m) (eq. 4.19).
//!   SMC/ASMC ρ_i = (φ_i + D̂_ii 2φ_M)/(1 − m) (an effort, eq. 4.39, with a reaching
//!   margin); SMC-ERL/MERL K₂_i = η_i (an
//!   acceleration, eq. 4.38); robust FBL ρ = ‖η‖ (eq. 4.26: ρ > ‖η‖ on the sliding plane,
//!   where the ‖K‖‖ξ‖ term of 4.27 vanishes).
//! * Boundary layers from the sampled loop. Inside a layer each law is a linear loop whose
//!   fastest mode has the rate g (1/s): ṡ ≈ −g s. Held over h by the zero-order hold,
//!   s_{k+1} = (1 − g h) s_k: no sign alternation for g h < 1, unstable for g h > 2. The
//!   rule puts every layer at g h = [`LAYER_STEP_GAIN`] = 0.5 on the nominal model, so that
//!   a true plant with up to twice less inertia (1/(1 − m) ≤ 2 for m ≤ 0.5) still does not
//!   alternate: the smallest ε whose layer is smooth, hence the stiffest chatter-free law.
//!
//! The thesis' printed gains are the preset `design.preset = 1` (each law's
//! [`super::Gains::for_arm`]).

use crate::dynamics::{Arm, JointKind, JointMatrix, JointVector, Workspace};

use super::params::{GainError, ParameterVisitor};

/// g·h of every boundary layer the rule sizes (see the module docs).
pub const LAYER_STEP_GAIN: f64 = 0.5;

/// The reaching laws' (SMC-ERL, SMC-MERL) layer rate as a share of [`GainRule::layer_rate`].
/// Their switching term D̂ K₂ sat(s/ε) is an acceleration passed through D̂, so a layer
/// at the sampled limit couples every joint's stiff loop into its neighbours: from the
/// tables' unmatched start (0.37–0.68 rad off the reference) the UR10 shoulder's torque
/// swung +5 700 → −1 500 N·m within 30 ms, the run's mean |Δτ| 1.3–1.45 N·m per step on
/// the shoulder. A third of the rate (g h = (1 − m)/6) keeps that start-up below 0.6 N·m
/// per step over 40 unseen plants (docs/control.md §3 gives the measurement).
pub const REACHING_LAYER_SHARE: f64 = 1.0 / 3.0;

/// The reaching authority of SMC/ASMC in units of φ_M ([`GainRule::switching_effort`]).
pub const REACHING_FACTOR: f64 = 2.0;

/// Number of sample configurations of [`ArmScales`] (q = 0 and a Weyl sequence).
pub const SAMPLE_CONFIGURATIONS: usize = 64;

/// Range of a prismatic joint in the samples, m (revolute joints span [−π, π)).
pub const PRISMATIC_SAMPLE_RANGE: f64 = 0.3;

/// What the user declares: the loop's speed and the uncertainty it must survive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DesignSpec<const N: usize> {
    /// 1: the thesis' printed gains (each law's `for_arm`); 0: this rule.
    pub thesis_preset: bool,
    /// ω, rad/s.
    pub bandwidth: f64,
    /// ζ.
    pub damping: f64,
    /// m ∈ [0, 0.5): relative error of every mass, centre of mass and inertia (and of the
    /// payload relative to the arm) the laws must cover.
    pub model_error: f64,
    /// d̄_i: bound of the external disturbance on joint i, N·m (N on prismatic joints).
    pub disturbance: JointVector<N>,
    /// φ_M ≥ ‖q̈_d‖ (eq. 4.21), rad/s².
    pub qdd_ref_bound: f64,
    /// h the layers are sized for, s.
    pub step: f64,
}

/// Default bandwidth, rad/s: ω h = 0.02 at 1 ms, fast against the thesis' references
/// (1–2 rad/s) and slow against the sampling.
pub const DEFAULT_BANDWIDTH: f64 = 20.0;
/// Default declared relative model error (the tables perturb by 20–30 %).
pub const DEFAULT_MODEL_ERROR: f64 = 0.3;
/// Default φ_M, rad/s² (the thesis' references peak at 2.3–5.8 rad/s²).
pub const DEFAULT_QDD_REF_BOUND: f64 = 10.0;
/// Default declared disturbance: this fraction of each joint's effort scale
/// max_q |ĝ_i(q)| + max_q D̂_ii(q) φ_M (the scenarios disturb by 20 % of the peak nominal
/// effort along the reference, src/scenarios.rs).
pub const DEFAULT_DISTURBANCE_FRACTION: f64 = 0.25;

impl<const N: usize> DesignSpec<N> {
    /// The defaults for `nominal`: ω = 20 rad/s, ζ = 1, m = 0.3, φ_M = 10 rad/s², h = 1 ms,
    /// d̄_i = 0.25 of joint i's effort scale.
    pub fn default_for(nominal: &Arm<N>) -> Self {
        let scales = ArmScales::of(nominal);
        Self {
            thesis_preset: false,
            bandwidth: DEFAULT_BANDWIDTH,
            damping: 1.0,
            model_error: DEFAULT_MODEL_ERROR,
            disturbance: scales.effort_scale(DEFAULT_QDD_REF_BOUND) * DEFAULT_DISTURBANCE_FRACTION,
            qdd_ref_bound: DEFAULT_QDD_REF_BOUND,
            step: 1e-3,
        }
    }

    pub fn check(&self) -> Result<(), GainError> {
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(GainError(format!("{name} = {v} must be finite and > 0")))
            }
        };
        positive("design.bandwidth", self.bandwidth)?;
        positive("design.damping", self.damping)?;
        positive("design.step", self.step)?;
        if !(self.model_error.is_finite() && (0.0..0.5).contains(&self.model_error)) {
            return Err(GainError(format!(
                "design.model_error = {} must be in [0, 0.5)",
                self.model_error
            )));
        }
        if !(self.qdd_ref_bound.is_finite() && self.qdd_ref_bound >= 0.0) {
            return Err(GainError(format!(
                "design.qdd_ref_bound = {} must be finite and >= 0",
                self.qdd_ref_bound
            )));
        }
        for (i, d) in self.disturbance.iter().enumerate() {
            if !(d.is_finite() && *d >= 0.0) {
                return Err(GainError(format!(
                    "design.disturbance[{}] = {d} must be finite and >= 0",
                    i + 1
                )));
            }
        }
        Ok(())
    }

    pub fn visit(&mut self, visitor: &mut ParameterVisitor<'_>) {
        visitor.flag(
            "design.preset",
            "gain source: 0 = the gain rule (docs/control.md), 1 = the thesis' printed gains",
            &mut self.thesis_preset,
        );
        visitor.scalar(
            "design.bandwidth",
            "rad/s",
            "gain rule: closed-loop bandwidth omega (K_P = omega^2, lambda = omega)",
            &mut self.bandwidth,
        );
        visitor.scalar(
            "design.damping",
            "",
            "gain rule: damping zeta (K_D = 2 zeta omega)",
            &mut self.damping,
        );
        visitor.scalar(
            "design.model_error",
            "",
            "gain rule: declared relative model error m in [0, 0.5) the robust terms cover",
            &mut self.model_error,
        );
        visitor.vector(
            "design.disturbance",
            "N.m",
            "gain rule: declared bound of the external disturbance per joint (N on prismatic joints)",
            &mut self.disturbance,
        );
        visitor.scalar(
            "design.qdd_ref_bound",
            "rad/s2",
            "gain rule: declared bound phi_M of ||qdd_ref||, eq. 4.21",
            &mut self.qdd_ref_bound,
        );
        visitor.scalar(
            "design.step",
            "s",
            "gain rule: communication step the boundary layers are sized for",
            &mut self.step,
        );
    }
}

/// Extremes of the nominal model over [`SAMPLE_CONFIGURATIONS`] configurations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmScales<const N: usize> {
    /// max_q |ĝ_i(q)|.
    pub gravity_max: JointVector<N>,
    /// max_q D̂_ii(q) and min_q D̂_ii(q).
    pub inertia_max: JointVector<N>,
    pub inertia_min: JointVector<N>,
    /// max_q (D̂⁻¹(q))_ii.
    pub inverse_inertia_max: JointVector<N>,
    /// max_q ‖D̂⁻¹(q)‖₂ (D_M of eq. 4.22).
    pub inverse_inertia_norm_max: f64,
}

/// The sample configurations: q = 0, then a Weyl sequence q_j = frac(k √p_j) mapped to
/// [−π, π) (revolute) or [−0.3, 0.3) m (prismatic). Deterministic, platform independent.
pub fn sample_configuration<const N: usize>(arm: &Arm<N>, k: usize) -> JointVector<N> {
    const ROOTS: [f64; 8] = [
        std::f64::consts::SQRT_2,
        1.732_050_807_568_877,
        2.236_067_977_499_79,
        2.645_751_311_064_591,
        3.316_624_790_355_4,
        3.605_551_275_463_989,
        4.123_105_625_617_661,
        4.358_898_943_540_674,
    ];
    JointVector::from_fn(|j, _| {
        if k == 0 {
            return 0.0;
        }
        let root = ROOTS[j % ROOTS.len()] + (j / ROOTS.len()) as f64;
        let u = (k as f64 * root).fract() * 2.0 - 1.0;
        match arm.joints[j].kind() {
            JointKind::Revolute => u * std::f64::consts::PI,
            JointKind::Prismatic => u * PRISMATIC_SAMPLE_RANGE,
        }
    })
}

impl<const N: usize> ArmScales<N> {
    pub fn of(arm: &Arm<N>) -> Self {
        let mut ws = Workspace::new();
        let mut scales = Self::empty();
        for k in 0..SAMPLE_CONFIGURATIONS {
            let q = sample_configuration(arm, k);
            let g = arm.gravity_torque(&q, &mut ws);
            let d = arm.mass_matrix(&q, &mut ws);
            scales.include(&g, &d);
        }
        scales
    }

    fn empty() -> Self {
        Self {
            gravity_max: JointVector::zeros(),
            inertia_max: JointVector::zeros(),
            inertia_min: JointVector::repeat(f64::INFINITY),
            inverse_inertia_max: JointVector::zeros(),
            inverse_inertia_norm_max: 0.0,
        }
    }

    /// Widens the extremes by one sample's ĝ(q) and D̂(q).
    fn include(&mut self, g: &JointVector<N>, d: &JointMatrix<N>) {
        let inverse = inverse_inertia(d);
        for i in 0..N {
            self.gravity_max[i] = self.gravity_max[i].max(g[i].abs());
            self.inertia_max[i] = self.inertia_max[i].max(d[(i, i)]);
            self.inertia_min[i] = self.inertia_min[i].min(d[(i, i)]);
            self.inverse_inertia_max[i] = self.inverse_inertia_max[i].max(inverse[(i, i)]);
        }
        // ‖D̂⁻¹‖₂ = 1/λ_min(D̂) for the SPD D̂.
        let dynamic = nalgebra::DMatrix::from_fn(N, N, |r, c| d[(r, c)]);
        let smallest = dynamic.symmetric_eigenvalues().min();
        if smallest > 0.0 {
            self.inverse_inertia_norm_max = self.inverse_inertia_norm_max.max(1.0 / smallest);
        }
    }

    /// max_q |ĝ_i| + max_q D̂_ii φ_M: the effort joint i needs at most, by joint.
    pub fn effort_scale(&self, qdd_ref_bound: f64) -> JointVector<N> {
        self.gravity_max + self.inertia_max * qdd_ref_bound
    }
}

/// D̂⁻¹ of a mass matrix (SPD, so Cholesky); a non-SPD matrix gives zeros.
pub fn inverse_inertia<const N: usize>(d: &JointMatrix<N>) -> JointMatrix<N> {
    d.cholesky().map(|c| c.inverse()).unwrap_or_else(JointMatrix::zeros)
}

/// The rule's numbers for one arm and one design: every law's gains derive from these.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GainRule<const N: usize> {
    pub design: DesignSpec<N>,
    pub scales: ArmScales<N>,
    /// K_P = ω², K_D = 2ζω.
    pub kp: f64,
    pub kd: f64,
    /// λ = ω.
    pub lambda: f64,
    /// α = m/(1 − m) ≥ ‖I − D⁻¹D̂‖ (eq. 4.19).
    pub alpha: f64,
    /// Effort bound φ_i per joint.
    pub effort_bound: JointVector<N>,
    /// Acceleration bound η_i per joint.
    pub acceleration_bound: JointVector<N>,
}

impl<const N: usize> GainRule<N> {
    pub fn new(nominal: &Arm<N>, design: DesignSpec<N>) -> Result<Self, GainError> {
        design.check()?;
        let mut scales = ArmScales::empty();
        let m = design.model_error;
        let alpha = m / (1.0 - m);
        let mut ws = Workspace::new();
        let mut effort_bound = JointVector::<N>::zeros();
        let mut acceleration_bound = JointVector::<N>::zeros();
        for k in 0..SAMPLE_CONFIGURATIONS {
            let q = sample_configuration(nominal, k);
            let g = nominal.gravity_torque(&q, &mut ws);
            let d = nominal.mass_matrix(&q, &mut ws);
            scales.include(&g, &d);
            let phi = JointVector::<N>::from_fn(|i, _| {
                m * (g[i].abs() + d[(i, i)] * design.qdd_ref_bound) + design.disturbance[i]
            });
            // |D̂⁻¹ φ| with every sign combination bounded by |D̂⁻¹| |φ| (entry-wise).
            let eta = inverse_inertia(&d).abs() * phi / (1.0 - m);
            for i in 0..N {
                effort_bound[i] = effort_bound[i].max(phi[i]);
                acceleration_bound[i] = acceleration_bound[i].max(eta[i] + alpha * design.qdd_ref_bound);
            }
        }
        Ok(Self {
            design,
            scales,
            kp: design.bandwidth * design.bandwidth,
            kd: 2.0 * design.damping * design.bandwidth,
            lambda: design.bandwidth,
            alpha,
            effort_bound,
            acceleration_bound,
        })
    }

    /// The largest rate g (1/s) of a layer's fastest mode: g h = [`LAYER_STEP_GAIN`] on
    /// the nominal model, divided by 1/(1 − m) for the true plant's smaller inertia.
    pub fn layer_rate(&self) -> f64 {
        LAYER_STEP_GAIN * (1.0 - self.design.model_error) / self.design.step
    }

    /// SMC/ASMC switching effort ρ_i = (φ_i + max_q D̂_ii · 2 φ_M)/(1 − m): eq. 4.39's ρ
    /// must exceed the uncertainty's effort φ_i (on the true inertia, hence 1/(1 − m)),
    /// and the margin D̂_ii 2φ_M is the reaching authority: off the surface the constant
    /// reaching law accelerates s at ≥ 2 φ_M, twice the reference's peak, so that s
    /// reaches the layer from a 1 rad/s error within 1/(2 φ_M) s per rad/s.
    pub fn switching_effort(&self) -> JointVector<N> {
        (self.effort_bound + self.scales.inertia_max * (REACHING_FACTOR * self.design.qdd_ref_bound))
            / (1.0 - self.design.model_error)
    }

    /// ε of SMC/ASMC: inside the layer ṡ_i = −ρ_i (D⁻¹)_ii s_i/ε, so
    /// ε = max_i ρ_i max_q (D̂⁻¹)_ii / g.
    pub fn switching_layer(&self, rho: &JointVector<N>) -> f64 {
        let rate = self.layer_rate();
        (0..N)
            .map(|i| rho[i] * self.scales.inverse_inertia_max[i] / rate)
            .fold(0.0, f64::max)
    }

    /// ε of SMC-ERL/MERL: inside the layer ṡ = −(K₁ + K₂/ε) s, so
    /// ε = max_i K₂_i/(g_r − K₁) with g_r = [`REACHING_LAYER_SHARE`] g (and the room
    /// g_r − K₁ is at least g_r/2). SMC-MERL passes K₁ plus its surface's peak slope, which
    /// feeds ė back beside K₁ (eq. 4.41).
    pub fn reaching_layer(&self, k1: f64, k2: &JointVector<N>) -> f64 {
        let rate = REACHING_LAYER_SHARE * self.layer_rate();
        let room = (rate - k1).max(0.5 * rate);
        k2.max() / room
    }

    /// ‖η‖ of eq. 4.26 on the sliding plane: the robust FBL ρ.
    pub fn robust_rho(&self) -> f64 {
        self.acceleration_bound.norm()
    }
}
