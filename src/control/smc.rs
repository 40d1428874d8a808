//! Sliding mode control, linear surface and constant reaching law, eq. 4.36, 4.39, 4.42:
//!
//! s = λ e + ė                                                              (4.36)
//! τ = n̂(q, q̇) + D̂(q)(q̈_d + λ ė) + ρ sat(s/ε)                              (4.39, 4.42)
//!
//! Eq. 4.39 prints D̂(q) q̈ where q̈_d is meant (q̈ is not measured; with q̈_d the nominal
//! loop gives ṡ = −D̂⁻¹ ρ sat(s/ε)). λ and ρ are diagonal (per joint; a scalar ρ is every
//! entry equal, figure 5.17 vs 5.18); ρ is an effort (N·m, N on prismatic joints) as the
//! thesis' SCARA values (200 on the prismatic joint carrying the 147 N load) show. ε = 0 is
//! the pure sign law. sat is component-wise, sign(0) = 0.
//!
//! Diagnostics: s, V = ½ sᵀs, V̇ its backward difference over the last step.

use crate::dynamics::{Arm, JointVector};

use super::common::{
    LyapunovMonitor, NominalModel, check_non_negative, check_non_negative_vector, check_positive_vector, per_joint,
    sat_vector,
};
use super::gain_rule::{GainRule, inverse_inertia};
use super::params::{GainError, Gains, ParameterVisitor};
use super::{ControlInput, Controller, ControllerSnapshot, Diagnostics, SampledLoop};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmcGains<const N: usize> {
    /// λ of eq. 4.36 (diagonal), 1/s.
    pub lambda: JointVector<N>,
    /// ρ of eq. 4.39 (diagonal), N·m (N on prismatic joints).
    pub rho: JointVector<N>,
    /// Boundary layer ε of eq. 4.42 (units of s: rad/s or m/s); 0 is the sign law.
    pub epsilon: f64,
}

/// λ of the linear surface per arm: the thesis' SCARA and UR10 values (§5.2.5, §5.3.5);
/// for RR (not given) the SCARA values of the first two joints.
pub(crate) fn thesis_lambda<const N: usize>(arm_name: &str) -> JointVector<N> {
    match arm_name {
        "rr" => per_joint(&[20.0, 30.0], 20.0),
        "scara" => per_joint(&[20.0, 30.0, 50.0, 30.0], 20.0),
        "ur10" => per_joint(&[20.0, 30.0, 50.0, 30.0, 30.0, 30.0], 20.0),
        _ => JointVector::repeat(20.0),
    }
}

impl<const N: usize> Gains<N> for SmcGains<N> {
    /// SCARA: the thesis' ρ = diag(70, 30, 200, 10), ε = 3, λ (§5.2.5). RR (not given):
    /// ρ = (50, 10) N·m, about twice the largest gravity torque of joint 1 (27 N·m) and a
    /// few times joint 2's (1.8 N·m), ε = 1 (figure 5.8). UR10 (ρ not given): ρ = (100,
    /// 200, 50, 20, 20, 10) N·m, ≈ the static torques of the shoulder/elbow (119, 38 N·m at
    /// q = 0) with margin and small values on the wrist; ε = 7 as the thesis' UR10 ASMC.
    fn for_arm(arm_name: &str) -> Self {
        let (rho, epsilon) = match arm_name {
            "rr" => (per_joint(&[50.0, 10.0], 20.0), 1.0),
            "scara" => (per_joint(&[70.0, 30.0, 200.0, 10.0], 20.0), 3.0),
            "ur10" => (per_joint(&[100.0, 200.0, 50.0, 20.0, 20.0, 10.0], 20.0), 7.0),
            _ => (JointVector::repeat(20.0), 1.0),
        };
        Self {
            lambda: thesis_lambda(arm_name),
            rho,
            epsilon,
        }
    }

    /// λ = ω; ρ_i = φ_i/(1 − m) from the declared uncertainty; ε so that the layer's
    /// fastest mode has g h = ½ (docs/control.md).
    fn from_rule(rule: &GainRule<N>) -> Self {
        let rho = rule.switching_effort();
        Self {
            lambda: JointVector::repeat(rule.lambda),
            rho,
            epsilon: rule.switching_layer(&rho),
        }
    }

