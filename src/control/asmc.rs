//! Adaptive sliding mode control (ASMC): the SMC of eq. 4.36, 4.39, 4.42 with ρ per joint
//! adapted by the thesis' Lyapunov rule (the note after eq. 4.42: "the update law in
//! section 4.4.1 can be used to update ρ based on the derivative of Lyapunov function";
//! figures 5.9, 5.20, 5.31), made safe for a sampled loop (docs/control.md, "ASMC").
//!
//! s = λ e + ė,  τ = n̂ + D̂(q̈_d + λ ė) + ρ(t) ∘ sat(s/ε)
//!
//! Adaptation: eq. 4.35 applied to each joint's V_i = ½ s_i², with the ideal rate the
//! nominal reaching law gives outside the layer, V̇_id,i = −|s_i| (D̂⁻¹)_ii ρ_i:
//! ρ̇_i = +k_ρ,i if V̇_i > V̇_id,i/2,  −k_a,i if V̇_i < V̇_id,i,  0 in between.
//! V̇_i is the backward difference of V_i over the last communication step (as every
//! law's V̇, see `common::BackwardDifference`).
//! * Only outside the boundary layer (|s_i| > ε): inside it sat is linear, s_i cannot reach
//!   0 under a persistent disturbance, and any rule driven by s_i would wind ρ up without
//!   bound (what the γ|s| law did). Inside, ρ_i holds.
//! * Per-joint ceiling from the sampled loop at the actual step h: inside the layer
//!   ṡ_i ≈ −ρ_i (D⁻¹)_ii s_i/ε, held over h: s_{k+1} = (1 − ρ_i (D⁻¹)_ii h/ε) s_k.
//!   ρ_i ≤ ρ̄_i = c ε/(h (D̂⁻¹(q))_ii) with c = [`LAYER_STEP_GAIN`] = 0.5 keeps the ratio
//!   ρ_i h/(ε D_ii) at ½ on the model: a true inertia up to 2× smaller still does not
//!   alternate sign (ratio < 1), up to 4× smaller is still stable (ratio < 2). ρ̄ is
//!   evaluated at the measured q every step (allocation-free Cholesky of D̂(q)).
//!   With ε = 0 (the sign law) no ratio is finite and no ceiling applies: the sign law
//!   chatters by nature (fig. 5.8), as the chattering tests demonstrate.
//! * ρ_i ≥ 0 (a negative switching gain would push s away).
//!
//! With the inputs held over a step, the rate chosen at the start holds over the step.
//! Diagnostics: s, ρ per joint, V = ½ sᵀs, V̇ its backward difference.

use crate::dynamics::{Arm, JointVector};

use super::common::{
    LyapunovMonitor, NominalModel, check_non_negative, check_non_negative_vector, check_positive_vector, per_joint,
};
use super::gain_rule::{GainRule, LAYER_STEP_GAIN, inverse_inertia};
use super::marfbl::modified_rho_rate;
use super::params::{GainError, Gains, ParameterVisitor};
use super::smc::{constant_reaching_torque, linear_surface, sliding_lyapunov, thesis_lambda};
use super::{ControlInput, Controller, ControllerSnapshot, Diagnostics, SampledLoop};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AsmcGains<const N: usize> {
    /// λ of eq. 4.36, 1/s.
    pub lambda: JointVector<N>,
    /// ρ(0) per joint, N·m (N on prismatic joints).
    pub rho0: JointVector<N>,
    /// k_ρ of eq. 4.35 per joint, N·m/s.
    pub k_rho: JointVector<N>,
    /// k_a of eq. 4.35 per joint, N·m/s.
    pub k_a: JointVector<N>,
    /// Boundary layer ε of eq. 4.42; 0 is the sign law.
    pub epsilon: f64,
}

