//! Adaptive sliding mode control (ASMC): the SMC of eq. 4.36, 4.39, 4.42 with ρ per joint
//! adapted on line from ρ₀ (figures 5.20, 5.31; the note after eq. 4.42).
//!
//! s = λ e + ė,  τ = n̂ + D̂(q̈_d + λ ė) + ρ(t) ∘ sat(s/ε)
//! ρ̇_i = γ_i |s_i| − σ_i (ρ_i − ρ₀_i)   if |s_i| > δ_i
//! ρ̇_i =          − σ_i (ρ_i − ρ₀_i)   if |s_i| ≤ δ_i,      ρ₀_i ≤ ρ_i ≤ ρ_max
//!
//! Why this law: the thesis states none beyond "based on the Lyapunov function" and shows
//! ρ_i rising from ρ₀ and levelling off. The classical choice for that is the
//! gradient law ρ̇_i = γ_i |s_i| (from V = ½ sᵀs + Σ (ρ_i − ρ_i*)²/(2γ_i), whose rate
//! loses its ρ-error term with it): ρ_i grows while joint i is off its surface, and stops
//! once it is on it. Two standard modifications keep ρ bounded when s cannot reach 0
//! exactly (boundary layer, persistent disturbance), where the pure law would integrate
//! the residual |s| for ever:
//! * a dead zone δ: no growth for |s_i| ≤ δ_i (default δ = 0.01, far inside ε, so the
//!   layer still shrinks s by a factor ~ε/δ before adaptation stops);
//! * leakage σ (σ-modification) towards ρ₀ (default 0: ρ keeps what it learned, the
//!   levelling-off of the figures; σ > 0 lets ρ relax back when the error stays small).
//!
//! ρ is also capped at ρ_max as a guard against a mis-set γ. The alternative the note after
//! eq. 4.42 suggests, eq. 4.34 applied per joint to V_i = ½ s_i² (ρ̇_i = k if s_i ṡ_i > 0),
//! has no settling mechanism: with the coupled D̂⁻¹ of a real arm, s_i ṡ_i can change sign
//! through the other joints' motion, and every positive sample raises ρ_i for good (the
//! drift §4.4.1 reports for ARFBL); the gradient law's growth instead vanishes with |s_i|.
//!
//! With the inputs held over a step, s is constant, so `advance` integrates ρ exactly:
//! ρ₀ + (ρ − ρ₀) e^{−σh} + (growth/σ)(1 − e^{−σh}) (growth · h for σ = 0).
//! Diagnostics: s, ρ per joint, V = ½ sᵀs, V̇ its backward difference.

use crate::dynamics::{Arm, JointVector};

use super::common::{
    LyapunovMonitor, NominalModel, check_non_negative, check_non_negative_vector, check_positive_vector, per_joint,
};
use super::params::{GainError, Gains, ParameterVisitor};
use super::smc::{constant_reaching_torque, linear_surface, sliding_lyapunov, thesis_lambda};
use super::{ControlInput, Controller, ControllerSnapshot, Diagnostics};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AsmcGains<const N: usize> {
    /// λ of eq. 4.36, 1/s.
    pub lambda: JointVector<N>,
    /// ρ(0) per joint, N·m (N on prismatic joints).
    pub rho0: JointVector<N>,
    /// γ: growth of ρ_i per unit |s_i|, N·m/rad (N·s/m … per unit of s and time).
    pub gamma: JointVector<N>,
    /// δ: |s_i| at or below which ρ_i does not grow.
    pub dead_zone: JointVector<N>,
    /// σ: leakage rate towards ρ₀, 1/s.
    pub leakage: f64,
    /// Upper limit of every ρ_i.
    pub rho_max: f64,
    /// Boundary layer ε of eq. 4.42; 0 is the sign law.
    pub epsilon: f64,
}

