//! The native closed-loop simulator: docs/interface.md semantics, metrics (docs/conventions.md),
//! determinism, divergence reporting. Uses a computed-torque law local to this test.

use robofmu::control::{ControlInput, Controller, Diagnostics};
use robofmu::dynamics::{Arm, ArmState, JointVector, Workspace, rr, ur10};
use robofmu::simulate::{MetricsAccumulator, SimulationConfig, SimulationError, simulate};
use robofmu::trajectory::{Trajectory, thesis_rr, thesis_ur10};
use robofmu::uncertainty::{Disturbance, Perturbation, PlantModel, Uncertainty};

/// τ = D(q) (q̈_d + Kd ė + Kp e) + n(q, q̇) on the nominal model, plus a fake adaptive
/// state ρ that integrates |e| so that `advance` is exercised.
struct ComputedTorque<const N: usize> {
    model: Arm<N>,
    kp: f64,
    kd: f64,
    rho: f64,
    ws: Workspace<N>,
    last: Diagnostics<N>,
}

impl<const N: usize> ComputedTorque<N> {
    fn new(model: Arm<N>, kp: f64, kd: f64) -> Self {
        Self {
            model,
            kp,
            kd,
            rho: 0.0,
            ws: Workspace::new(),
            last: Diagnostics::default(),
        }
    }
}

impl<const N: usize> Controller<N> for ComputedTorque<N> {
    fn name(&self) -> &'static str {
        "test_computed_torque"
    }
    fn torque(&mut self, input: &ControlInput<N>) -> JointVector<N> {
        let a = input.qdd_ref + input.velocity_error() * self.kd + input.position_error() * self.kp;
        self.last.rho = self.rho;
        self.last.lyapunov = input.position_error().norm_squared();
        self.model.inverse_dynamics(&input.q, &input.qd, &a, &mut self.ws)
    }
    fn advance(&mut self, input: &ControlInput<N>, step: f64) {
        self.rho += input.position_error().norm() * step;
    }
    fn diagnostics(&self) -> Diagnostics<N> {
        self.last
    }
    fn reset(&mut self) {
        self.rho = 0.0;
    }
}

/// A law that returns a fixed torque whatever it measures.
struct Constant<const N: usize>(JointVector<N>);

impl<const N: usize> Controller<N> for Constant<N> {
    fn name(&self) -> &'static str {
        "test_constant"
    }
    fn torque(&mut self, _: &ControlInput<N>) -> JointVector<N> {
        self.0
    }
    fn advance(&mut self, _: &ControlInput<N>, _: f64) {}
    fn diagnostics(&self) -> Diagnostics<N> {
        Diagnostics::default()
    }
    fn reset(&mut self) {}
}

fn short(duration: f64) -> SimulationConfig {
    SimulationConfig {
        duration,
        ..SimulationConfig::default()
    }
}

fn uncertain_ur10() -> PlantModel<6> {
    Uncertainty::<6> {
        perturbation: Perturbation::new(0.2, 11),
        payload_mass: 1.0,
        friction: JointVector::repeat(0.3),
        disturbance: Disturbance::Sinusoidal {
            amplitude: JointVector::repeat(4.0),
            omega: JointVector::repeat(3.0),
            phase: JointVector::zeros(),
        },
    }
    .apply(&ur10())
    .unwrap()
}

#[test]
fn runs_are_deterministic_bit_for_bit() {
    let plant = uncertain_ur10();
    let run = || {
        let mut law = ComputedTorque::new(ur10(), 1000.0, 100.0);
        simulate(&plant, &mut law, &thesis_ur10(), ArmState::zeros(), &short(1.0)).unwrap()
    };
    let (first, second) = (run(), run());
    assert_eq!(first, second);
    let bits = |r: &robofmu::simulate::SimulationResult<6>| {
        r.history
            .q
            .iter()
            .flat_map(|q| q.iter().map(|v| v.to_bits()).collect::<Vec<_>>())
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&first), bits(&second));
    assert!(first.metrics.rmse > 0.0);
}