impl<const N: usize> Gains<N> for AsmcGains<N> {
    /// The thesis' preset: ρ₀, ε, λ for SCARA (ρ₀ = 10, ε = 3, §5.2.5) and UR10 (ρ₀ = (30,
    /// 60, 10, 10, 10, 10), ε = 7, §5.3.5); RR (not given): ρ₀ = (10, 10), ε = 1 (figure
    /// 5.9 is the RR ASMC "at small ε"). k_ρ = k_a = 10 N·m/s (not printed).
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
            k_rho: JointVector::repeat(10.0),
            k_a: JointVector::repeat(10.0),
            epsilon,
        }
    }

    /// λ = ω; ρ₀ = SMC's declared-uncertainty ρ (ASMC corrects it on line where the
    /// declaration was wrong); k_ρ = k_a = that ρ per second; ε as SMC's rule.
    fn from_rule(rule: &GainRule<N>) -> Self {
        let rho = rule.switching_effort();
        Self {
            lambda: JointVector::repeat(rule.lambda),
            rho0: rho,
            k_rho: rho,
            k_a: rho,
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
            "rho0",
            "N.m",
            "initial switching gain rho(0) (N on prismatic joints)",
            &mut self.rho0,
        );
        visitor.vector(
            "k_rho",
            "N.m/s",
            "rate of increase of rho_i, eq. 4.35 per joint (outside the boundary layer only)",
            &mut self.k_rho,
        );
        visitor.vector(
            "k_a",
            "N.m/s",
            "rate of decrease of rho_i, eq. 4.35 per joint (outside the boundary layer only)",
            &mut self.k_a,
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
    const NAME: &'static str = "asmc";
    const DESCRIPTION: &'static str = "sliding mode with per-joint adaptive rho, eq. 4.36, 4.39, 4.42";
    type Gains<const N: usize> = AsmcGains<N>;
    type Controller<const N: usize> = Asmc<N>;

    fn new<const N: usize>(nominal: Arm<N>, gains: AsmcGains<N>) -> Result<Asmc<N>, GainError> {
        Asmc::new(nominal, gains)
    }
}

pub struct Asmc<const N: usize> {
    model: NominalModel<N>,
    gains: AsmcGains<N>,
    rho: JointVector<N>,
    /// s at the last communication point, for the per-joint V̇_i.
    previous_sliding: Option<(f64, JointVector<N>)>,
    monitor: LyapunovMonitor<N>,
}

impl<const N: usize> Asmc<N> {
    pub fn new(nominal: Arm<N>, gains: AsmcGains<N>) -> Result<Self, GainError> {
        check_positive_vector("lambda", &gains.lambda)?;
        check_non_negative_vector("rho0", &gains.rho0)?;
        check_non_negative_vector("k_rho", &gains.k_rho)?;
        check_non_negative_vector("k_a", &gains.k_a)?;
        check_non_negative("epsilon", gains.epsilon)?;
        Ok(Self {
            model: NominalModel::new(nominal)?,
            rho: gains.rho0,
            gains,
            previous_sliding: None,
            monitor: LyapunovMonitor::default(),
        })
    }

    pub fn rho(&self) -> JointVector<N> {
        self.rho
    }

    /// ρ̄_i = c ε/(h (D̂⁻¹(q))_ii): the sampled-loop ceiling at step h (module docs).
    pub fn rho_ceiling(&mut self, q: &JointVector<N>, step: f64) -> JointVector<N> {
        let inverse = inverse_inertia(&self.model.mass_matrix(q));
        JointVector::from_fn(|i, _| LAYER_STEP_GAIN * self.gains.epsilon / (step * inverse[(i, i)]))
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
        let g = self.gains;
        let s = linear_surface(&g.lambda, input);
        if step > 0.0 {
            let inverse = inverse_inertia(&self.model.mass_matrix(&input.q));
            if let Some((t0, s0)) = self.previous_sliding
                && input.time > t0
            {
                let dt = input.time - t0;
                for i in 0..N {
                    if s[i].abs() <= g.epsilon {
                        continue;
                    }
                    let rate = 0.5 * (s[i] * s[i] - s0[i] * s0[i]) / dt;
                    let ideal = -s[i].abs() * inverse[(i, i)] * self.rho[i];
                    self.rho[i] += modified_rho_rate(rate, ideal, g.k_rho[i], g.k_a[i]) * step;
                }
            }
            for i in 0..N {
                let ceiling = if g.epsilon > 0.0 {
                    LAYER_STEP_GAIN * g.epsilon / (step * inverse[(i, i)])
                } else {
                    f64::INFINITY
                };
                self.rho[i] = self.rho[i].min(ceiling).max(0.0);
            }
        }
        if super::common::is_new_anchor(self.previous_sliding.map(|(t0, _)| t0), input.time) {
            self.previous_sliding = Some((input.time, s));
        }
        self.monitor.record(input.time, sliding_lyapunov(&s), 0.0);
        self.monitor.show_gain(self.rho);
    }

    fn diagnostics(&self) -> Diagnostics<N> {
        self.monitor.diagnostics()
    }

    fn reset(&mut self) {
        self.rho = self.gains.rho0;
        self.previous_sliding = None;
        self.monitor.reset();
    }

    fn snapshot(&self) -> ControllerSnapshot<N> {
        let mut snapshot = self.monitor.snapshot_with_gain(self.rho);
        snapshot.previous_sliding = self.previous_sliding;
        snapshot
    }

    fn restore(&mut self, snapshot: &ControllerSnapshot<N>) {
        self.rho = snapshot.adaptive_gain;
        self.previous_sliding = snapshot.previous_sliding;
        self.monitor.restore(snapshot);
    }

    /// Inside the layer: ṡ = −ρ (D̂⁻¹)_ii s/ε, e on the surface at λ (ρ at its ceiling
    /// gives g h = ½ by construction; a user's λ can still be too fast).
    fn sampled_loop(&mut self, input: &ControlInput<N>, step: f64) -> Option<SampledLoop> {
        let inverse = inverse_inertia(&self.model.mass_matrix(&input.q));
        let g = self.gains;
        (0..N).find_map(|i| {
            let rate = if g.epsilon > 0.0 {
                self.rho[i] * inverse[(i, i)] / g.epsilon
            } else {
                0.0
            };
            SampledLoop::check_surface("lambda", i, g.lambda[i], rate, step)
        })
    }
}
