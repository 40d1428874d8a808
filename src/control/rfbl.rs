//! Robust feedback linearization, eq. 4.11–4.33.
//!
//! τ = D̂ a + n̂(q, q̇),  a = q̈_d + K_D ė + K_P e + w                      (4.5, 4.11)
//! ξ = [e; ė],  H̃ = [[0, I], [−K_P, −K_D]],  H̃ᵀQ + QH̃ = −P               (4.12, 4.16, 4.17)
//! z = Gᵀ Q ξ = Q₂₁ e + Q₂₂ ė,  V = ξᵀ Q ξ                                   (4.15, 4.25)
//! w = ρ z/‖z‖ if ‖z‖ ≥ ε,  ρ z/ε if ‖z‖ < ε;  ε = 0 is the pure sign law  (4.25, 4.33)
//!
//! * Q is solved once at construction for the chosen P and any SPD K_P, K_D (Kronecker
//!   form, [`super::lyapunov`]); for K_P = k_p I, K_D = k_d I, P = p̄ I it reduces to
//!   eq. 4.29. Note: solving 4.17 by hand gives q₁ = p̄(k_d² + k_p + k_p²)/(2 k_p k_d); the
//!   thesis prints k_d for k_d² in q₁ (q₁ does not enter z, only V). q₂ = q₃ and q₄ are as
//!   printed.
//! * ρ is set directly, or from the bound 4.28:
//!   ρ = (α φ_M + α ‖K‖ ‖ξ‖ + D_M Φ)/(1 − α) + margin, K = [K_P K_D], ‖·‖ spectral.
//!   4.28 contains ‖ξ‖, so in that mode ρ is re-evaluated from the measured error at every
//!   call: state dependent, ρ grows with the error. ‖ξ‖ = (‖e‖² + ‖ė‖²)^½ mixes rad, m and
//!   rad/s, as ξ itself does.
//! * D̂ is the model's D̂(q), or (option, eq. 4.23) a constant D̄ I, D̄ = 2/(D_m + D_M);
//!   n̂ stays the model's n̂(q, q̇).
//!
//! The adaptive variants (ARFBL, MARFBL) reuse `RobustFblCore` with their own ρ.

use nalgebra::DMatrix;

use crate::dynamics::{Arm, JointMatrix, JointVector};

use super::common::{LyapunovMonitor, NominalModel, check_finite, check_non_negative, check_positive};
use super::fbl::FblGains;
use super::gain_rule::{GainRule, LAYER_STEP_GAIN};
use super::lyapunov::{lyapunov_residual, solve_lyapunov};
use super::params::{GainError, Gains, ParameterVisitor};
use super::{ControlInput, Controller, ControllerSnapshot, Diagnostics, SampledLoop};

/// The a-priori bounds of eq. 4.19–4.22 that give ρ by eq. 4.28.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UncertaintyBound {
    /// α ≥ ‖I − D⁻¹D̂‖, in [0, 1) (eq. 4.19).
    pub alpha: f64,
    /// Φ ≥ ‖ñ‖ (eq. 4.20), N·m.
    pub phi: f64,
    /// φ_M ≥ ‖q̈_d‖ (eq. 4.21), rad/s².
    pub qdd_ref_bound: f64,
    /// D_M ≥ ‖D⁻¹‖ (eq. 4.22), 1/(kg·m²).
    pub inv_inertia_bound: f64,
}

/// Gains of robust FBL.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RfblGains<const N: usize> {
    /// K_P, K_D of eq. 4.11.
    pub pd: FblGains<N>,
    /// P = [[p11, p12], [p12ᵀ, p22]] of eq. 4.17 (SPD); the thesis uses P = I.
    pub p11: JointMatrix<N>,
    pub p12: JointMatrix<N>,
    pub p22: JointMatrix<N>,
    /// ρ of eq. 4.25 (rad/s², it is added to an acceleration); for ARFBL/MARFBL ρ(0).
    pub rho: f64,
    /// Boundary layer ε of eq. 4.33 in units of z; 0 is the sign law 4.25.
    pub epsilon: f64,
    /// ρ from eq. 4.28 instead of `rho`.
    pub rho_from_bound: bool,
    pub bound: UncertaintyBound,
    /// Added to the bound of 4.28 (the inequality is strict).
    pub rho_margin: f64,
    /// 0: D̂ = D̂(q) of the nominal model; > 0: D̂ = constant_inertia · I (eq. 4.23).
    pub constant_inertia: f64,
}

