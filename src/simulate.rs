//! The native closed-loop simulator: the oracle that FMU co-simulations must reproduce.
//!
//! Semantics (docs/interface.md), for communication points t_k = k·h, k = 0, 1, …, n with
//! n = T / h (an integer):
//!
//! 1. read the plant outputs q(t_k), q̇(t_k) and the trajectory outputs q_d, q̇_d, q̈_d at t_k;
//! 2. τ_k = controller.torque(input_k) (direct feedthrough, no state change);
//! 3. record the sample k (time, q, q̇, q_d, τ_k, diagnostics);
//! 4. if k < n: the plant integrates [t_k, t_k + h] with τ_k held and d(t) evaluated at
//!    the RK4 stage times, in ceil(h / internal_step) equal RK4 sub-steps
//!    ([`PlantModel::advance`]); then controller.advance(input_k, h).
//!
//! t_k is computed as `k as f64 * h` (never accumulated), so a master that does the
//! same hits the same times bit for bit. The trajectory and the controller are evaluated
//! at the time an FMU reaches after `doStep(t_{k-1}, h)`, that is `t_{k-1} + h` (equal to
//! t_k up to the last bit), so FMU runs reproduce this loop exactly. The controller's advance happens after the plant
//! step; both see only the held inputs, so the order does not change any number.
//!
//! Metrics over the n + 1 communication points, t = 0 and t = T included (docs/conventions.md):
//! e_k = q_d(t_k) − q(t_k); RMSE per joint `sqrt(mean_k e_ki²)`, aggregate
//! `sqrt(mean_k mean_i e_ki²)`; max |τ| per joint and overall; chattering = mean |Δτ|
//! over the n steps, Δτ_k = τ_k − τ_{k−1}, per joint and aggregate (mean over joints).
//! Sums run in increasing k, so a reimplementation that sums in the same order gets the
//! same bits.

use crate::control::{ControlInput, Controller, Diagnostics};
use crate::dynamics::{ArmState, DynamicsError, JointVector, Workspace};
use crate::imperfection::{DelayLine, Imperfections, NoiseRng, saturate};
use crate::trajectory::Trajectory;
use crate::uncertainty::PlantModel;

/// How one closed-loop run is set up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimulationConfig {
    /// Final time T, s (docs/conventions.md default 10 s).
    pub duration: f64,
    /// Communication step h, s (default 1 ms).
    pub step: f64,
    /// Largest plant RK4 sub-step, s (default 1 ms).
    pub internal_step: f64,
    /// |q_i| or |q̇_i| above this ends the run as diverged (default 1e6).
    pub divergence_limit: f64,
    /// Keep the full history (`false` keeps only the metrics: no allocation at all).
    pub record_history: bool,
}

impl Default for SimulationConfig {
    fn default() -> Self {
        Self {
            duration: 10.0,
            step: 1e-3,
            internal_step: 1e-3,
            divergence_limit: 1e6,
            record_history: true,
        }
    }
}

impl SimulationConfig {
    /// n = T / h, which must be a positive integer (to 1e-9 relative).
    pub fn step_count(&self) -> Result<usize, SimulationError> {
        let valid = self.duration.is_finite()
            && self.step.is_finite()
            && self.internal_step.is_finite()
            && self.duration > 0.0
            && self.step > 0.0
            && self.internal_step > 0.0
            && self.divergence_limit > 0.0;
        if !valid {
            return Err(SimulationError::InvalidConfig(
                "duration, step, internal_step and divergence_limit must be finite and > 0",
            ));
        }
        let ratio = self.duration / self.step;
        let rounded = ratio.round();
        if (ratio - rounded).abs() > 1e-9 * rounded.max(1.0) || rounded < 1.0 {
            return Err(SimulationError::InvalidConfig(
                "duration must be an integer multiple of step",
            ));
        }
        Ok(rounded as usize)
    }
}