    fn visit(&mut self, visitor: &mut ParameterVisitor<'_>) {
        visitor.vector(
            "lambda",
            "1/s",
            "sliding surface slope lambda (diagonal), eq. 4.36",
            &mut self.lambda,
        );
        visitor.vector(
            "rho",
            "N.m",
            "switching gain rho (diagonal; N on prismatic joints), eq. 4.39",
            &mut self.rho,
        );
        visitor.scalar(
            "epsilon",
            "",
            "boundary layer of sat, eq. 4.42 (units of s); 0 = sign law",
            &mut self.epsilon,
        );
    }
}

/// s = λ e + ė (eq. 4.36), shared with SMC-ERL and ASMC.
pub(crate) fn linear_surface<const N: usize>(lambda: &JointVector<N>, input: &ControlInput<N>) -> JointVector<N> {
    lambda.component_mul(&input.position_error()) + input.velocity_error()
}

/// V = ½ sᵀs, the Lyapunov function of every sliding law.
pub(crate) fn sliding_lyapunov<const N: usize>(s: &JointVector<N>) -> f64 {
    0.5 * s.norm_squared()
}

/// τ = n̂ + D̂(q̈_d + λ ė) + ρ ∘ sat(s/ε) (eq. 4.39, 4.42), shared with ASMC.
pub(crate) fn constant_reaching_torque<const N: usize>(
    model: &mut NominalModel<N>,
    input: &ControlInput<N>,
    lambda: &JointVector<N>,
    s: &JointVector<N>,
    rho: &JointVector<N>,
    epsilon: f64,
) -> JointVector<N> {
    let a = input.qdd_ref + lambda.component_mul(&input.velocity_error());
    model.computed_torque(&input.q, &input.qd, &a) + rho.component_mul(&sat_vector(s, epsilon))
}

/// The law's entry in the registry of `src/control/mod.rs` (`laws!`): its FMU name,
/// its one-line description with the thesis' equations, its gains and its constructor.
pub struct Spec;

impl super::LawSpec for Spec {
    const NAME: &'static str = "smc";
    const DESCRIPTION: &'static str = "sliding mode, linear surface, constant reaching law, eq. 4.36, 4.39, 4.42";
    type Gains<const N: usize> = SmcGains<N>;
    type Controller<const N: usize> = Smc<N>;

    fn new<const N: usize>(nominal: Arm<N>, gains: SmcGains<N>) -> Result<Smc<N>, GainError> {
        Smc::new(nominal, gains)
    }
}

pub struct Smc<const N: usize> {
    model: NominalModel<N>,
    gains: SmcGains<N>,
    monitor: LyapunovMonitor<N>,
}

impl<const N: usize> Smc<N> {
    pub fn new(nominal: Arm<N>, gains: SmcGains<N>) -> Result<Self, GainError> {
        check_positive_vector("lambda", &gains.lambda)?;
        check_non_negative_vector("rho", &gains.rho)?;
        check_non_negative("epsilon", gains.epsilon)?;
        Ok(Self {
            model: NominalModel::new(nominal)?,
            gains,
            monitor: LyapunovMonitor::default(),
        })
    }
}

impl<const N: usize> Controller<N> for Smc<N> {
    fn name(&self) -> &'static str {
        "smc"
    }

    fn torque(&mut self, input: &ControlInput<N>) -> JointVector<N> {
        let g = self.gains;
        let s = linear_surface(&g.lambda, input);
        self.monitor.show(input.time, sliding_lyapunov(&s), s, g.rho);
        constant_reaching_torque(&mut self.model, input, &g.lambda, &s, &g.rho, g.epsilon)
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

    /// Inside the layer ṡ_i = −ρ_i (D̂⁻¹)_ii s_i/ε.
    fn sampled_loop(&mut self, input: &ControlInput<N>, step: f64) -> Option<SampledLoop> {
        let inverse = inverse_inertia(&self.model.mass_matrix(&input.q));
        let g = self.gains;
        (0..N).find_map(|i| {
            let rate = if g.epsilon > 0.0 {
                g.rho[i] * inverse[(i, i)] / g.epsilon
            } else {
                0.0
            };
            SampledLoop::check_surface("lambda", i, g.lambda[i], rate, step)
        })
    }
}