#[test]
fn computed_torque_on_the_exact_nominal_arm_converges() {
    // With the exact model the only error left after the transient comes from holding τ
    // over each communication step (zero-order hold): it shrinks with h.
    let final_error = |step: f64| {
        let mut law = ComputedTorque::new(rr(), 120.0, 15.0);
        let config = SimulationConfig {
            step,
            internal_step: step,
            ..short(3.0)
        };
        let result = simulate(
            &PlantModel::nominal(rr()),
            &mut law,
            &thesis_rr(),
            ArmState::zeros(),
            &config,
        )
        .unwrap();
        let last = result.history.len() - 1;
        // The initial error (q(0) = 0, q_d(0) = (0, π/6 cos π/4)) dominates the RMSE.
        assert!(result.metrics.rmse > 1e-3 && result.metrics.rmse < 0.2);
        (result.history.q_ref[last] - result.history.q[last]).amax()
    };
    let (coarse, fine) = (final_error(1e-3), final_error(2.5e-4));
    assert!(coarse < 1e-3, "final error {coarse}");
    assert!(fine < coarse / 2.5, "{fine} vs {coarse}");
}

#[test]
fn rmse_max_tau_and_chattering_of_a_hand_made_history() {
    let mut accumulator = MetricsAccumulator::<2>::new();
    let samples = [
        ((1.0, 0.0), (0.0, 0.0)),
        ((-1.0, 2.0), (1.0, -2.0)),
        ((0.0, 0.0), (4.0, -2.0)),
    ];
    for ((e1, e2), (t1, t2)) in samples {
        accumulator.push(&JointVector::<2>::new(e1, e2), &JointVector::<2>::new(t1, t2));
    }
    let m = accumulator.finish();
    assert_eq!(m.samples, 3);
    assert!((m.rmse_joint[0] - (2.0f64 / 3.0).sqrt()).abs() < 1e-15);
    assert!((m.rmse_joint[1] - (4.0f64 / 3.0).sqrt()).abs() < 1e-15);
    assert!((m.rmse - 1.0).abs() < 1e-15, "aggregate sqrt((1+0+1+4+0+0)/6) = 1");
    assert_eq!(m.max_abs_tau_joint, JointVector::<2>::new(4.0, 2.0));
    assert_eq!(m.max_abs_tau, 4.0);
    assert_eq!(m.chattering_joint, JointVector::<2>::new(2.0, 1.0));
    assert_eq!(m.chattering, 1.5);
}

#[test]
fn metrics_cover_both_ends_of_the_interval() {
    let plant = uncertain_ur10();
    let trajectory = thesis_ur10();
    let mut law = ComputedTorque::new(ur10(), 1000.0, 100.0);
    let config = short(0.5);
    let result = simulate(&plant, &mut law, &trajectory, ArmState::zeros(), &config).unwrap();
    let h = &result.history;
    assert_eq!(h.len(), 501);
    assert_eq!(result.metrics.samples, 501);
    assert_eq!(h.time[0], 0.0);
    assert_eq!(h.time[500], 0.5);
    assert_eq!(h.metrics(), result.metrics);
    // Independent: e = q_ref − q with q_ref from the trajectory itself.
    let mut sum = 0.0;
    for (k, q) in h.q.iter().enumerate() {
        let e = trajectory.sample(k as f64 * 1e-3).q - q;
        sum += e.norm_squared();
    }
    let rmse = (sum / (501.0 * 6.0)).sqrt();
    assert!((rmse - result.metrics.rmse).abs() < 1e-12 * rmse);
    assert_eq!(h.q[0], JointVector::<6>::zeros());
    assert_eq!(h.q[500], result.final_state.q);
    // ρ of the test law integrates |e| dt over the 500 steps before T.
    let integral: f64 = (0..500).map(|k| (h.q_ref[k] - h.q[k]).norm() * 1e-3).sum();
    assert!((result.final_diagnostics.rho - integral).abs() < 1e-12);
}

