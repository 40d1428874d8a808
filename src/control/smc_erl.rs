//! Sliding mode with the linear surface and the exponential reaching law (SMC-ERL),
//! eq. 4.36, 4.38, 4.40:
//!
//! s = λ e + ė,   target ṡ = −K₁ s − K₂ sat(s/ε)                             (4.36, 4.38)
//! τ = D̂(q)(q̈_d + K₁ s + K₂ sat(s/ε) + K₃ ė) + n̂(q, q̇),  K₃ = λ           (4.40)
//!
//! Why K₃ = λ: on the nominal plant the law gives q̈ = q̈_d + K₁ s + K₂ sat + K₃ ė, so
//! ë = −K₁ s − K₂ sat − K₃ ė and ṡ = λ ė + ë = (λ − K₃) ė − K₁ s − K₂ sat(s/ε).
//! The reaching law 4.38 holds exactly iff K₃ = λ; any other K₃ leaves a term in ė that
//! the reaching law does not have. So there is no separate K₃ parameter: the K₃ ė term is
//! λ ė with the surface's λ. K₁, K₂ are diagonal (per joint) accelerations gains as the
//! thesis' vectors K₁ = [k₁₁ … k₁ₙ], K₂ = [k₂₁ … k₂ₙ]. sat per eq. 4.42 (ε = 0: sign).
//!
//! Diagnostics: s, V = ½ sᵀs, V̇ its backward difference.

use crate::dynamics::{Arm, JointVector};

use super::common::{
    LyapunovMonitor, NominalModel, check_non_negative, check_non_negative_vector, check_positive_vector, sat_vector,
};
use super::gain_rule::GainRule;
use super::params::{GainError, Gains, ParameterVisitor};
use super::smc::{linear_surface, sliding_lyapunov, thesis_lambda};
use super::{ControlInput, Controller, ControllerSnapshot, Diagnostics, SampledLoop};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmcErlGains<const N: usize> {
    /// λ of eq. 4.36 (= K₃ of 4.40), 1/s.
    pub lambda: JointVector<N>,
    /// K₁ of eq. 4.38, 1/s.
    pub k1: JointVector<N>,
    /// K₂ of eq. 4.38, rad/s² (m/s² on prismatic joints).
    pub k2: JointVector<N>,
    /// Boundary layer of sat (units of s); 0 is the sign law.
    pub epsilon: f64,
}

impl<const N: usize> Gains<N> for SmcErlGains<N> {
    /// λ as the thesis' SMC (§5.2.5, §5.3.5). K₁ = 10 1/s: s decays with a 0.1 s time
    /// constant, slower than the surface itself (λ ≥ 20), so e follows s without overshoot.
    /// K₂ = 5 rad/s²: the finite-time term, a fraction of the trajectory's peak q̈_d
    /// (2–6 rad/s²). ε = 0.5 (the first column of table 5.9) on every arm.
    fn for_arm(arm_name: &str) -> Self {
        Self {
            lambda: thesis_lambda(arm_name),
            k1: JointVector::repeat(10.0),
            k2: JointVector::repeat(5.0),
            epsilon: 0.5,
        }
    }

    /// λ = K₁ = ω; K₂_i = η_i, the declared-uncertainty acceleration bound; ε so that the
    /// layer's ṡ = −(K₁ + K₂/ε) s runs at the reaching laws' share of the sampled-limit rate
    /// ([`super::gain_rule::REACHING_LAYER_SHARE`], docs/control.md).
    fn from_rule(rule: &GainRule<N>) -> Self {
        let k2 = rule.acceleration_bound;
        Self {
            lambda: JointVector::repeat(rule.lambda),
            k1: JointVector::repeat(rule.lambda),
            k2,
            epsilon: rule.reaching_layer(rule.lambda, &k2),
        }
    }