impl<const N: usize> RfblGains<N> {
    /// Eq. 4.23: D̄ = 2/(D_m + D_M) for D_m ≤ ‖D⁻¹(q)‖ ≤ D_M.
    pub fn constant_inertia_from_bounds(inv_inertia_min: f64, inv_inertia_max: f64) -> f64 {
        2.0 / (inv_inertia_min + inv_inertia_max)
    }

    /// P as one 2N×2N matrix.
    pub fn lyapunov_p(&self) -> DMatrix<f64> {
        block_matrix(&self.p11, &self.p12, &self.p12.transpose(), &self.p22)
    }

    /// The closed-loop matrix H̃ of eq. 4.16.
    pub fn error_dynamics(&self) -> DMatrix<f64> {
        block_matrix(
            &JointMatrix::zeros(),
            &JointMatrix::identity(),
            &(-self.pd.kp),
            &(-self.pd.kd),
        )
    }

    pub fn check(&self) -> Result<(), GainError> {
        self.pd.check()?;
        if self.lyapunov_p().cholesky().is_none() {
            return Err(GainError("P must be symmetric positive definite".into()));
        }
        check_non_negative("rho0", self.rho)?;
        check_non_negative("epsilon", self.epsilon)?;
        check_non_negative("rho_margin", self.rho_margin)?;
        check_non_negative("constant_inertia", self.constant_inertia)?;
        if self.rho_from_bound {
            let b = &self.bound;
            if !(b.alpha.is_finite() && (0.0..1.0).contains(&b.alpha)) {
                return Err(GainError(format!("alpha = {} must be in [0, 1) (eq. 4.19)", b.alpha)));
            }
            check_non_negative("phi_bound", b.phi)?;
            check_non_negative("qdd_ref_bound", b.qdd_ref_bound)?;
            check_positive("inv_inertia_bound", b.inv_inertia_bound)?;
        }
        Ok(())
    }

    /// K_P, K_D, P (diagonal), ρ, ε and the constant-D̂ option: shared with ARFBL/MARFBL.
    pub(crate) fn visit_common(&mut self, visitor: &mut ParameterVisitor<'_>, rho_description: &'static str) {
        self.pd.visit_pd(visitor);
        for i in 0..N {
            visitor.scalar(
                &format!("p[{}]", i + 1),
                "",
                "Lyapunov weight P (diagonal, position part), eq. 4.17",
                &mut self.p11[(i, i)],
            );
        }
        for i in 0..N {
            visitor.scalar(
                &format!("p[{}]", N + i + 1),
                "",
                "Lyapunov weight P (diagonal, velocity part), eq. 4.17",
                &mut self.p22[(i, i)],
            );
        }
        visitor.scalar("rho0", "rad/s2", rho_description, &mut self.rho);
        visitor.scalar(
            "epsilon",
            "",
            "boundary layer on ||z|| (units of z = Q21 e + Q22 edot), eq. 4.33; 0 = sign law 4.25",
            &mut self.epsilon,
        );
        visitor.scalar(
            "constant_inertia",
            "kg.m2",
            "0: D^ = D^(q) of the nominal model; > 0: D^ = constant_inertia * I, eq. 4.23",
            &mut self.constant_inertia,
        );
    }
}

