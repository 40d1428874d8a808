//! Fixed-step RK4 integration of the arm's state, and the sub-stepping a plant FMU uses
//! over one communication step (docs/conventions.md).

use super::forward::DynamicsError;
use super::model::{Arm, JointVector};
use super::workspace::Workspace;

/// Joint positions and velocities.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmState<const N: usize> {
    pub q: JointVector<N>,
    pub qd: JointVector<N>,
}

impl<const N: usize> ArmState<N> {
    pub fn new(q: JointVector<N>, qd: JointVector<N>) -> Self {
        Self { q, qd }
    }

    pub fn zeros() -> Self {
        Self {
            q: JointVector::zeros(),
            qd: JointVector::zeros(),
        }
    }

    pub fn is_finite(&self) -> bool {
        self.q.iter().chain(self.qd.iter()).all(|v| v.is_finite())
    }
}

impl<const N: usize> Arm<N> {
    /// One classical RK4 step of length `dt` from time `t`. `effort(t, state)` gives the
    /// generalized force at each stage (actuator effort plus disturbances); a held input
    /// is simply a closure that ignores its arguments.
    pub fn rk4_step<F>(
        &self,
        t: f64,
        state: &ArmState<N>,
        dt: f64,
        mut effort: F,
        ws: &mut Workspace<N>,
    ) -> Result<ArmState<N>, DynamicsError>
    where
        F: FnMut(f64, &ArmState<N>) -> JointVector<N>,
    {
        let mut derivative = |time: f64, s: &ArmState<N>| -> Result<(JointVector<N>, JointVector<N>), DynamicsError> {
            let tau = effort(time, s);
            Ok((s.qd, self.forward_dynamics(&s.q, &s.qd, &tau, ws)?))
        };
        let half = 0.5 * dt;
        let (k1q, k1v) = derivative(t, state)?;
        let s2 = ArmState::new(state.q + k1q * half, state.qd + k1v * half);
        let (k2q, k2v) = derivative(t + half, &s2)?;
        let s3 = ArmState::new(state.q + k2q * half, state.qd + k2v * half);
        let (k3q, k3v) = derivative(t + half, &s3)?;
        let s4 = ArmState::new(state.q + k3q * dt, state.qd + k3v * dt);
        let (k4q, k4v) = derivative(t + dt, &s4)?;
        let sixth = dt / 6.0;
        let next = ArmState::new(
            state.q + (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * sixth,
            state.qd + (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * sixth,
        );
        if next.is_finite() {
            Ok(next)
        } else {
            Err(DynamicsError::NonFinite)
        }
    }

    /// Integrates over `[t, t + interval]` in `ceil(interval / max_step)` equal RK4
    /// sub-steps (docs/conventions.md: a step of h is split into ceil(h / internal_step) equal
    /// sub-steps). Returns the state at the end, or the error of the first failing stage.
    pub fn integrate<F>(
        &self,
        t: f64,
        state: &ArmState<N>,
        interval: f64,
        max_step: f64,
        mut effort: F,
        ws: &mut Workspace<N>,
    ) -> Result<ArmState<N>, DynamicsError>
    where
        F: FnMut(f64, &ArmState<N>) -> JointVector<N>,
    {
        let steps = substep_count(interval, max_step);
        let dt = interval / steps as f64;
        let mut current = *state;
        for k in 0..steps {
            current = self.rk4_step(t + k as f64 * dt, &current, dt, &mut effort, ws)?;
        }
        Ok(current)
    }
}

/// `ceil(interval / max_step)`, at least 1, robust to the rounding of e.g. 1e-3 / 1e-3.
pub fn substep_count(interval: f64, max_step: f64) -> usize {
    let ratio = interval / max_step;
    let rounded = ratio.round();
    let steps = if (ratio - rounded).abs() <= 1e-9 * rounded.max(1.0) {
        rounded
    } else {
        ratio.ceil()
    };
    steps.max(1.0) as usize
}

/// Where RK4's region of absolute stability ends on the negative real axis: a decaying
/// mode e^{−λt} is integrated stably for λh ≤ 2.785 (the root of 1 − x + x²/2 − x³/6 +
/// x⁴/24 = 1 beside 0).
pub const RK4_REAL_STABILITY_LIMIT: f64 = 2.785_293_563_405_282;

/// The largest step at which RK4 integrates the viscous damping of `arm` stably at every
/// configuration of `configurations`: 2.785 / max λ(D⁻¹(q) F), F = diag(friction) (the
/// damping term of eq. 4.1 alone; the velocity-squared Coriolis terms are not stiff at the
/// speeds of a manipulator), with the smoothed Coulomb friction's slope at rest added
/// (`Arm::friction_stiffness`). λ(D⁻¹F) are those of the symmetric L⁻¹ F L⁻ᵀ, D = L Lᵀ.
/// Infinite for an undamped arm. Allocates: call it when an arm is loaded, not per step.
pub fn damping_stable_step<const N: usize>(
    arm: &Arm<N>,
    configurations: impl IntoIterator<Item = JointVector<N>>,
) -> Result<f64, DynamicsError> {
    let stiffness = arm.friction_stiffness();
    if stiffness.iter().all(|&f| f == 0.0) {
        return Ok(f64::INFINITY);
    }
    let mut ws = Workspace::new();
    let mut fastest: f64 = 0.0;
    for q in configurations {
        let mass = arm.mass_matrix(&q, &mut ws);
        let cholesky = nalgebra::Cholesky::new(nalgebra::DMatrix::from_fn(N, N, |r, c| mass[(r, c)]))
            .ok_or(DynamicsError::SingularMassMatrix)?;
        let lower = cholesky.l();
        let damping = nalgebra::DMatrix::from_fn(N, N, |r, c| if r == c { stiffness[r] } else { 0.0 });
        // L⁻¹ F L⁻ᵀ: two triangular solves.
        let left = lower
            .solve_lower_triangular(&damping)
            .ok_or(DynamicsError::SingularMassMatrix)?;
        let both = lower
            .solve_lower_triangular(&left.transpose())
            .ok_or(DynamicsError::SingularMassMatrix)?;
        let symmetric = (&both + both.transpose()) * 0.5;
        fastest = fastest.max(symmetric.symmetric_eigenvalues().max());
    }
    Ok(if fastest > 0.0 {
        RK4_REAL_STABILITY_LIMIT / fastest
    } else {
        f64::INFINITY
    })
}