/// Why a run ended without a result.
#[derive(Clone, Debug, PartialEq)]
pub enum SimulationError {
    InvalidConfig(&'static str),
    /// The plant integration failed on the step that starts at `time`.
    Diverged {
        time: f64,
        cause: DynamicsError,
    },
    /// The state left the divergence limit at `time` (finite but unbounded growth).
    StateOutOfBounds {
        time: f64,
        limit: f64,
    },
    /// The controller returned a non-finite torque at `time`.
    NonFiniteTorque {
        time: f64,
    },
}

impl std::fmt::Display for SimulationError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::InvalidConfig(why) => write!(f, "invalid simulation configuration: {why}"),
            Self::Diverged { time, cause } => write!(f, "the closed loop diverged at t = {time} s: {cause}"),
            Self::StateOutOfBounds { time, limit } => {
                write!(
                    f,
                    "the closed loop diverged at t = {time} s: |q| or |qd| exceeded {limit}"
                )
            }
            Self::NonFiniteTorque { time } => write!(f, "the controller returned a non-finite torque at t = {time} s"),
        }
    }
}

impl std::error::Error for SimulationError {}

/// The recorded signals, one entry per communication point (n + 1 of them).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct History<const N: usize> {
    pub time: Vec<f64>,
    pub q: Vec<JointVector<N>>,
    pub qd: Vec<JointVector<N>>,
    pub q_ref: Vec<JointVector<N>>,
    pub tau: Vec<JointVector<N>>,
    /// ρ (scalar) from the diagnostics after `torque` at t_k.
    pub rho: Vec<f64>,
    /// ρ per joint.
    pub rho_joint: Vec<JointVector<N>>,
    /// V.
    pub lyapunov: Vec<f64>,
    /// V̇ as the law estimates it.
    pub lyapunov_rate: Vec<f64>,
}

impl<const N: usize> History<N> {
    pub fn with_capacity(samples: usize) -> Self {
        Self {
            time: Vec::with_capacity(samples),
            q: Vec::with_capacity(samples),
            qd: Vec::with_capacity(samples),
            q_ref: Vec::with_capacity(samples),
            tau: Vec::with_capacity(samples),
            rho: Vec::with_capacity(samples),
            rho_joint: Vec::with_capacity(samples),
            lyapunov: Vec::with_capacity(samples),
            lyapunov_rate: Vec::with_capacity(samples),
        }
    }

    fn push(
        &mut self,
        time: f64,
        state: &ArmState<N>,
        q_ref: &JointVector<N>,
        tau: &JointVector<N>,
        diagnostics: &Diagnostics<N>,
    ) {
        self.time.push(time);
        self.q.push(state.q);
        self.qd.push(state.qd);
        self.q_ref.push(*q_ref);
        self.tau.push(*tau);
        self.rho.push(diagnostics.rho);
        self.rho_joint.push(diagnostics.rho_joint);
        self.lyapunov.push(diagnostics.lyapunov);
        self.lyapunov_rate.push(diagnostics.lyapunov_rate);
    }

    pub fn len(&self) -> usize {
        self.time.len()
    }

    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// The metrics recomputed from the recorded samples (same order, same bits as the
    /// simulator's running metrics).
    pub fn metrics(&self) -> Metrics<N> {
        let mut accumulator = MetricsAccumulator::new();
        for k in 0..self.len() {
            accumulator.push(&(self.q_ref[k] - self.q[k]), &self.tau[k]);
        }
        accumulator.finish()
    }
}

/// Tracking and effort metrics of one run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Metrics<const N: usize> {
    /// Number of communication points used (n + 1).
    pub samples: usize,
    /// sqrt(mean_k e_ki²) per joint.
    pub rmse_joint: JointVector<N>,
    /// sqrt(mean_k mean_i e_ki²): the tables' number.
    pub rmse: f64,
    /// max_k |τ_ki| per joint.
    pub max_abs_tau_joint: JointVector<N>,
    /// max over joints of `max_abs_tau_joint`.
    pub max_abs_tau: f64,
    /// mean_k |τ_ki − τ_(k−1)i| per joint (zero for a single sample).
    pub chattering_joint: JointVector<N>,
    /// mean over joints of `chattering_joint`.
    pub chattering: f64,
}