    fn visit(&mut self, visitor: &mut ParameterVisitor<'_>) {
        visitor.vector(
            "lambda",
            "1/s",
            "surface slope lambda = K3 (diagonal), eq. 4.36, 4.40",
            &mut self.lambda,
        );
        visitor.vector(
            "k1",
            "1/s",
            "exponential reaching gain K1 (diagonal), eq. 4.38",
            &mut self.k1,
        );
        visitor.vector(
            "k2",
            "rad/s2",
            "constant reaching gain K2 (diagonal; m/s2 on prismatic joints), eq. 4.38",
            &mut self.k2,
        );
        visitor.scalar(
            "epsilon",
            "",
            "boundary layer of sat, eq. 4.42 (units of s); 0 = sign law",
            &mut self.epsilon,
        );
    }
}

/// The law's entry in the registry of `src/control/mod.rs` (`laws!`): its FMU name,
/// its one-line description with the thesis' equations, its gains and its constructor.
pub struct Spec;

impl super::LawSpec for Spec {
    const NAME: &'static str = "smc_erl";
    const DESCRIPTION: &'static str = "sliding mode, linear surface, exponential reaching law, eq. 4.36, 4.38, 4.40";
    type Gains<const N: usize> = SmcErlGains<N>;
    type Controller<const N: usize> = SmcErl<N>;

    fn new<const N: usize>(nominal: Arm<N>, gains: SmcErlGains<N>) -> Result<SmcErl<N>, GainError> {
        SmcErl::new(nominal, gains)
    }
}

pub struct SmcErl<const N: usize> {
    model: NominalModel<N>,
    gains: SmcErlGains<N>,
    monitor: LyapunovMonitor<N>,
}

impl<const N: usize> SmcErl<N> {
    pub fn new(nominal: Arm<N>, gains: SmcErlGains<N>) -> Result<Self, GainError> {
        check_positive_vector("lambda", &gains.lambda)?;
        check_non_negative_vector("k1", &gains.k1)?;
        check_non_negative_vector("k2", &gains.k2)?;
        check_non_negative("epsilon", gains.epsilon)?;
        Ok(Self {
            model: NominalModel::new(nominal)?,
            gains,
            monitor: LyapunovMonitor::default(),
        })
    }
}

impl<const N: usize> Controller<N> for SmcErl<N> {
    fn name(&self) -> &'static str {
        "smc_erl"
    }

    fn torque(&mut self, input: &ControlInput<N>) -> JointVector<N> {
        let g = self.gains;
        let s = linear_surface(&g.lambda, input);
        self.monitor
            .show(input.time, sliding_lyapunov(&s), s, JointVector::zeros());
        // Eq. 4.40 with K₃ = λ.
        let a = input.qdd_ref
            + g.k1.component_mul(&s)
            + g.k2.component_mul(&sat_vector(&s, g.epsilon))
            + g.lambda.component_mul(&input.velocity_error());
        self.model.computed_torque(&input.q, &input.qd, &a)
    }

    fn advance(&mut self, input: &ControlInput<N>, _step: f64) {
        let s = linear_surface(&self.gains.lambda, input);
        self.monitor.record(input.time, sliding_lyapunov(&s), 0.0);
    }

    fn diagnostics(&self) -> Diagnostics<N> {
        self.monitor.diagnostics()
    }

    fn reset(&mut self) {
        self.monitor.reset();
    }

    fn snapshot(&self) -> ControllerSnapshot<N> {
        self.monitor.snapshot()
    }

    fn restore(&mut self, snapshot: &ControllerSnapshot<N>) {
        self.monitor.restore(snapshot);
    }

    /// Inside the layer ṡ = −(K₁ + K₂/ε) s.
    fn sampled_loop(&mut self, _input: &ControlInput<N>, step: f64) -> Option<SampledLoop> {
        let g = self.gains;
        (0..N).find_map(|i| {
            let rate = g.k1[i] + if g.epsilon > 0.0 { g.k2[i] / g.epsilon } else { 0.0 };
            SampledLoop::check_surface("lambda", i, g.lambda[i], rate, step)
        })
    }
}
