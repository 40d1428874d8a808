//! Small pieces every law shares: the nominal model, sign/sat, the V̇ estimate, and the
//! checks run on gains at construction.

use crate::dynamics::{Arm, JointMatrix, JointVector, Workspace};

use super::params::GainError;
use super::{ControllerSnapshot, Diagnostics};

/// The controller's own copy of the nominal arm (D̂, n̂) and its scratch space.
#[derive(Clone, Debug)]
pub(crate) struct NominalModel<const N: usize> {
    pub arm: Arm<N>,
    workspace: Workspace<N>,
}

impl<const N: usize> NominalModel<N> {
    pub fn new(arm: Arm<N>) -> Result<Self, GainError> {
        arm.check()
            .map_err(|reason| GainError(format!("nominal arm: {reason}")))?;
        Ok(Self {
            arm,
            workspace: Workspace::new(),
        })
    }

    /// D̂(q) a + n̂(q, q̇), in one RNEA pass (no mass matrix needed: RNEA with q̈ = a is
    /// exactly D̂(q) a + n̂(q, q̇), friction included).
    pub fn computed_torque(&mut self, q: &JointVector<N>, qd: &JointVector<N>, a: &JointVector<N>) -> JointVector<N> {
        self.arm.inverse_dynamics(q, qd, a, &mut self.workspace)
    }

    /// D̂(q).
    pub fn mass_matrix(&mut self, q: &JointVector<N>) -> JointMatrix<N> {
        self.arm.mass_matrix(q, &mut self.workspace)
    }

    /// n̂(q, q̇) = Ĉ q̇ + F̂ q̇ + ĝ.
    pub fn nonlinear_effects(&mut self, q: &JointVector<N>, qd: &JointVector<N>) -> JointVector<N> {
        self.arm.nonlinear_effects(q, qd, &mut self.workspace)
    }
}

/// sign(x) with sign(0) = 0, so that zero errors give zero switching action.
pub(crate) fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// sat(x) of eq. 4.42 with boundary-layer width `epsilon`; `epsilon = 0` is the sign law.
pub(crate) fn sat(x: f64, epsilon: f64) -> f64 {
    if epsilon > 0.0 {
        (x / epsilon).clamp(-1.0, 1.0)
    } else {
        sign(x)
    }
}

/// Component-wise [`sat`].
pub(crate) fn sat_vector<const N: usize>(s: &JointVector<N>, epsilon: f64) -> JointVector<N> {
    s.map(|x| sat(x, epsilon))
}

/// The shortest interval a backward difference is taken over. A master may hand out a
/// communication step of 1e-13 s (a remainder of its time arithmetic); a difference over it
/// divides the rounding of V by 1e-13. Over shorter steps the previous anchor is kept, so
/// the estimate spans at least this long; at the steps of any ordinary master (≥ 1 µs) it
/// changes nothing.
pub(crate) const MIN_RATE_INTERVAL: f64 = 1e-6;

/// Whether a point at `time` replaces the anchor recorded at `anchor`: yes when there is
/// none, when it is at least [`MIN_RATE_INTERVAL`] old, or when it lies ahead of `time`.
pub(crate) fn is_new_anchor(anchor: Option<f64>, time: f64) -> bool {
    anchor.is_none_or(|t0| !(0.0..MIN_RATE_INTERVAL).contains(&(time - t0)))
}

/// The V̇ estimate of every law: the backward difference of V between successive
/// communication points, `V̇(t_k) ≈ (V(t_k) − V(t_{k−1})) / (t_k − t_{k−1})`.
///
/// Why a difference and not eq. 4.18: V̇ = −ξᵀPξ + 2zᵀ(η − w) needs η, i.e. the true q̈,
/// which a controller does not measure; the part it can evaluate, −ξᵀPξ − 2zᵀw, is
/// negative by construction and would never let ρ grow. V itself is a function of the
/// measured error only, so its difference quotient is the exact mean rate of V over the
/// last step, uncertainty included, at the price of one step of delay (1 ms by default).
/// `torque` reads the estimate without changing it; `advance` records the new point.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct BackwardDifference {
    /// (time, V, ξᵀPξ or any companion value) at the last recorded point.
    last: Option<(f64, f64, f64)>,
    /// The last rate, returned again when time has not advanced since the record.
    last_rate: f64,
}

impl BackwardDifference {
    /// (V̇ estimate, companion value at the previous point) at `time` for the value `value`.
    pub fn rate(&self, time: f64, value: f64) -> (f64, Option<f64>) {
        match self.last {
            Some((t0, v0, c0)) if time > t0 => ((value - v0) / (time - t0), Some(c0)),
            Some((_, _, c0)) => (self.last_rate, Some(c0)),
            None => (0.0, None),
        }
    }

    /// Stores this estimator's state in `snapshot`.
    pub fn save<const N: usize>(&self, snapshot: &mut ControllerSnapshot<N>) {
        snapshot.rate_point = self.last;
        snapshot.last_rate = self.last_rate;
    }

    /// The estimator a snapshot describes.
    pub fn restored<const N: usize>(snapshot: &ControllerSnapshot<N>) -> Self {
        Self {
            last: snapshot.rate_point,
            last_rate: snapshot.last_rate,
        }
    }