/// Running sums of the metrics; `push` one sample per communication point in order.
#[derive(Clone, Copy, Debug)]
pub struct MetricsAccumulator<const N: usize> {
    samples: usize,
    squared_error: JointVector<N>,
    max_abs_tau: JointVector<N>,
    absolute_change: JointVector<N>,
    previous_tau: Option<JointVector<N>>,
}

impl<const N: usize> Default for MetricsAccumulator<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> MetricsAccumulator<N> {
    pub fn new() -> Self {
        Self {
            samples: 0,
            squared_error: JointVector::zeros(),
            max_abs_tau: JointVector::zeros(),
            absolute_change: JointVector::zeros(),
            previous_tau: None,
        }
    }

    /// Adds the sample with tracking error e = q_d − q and torque τ.
    pub fn push(&mut self, error: &JointVector<N>, tau: &JointVector<N>) {
        self.samples += 1;
        for i in 0..N {
            self.squared_error[i] += error[i] * error[i];
            self.max_abs_tau[i] = self.max_abs_tau[i].max(tau[i].abs());
        }
        if let Some(previous) = self.previous_tau {
            for i in 0..N {
                self.absolute_change[i] += (tau[i] - previous[i]).abs();
            }
        }
        self.previous_tau = Some(*tau);
    }

    pub fn finish(&self) -> Metrics<N> {
        let samples = self.samples.max(1) as f64;
        let steps = self.samples.saturating_sub(1).max(1) as f64;
        let rmse_joint = self.squared_error.map(|s| (s / samples).sqrt());
        let mean_square: f64 = self.squared_error.iter().map(|s| s / samples).sum::<f64>() / N as f64;
        let chattering_joint = self.absolute_change / steps;
        Metrics {
            samples: self.samples,
            rmse_joint,
            rmse: mean_square.sqrt(),
            max_abs_tau_joint: self.max_abs_tau,
            max_abs_tau: self.max_abs_tau.max(),
            chattering_joint,
            chattering: chattering_joint.sum() / N as f64,
        }
    }
}

/// A finished run.
#[derive(Clone, Debug, PartialEq)]
pub struct SimulationResult<const N: usize> {
    pub metrics: Metrics<N>,
    /// Empty unless `record_history`.
    pub history: History<N>,
    /// The plant state at T.
    pub final_state: ArmState<N>,
    /// The controller's diagnostics at T.
    pub final_diagnostics: Diagnostics<N>,
}

/// Runs the closed loop plant ← controller ← trajectory from `initial` at t = 0 (see the
/// module documentation for the exact semantics). The controller is used as given (call
/// `reset` first to rerun it). Allocates only the history, once, before the loop.
pub fn simulate<const N: usize, C>(
    plant: &PlantModel<N>,
    controller: &mut C,
    trajectory: &Trajectory<N>,
    initial: ArmState<N>,
    config: &SimulationConfig,
) -> Result<SimulationResult<N>, SimulationError>
where
    C: Controller<N> + ?Sized,
{
    simulate_imperfect(plant, &Imperfections::none(), controller, trajectory, initial, config)
}

