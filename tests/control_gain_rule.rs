//! The gain rule (docs/control.md): every law's defaults from one bandwidth, damping and
//! declared uncertainty; overrides; the thesis preset; the sampled-loop check; the ASMC
//! ceiling.

use robofmu::control::gain_rule::{ArmScales, DesignSpec, GainRule, LAYER_STEP_GAIN, inverse_inertia};
use robofmu::control::{Asmc, AsmcGains, ControlInput, Controller, Gains, Law, Rfbl, RfblGains, SampledLoop};
use robofmu::dynamics::{ArmState, Workspace, rr, scara, ur10};
use robofmu::trajectory::thesis_ur10;

fn value(list: &[robofmu::control::ParameterInfo], name: &str) -> f64 {
    list.iter()
        .find(|p| p.name == name)
        .unwrap_or_else(|| panic!("{name}"))
        .default
}

#[test]
fn bandwidth_and_damping_give_the_pd_and_surface_gains() {
    let fbl = Law::Fbl.parameters::<2>("rr");
    assert_eq!(value(&fbl, "design.bandwidth"), 20.0);
    assert_eq!((value(&fbl, "kp[1]"), value(&fbl, "kd[2]")), (400.0, 40.0));
    // A new design retunes the gains left at their defaults, and keeps the ones set.
    let tuned = Law::Fbl
        .resolved_parameters(
            &rr(),
            &[("design.bandwidth", 10.0), ("design.damping", 0.7), ("kp[2]", 50.0)],
        )
        .unwrap();
    assert_eq!(value(&tuned, "kp[1]"), 100.0);
    assert!((value(&tuned, "kd[1]") - 14.0).abs() < 1e-12);
    assert_eq!(value(&tuned, "kp[2]"), 50.0);
    let smc = Law::Smc
        .resolved_parameters(&ur10(), &[("design.bandwidth", 30.0)])
        .unwrap();
    assert_eq!(value(&smc, "lambda[6]"), 30.0);
    // The thesis preset.
    let preset = Law::Fbl.resolved_parameters(&rr(), &[("design.preset", 1.0)]).unwrap();
    assert_eq!((value(&preset, "kp[1]"), value(&preset, "kd[1]")), (120.0, 15.0));
    let preset = Law::Asmc
        .resolved_parameters(&ur10(), &[("design.preset", 1.0)])
        .unwrap();
    assert_eq!((value(&preset, "rho0[2]"), value(&preset, "epsilon")), (60.0, 7.0));
    // Bad designs are refused by name.
    let error = Law::Fbl.build(rr(), &[("design.model_error", 0.6)]).err().unwrap();
    assert!(error.0.contains("design.model_error"), "{error}");
}

#[test]
fn the_switching_gains_grow_with_the_declared_uncertainty() {
    for law in [Law::Rfbl, Law::Smc, Law::SmcErl] {
        let name = match law {
            Law::Rfbl => "rho0",
            Law::Smc => "rho[2]",
            _ => "k2[2]",
        };
        let small = Law::resolved_parameters(law, &scara(), &[("design.model_error", 0.1)]).unwrap();
        let large = Law::resolved_parameters(law, &scara(), &[("design.model_error", 0.4)]).unwrap();
        assert!(value(&large, name) > 1.5 * value(&small, name), "{}", law.name());
    }
}

#[test]
fn robust_fbl_p_makes_a_plane_of_slope_zeta_omega_and_rho_exceeds_eta() {
    let rule = GainRule::new(&rr(), DesignSpec::default_for(&rr())).unwrap();
    let gains = RfblGains::<2>::from_rule(&rule);
    let controller = Rfbl::new(rr(), gains).unwrap();
    let q = controller.lyapunov_q();
    // Q₂₁ = ½ I, Q₂₂ = K_D⁻¹: z = (ė + ζω e)/k_d.
    for i in 0..2 {
        assert!((q[(2 + i, i)] - 0.5).abs() < 1e-9, "{q}");
        assert!((q[(2 + i, 2 + i)] - 1.0 / rule.kd).abs() < 1e-9, "{q}");
    }
    // Eq. 4.26 at the samples: ρ ≥ ‖η‖ for the worst model error of every joint.
    assert!(gains.rho >= rule.acceleration_bound.norm() && gains.rho > 0.0);
    // The layer: inside it the fastest mode is k_d + ρ Q₂₂/ε = the rule's rate.
    let rate = rule.kd + gains.rho / (rule.kd * gains.epsilon);
    assert!((rate - rule.layer_rate()).abs() < 1e-6 * rate, "{rate}");
}

#[test]
fn an_unseen_arm_gets_a_stable_loop() {
    // The UR10 with every link twice as heavy and a new name: no table of ours knows it.
    let mut arm = ur10();
    arm.name = "heavy_ur10".into();
    for link in arm.links.iter_mut() {
        link.mass *= 2.0;
        link.inertia *= 2.0;
    }
    let input = ControlInput::<6>::default();
    for law in Law::ALL.into_iter().filter(|l| l.is_feedback()) {
        let list = law.parameters_for(&arm);
        assert!(list.iter().all(|p| p.default.is_finite()), "{}", law.name());
        let mut controller = law.build(arm.clone(), &[]).unwrap();
        assert_eq!(controller.sampled_loop(&input, 1e-3), None, "{}", law.name());
    }
    let scales = ArmScales::of(&arm);
    assert!(scales.inertia_min.iter().all(|d| *d > 0.0));
}