    /// Records the point `(time, value)`; the point stays the anchor of later differences
    /// unless the anchor is younger than [`MIN_RATE_INTERVAL`] (see there).
    pub fn record(&mut self, time: f64, value: f64, companion: f64) {
        self.last_rate = self.rate(time, value).0;
        if is_new_anchor(self.last.map(|(t0, ..)| t0), time) {
            self.last = Some((time, value, companion));
        }
    }
}

/// What every law with a Lyapunov function keeps besides its gains and adaptive ρ: the V̇
/// estimator and the diagnostics of the last `torque`. One place for the reset, snapshot
/// and restore that the robust and sliding laws would otherwise each write out.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct LyapunovMonitor<const N: usize> {
    rate: BackwardDifference,
    diagnostics: Diagnostics<N>,
}

impl<const N: usize> LyapunovMonitor<N> {
    /// Sets the diagnostics of a `torque` evaluation: V, the sliding variable (s or z) and ρ
    /// per joint (the scalar ρ shown is the largest ρ_i), with V̇ estimated at `time`.
    pub fn show(&mut self, time: f64, lyapunov: f64, sliding: JointVector<N>, rho_joint: JointVector<N>) {
        self.diagnostics = Diagnostics {
            rho: rho_joint.max(),
            rho_joint,
            lyapunov,
            lyapunov_rate: self.rate.rate(time, lyapunov).0,
            sliding,
        };
    }

    /// Shows ρ as `advance` left it, before the next `torque` refreshes the rest.
    pub fn show_gain(&mut self, rho_joint: JointVector<N>) {
        self.diagnostics.rho = rho_joint.max();
        self.diagnostics.rho_joint = rho_joint;
    }

    pub fn diagnostics(&self) -> Diagnostics<N> {
        self.diagnostics
    }

    /// See [`BackwardDifference::rate`].
    pub fn rate(&self, time: f64, lyapunov: f64) -> (f64, Option<f64>) {
        self.rate.rate(time, lyapunov)
    }

    /// Records the communication point `advance` ends on; see [`BackwardDifference::record`].
    pub fn record(&mut self, time: f64, lyapunov: f64, companion: f64) {
        self.rate.record(time, lyapunov, companion);
    }

    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// The whole state of a law without adaptive gains.
    pub fn snapshot(&self) -> ControllerSnapshot<N> {
        self.snapshot_with_gain(JointVector::zeros())
    }

    /// The state of an adaptive law: its ρ (per joint, or in entry 0 for a scalar ρ) and
    /// the V̇ estimator.
    pub fn snapshot_with_gain(&self, adaptive_gain: JointVector<N>) -> ControllerSnapshot<N> {
        let mut snapshot = ControllerSnapshot {
            adaptive_gain,
            ..Default::default()
        };
        self.rate.save(&mut snapshot);
        snapshot
    }

    /// Puts back the V̇ estimator; the diagnostics follow at the next `torque`.
    pub fn restore(&mut self, snapshot: &ControllerSnapshot<N>) {
        self.rate = BackwardDifference::restored(snapshot);
    }
}

pub(crate) fn check_finite(name: &str, value: f64) -> Result<(), GainError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(GainError(format!("{name} = {value} must be finite")))
    }
}

pub(crate) fn check_positive(name: &str, value: f64) -> Result<(), GainError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(GainError(format!("{name} = {value} must be finite and > 0")))
    }
}

pub(crate) fn check_non_negative(name: &str, value: f64) -> Result<(), GainError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(GainError(format!("{name} = {value} must be finite and >= 0")))
    }
}

pub(crate) fn check_positive_vector<const N: usize>(name: &str, values: &JointVector<N>) -> Result<(), GainError> {
    for (i, &v) in values.iter().enumerate() {
        check_positive(&format!("{name}[{}]", i + 1), v)?;
    }
    Ok(())
}

pub(crate) fn check_non_negative_vector<const N: usize>(name: &str, values: &JointVector<N>) -> Result<(), GainError> {
    for (i, &v) in values.iter().enumerate() {
        check_non_negative(&format!("{name}[{}]", i + 1), v)?;
    }
    Ok(())
}

/// Symmetric (to rounding) and positive definite (Cholesky succeeds).
pub(crate) fn check_spd<const N: usize>(name: &str, m: &JointMatrix<N>) -> Result<(), GainError> {
    if !m.iter().all(|v| v.is_finite()) {
        return Err(GainError(format!("{name} must be finite")));
    }
    if (m - m.transpose()).abs().max() > 1e-12 * (1.0 + m.abs().max()) {
        return Err(GainError(format!("{name} must be symmetric")));
    }
    if m.cholesky().is_none() {
        return Err(GainError(format!("{name} must be positive definite")));
    }
    Ok(())
}

/// `values` when it has one entry per joint, else `fallback` on every joint: per-arm
/// default tables fall back to a generic value for an arm of another size.
pub(crate) fn per_joint<const N: usize>(values: &[f64], fallback: f64) -> JointVector<N> {
    if values.len() == N {
        JointVector::from_column_slice(values)
    } else {
        JointVector::repeat(fallback)
    }
}
