//! Feedback linearization (computed torque), eq. 4.4–4.5 with the outer loop 4.9:
//!
//! τ = D̂(q) a + n̂(q, q̇),  a = q̈_d + K_D ė + K_P e,  e = q_d − q.
//!
//! Eq. 4.4 prints D(q_d) and n(q_d, q̇_d), and its `a` prints q̈ for q̈_d. Evaluated at the
//! reference, the model terms do not cancel the arm's own nonlinearity at the measured
//! state, so the closed loop is not the linear 4.3 (ë + K_d ė + K_p e = 0) unless q = q_d
//! already; the derivation the thesis gives right after (eq. 4.5–4.10: u = D̂(q) a +
//! n̂(q, q̇), "q̈ = a − η") uses the measured state, and that is the usual computed torque.
//! With D̂ = D and n̂ = n it gives exactly ë + K_D ė + K_P e = 0, hence η = 0 in 4.10.
//! We therefore evaluate the model at the measured (q, q̇).

use crate::dynamics::{Arm, JointMatrix, JointVector};

use super::common::{NominalModel, check_spd, per_joint};
use super::gain_rule::GainRule;
use super::params::{GainError, Gains, ParameterVisitor};
use super::{ControlInput, Controller, Diagnostics, SampledLoop};

/// K_P and K_D of eq. 4.9 (symmetric positive definite).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FblGains<const N: usize> {
    pub kp: JointMatrix<N>,
    pub kd: JointMatrix<N>,
}

impl<const N: usize> FblGains<N> {
    pub fn diagonal(kp: f64, kd: f64) -> Self {
        Self {
            kp: JointMatrix::identity() * kp,
            kd: JointMatrix::identity() * kd,
        }
    }

    /// The thesis' gains: RR K_p = 120 I, K_d = 15 I (§5.1.3); SCARA and UR10
    /// K_p = 1000 I, K_d = 100 I (§5.2.3, §5.3.3). Another arm gets the SCARA/UR10 gains
    /// (ω_n ≈ 31.6 rad/s, ζ ≈ 1.58: overdamped, well inside the 1 kHz sampling).
    pub fn thesis(arm_name: &str) -> Self {
        let (kp, kd) = match arm_name {
            "rr" => (120.0, 15.0),
            _ => (1000.0, 100.0),
        };
        Self {
            kp: JointMatrix::from_diagonal(&per_joint(&[], kp)),
            kd: JointMatrix::from_diagonal(&per_joint(&[], kd)),
        }
    }

    pub fn check(&self) -> Result<(), GainError> {
        check_spd("kp", &self.kp)?;
        check_spd("kd", &self.kd)
    }

    /// a = q̈_d + K_D ė + K_P e (eq. 4.9).
    pub fn outer_loop(&self, input: &ControlInput<N>) -> JointVector<N> {
        input.qdd_ref + self.kd * input.velocity_error() + self.kp * input.position_error()
    }

    pub(crate) fn visit_pd(&mut self, visitor: &mut ParameterVisitor<'_>) {
        visitor.diagonal("kp", "1/s2", "proportional gain K_P (diagonal), eq. 4.9", &mut self.kp);
        visitor.diagonal("kd", "1/s", "derivative gain K_D (diagonal), eq. 4.9", &mut self.kd);
    }
}

impl<const N: usize> Gains<N> for FblGains<N> {
    fn for_arm(arm_name: &str) -> Self {
        Self::thesis(arm_name)
    }

    /// K_P = ω² I, K_D = 2ζω I.
    fn from_rule(rule: &GainRule<N>) -> Self {
        Self::diagonal(rule.kp, rule.kd)
    }

    fn visit(&mut self, visitor: &mut ParameterVisitor<'_>) {
        self.visit_pd(visitor);
    }
}

/// The law's entry in the registry of `src/control/mod.rs` (`laws!`): its FMU name,
/// its one-line description with the thesis' equations, its gains and its constructor.
pub struct Spec;

impl super::LawSpec for Spec {
    const NAME: &'static str = "fbl";
    const DESCRIPTION: &'static str = "feedback linearization (computed torque), eq. 4.4-4.5, 4.9";
    type Gains<const N: usize> = FblGains<N>;
    type Controller<const N: usize> = Fbl<N>;

    fn new<const N: usize>(nominal: Arm<N>, gains: FblGains<N>) -> Result<Fbl<N>, GainError> {
        Fbl::new(nominal, gains)
    }
}

pub struct Fbl<const N: usize> {
    model: NominalModel<N>,
    gains: FblGains<N>,
}

impl<const N: usize> Fbl<N> {
    pub fn new(nominal: Arm<N>, gains: FblGains<N>) -> Result<Self, GainError> {
        gains.check()?;
        Ok(Self {
            model: NominalModel::new(nominal)?,
            gains,
        })
    }

    pub fn gains(&self) -> &FblGains<N> {
        &self.gains
    }
}

impl<const N: usize> Controller<N> for Fbl<N> {
    fn name(&self) -> &'static str {
        "fbl"
    }

    fn torque(&mut self, input: &ControlInput<N>) -> JointVector<N> {
        let a = self.gains.outer_loop(input);
        // Eq. 4.5: D̂(q) a + n̂(q, q̇) in one RNEA pass.
        self.model.computed_torque(&input.q, &input.qd, &a)
    }

    fn advance(&mut self, _input: &ControlInput<N>, _step: f64) {}

    fn diagnostics(&self) -> Diagnostics<N> {
        Diagnostics::default()
    }

    fn reset(&mut self) {}

    fn sampled_loop(&mut self, _input: &ControlInput<N>, step: f64) -> Option<SampledLoop> {
        self.gains.sampled_loop(step)
    }
}

impl<const N: usize> FblGains<N> {
    /// The decoupled PD loop of each joint (diagonal of K_P, K_D) at step h.
    pub fn sampled_loop(&self, step: f64) -> Option<SampledLoop> {
        (0..N).find_map(|i| SampledLoop::check_pd(i, self.kp[(i, i)], self.kd[(i, i)], step))
    }
}
