//! Forward dynamics: q̈ = D(q)⁻¹ (τ − n(q, q̇)), by CRBA, RNEA and a root-free Cholesky
//! (L Λ Lᵀ) solve.

use super::model::{Arm, JointVector};
use super::workspace::Workspace;

/// Why a dynamics evaluation has no meaningful result.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DynamicsError {
    /// D(q) is not positive definite (a massless or otherwise degenerate arm).
    SingularMassMatrix,
    /// An input or the result is NaN or infinite.
    NonFinite,
}

impl std::fmt::Display for DynamicsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DynamicsError::SingularMassMatrix => write!(f, "the mass matrix D(q) is not positive definite"),
            DynamicsError::NonFinite => write!(f, "a state, effort or acceleration is not finite"),
        }
    }
}

impl std::error::Error for DynamicsError {}

impl<const N: usize> Arm<N> {
    /// The joint accelerations under efforts `tau` (friction included).
    pub fn forward_dynamics(
        &self,
        q: &JointVector<N>,
        qd: &JointVector<N>,
        tau: &JointVector<N>,
        ws: &mut Workspace<N>,
    ) -> Result<JointVector<N>, DynamicsError> {
        forward_dynamics_for_cpu(self, q, qd, tau, ws)
    }
}

compiled_for_each_cpu! {
    // Not inlined: RK4 calls it four times, and four inlined copies of the solve only
    // enlarge the code that the four stages run through.
    #[inline(never)]
    fn forward_dynamics_for_cpu<const N: usize>(
        arm: &Arm<N>,
        q: &JointVector<N>,
        qd: &JointVector<N>,
        tau: &JointVector<N>,
        ws: &mut Workspace<N>,
    ) -> Result<JointVector<N>, DynamicsError> {
        arm.update_kinematics::<false>(q, ws);
        let bias = arm.nonlinear_effects_pass(qd, ws);
        let mass_matrix = arm.crba_upper_columns(ws);
        let qdd = super::ldlt::solve_symmetric_positive_definite(&mass_matrix, &(tau - bias))?;
        if qdd.iter().all(|v| v.is_finite()) {
            Ok(qdd)
        } else {
            Err(DynamicsError::NonFinite)
        }
    }
}
