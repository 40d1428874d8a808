//! Open-loop inverse dynamics, eq. 4.2: τ = D̂(q_d) q̈_d + n̂(q_d, q̇_d).
//!
//! The torque depends on the reference only: with exact initialisation and an exact
//! model the arm follows q_d (q̈ = q̈_d, §4.2); any initial mismatch, disturbance or model
//! error stays uncorrected. It is the baseline the feedback laws are compared against.

use crate::dynamics::{Arm, JointVector};

use super::common::NominalModel;
use super::params::{GainError, Gains, ParameterVisitor};
use super::{ControlInput, Controller, Diagnostics};

/// Inverse dynamics has no gains; the struct exists so that every law has one.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct InverseDynamicsGains<const N: usize>;

impl<const N: usize> Gains<N> for InverseDynamicsGains<N> {
    fn for_arm(_arm_name: &str) -> Self {
        Self
    }

    fn from_rule(_rule: &super::gain_rule::GainRule<N>) -> Self {
        Self
    }

    fn visit(&mut self, _visitor: &mut ParameterVisitor<'_>) {}
}

/// The law's entry in the registry of `src/control/mod.rs` (`laws!`): its FMU name,
/// its one-line description with the thesis' equations, its gains and its constructor.
pub struct Spec;

impl super::LawSpec for Spec {
    const NAME: &'static str = "inverse_dynamics";
    const DESCRIPTION: &'static str = "open-loop inverse dynamics, eq. 4.2";
    const FEEDBACK: bool = false;
    type Gains<const N: usize> = InverseDynamicsGains<N>;
    type Controller<const N: usize> = InverseDynamics<N>;

    fn new<const N: usize>(nominal: Arm<N>, gains: InverseDynamicsGains<N>) -> Result<InverseDynamics<N>, GainError> {
        InverseDynamics::new(nominal, gains)
    }
}

pub struct InverseDynamics<const N: usize> {
    model: NominalModel<N>,
}

impl<const N: usize> InverseDynamics<N> {
    pub fn new(nominal: Arm<N>, _gains: InverseDynamicsGains<N>) -> Result<Self, GainError> {
        Ok(Self {
            model: NominalModel::new(nominal)?,
        })
    }
}

impl<const N: usize> Controller<N> for InverseDynamics<N> {
    fn name(&self) -> &'static str {
        "inverse_dynamics"
    }

    fn torque(&mut self, input: &ControlInput<N>) -> JointVector<N> {
        // Eq. 4.2: one RNEA pass at the reference state.
        self.model.computed_torque(&input.q_ref, &input.qd_ref, &input.qdd_ref)
    }

    fn advance(&mut self, _input: &ControlInput<N>, _step: f64) {}

    fn diagnostics(&self) -> Diagnostics<N> {
        Diagnostics::default()
    }

    fn reset(&mut self) {}
}