impl<const N: usize> Gains<N> for RfblGains<N> {
    /// K_P, K_D as FBL (the thesis runs RFBL with the FBL gains: table 5.6 shows equal
    /// RMSE); P = I (as in §4.4.1). ρ and ε are our choice, sized to z: with P = I,
    /// z ≈ q₂ e + q₄ ė with q₄ = (k_p + 1)/(2 k_p k_d) ≈ 0.034 (RR) or 0.005 (SCARA,
    /// UR10), so ε is a few % of the z of a 1 rad/s velocity error, and inside the layer
    /// w adds ρ q₄/ε ≈ 34 (RR) / 50 (SCARA, UR10) 1/s of damping: strong but far from the
    /// 1 kHz sampling limit. The bounds of 4.28 are illustrative (used only when
    /// `rho_from_bound` = 1): φ_M is ‖q̈_d‖ at its peak for the thesis trajectory, α = 0.2,
    /// Φ = 5 N·m, D_M from the nominal D(q) at q = 0 rounded up.
    fn for_arm(arm_name: &str) -> Self {
        let (rho, epsilon, qdd_ref_bound, inv_inertia_bound) = match arm_name {
            "rr" => (10.0, 0.01, 2.3, 30.0),
            "scara" => (10.0, 1e-3, 3.2, 10.0),
            "ur10" => (10.0, 1e-3, 5.8, 20.0),
            _ => (10.0, 1e-3, 5.0, 20.0),
        };
        Self {
            pd: FblGains::thesis(arm_name),
            p11: JointMatrix::identity(),
            p12: JointMatrix::zeros(),
            p22: JointMatrix::identity(),
            rho,
            epsilon,
            rho_from_bound: false,
            bound: UncertaintyBound {
                alpha: 0.2,
                phi: 5.0,
                qdd_ref_bound,
                inv_inertia_bound,
            },
            rho_margin: 0.0,
            constant_inertia: 0.0,
        }
    }

    /// K_P = ω² I, K_D = 2ζω I as FBL. P = diag(K_P, I): then Q₂₁ = ½ I, Q₂₂ = K_D⁻¹
    /// (eq. 4.17 solved per joint), so z = (ė + ζω e)/k_d: a sliding plane of slope ζω, the
    /// FBL loop's own decay rate, instead of P = I's 1/(k_p + 1) (a ~8 s time constant on
    /// RR). ρ = ‖η‖ of eq. 4.26 for the declared uncertainty (docs/control.md); ε in units
    /// of z, sized so that inside the layer the fastest mode k_d + ρ Q₂₂/ε is the rule's
    /// g = ½ (1 − m)/h: ε = ρ/(k_d (g − k_d)). The bounds of the `rho_from_bound` mode
    /// (eq. 4.28) are the rule's: α = m/(1 − m), Φ = ‖φ‖, φ_M, D_M over the samples.
    fn from_rule(rule: &GainRule<N>) -> Self {
        let rho = rule.robust_rho();
        let room = (rule.layer_rate() - rule.kd).max(0.5 * rule.layer_rate());
        Self {
            pd: FblGains::from_rule(rule),
            p11: JointMatrix::identity() * rule.kp,
            p12: JointMatrix::zeros(),
            p22: JointMatrix::identity(),
            rho,
            epsilon: rho / (rule.kd * room),
            rho_from_bound: false,
            bound: UncertaintyBound {
                alpha: rule.alpha,
                phi: rule.effort_bound.norm(),
                qdd_ref_bound: rule.design.qdd_ref_bound,
                inv_inertia_bound: rule.scales.inverse_inertia_norm_max,
            },
            rho_margin: 0.0,
            constant_inertia: 0.0,
        }
    }

