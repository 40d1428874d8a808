//! Robust FBL with adaptive ρ (ARFBL), eq. 4.34 on top of eq. 4.11–4.33:
//!
//! ρ̇ = k_ρ if V̇ > 0,  0 otherwise (V̇ ≤ 0; V̇ = 0 exactly, e.g. zero error, holds ρ).
//!
//! V̇ is the backward difference of V = ξᵀQξ over the last communication step (see
//! `common::BackwardDifference` for why not eq. 4.18: its model-known part is negative by
//! construction). ρ only grows, so it never decreases: the monotone drift §4.4.1 and
//! figure 5.6 report. In `advance` the increment k_ρ·h is applied with the inputs held,
//! i.e. the rate estimated at the start of the step holds over the step (exact for this
//! piecewise-constant law).
//!
//! ρ starts at ρ(0) = `rho0` and is bounded by `rho_max`, the declared worst case with a
//! margin (by default twice eq. 4.28 at ξ = 0 from the rule's bounds), not by the sampled
//! loop: above the loop's ceiling ρ̄ the boundary layer widens to ε ρ/ρ̄
//! (`RobustFblCore::adaptive_layer`), so the gain inside it stays what the loop carries.

use crate::dynamics::{Arm, JointVector};

use super::gain_rule::GainRule;
use super::params::{GainError, Gains, ParameterVisitor};
use super::rfbl::{RfblGains, RobustFblCore};
use super::{ControlInput, Controller, ControllerSnapshot, Diagnostics, SampledLoop};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArfblGains<const N: usize> {
    /// K_P, K_D, P, ε, D̂ option as robust FBL; `robust.rho` is ρ(0). The bound mode of
    /// 4.28 does not apply (ρ is adapted instead).
    pub robust: RfblGains<N>,
    /// k_ρ of eq. 4.34, rad/s³.
    pub k_rho: f64,
    /// The ceiling of ρ, rad/s².
    pub rho_max: f64,
}

impl<const N: usize> Gains<N> for ArfblGains<N> {
    /// RFBL's gains with ρ(0) = 0 (the law is meant to need no a-priori bound: it starts
    /// from nothing) and k_ρ = 5 rad/s³ (ρ can reach the RFBL default 10 within ~2 s of
    /// growing V, and the effective damping ρ q₄/ε stays far below the 1 kHz limit even
    /// if ρ grew for all 10 s).
    fn for_arm(arm_name: &str) -> Self {
        let mut robust = RfblGains::for_arm(arm_name);
        robust.rho = 0.0;
        let rho_max = RHO_MAX_MARGIN * RobustFblCore::bound_at_rest(&robust);
        Self {
            robust,
            k_rho: 5.0,
            rho_max,
        }
    }

    /// RFBL's rule with ρ(0) = 0 (no a-priori bound needed), k_ρ = the rule's ρ per
    /// second and ρ_max = [`RHO_MAX_MARGIN`] × eq. 4.28 at ξ = 0 from the rule's bounds.
    fn from_rule(rule: &GainRule<N>) -> Self {
        let mut robust = RfblGains::from_rule(rule);
        let k_rho = robust.rho;
        robust.rho = 0.0;
        let rho_max = RHO_MAX_MARGIN * RobustFblCore::bound_at_rest(&robust);
        Self { robust, k_rho, rho_max }
    }

    fn visit(&mut self, visitor: &mut ParameterVisitor<'_>) {
        self.robust
            .visit_common(visitor, "initial robust gain rho(0), eq. 4.34");
        visitor.scalar(
            "k_rho",
            "rad/s3",
            "growth rate k_rho of rho while Vdot > 0, eq. 4.34",
            &mut self.k_rho,
        );
        visitor.scalar(
            "rho_max",
            "rad/s2",
            "ceiling of rho (default: twice eq. 4.28 at xi = 0 from the declared bounds)",
            &mut self.rho_max,
        );
    }
}

/// ρ_max of ARFBL and MARFBL in units of eq. 4.28 at ξ = 0 from the declared bounds: the
/// declared worst case with a margin of 2.
pub const RHO_MAX_MARGIN: f64 = 2.0;

/// The law's entry in the registry of `src/control/mod.rs` (`laws!`): its FMU name,
/// its one-line description with the thesis' equations, its gains and its constructor.
pub struct Spec;

impl super::LawSpec for Spec {
    const NAME: &'static str = "arfbl";
    const DESCRIPTION: &'static str = "robust feedback linearization with adaptive rho, eq. 4.34";
    type Gains<const N: usize> = ArfblGains<N>;
    type Controller<const N: usize> = Arfbl<N>;

    fn new<const N: usize>(nominal: Arm<N>, gains: ArfblGains<N>) -> Result<Arfbl<N>, GainError> {
        Arfbl::new(nominal, gains)
    }
}

pub struct Arfbl<const N: usize> {
    core: RobustFblCore<N>,
    k_rho: f64,
    rho_max: f64,
    rho: f64,
}

impl<const N: usize> Arfbl<N> {
    pub fn new(nominal: Arm<N>, gains: ArfblGains<N>) -> Result<Self, GainError> {
        let mut robust = gains.robust;
        robust.rho_from_bound = false;
        super::common::check_non_negative("k_rho", gains.k_rho)?;
        super::common::check_non_negative("rho_max", gains.rho_max)?;
        let core = RobustFblCore::new(nominal, robust)?;
        Ok(Self {
            rho: core.gains.rho,
            core,
            k_rho: gains.k_rho,
            rho_max: gains.rho_max,
        })
    }

    pub fn rho(&self) -> f64 {
        self.rho
    }
}

impl<const N: usize> Controller<N> for Arfbl<N> {
    fn name(&self) -> &'static str {
        "arfbl"
    }

    fn torque(&mut self, input: &ControlInput<N>) -> JointVector<N> {
        let signals = self.core.signals(input);
        self.core.adaptive_torque(input, &signals, self.rho)
    }

    fn advance(&mut self, input: &ControlInput<N>, step: f64) {
        let signals = self.core.signals(input);
        let (lyapunov_rate, _) = self.core.monitor.rate(input.time, signals.lyapunov);
        // Eq. 4.34, up to ρ_max (an earlier ρ above it, e.g. a large ρ(0), is not raised).
        if lyapunov_rate > 0.0 && step > 0.0 {
            self.rho = (self.rho + self.k_rho * step).min(self.rho_max.max(self.rho));
        }
        self.core.widen_for_step(step);
        self.core.record_adapted(input.time, &signals, self.rho);
    }

    fn diagnostics(&self) -> Diagnostics<N> {
        self.core.monitor.diagnostics()
    }

    fn reset(&mut self) {
        self.rho = self.core.gains.rho;
        self.core.reset_adaptive();
    }

    fn snapshot(&self) -> ControllerSnapshot<N> {
        self.core.snapshot_with_rho(self.rho)
    }

    fn restore(&mut self, snapshot: &ControllerSnapshot<N>) {
        self.rho = snapshot.adaptive_gain[0];
        self.core.restore_adaptive(snapshot);
    }

    /// The loop inside the layer at step h: its gain is that of ρ up to the ceiling the
    /// layer was widened for.
    fn sampled_loop(&mut self, _input: &ControlInput<N>, step: f64) -> Option<SampledLoop> {
        self.core.adaptive_sampled_loop(self.rho, step)
    }
}
