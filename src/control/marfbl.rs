//! Robust FBL with the modified adaptive ρ (MARFBL), eq. 4.35 on top of eq. 4.11–4.33:
//!
//! ρ̇ = +k_ρ  if V̇ > V̇_id/2
//!      0    if V̇_id ≤ V̇ ≤ V̇_id/2
//!     −k_a  if V̇ < V̇_id,           V̇_id = −ξᵀPξ ≤ 0,  ρ ≥ ρ_min.
//!
//! The bands, read as printed. V̇_id is the rate V would have with no uncertainty and no
//! robust term (the first term of 4.18). It is negative, so V̇_id < V̇_id/2 < 0 and the
//! three bands are ordered and all non-empty: the middle band `V̇_id < V̇ < V̇_id/2` is the
//! interval (V̇_id, V̇_id/2) (e.g. V̇_id = −2: (−2, −1)), not an empty one. Meaning:
//! * V̇ > V̇_id/2: V decays at less than half the ideal rate (or grows): the uncertainty
//!   term 2zᵀ(η − w) of 4.18 eats more than half of the nominal dissipation → raise ρ;
//! * V̇ < V̇_id: V decays faster than even the ideal loop would: 2zᵀ(η − w) < 0 by a
//!   margin, ρ over-compensates → lower ρ (this is what stops ARFBL's drift);
//! * in between: hold. Equalities fall in the hold band; at ξ = 0 both rates are 0: hold.
//!
//! ρ(0) and the floor ρ_min are parameters (the printed law does not keep ρ ≥ 0; w with
//! ρ < 0 would push the error away, so ρ is clamped at ρ_min ≥ 0). The thesis prints k_p
//! in the first band: it is k_ρ of eq. 4.34.
//!
//! Estimates: V̇ is the backward difference of V over the last step (as ARFBL), and V̇_id
//! is taken over the same interval, −(ξ_kᵀPξ_k + ξ_{k−1}ᵀPξ_{k−1})/2 (trapezoid), so that
//! both sides of each comparison describe the same step.
//!
//! Bounds as ARFBL's: ρ ≤ `rho_max` (the declared worst case with a margin), and above the
//! sampled loop's ceiling the layer widens instead of ρ stopping there.

use crate::dynamics::{Arm, JointVector};

use super::common::check_non_negative;
use super::gain_rule::GainRule;
use super::params::{GainError, Gains, ParameterVisitor};
use super::arfbl::RHO_MAX_MARGIN;
use super::rfbl::{RfblGains, RobustFblCore};
use super::{ControlInput, Controller, ControllerSnapshot, Diagnostics, SampledLoop};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MarfblGains<const N: usize> {
    /// K_P, K_D, P (P of V̇_id too), ε, D̂ option as robust FBL; `robust.rho` is ρ(0).
    pub robust: RfblGains<N>,
    /// k_ρ of eq. 4.35, rad/s³.
    pub k_rho: f64,
    /// k_a of eq. 4.35, rad/s³.
    pub k_a: f64,
    /// Lower limit of ρ, rad/s².
    pub rho_min: f64,
    /// Upper limit of ρ, rad/s² (as ARFBL's).
    pub rho_max: f64,
}

impl<const N: usize> Gains<N> for MarfblGains<N> {
    /// As ARFBL (ρ(0) = 0, k_ρ = 5 rad/s³) with k_a = k_ρ (no preference between raising
    /// and lowering) and ρ_min = 0.
    fn for_arm(arm_name: &str) -> Self {
        let mut robust = RfblGains::for_arm(arm_name);
        robust.rho = 0.0;
        let rho_max = RHO_MAX_MARGIN * RobustFblCore::bound_at_rest(&robust);
        Self {
            robust,
            k_rho: 5.0,
            k_a: 5.0,
            rho_min: 0.0,
            rho_max,
        }
    }

    /// As ARFBL's rule, with k_a = k_ρ.
    fn from_rule(rule: &GainRule<N>) -> Self {
        let mut robust = RfblGains::from_rule(rule);
        let k_rho = robust.rho;
        robust.rho = 0.0;
        let rho_max = RHO_MAX_MARGIN * RobustFblCore::bound_at_rest(&robust);
        Self {
            robust,
            k_rho,
            k_a: k_rho,
            rho_min: 0.0,
            rho_max,
        }
    }

