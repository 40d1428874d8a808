//! Closed loops of every feedback law on the three nominal arms (docs/conventions.md semantics:
//! h = 1 ms, τ held over the step, RK4 plant, controller `advance` every step).
//! About 40 closed loops of 10 s: run with `cargo test --release` (a few seconds; the
//! unoptimised build takes minutes).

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

#[test]
#[ignore = "prints the RMSE table; run with --ignored --nocapture"]
fn print_rmse_table() {
    for law in Law::ALL {
        let a = run_law(law, rr(), &thesis_rr(), &[]);
        let b = run_law(law, scara(), &thesis_scara(), &[]);
        let c = run_law(law, ur10(), &thesis_ur10(), &[]);
        println!(
            "{:18} rr {:.4e} (fin {:.1e}, ch {:.2e}, rho {:.1}) scara {:.4e} (fin {:.1e}, ch {:.2e}, rho {:.1}) ur10 {:.4e} (fin {:.1e}, ch {:.2e}, rho {:.1}) finite {}",
            law.name(),
            a.rmse,
            a.final_error,
            a.chattering,
            a.rho_history.last().unwrap(),
            b.rmse,
            b.final_error,
            b.chattering,
            b.rho_history.last().unwrap(),
            c.rmse,
            c.final_error,
            c.chattering,
            c.rho_history.last().unwrap(),
            a.all_finite && b.all_finite && c.all_finite
        );
    }
}

/// Measured aggregate RMSE (rad/m, 10 s, nominal arm, q(0) = 0, defaults: the gain rule
/// of docs/control.md, which replaced the thesis-gain defaults these bounds
/// were first measured with), rounded up by about 1.5×: rr, scara, ur10.
const RMSE_BOUNDS: [(Law, [f64; 3]); 8] = [
    (Law::Fbl, [0.030, 0.030, 0.044]),     // measured 0.0199, 0.0199, 0.0293
    (Law::Rfbl, [0.024, 0.023, 0.032]),    // 0.0160, 0.0151, 0.0214
    (Law::Arfbl, [0.030, 0.030, 0.044]),   // 0.0199, 0.0199, 0.0293 (ρ stays 0: V never grows)
    (Law::Marfbl, [0.030, 0.030, 0.044]),  // 0.0199, 0.0199, 0.0293
    (Law::Smc, [0.027, 0.123, 0.069]),     // 0.0180, 0.0820, 0.0456 (constant reaching law)
    (Law::SmcErl, [0.025, 0.023, 0.035]),  // 0.0161, 0.0151, 0.0228
    (Law::SmcMerl, [0.025, 0.023, 0.035]), // 0.016, 0.015, 0.023
    (Law::Asmc, [0.027, 0.116, 0.067]),    // 0.0181, 0.0769, 0.0444
];

#[test]
fn every_feedback_law_tracks_every_nominal_arm() {
    for (law, [bound_rr, bound_scara, bound_ur10]) in RMSE_BOUNDS {
        let runs = [
            ("rr", run_law(law, rr(), &thesis_rr(), &[]), bound_rr),
            ("scara", run_law(law, scara(), &thesis_scara(), &[]), bound_scara),
            ("ur10", run_law(law, ur10(), &thesis_ur10(), &[]), bound_ur10),
        ];
        for (arm, run, bound) in runs {
            println!(
                "{} {arm}: rmse {:.4e}, final |e| {:.2e}",
                law.name(),
                run.rmse,
                run.final_error
            );
            assert!(run.all_finite, "{} {arm}: non-finite signal", law.name());
            assert!(run.rmse < bound, "{} {arm}: rmse {} >= {bound}", law.name(), run.rmse);
            // Transients are over after 10 s: the residual is the O(h) hold error.
            assert!(
                run.final_error < 1e-3,
                "{} {arm}: final |e| {}",
                law.name(),
                run.final_error
            );
        }
    }
    assert_eq!(
        RMSE_BOUNDS.len(),
        Law::ALL.iter().filter(|law| law.is_feedback()).count()
    );
}