#[test]
fn jurys_test_is_exact_at_tiny_steps() {
    // 1 - trace + det = K_P h^2: evaluated from trace and det it is lost to rounding at
    // h = 1e-13 s, and a stable loop was called unstable (OMSimulator's remainder steps).
    for h in [1e-13, 1e-11, 1e-9, 1e-6, 1e-3] {
        assert!(SampledLoop::is_stable(2.5e5, 1000.0, h), "h = {h:e}");
        assert!(SampledLoop::is_stable(1.0, 1e-3, h), "h = {h:e}");
    }
    // The boundaries themselves: K_D h < 2, K_P h/2 < K_D, K_P > 0.
    assert!(!SampledLoop::is_stable(100.0, 2000.0, 1e-3));
    assert!(SampledLoop::is_stable(100.0, 1999.0, 1e-3));
    assert!(!SampledLoop::is_stable(4.0e6, 1999.0, 1e-3));
    assert!(!SampledLoop::is_stable(0.0, 10.0, 1e-13));
    // Against the eigenvalues of A - B K where they are well conditioned.
    for (kp, kd, h) in [
        (400.0, 40.0, 1e-3),
        (1e6, 1500.0, 1e-3),
        (1e6, 300.0, 2e-3),
        (5e5, 900.0, 2.5e-3),
    ] {
        let trace = 2.0 - kd * h - kp * h * h / 2.0;
        let det = 1.0 - kd * h + kp * h * h / 2.0;
        let discriminant: f64 = trace * trace - 4.0 * det;
        let radius = if discriminant < 0.0 {
            det.sqrt()
        } else {
            (trace.abs() + discriminant.sqrt()) / 2.0
        };
        assert_eq!(
            SampledLoop::is_stable(kp, kd, h),
            radius < 1.0,
            "K_P {kp}, K_D {kd}, h {h}"
        );
    }
}

#[test]
fn the_sampled_loop_check_names_the_gain() {
    let input = ControlInput::<2>::default();
    let mut fbl = Law::Fbl.build(rr(), &[("kd[2]", 3000.0)]).unwrap();
    let issue = fbl.sampled_loop(&input, 1e-3).expect("K_D h = 3 is unstable");
    assert_eq!((issue.gain, issue.joint), ("kd", Some(1)));
    assert!(
        issue.to_string().starts_with("kd[2] makes the sampled loop unstable"),
        "{issue}"
    );
    // The defaults are stable at 1 ms but not at 0.1 s.
    let mut fbl = Law::Fbl.build(rr(), &[]).unwrap();
    assert_eq!(fbl.sampled_loop(&input, 1e-3), None);
    assert!(fbl.sampled_loop(&input, 0.1).is_some());
    let mut smc = Law::Smc.build(rr(), &[("epsilon", 1e-4)]).unwrap();
    assert_eq!(smc.sampled_loop(&input, 1e-3).map(|i| i.gain), Some("epsilon"));
    let mut rfbl = Law::Rfbl.build(rr(), &[("epsilon", 1e-6)]).unwrap();
    assert_eq!(rfbl.sampled_loop(&input, 1e-3).map(|i| i.gain), Some("epsilon"));
}

#[test]
fn asmc_rho_stays_under_its_sampled_loop_ceiling() {
    // The situation of the old law: UR10, constant disturbance, thesis preset (ρ₀ = 30, 60,
    // 10, … far above what the wrist tolerates at ε = 0.5).
    let arm = ur10();
    let gains = AsmcGains {
        epsilon: 0.5,
        ..AsmcGains::<6>::for_arm("ur10")
    };
    let mut controller = Asmc::new(arm.clone(), gains).unwrap();
    let trajectory = thesis_ur10();
    let mut ws = Workspace::new();
    let mut state = ArmState::<6>::zeros();
    // The tables' constant disturbance, scaled per joint (src/scenarios.rs): a 1 N·m
    // disturbance on the 0.0018 kg·m² wrist is beyond what any sampled-loop-safe ρ₆ at
    // ε = 0.5 can hold (ρ̄₆ ≈ 0.45 N·m, docs/control.md §6).
    let d = robofmu::scenarios::ur10_uncertainty().disturbance_amplitude;
    let h = 1e-3;
    let mut worst_ratio: f64 = 0.0;
    for k in 0..3000 {
        let t = k as f64 * h;
        let r = trajectory.sample(t);
        let input = ControlInput {
            time: t,
            q: state.q,
            qd: state.qd,
            q_ref: r.q,
            qd_ref: r.qd,
            qdd_ref: r.qdd,
        };
        let tau = controller.torque(&input);
        controller.advance(&input, h);
        let inverse = inverse_inertia(&arm.mass_matrix(&state.q, &mut ws));
        let rho = controller.rho();
        for i in 0..6 {
            worst_ratio = worst_ratio.max(rho[i] * h * inverse[(i, i)] / gains.epsilon);
        }
        state = arm.integrate(t, &state, h, h, |_, _| tau + d, &mut ws).unwrap();
    }
    println!("worst rho_i h (D^-1)_ii / eps = {worst_ratio:.3}");
    assert!(worst_ratio <= LAYER_STEP_GAIN + 1e-9, "{worst_ratio}");
    assert!(state.q.iter().all(|q| q.abs() < 10.0), "wound up: {:?}", state.q);
}
