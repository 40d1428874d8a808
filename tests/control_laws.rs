//! Closed loops of every feedback law on the three nominal arms (SPEC.md §3 semantics:
//! h = 1 ms, τ held over the step, RK4 plant, controller `advance` every step).

use robofmu::control::{ControlInput, Controller, Law};
use robofmu::dynamics::{Arm, ArmState, JointVector, Workspace, rr, scara, ur10};
use robofmu::trajectory::{Sinusoid, Trajectory, thesis_rr, thesis_scara, thesis_ur10};

const STEP: f64 = 1e-3;

struct Run {
    /// Aggregate RMSE sqrt(mean_k mean_i e_ki²) over the communication points of [0, T].
    rmse: f64,
    /// max_i |e_i| at t = T.
    final_error: f64,
    /// mean_k ‖τ_k − τ_{k−1}‖_∞: the chattering measure.
    chattering: f64,
    rho_history: Vec<f64>,
    all_finite: bool,
}

fn simulate<const N: usize>(
    arm: &Arm<N>,
    trajectory: &Trajectory<N>,
    controller: &mut dyn Controller<N>,
    duration: f64,
) -> Run {
    simulate_with_step(arm, trajectory, controller, duration, STEP)
}

fn simulate_with_step<const N: usize>(
    arm: &Arm<N>,
    trajectory: &Trajectory<N>,
    controller: &mut dyn Controller<N>,
    duration: f64,
    step: f64,
) -> Run {
    let steps = (duration / step).round() as usize;
    let mut ws = Workspace::new();
    let mut state = ArmState::<N>::zeros();
    let mut sum_sq = 0.0;
    let mut chatter = 0.0;
    let mut previous_tau: Option<JointVector<N>> = None;
    let mut rho_history = Vec::with_capacity(steps + 1);
    let mut all_finite = true;
    let mut final_error = 0.0;
    for k in 0..=steps {
        let t = k as f64 * step;
        let reference = trajectory.sample(t);
        let input = ControlInput {
            time: t,
            q: state.q,
            qd: state.qd,
            q_ref: reference.q,
            qd_ref: reference.qd,
            qdd_ref: reference.qdd,
        };
        let e = input.position_error();
        sum_sq += e.norm_squared() / N as f64;
        final_error = e.amax();
        if k == steps {
            break;
        }
        let tau = controller.torque(&input);
        let diagnostics = controller.diagnostics();
        rho_history.push(diagnostics.rho);
        all_finite &= tau.iter().all(|v| v.is_finite())
            && diagnostics.rho.is_finite()
            && diagnostics.lyapunov.is_finite()
            && diagnostics.lyapunov_rate.is_finite()
            && diagnostics.sliding.iter().all(|v| v.is_finite());
        if let Some(previous) = previous_tau {
            chatter += (tau - previous).amax();
        }
        previous_tau = Some(tau);
        controller.advance(&input, step);
        state = arm
            .integrate(t, &state, step, step, |_, _| tau, &mut ws)
            .expect("plant diverged");
    }
    Run {
        rmse: (sum_sq / (steps + 1) as f64).sqrt(),
        final_error,
        chattering: chatter / steps as f64,
        rho_history,
        all_finite,
    }
}

fn run_law<const N: usize>(law: Law, arm: Arm<N>, trajectory: &Trajectory<N>, overrides: &[(&str, f64)]) -> Run {
    let mut controller = law.build(arm.clone(), overrides).expect("gains");
    simulate(&arm, trajectory, controller.as_mut(), 10.0)
}

/// A set point at `offset` on every joint (regulation: the held τ is then exact at rest).
fn set_point<const N: usize>(offset: [f64; N]) -> Trajectory<N> {
    Trajectory::new(offset.map(|q| Sinusoid::new(q, 0.0, 0.0, 0.0)))
}

#[test]
fn fbl_on_the_exact_nominal_arm_converges_to_zero_error() {
    // Regulation: nothing moves once at rest, so the held torque is exact and the error
    // obeys ë + K_D ė + K_P e = 0 up to RK4 rounding: it must reach ~0.
    let runs = [
        ("rr", run_law(Law::Fbl, rr(), &set_point([0.5, -0.4]), &[]).final_error),
        (
            "scara",
            run_law(Law::Fbl, scara(), &set_point([0.5, -0.4, 0.1, 0.3]), &[]).final_error,
        ),
        (
            "ur10",
            run_law(Law::Fbl, ur10(), &set_point([0.5, -0.4, 0.3, 0.2, -0.6, 0.7]), &[]).final_error,
        ),
    ];
    for (name, error) in runs {
        println!("fbl regulation {name}: final |e| {error:.3e}");
        assert!(error < 1e-9, "{name}: final |e| = {error}");
    }
}

#[test]
fn fbl_tracking_residual_is_the_zero_order_hold_only() {
    // Tracking with τ held over h leaves an O(h) residual (the held torque lags the
    // moving reference by h/2 on average): it must be small and halve with h.
    let arm = rr();
    let trajectory = thesis_rr();
    let mut final_errors = Vec::new();
    for step in [1e-3, 5e-4] {
        let mut controller = Law::Fbl.build(arm.clone(), &[]).unwrap();
        let run = simulate_with_step(&arm, &trajectory, controller.as_mut(), 5.0, step);
        println!("fbl rr tracking h = {step}: final |e| {:.3e}", run.final_error);
        final_errors.push(run.final_error);
    }
    assert!(final_errors[0] < 5e-4, "{final_errors:?}");
    let ratio = final_errors[0] / final_errors[1];
    assert!((1.6..2.4).contains(&ratio), "h-halving ratio {ratio}");
}
