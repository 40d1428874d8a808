//! Torque limit, measurement noise and delay in the native loop (`simulate_imperfect`):
//! off, they are `simulate` bit for bit; on, each does what docs/interface.md says.

use robofmu::control::{ControlInput, Law};
use robofmu::dynamics::{ArmState, JointVector, ur10};
use robofmu::imperfection::Imperfections;
use robofmu::simulate::{SimulationConfig, SimulationResult, simulate, simulate_imperfect};
use robofmu::trajectory::thesis_ur10;
use robofmu::uncertainty::{Perturbation, PlantModel, Uncertainty};

fn config() -> SimulationConfig {
    SimulationConfig {
        duration: 1.0,
        ..SimulationConfig::default()
    }
}

fn plant() -> PlantModel<6> {
    Uncertainty::<6> {
        perturbation: Perturbation::new(0.2, 11),
        ..Uncertainty::nominal()
    }
    .apply(&ur10())
    .unwrap()
}

fn run(imperfections: &Imperfections<6>) -> SimulationResult<6> {
    let mut law = Law::Fbl.build(ur10(), &[]).unwrap();
    simulate_imperfect(
        &plant(),
        imperfections,
        law.as_mut(),
        &thesis_ur10(),
        ArmState::zeros(),
        &config(),
    )
    .unwrap()
}

#[test]
fn switched_off_they_are_the_plain_loop_bit_for_bit() {
    let mut law = Law::Fbl.build(ur10(), &[]).unwrap();
    let plain = simulate(&plant(), law.as_mut(), &thesis_ur10(), ArmState::zeros(), &config()).unwrap();
    assert_eq!(run(&Imperfections::none()), plain);
}

#[test]
fn a_torque_limit_changes_the_motion_and_a_huge_one_does_not() {
    let free = run(&Imperfections::none());
    let peak = free.metrics.max_abs_tau;
    let mut huge = Imperfections::none();
    huge.torque_limit = JointVector::repeat(10.0 * peak);
    assert_eq!(run(&huge), free);
    let mut tight = Imperfections::none();
    tight.torque_limit = JointVector::repeat(0.2 * peak);
    let limited = run(&tight);
    assert_ne!(limited.final_state, free.final_state);
    assert!(limited.metrics.rmse > free.metrics.rmse);
}

#[test]
fn noise_is_reproducible_by_seed_and_reaches_only_the_controller() {
    let mut noisy = Imperfections::none();
    noisy.noise_q_std = JointVector::repeat(1e-3);
    noisy.noise_qd_std = JointVector::repeat(1e-2);
    noisy.noise_seed = 5;
    let (a, b) = (run(&noisy), run(&noisy));
    assert_eq!(a, b);
    noisy.noise_seed = 6;
    let c = run(&noisy);
    assert_ne!(a.final_state, c.final_state);
    let free = run(&Imperfections::none());
    // The recorded q is the true state, which differs from the noise-free run only
    // through the noisy torques: the first sample is the same initial state.
    assert_eq!(a.history.q[0], free.history.q[0]);
    assert_ne!(a.history.tau[0], free.history.tau[0]);
}

#[test]
fn a_delay_of_d_steps_feeds_the_law_the_measurement_of_point_k_minus_d() {
    let d = 5;
    let mut delayed = Imperfections::none();
    delayed.delay_steps = d;
    let late = run(&delayed);
    let free = run(&Imperfections::none());
    assert_ne!(late.final_state, free.final_state);
    // FBL is static: τ_k is a function of the input alone, so rebuild each input.
    let mut law = Law::Fbl.build(ur10(), &[]).unwrap();
    let trajectory = thesis_ur10();
    let h = config().step;
    for k in [0, 1, d, d + 1, 100, 1000] {
        let time = if k == 0 { 0.0 } else { (k - 1) as f64 * h + h };
        let seen = k.saturating_sub(d);
        let reference = trajectory.sample(time);
        let input = ControlInput {
            time,
            q: late.history.q[seen],
            qd: late.history.qd[seen],
            q_ref: reference.q,
            qd_ref: reference.qd,
            qdd_ref: reference.qdd,
        };
        assert_eq!(law.torque(&input), late.history.tau[k], "point {k}");
    }
}