#[test]
fn boundary_layer_removes_the_chattering_of_the_sign_law() {
    // The layer is the gain rule's default ε of each law (docs/control.md §3).
    for law in [Law::Rfbl, Law::Smc, Law::SmcErl, Law::SmcMerl, Law::Asmc] {
        let epsilon = law
            .parameters::<2>("rr")
            .into_iter()
            .find(|p| p.name == "epsilon")
            .unwrap()
            .default;
        let sign = run_law(law, rr(), &thesis_rr(), &[("epsilon", 0.0)]);
        let layer = run_law(law, rr(), &thesis_rr(), &[]);
        println!(
            "{} rr chattering: sign law {:.3e}, epsilon {epsilon} {:.3e} (rmse {:.3e} vs {:.3e})",
            law.name(),
            sign.chattering,
            layer.chattering,
            sign.rmse,
            layer.rmse
        );
        assert!(sign.all_finite && layer.all_finite);
        assert!(
            sign.chattering > 5.0 * layer.chattering,
            "{}: {} vs {}",
            law.name(),
            sign.chattering,
            layer.chattering
        );
    }
}

/// The nominal RR arm with every link 30 % heavier: the plant the controller does not know.
fn heavier_rr() -> Arm<2> {
    let mut arm = rr();
    for link in arm.links.iter_mut() {
        link.mass *= 1.3;
        link.inertia *= 1.3;
    }
    arm
}

#[test]
fn arfbl_rho_never_decreases_and_marfbl_rho_moves_both_ways() {
    // The update laws 4.34 and 4.35 on the thesis' gains (preset: P = I, ρ(0) = 0,
    // k_ρ = k_a = 5); with the rule's P = diag(K_P, I) V̇_id is far more negative and
    // MARFBL's ρ does not come down within 10 s on this plant.
    let plant = heavier_rr();
    let preset = [("design.preset", 1.0)];
    let mut arfbl = Law::Arfbl.build(rr(), &preset).unwrap();
    let run = simulate(&plant, &thesis_rr(), arfbl.as_mut(), 10.0);
    assert!(run.all_finite);
    assert!(run.rho_history.windows(2).all(|w| w[1] >= w[0]), "ARFBL rho decreased");
    let arfbl_final = *run.rho_history.last().unwrap();
    assert!(arfbl_final > 0.0, "ARFBL rho never grew");

    let mut marfbl = Law::Marfbl.build(rr(), &preset).unwrap();
    let run = simulate(&plant, &thesis_rr(), marfbl.as_mut(), 10.0);
    assert!(run.all_finite);
    let rises = run.rho_history.windows(2).any(|w| w[1] > w[0]);
    let falls = run.rho_history.windows(2).any(|w| w[1] < w[0]);
    let marfbl_final = *run.rho_history.last().unwrap();
    println!("perturbed rr: ARFBL rho(10) = {arfbl_final:.3}, MARFBL rho(10) = {marfbl_final:.3}");
    assert!(rises && falls, "MARFBL rho should both rise and fall");
    assert!(marfbl_final < arfbl_final, "MARFBL should not drift like ARFBL");
}

#[test]
fn asmc_rho_grows_from_rho0_and_settles() {
    // The thesis' SCARA ASMC (preset: ρ₀ = 10 on every joint, ε = 3, fig. 5.20): ρ₀ is far
    // below joint 3's 147 N load, so ρ must grow, then settle.
    let mut asmc = Law::Asmc.build(scara(), &[("design.preset", 1.0)]).unwrap();
    let run = simulate(&scara(), &thesis_scara(), asmc.as_mut(), 10.0);
    let at = |t: f64| run.rho_history[(t / STEP) as usize];
    println!(
        "scara asmc max rho: 0 s {:.2}, 2 s {:.2}, 5 s {:.2}, 10 s {:.2}",
        at(0.0),
        at(2.0),
        at(5.0),
        at(9.999)
    );
    assert!(at(2.0) > at(0.0));
    assert!(at(9.999) - at(5.0) < 0.05 * at(5.0), "rho should have settled");
}