    fn visit(&mut self, visitor: &mut ParameterVisitor<'_>) {
        self.visit_common(visitor, "robust gain rho, eq. 4.25 (ignored when rho_from_bound = 1)");
        visitor.flag(
            "rho_from_bound",
            "1: rho from the bound of eq. 4.28 at the current ||xi||",
            &mut self.rho_from_bound,
        );
        visitor.scalar(
            "alpha",
            "",
            "alpha >= ||I - D^-1 D^||, in [0, 1), eq. 4.19",
            &mut self.bound.alpha,
        );
        visitor.scalar("phi_bound", "N.m", "Phi >= ||n~||, eq. 4.20", &mut self.bound.phi);
        visitor.scalar(
            "qdd_ref_bound",
            "rad/s2",
            "phi_M >= ||qdd_ref||, eq. 4.21",
            &mut self.bound.qdd_ref_bound,
        );
        visitor.scalar(
            "inv_inertia_bound",
            "1/(kg.m2)",
            "D_M >= ||D^-1||, eq. 4.22",
            &mut self.bound.inv_inertia_bound,
        );
        visitor.scalar(
            "rho_margin",
            "rad/s2",
            "added to the bound of eq. 4.28",
            &mut self.rho_margin,
        );
    }
}

fn block_matrix<const N: usize>(
    top_left: &JointMatrix<N>,
    top_right: &JointMatrix<N>,
    bottom_left: &JointMatrix<N>,
    bottom_right: &JointMatrix<N>,
) -> DMatrix<f64> {
    DMatrix::from_fn(2 * N, 2 * N, |i, j| match (i < N, j < N) {
        (true, true) => top_left[(i, j)],
        (true, false) => top_right[(i, j - N)],
        (false, true) => bottom_left[(i - N, j)],
        (false, false) => bottom_right[(i - N, j - N)],
    })
}

fn block<const N: usize>(m: &DMatrix<f64>, row: usize, col: usize) -> JointMatrix<N> {
    JointMatrix::from_fn(|i, j| m[(row * N + i, col * N + j)])
}

/// What the robust laws compute from the measured error.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ErrorSignals<const N: usize> {
    pub z: JointVector<N>,
    /// V = ξᵀQξ (eq. 4.15).
    pub lyapunov: f64,
    /// ξᵀPξ: −V̇_id of eq. 4.35.
    pub dissipation: f64,
    pub xi_norm: f64,
}

/// Eq. 4.28: ρ = (α φ_M + α ‖K‖ ‖ξ‖ + D_M Φ)/(1 − α), with `k_xi` = ‖K‖ ‖ξ‖.
fn eq_4_28(b: &UncertaintyBound, k_xi: f64) -> f64 {
    (b.alpha * b.qdd_ref_bound + b.alpha * k_xi + b.inv_inertia_bound * b.phi) / (1.0 - b.alpha)
}

/// The machinery of eq. 4.11–4.33 with ρ supplied by the caller.
pub(crate) struct RobustFblCore<const N: usize> {
    model: NominalModel<N>,
    pub gains: RfblGains<N>,
    q11: JointMatrix<N>,
    q12: JointMatrix<N>,
    q21: JointMatrix<N>,
    q22: JointMatrix<N>,
    /// ‖[K_P K_D]‖₂ for eq. 4.28.
    k_norm: f64,
    /// V̇ estimator and diagnostics, for RFBL and the adaptive variants alike.
    pub monitor: LyapunovMonitor<N>,
    /// The adaptive laws' layer ceiling ρ̄ at the longest step so far (infinite before
    /// one; RFBL, whose ρ is fixed, never widens its layer).
    layer_ceiling: f64,
}

impl<const N: usize> RobustFblCore<N> {
    pub fn new(nominal: Arm<N>, gains: RfblGains<N>) -> Result<Self, GainError> {
        gains.check()?;
        let h = gains.error_dynamics();
        let p = gains.lyapunov_p();
        let q = solve_lyapunov(&h, &p).ok_or_else(|| GainError("Lyapunov equation 4.17 is singular".into()))?;
        let scale = 1.0 + p.abs().max() + q.abs().max() * h.abs().max();
        if lyapunov_residual(&h, &p, &q) > 1e-9 * scale || q.clone().cholesky().is_none() {
            return Err(GainError("Lyapunov solution Q is not SPD (is H~ Hurwitz?)".into()));
        }
        let kkt = gains.pd.kp * gains.pd.kp.transpose() + gains.pd.kd * gains.pd.kd.transpose();
        let kkt = DMatrix::from_fn(N, N, |i, j| kkt[(i, j)]);
        let k_norm = kkt.symmetric_eigenvalues().max().max(0.0).sqrt();
        check_finite("||K||", k_norm)?;
        Ok(Self {
            model: NominalModel::new(nominal)?,
            gains,
            q11: block(&q, 0, 0),
            q12: block(&q, 0, 1),
            q21: block(&q, 1, 0),
            q22: block(&q, 1, 1),
            k_norm,
            monitor: LyapunovMonitor::default(),
            layer_ceiling: f64::INFINITY,
        })
    }