impl<const N: usize> Gains<N> for AsmcGains<N> {
    /// The thesis' ρ₀, ε, λ for SCARA (ρ₀ = 10, ε = 3, §5.2.5) and UR10 (ρ₀ = (30, 60,
    /// 10, 10, 10, 10), ε = 7, §5.3.5); RR (not given): ρ₀ = (10, 10), ε = 1 (figure 5.9
    /// is the RR ASMC "at small ε"). γ = 100: a 0.5 rad/s surface error (the initial
    /// |s| of the thesis trajectory is 0.79 on joint 1) raises ρ by 50 N·m per second,
    /// so ρ reaches the SMC values of SCARA (30–200) within the first seconds. δ = 0.01,
    /// σ = 0, ρ_max = 1000.
    fn for_arm(arm_name: &str) -> Self {
        let (rho0, epsilon) = match arm_name {
            "rr" => (per_joint(&[10.0, 10.0], 10.0), 1.0),
            "scara" => (per_joint(&[10.0, 10.0, 10.0, 10.0], 10.0), 3.0),
            "ur10" => (per_joint(&[30.0, 60.0, 10.0, 10.0, 10.0, 10.0], 10.0), 7.0),
            _ => (JointVector::repeat(10.0), 1.0),
        };
        Self {
            lambda: thesis_lambda(arm_name),
            rho0,
            // UR10's wrist is very light (D66 ≈ 0.0018 kg·m²): with γ = 100, ρ grows until
            // ρ·h/(ε·D_ii) ≫ 2, the sampled loop (τ held for h = 1 ms) chatters and ρ sits at
            // rho_max. γ = 10 keeps that ratio near 1 (docs/thesis_tables.md, UR10 findings).
            gamma: JointVector::repeat(if arm_name == "ur10" { 10.0 } else { 100.0 }),
            dead_zone: JointVector::repeat(0.01),
            leakage: 0.0,
            rho_max: 1000.0,
            epsilon,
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
            "rho0",
            "N.m",
            "initial switching gain rho(0) (N on prismatic joints)",
            &mut self.rho0,
        );
        visitor.vector(
            "gamma",
            "",
            "adaptation gain: drho_i/dt = gamma_i |s_i| outside the dead zone",
            &mut self.gamma,
        );
        visitor.vector(
            "dead_zone",
            "",
            "|s_i| at or below which rho_i does not grow",
            &mut self.dead_zone,
        );
        visitor.scalar(
            "leakage",
            "1/s",
            "leakage sigma of rho towards rho0 (0 = none)",
            &mut self.leakage,
        );
        visitor.scalar("rho_max", "N.m", "upper limit of every rho_i", &mut self.rho_max);
        visitor.scalar(
            "epsilon",
            "",
            "boundary layer of sat, eq. 4.42 (units of s); 0 = sign law",
            &mut self.epsilon,
        );
    }
}

pub struct Asmc<const N: usize> {
    model: NominalModel<N>,
    gains: AsmcGains<N>,
    rho: JointVector<N>,
    monitor: LyapunovMonitor<N>,
}

impl<const N: usize> Asmc<N> {
    pub fn new(nominal: Arm<N>, gains: AsmcGains<N>) -> Result<Self, GainError> {
        check_positive_vector("lambda", &gains.lambda)?;
        check_non_negative_vector("rho0", &gains.rho0)?;
        check_non_negative_vector("gamma", &gains.gamma)?;
        check_non_negative_vector("dead_zone", &gains.dead_zone)?;
        check_non_negative("leakage", gains.leakage)?;
        check_non_negative("epsilon", gains.epsilon)?;
        if !(gains.rho_max.is_finite() && gains.rho_max >= gains.rho0.max()) {
            return Err(GainError(format!(
                "rho_max = {} must be finite and >= every rho0",
                gains.rho_max
            )));
        }
        Ok(Self {
            model: NominalModel::new(nominal)?,
            rho: gains.rho0,
            gains,
            monitor: LyapunovMonitor::default(),
        })
    }

    pub fn rho(&self) -> JointVector<N> {
        self.rho
    }
}

impl<const N: usize> Controller<N> for Asmc<N> {
    fn name(&self) -> &'static str {
        "asmc"
    }

    fn torque(&mut self, input: &ControlInput<N>) -> JointVector<N> {
        let g = self.gains;
        let s = linear_surface(&g.lambda, input);
        self.monitor.show(input.time, sliding_lyapunov(&s), s, self.rho);
        constant_reaching_torque(&mut self.model, input, &g.lambda, &s, &self.rho, g.epsilon)
    }

    fn advance(&mut self, input: &ControlInput<N>, step: f64) {
        let g = &self.gains;
        let s = linear_surface(&g.lambda, input);
        if step > 0.0 {
            let decay = libm::exp(-g.leakage * step);
            for i in 0..N {
                let growth = if s[i].abs() > g.dead_zone[i] {
                    g.gamma[i] * s[i].abs()
                } else {
                    0.0
                };
                let increment = if g.leakage > 0.0 {
                    growth / g.leakage * (1.0 - decay)
                } else {
                    growth * step
                };
                let next = g.rho0[i] + (self.rho[i] - g.rho0[i]) * decay + increment;
                self.rho[i] = next.clamp(g.rho0[i], g.rho_max);
            }
        }
        self.monitor.record(input.time, sliding_lyapunov(&s), 0.0);
        self.monitor.show_gain(self.rho);
    }

    fn diagnostics(&self) -> Diagnostics<N> {
        self.monitor.diagnostics()
    }

    fn reset(&mut self) {
        self.rho = self.gains.rho0;
        self.monitor.reset();
    }

    fn snapshot(&self) -> ControllerSnapshot<N> {
        self.monitor.snapshot_with_gain(self.rho)
    }

    fn restore(&mut self, snapshot: &ControllerSnapshot<N>) {
        self.rho = snapshot.adaptive_gain;
        self.monitor.restore(snapshot);
    }
}