/// [`simulate`] with actuator saturation, measurement noise and delay
/// ([`crate::imperfection`]); the plant FMUs' `torque_limit[i]`, `noise_*` and the
/// controller FMUs' `delay_steps` do the same (docs/interface.md, reproduced bit for bit by
/// tests/fmu_imperfection.rs). At point k: the plant's outputs are the
/// state plus the noise of point k (drawn at point k, in increasing k); the controller sees
/// those outputs of point max(k − d, 0) with the reference of point k; the error in the
/// metrics is q_d(t_k) − q(t_k) of the true (noise-free) state; the recorded τ is the
/// commanded one; the plant integrates with τ clamped to the limits. With
/// [`Imperfections::none`] this is [`simulate`] bit for bit (no draws, no clamping, no
/// delay line). Allocates the history and a delay line of d + 1 samples, once.
pub fn simulate_imperfect<const N: usize, C>(
    plant: &PlantModel<N>,
    imperfections: &Imperfections<N>,
    controller: &mut C,
    trajectory: &Trajectory<N>,
    initial: ArmState<N>,
    config: &SimulationConfig,
) -> Result<SimulationResult<N>, SimulationError>
where
    C: Controller<N> + ?Sized,
{
    imperfections
        .check()
        .map_err(|_| SimulationError::InvalidConfig("invalid torque limit, noise or delay"))?;
    let steps = config.step_count()?;
    let noisy = imperfections.has_noise();
    let mut noise = NoiseRng::new(imperfections.noise_seed);
    let mut delay_line = (imperfections.delay_steps > 0).then(|| {
        DelayLine::new(
            imperfections.delay_steps,
            (JointVector::<N>::zeros(), JointVector::<N>::zeros()),
        )
    });
    let limited = imperfections.torque_limit.iter().any(|l| *l > 0.0);
    let mut history = if config.record_history {
        History::with_capacity(steps + 1)
    } else {
        History::default()
    };
    let mut metrics = MetricsAccumulator::new();
    let mut ws = Workspace::new();
    let mut state = initial;
    for k in 0..=steps {
        let time = k as f64 * config.step;
        // The time a model reaches at this point: an FMU stepped by doStep(t_{k-1}, h) is at
        // t_{k-1} + h, which can differ from k·h in the last bit. Trajectory and controller
        // see that time, so FMU runs reproduce this loop bit for bit.
        let model_time = if k == 0 {
            time
        } else {
            (k - 1) as f64 * config.step + config.step
        };
        let mut measured = state;
        if noisy {
            let (nq, nqd) = noise.sample(&imperfections.noise_q_std, &imperfections.noise_qd_std);
            measured.q += nq;
            measured.qd += nqd;
        }
        if let Some(line) = delay_line.as_mut() {
            let (q, qd) = line.push((measured.q, measured.qd));
            measured = ArmState::new(q, qd);
        }
        // The true state decides divergence; the law sees the measurement.
        check_state(&state, model_time, config.divergence_limit)?;
        let (input, tau) = communication_point(controller, trajectory, &measured, model_time, config.divergence_limit)?;
        // The tracking error is that of the true state, not of the measurement.
        metrics.push(&(input.q_ref - state.q), &tau);
        if config.record_history {
            history.push(time, &state, &input.q_ref, &tau, &controller.diagnostics());
        }
        if k < steps {
            let applied = if limited {
                saturate(&tau, &imperfections.torque_limit)
            } else {
                tau
            };
            state = plant
                .advance(time, &state, config.step, config.internal_step, &applied, &mut ws)
                .map_err(|cause| SimulationError::Diverged { time, cause })?;
            controller.advance(&input, config.step);
        }
    }
    Ok(SimulationResult {
        metrics: metrics.finish(),
        history,
        final_state: state,
        final_diagnostics: controller.diagnostics(),
    })
}

/// Steps 1–2 at one communication point: checks the state, samples the trajectory and
/// evaluates the law.
fn communication_point<const N: usize, C>(
    controller: &mut C,
    trajectory: &Trajectory<N>,
    state: &ArmState<N>,
    time: f64,
    limit: f64,
) -> Result<(ControlInput<N>, JointVector<N>), SimulationError>
where
    C: Controller<N> + ?Sized,
{
    check_state(state, time, limit)?;
    let reference = trajectory.sample(time);
    let input = ControlInput {
        time,
        q: state.q,
        qd: state.qd,
        q_ref: reference.q,
        qd_ref: reference.qd,
        qdd_ref: reference.qdd,
    };
    let tau = controller.torque(&input);
    if tau.iter().all(|v| v.is_finite()) {
        Ok((input, tau))
    } else {
        Err(SimulationError::NonFiniteTorque { time })
    }
}

/// A non-finite state or one beyond the divergence limit ends the run.
fn check_state<const N: usize>(state: &ArmState<N>, time: f64, limit: f64) -> Result<(), SimulationError> {
    if !state.is_finite() {
        return Err(SimulationError::Diverged {
            time,
            cause: DynamicsError::NonFinite,
        });
    }
    if state.q.amax() > limit || state.qd.amax() > limit {
        return Err(SimulationError::StateOutOfBounds { time, limit });
    }
    Ok(())
}