    /// Q as one 2N×2N matrix.
    pub fn lyapunov_q(&self) -> DMatrix<f64> {
        block_matrix(&self.q11, &self.q12, &self.q21, &self.q22)
    }

    /// The largest ρ whose layer keeps the sampled loop smooth at step h: inside the layer
    /// the fastest mode is k_d + ρ Q₂₂/ε per joint, held at g = ½/((1 + α) h) (α of the
    /// bound: the true D⁻¹D̂ is up to 1 + α); infinite for the sign law (ε = 0).
    pub fn rho_ceiling(&self, step: f64) -> f64 {
        let g = &self.gains;
        if g.epsilon <= 0.0 || step <= 0.0 {
            return f64::INFINITY;
        }
        let rate = LAYER_STEP_GAIN / ((1.0 + g.bound.alpha) * step);
        (0..N)
            .map(|i| {
                let room = (rate - g.pd.kd[(i, i)]).max(0.0);
                g.epsilon * room / self.q22[(i, i)].abs().max(f64::MIN_POSITIVE)
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// The PD loop of each joint with the layer's gains ρ Q₂₁/ε, ρ Q₂₂/ε added (eq. 4.32).
    pub fn sampled_loop(&self, rho: f64, step: f64) -> Option<SampledLoop> {
        let g = &self.gains;
        if let Some(pd) = g.pd.sampled_loop(step) {
            return Some(pd);
        }
        if g.epsilon <= 0.0 {
            return None;
        }
        (0..N).find_map(|i| {
            let kp = g.pd.kp[(i, i)] + rho * self.q21[(i, i)] / g.epsilon;
            let kd = g.pd.kd[(i, i)] + rho * self.q22[(i, i)] / g.epsilon;
            SampledLoop::check_pd(i, kp, kd, step).map(|issue| SampledLoop {
                gain: "epsilon",
                joint: None,
                ..issue
            })
        })
    }

    pub fn signals(&self, input: &ControlInput<N>) -> ErrorSignals<N> {
        let e = input.position_error();
        let ed = input.velocity_error();
        let g = &self.gains;
        let z = self.q21 * e + self.q22 * ed;
        let lyapunov = e.dot(&(self.q11 * e + self.q12 * ed)) + ed.dot(&z);
        let dissipation = e.dot(&(g.p11 * e + g.p12 * ed)) + ed.dot(&(g.p12.transpose() * e + g.p22 * ed));
        ErrorSignals {
            z,
            lyapunov,
            dissipation,
            xi_norm: (e.norm_squared() + ed.norm_squared()).sqrt(),
        }
    }

    /// ρ of eq. 4.28 at the current ‖ξ‖, plus the margin.
    pub fn rho_from_bound(&self, xi_norm: f64) -> f64 {
        eq_4_28(&self.gains.bound, self.k_norm * xi_norm) + self.gains.rho_margin
    }

    /// The layer of an adaptive ρ: ε while ρ ≤ ρ̄ (the sampled-loop ceiling,
    /// [`Self::rho_ceiling`], at the longest step so far: [`Self::widen_for_step`]), ε ρ/ρ̄
    /// above it. Inside the layer eq. 4.33's gain ρ/ε is then never above ρ̄/ε, the largest
    /// the sampled loop carries, while ρ itself, the size of the robust term outside the
    /// layer, adapts freely (up to the law's ρ_max).
    ///
    /// A ceiling of 0 (a step at which k_d alone reaches the loop's limit) leaves nothing to
    /// widen for: the layer stays ε, and [`Self::adaptive_sampled_loop`] sees the full ρ,
    /// so an unstable layer is reported rather than switched off.
    fn adaptive_layer(&self, rho: f64) -> f64 {
        let (epsilon, ceiling) = (self.gains.epsilon, self.layer_ceiling);
        if rho > ceiling && ceiling > 0.0 && epsilon > 0.0 {
            epsilon * (rho / ceiling)
        } else {
            epsilon
        }
    }

    /// After a step of length `step`: the ceiling of the longest step so far (a shorter
    /// step, a master's remainder of 1e-13 s, would otherwise shrink the layer back for the
    /// steps after it).
    pub fn widen_for_step(&mut self, step: f64) {
        if step > 0.0 {
            self.layer_ceiling = self.layer_ceiling.min(self.rho_ceiling(step));
        }
    }

    /// The sampled loop of an adaptive ρ at step h: the gain inside its layer is that of ρ
    /// up to a positive ceiling.
    pub fn adaptive_sampled_loop(&self, rho: f64, step: f64) -> Option<SampledLoop> {
        let ceiling = self.layer_ceiling;
        self.sampled_loop(if ceiling > 0.0 { rho.min(ceiling) } else { rho }, step)
    }

    /// τ with an adaptive ρ: [`Self::torque_in_layer`] in [`Self::adaptive_layer`].
    pub fn adaptive_torque(&mut self, input: &ControlInput<N>, signals: &ErrorSignals<N>, rho: f64) -> JointVector<N> {
        let layer = self.adaptive_layer(rho);
        self.torque_in_layer(input, signals, rho, layer)
    }

    /// The declared worst case of the adaptive laws' ρ: eq. 4.28 at ξ = 0 from the bounds
    /// (α, Φ, φ_M, D_M), without the margin.
    pub fn bound_at_rest(gains: &RfblGains<N>) -> f64 {
        eq_4_28(&gains.bound, 0.0)
    }

    /// w of eq. 4.25 (`epsilon` = 0) or 4.33 (`epsilon` > 0, the layer: the law's ε, or
    /// [`Self::adaptive_layer`]); zero at z = 0.
    fn robust_term_in_layer(&self, z: &JointVector<N>, rho: f64, epsilon: f64) -> JointVector<N> {
        let norm = z.norm();
        if norm >= epsilon && norm > 0.0 {
            z * (rho / norm)
        } else if epsilon > 0.0 {
            z * (rho / epsilon)
        } else {
            JointVector::zeros()
        }
    }

    /// τ = D̂ a + n̂ with the robust term at `rho` (eq. 4.5, 4.11), and the diagnostics of
    /// this evaluation.
    pub fn torque(&mut self, input: &ControlInput<N>, signals: &ErrorSignals<N>, rho: f64) -> JointVector<N> {
        self.torque_in_layer(input, signals, rho, self.gains.epsilon)
    }

    /// [`Self::torque`] with the layer `epsilon` ([`Self::adaptive_layer`]).
    fn torque_in_layer(
        &mut self,
        input: &ControlInput<N>,
        signals: &ErrorSignals<N>,
        rho: f64,
        epsilon: f64,
    ) -> JointVector<N> {
        self.monitor
            .show(input.time, signals.lyapunov, signals.z, JointVector::repeat(rho));
        let a = self.gains.pd.outer_loop(input) + self.robust_term_in_layer(&signals.z, rho, epsilon);
        if self.gains.constant_inertia > 0.0 {
            // Eq. 4.23: D̂ = D̄ I.
            a * self.gains.constant_inertia + self.model.nonlinear_effects(&input.q, &input.qd)
        } else {
            self.model.computed_torque(&input.q, &input.qd, &a)
        }
    }

    /// Records the point `advance` ends on: V for the V̇ difference, ξᵀPξ for MARFBL's V̇_id.
    pub fn record(&mut self, time: f64, signals: &ErrorSignals<N>) {
        self.monitor.record(time, signals.lyapunov, signals.dissipation);
    }

    /// [`Self::record`] for the laws that adapt a scalar ρ (ARFBL, MARFBL), showing the
    /// adapted ρ in the diagnostics.
    pub fn record_adapted(&mut self, time: f64, signals: &ErrorSignals<N>, rho: f64) {
        self.record(time, signals);
        self.monitor.show_gain(JointVector::repeat(rho));
    }

    /// The state of a law that adapts a scalar ρ: ρ in entry 0 of the adaptive gain, and
    /// the layer ceiling.
    pub fn snapshot_with_rho(&self, rho: f64) -> ControllerSnapshot<N> {
        let mut adaptive_gain = JointVector::zeros();
        adaptive_gain[0] = rho;
        ControllerSnapshot {
            layer_ceiling: self.layer_ceiling,
            ..self.monitor.snapshot_with_gain(adaptive_gain)
        }
    }

    /// Puts back what [`Self::snapshot_with_rho`] saved but ρ (the law's own).
    pub fn restore_adaptive(&mut self, snapshot: &ControllerSnapshot<N>) {
        self.layer_ceiling = snapshot.layer_ceiling;
        self.monitor.restore(snapshot);
    }

    /// Back to before the first step: no V̇ history, no layer ceiling.
    pub fn reset_adaptive(&mut self) {
        self.layer_ceiling = f64::INFINITY;
        self.monitor.reset();
    }
}

/// The law's entry in the registry of `src/control/mod.rs` (`laws!`): its FMU name,
/// its one-line description with the thesis' equations, its gains and its constructor.
pub struct Spec;

impl super::LawSpec for Spec {
    const NAME: &'static str = "rfbl";
    const DESCRIPTION: &'static str = "robust feedback linearization, eq. 4.11-4.33";
    type Gains<const N: usize> = RfblGains<N>;
    type Controller<const N: usize> = Rfbl<N>;

    fn new<const N: usize>(nominal: Arm<N>, gains: RfblGains<N>) -> Result<Rfbl<N>, GainError> {
        Rfbl::new(nominal, gains)
    }
}

pub struct Rfbl<const N: usize> {
    core: RobustFblCore<N>,
}

impl<const N: usize> Rfbl<N> {
    pub fn new(nominal: Arm<N>, gains: RfblGains<N>) -> Result<Self, GainError> {
        Ok(Self {
            core: RobustFblCore::new(nominal, gains)?,
        })
    }

    /// The solution Q of eq. 4.17 (2N×2N).
    pub fn lyapunov_q(&self) -> DMatrix<f64> {
        self.core.lyapunov_q()
    }

    fn rho(&self, signals: &ErrorSignals<N>) -> f64 {
        if self.core.gains.rho_from_bound {
            self.core.rho_from_bound(signals.xi_norm)
        } else {
            self.core.gains.rho
        }
    }
}

impl<const N: usize> Controller<N> for Rfbl<N> {
    fn name(&self) -> &'static str {
        "rfbl"
    }

    fn torque(&mut self, input: &ControlInput<N>) -> JointVector<N> {
        let signals = self.core.signals(input);
        let rho = self.rho(&signals);
        self.core.torque(input, &signals, rho)
    }

    fn advance(&mut self, input: &ControlInput<N>, _step: f64) {
        // No adaptive state: only the point of the V̇ difference.
        let signals = self.core.signals(input);
        self.core.record(input.time, &signals);
    }

    fn diagnostics(&self) -> Diagnostics<N> {
        self.core.monitor.diagnostics()
    }

    fn reset(&mut self) {
        self.core.monitor.reset();
    }

    fn snapshot(&self) -> ControllerSnapshot<N> {
        self.core.monitor.snapshot()
    }

    fn restore(&mut self, snapshot: &ControllerSnapshot<N>) {
        self.core.monitor.restore(snapshot);
    }

    fn sampled_loop(&mut self, input: &ControlInput<N>, step: f64) -> Option<SampledLoop> {
        let rho = self.rho(&self.core.signals(input));
        self.core.sampled_loop(rho, step)
    }
}