    fn visit(&mut self, visitor: &mut ParameterVisitor<'_>) {
        self.robust
            .visit_common(visitor, "initial robust gain rho(0), eq. 4.35");
        visitor.scalar("k_rho", "rad/s3", "rate of increase of rho, eq. 4.35", &mut self.k_rho);
        visitor.scalar("k_a", "rad/s3", "rate of decrease of rho, eq. 4.35", &mut self.k_a);
        visitor.scalar("rho_min", "rad/s2", "lower limit of rho", &mut self.rho_min);
        visitor.scalar(
            "rho_max",
            "rad/s2",
            "upper limit of rho (default: twice eq. 4.28 at xi = 0 from the declared bounds)",
            &mut self.rho_max,
        );
    }
}

/// ρ̇ of eq. 4.35 for the given rate estimates.
pub fn modified_rho_rate(lyapunov_rate: f64, ideal_rate: f64, k_rho: f64, k_a: f64) -> f64 {
    if lyapunov_rate > 0.5 * ideal_rate {
        k_rho
    } else if lyapunov_rate < ideal_rate {
        -k_a
    } else {
        0.0
    }
}

/// The law's entry in the registry of `src/control/mod.rs` (`laws!`): its FMU name,
/// its one-line description with the thesis' equations, its gains and its constructor.
pub struct Spec;

impl super::LawSpec for Spec {
    const NAME: &'static str = "marfbl";
    const DESCRIPTION: &'static str = "robust feedback linearization with modified adaptive rho, eq. 4.35";
    type Gains<const N: usize> = MarfblGains<N>;
    type Controller<const N: usize> = Marfbl<N>;

    fn new<const N: usize>(nominal: Arm<N>, gains: MarfblGains<N>) -> Result<Marfbl<N>, GainError> {
        Marfbl::new(nominal, gains)
    }
}

pub struct Marfbl<const N: usize> {
    core: RobustFblCore<N>,
    gains: MarfblGains<N>,
    rho: f64,
}

impl<const N: usize> Marfbl<N> {
    pub fn new(nominal: Arm<N>, gains: MarfblGains<N>) -> Result<Self, GainError> {
        let mut robust = gains.robust;
        robust.rho_from_bound = false;
        check_non_negative("k_rho", gains.k_rho)?;
        check_non_negative("k_a", gains.k_a)?;
        check_non_negative("rho_min", gains.rho_min)?;
        check_non_negative("rho_max", gains.rho_max)?;
        if gains.rho_max < gains.rho_min {
            return Err(GainError(format!(
                "rho_max = {} must be >= rho_min = {}",
                gains.rho_max, gains.rho_min
            )));
        }
        let core = RobustFblCore::new(nominal, robust)?;
        Ok(Self {
            rho: core.gains.rho.max(gains.rho_min),
            core,
            gains,
        })
    }

    pub fn rho(&self) -> f64 {
        self.rho
    }
}

impl<const N: usize> Controller<N> for Marfbl<N> {
    fn name(&self) -> &'static str {
        "marfbl"
    }

    fn torque(&mut self, input: &ControlInput<N>) -> JointVector<N> {
        let signals = self.core.signals(input);
        self.core.adaptive_torque(input, &signals, self.rho)
    }

    fn advance(&mut self, input: &ControlInput<N>, step: f64) {
        let signals = self.core.signals(input);
        let (lyapunov_rate, previous_dissipation) = self.core.monitor.rate(input.time, signals.lyapunov);
        if let Some(previous_dissipation) = previous_dissipation
            && step > 0.0
        {
            let ideal_rate = -0.5 * (signals.dissipation + previous_dissipation);
            let rate = modified_rho_rate(lyapunov_rate, ideal_rate, self.gains.k_rho, self.gains.k_a);
            let mut next = (self.rho + rate * step).max(self.gains.rho_min);
            if rate > 0.0 {
                // Never above ρ_max (an earlier ρ above it, e.g. a large ρ(0), is not
                // raised further).
                next = next.min(self.gains.rho_max.max(self.rho));
            }
            self.rho = next;
        }
        self.core.widen_for_step(step);
        self.core.record_adapted(input.time, &signals, self.rho);
    }

    fn diagnostics(&self) -> Diagnostics<N> {
        self.core.monitor.diagnostics()
    }

    fn reset(&mut self) {
        self.rho = self.core.gains.rho.max(self.gains.rho_min);
        self.core.reset_adaptive();
    }

    fn snapshot(&self) -> ControllerSnapshot<N> {
        self.core.snapshot_with_rho(self.rho)
    }

    fn restore(&mut self, snapshot: &ControllerSnapshot<N>) {
        self.rho = snapshot.adaptive_gain[0];
        self.core.restore_adaptive(snapshot);
    }

    /// As ARFBL's: the gain inside the layer is that of ρ up to the layer's ceiling.
    fn sampled_loop(&mut self, _input: &ControlInput<N>, step: f64) -> Option<SampledLoop> {
        self.core.adaptive_sampled_loop(self.rho, step)
    }
}