#[test]
fn semantics_hold_tau_over_each_step_and_sub_step_with_internal_step() {
    let plant = uncertain_ur10();
    let trajectory = thesis_ur10();
    let config = SimulationConfig {
        duration: 0.2,
        step: 4e-3,
        internal_step: 1e-3,
        ..SimulationConfig::default()
    };
    let mut law = ComputedTorque::new(ur10(), 1000.0, 100.0);
    let result = simulate(&plant, &mut law, &trajectory, ArmState::zeros(), &config).unwrap();
    // The master loop of docs/interface.md written out by hand.
    let mut reference_law = ComputedTorque::new(ur10(), 1000.0, 100.0);
    let mut ws = Workspace::new();
    let mut state = ArmState::<6>::zeros();
    for k in 0..50 {
        let t = k as f64 * 4e-3;
        // Trajectory and law run at the time a stepped FMU has: t_{k-1} + h.
        let model_time = if k == 0 { t } else { (k - 1) as f64 * 4e-3 + 4e-3 };
        let r = trajectory.sample(model_time);
        let input = ControlInput {
            time: model_time,
            q: state.q,
            qd: state.qd,
            q_ref: r.q,
            qd_ref: r.qd,
            qdd_ref: r.qdd,
        };
        let tau = reference_law.torque(&input);
        assert_eq!(result.history.tau[k], tau);
        state = plant.advance(t, &state, 4e-3, 1e-3, &tau, &mut ws).unwrap();
        reference_law.advance(&input, 4e-3);
    }
    assert_eq!(result.final_state, state);
    // Four RK4 sub-steps of 1 ms differ from one RK4 step of 4 ms.
    let coarse = SimulationConfig {
        internal_step: 4e-3,
        ..config
    };
    let mut law = ComputedTorque::new(ur10(), 1000.0, 100.0);
    let coarse_result = simulate(&plant, &mut law, &trajectory, ArmState::zeros(), &coarse).unwrap();
    assert_ne!(coarse_result.final_state, result.final_state);
}

#[test]
fn divergence_is_an_error_not_nan() {
    let plant = PlantModel::nominal(rr());
    let trajectory: Trajectory<2> = thesis_rr();
    let mut nan = Constant(JointVector::<2>::new(f64::NAN, 0.0));
    let error = simulate(&plant, &mut nan, &trajectory, ArmState::zeros(), &short(1.0)).unwrap_err();
    assert_eq!(error, SimulationError::NonFiniteTorque { time: 0.0 });
    let mut huge = Constant(JointVector::<2>::new(1e300, -1e300));
    let error = simulate(&plant, &mut huge, &trajectory, ArmState::zeros(), &short(1.0)).unwrap_err();
    assert!(
        matches!(
            error,
            SimulationError::Diverged { .. } | SimulationError::StateOutOfBounds { .. }
        ),
        "{error}"
    );
    assert!(error.to_string().contains("diverged"));
    // Positive feedback grows without bound: caught by the divergence limit.
    let mut strong = Constant(JointVector::<2>::new(1e4, 1e4));
    let config = SimulationConfig {
        divergence_limit: 1e3,
        ..short(10.0)
    };
    let error = simulate(&plant, &mut strong, &trajectory, ArmState::zeros(), &config).unwrap_err();
    match error {
        SimulationError::StateOutOfBounds { time, limit } => assert!(time > 0.0 && time < 10.0 && limit == 1e3),
        other => panic!("unexpected {other}"),
    }
}

#[test]
fn invalid_configurations_are_rejected() {
    let plant = PlantModel::nominal(rr());
    let mut law = Constant(JointVector::<2>::zeros());
    for config in [
        SimulationConfig {
            duration: 1.0005,
            ..SimulationConfig::default()
        },
        SimulationConfig {
            step: 0.0,
            ..SimulationConfig::default()
        },
        SimulationConfig {
            internal_step: f64::NAN,
            ..SimulationConfig::default()
        },
    ] {
        assert!(matches!(
            simulate(&plant, &mut law, &thesis_rr(), ArmState::zeros(), &config),
            Err(SimulationError::InvalidConfig(_))
        ));
    }
}

#[test]
fn metrics_only_runs_keep_no_history_and_the_same_metrics() {
    let plant = uncertain_ur10();
    let mut law = ComputedTorque::new(ur10(), 1000.0, 100.0);
    let full = simulate(&plant, &mut law, &thesis_ur10(), ArmState::zeros(), &short(0.3)).unwrap();
    let mut law = ComputedTorque::new(ur10(), 1000.0, 100.0);
    let config = SimulationConfig {
        record_history: false,
        ..short(0.3)
    };
    let lean = simulate(&plant, &mut law, &thesis_ur10(), ArmState::zeros(), &config).unwrap();
    assert!(lean.history.is_empty() && lean.history.time.capacity() == 0);
    assert_eq!(lean.metrics, full.metrics);
    assert_eq!(lean.final_state, full.final_state);
}
