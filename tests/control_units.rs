//! Unit checks of the control laws: the Lyapunov solution, finiteness at zero error, the
//! parameter API.

use nalgebra::DMatrix;
use robofmu::control::lyapunov::{lyapunov_residual, solve_lyapunov};
use robofmu::control::{ControlInput, Controller, Law, Rfbl, RfblGains, SmcMerl, SmcMerlGains};
use robofmu::control::{FblGains, Gains};
use robofmu::dynamics::{JointMatrix, JointVector, rr, scara, ur10};

#[test]
fn q_solves_the_lyapunov_equation_and_matches_4_29() {
    for (arm_name, kp, kd, p_bar) in [("rr", 120.0, 15.0, 1.0), ("scara", 1000.0, 100.0, 2.5)] {
        let mut gains = RfblGains::<2>::for_arm(arm_name);
        gains.pd = FblGains::diagonal(kp, kd);
        gains.p11 = JointMatrix::identity() * p_bar;
        gains.p22 = JointMatrix::identity() * p_bar;
        let controller = Rfbl::new(rr(), gains).unwrap();
        let q = controller.lyapunov_q();
        let residual = lyapunov_residual(&gains.error_dynamics(), &gains.lyapunov_p(), &q);
        assert!(residual < 1e-10, "residual {residual}");
        // Eq. 4.29 (q1 with k_d², see rfbl.rs).
        let q1 = p_bar * (kd * kd + kp + kp * kp) / (2.0 * kp * kd);
        let q2 = p_bar / (2.0 * kp);
        let q4 = p_bar * (kp + 1.0) / (2.0 * kp * kd);
        for i in 0..2 {
            assert!((q[(i, i)] - q1).abs() < 1e-10 * q1);
            assert!((q[(i, i + 2)] - q2).abs() < 1e-12);
            assert!((q[(i + 2, i)] - q2).abs() < 1e-12);
            assert!((q[(i + 2, i + 2)] - q4).abs() < 1e-12);
            assert!(q[(i, 1 - i)].abs() < 1e-12 && q[(i, 3 - i)].abs() < 1e-12);
        }
    }
}

#[test]
fn lyapunov_solution_for_full_gain_matrices_of_six_joints() {
    // Non-diagonal SPD K_P, K_D and a full SPD P on N = 6.
    let m = JointMatrix::<6>::from_fn(|i, j| ((i * 7 + j * 3) % 5) as f64 * 0.3 - 0.4);
    let kp = m * m.transpose() + JointMatrix::identity() * 800.0;
    let kd = m.transpose() * m + JointMatrix::identity() * 60.0;
    let mut gains = RfblGains::<6>::for_arm("ur10");
    gains.pd.kp = kp;
    gains.pd.kd = kd;
    gains.p11 = JointMatrix::identity() * 2.0 + m * m.transpose() * 0.1;
    gains.p12 = JointMatrix::identity() * 0.05;
    let controller = Rfbl::new(ur10(), gains).unwrap();
    let q = controller.lyapunov_q();
    let residual = lyapunov_residual(&gains.error_dynamics(), &gains.lyapunov_p(), &q);
    assert!(residual < 1e-10, "residual {residual}");
    assert!((&q - q.transpose()).abs().max() < 1e-14);
    assert!(q.clone().cholesky().is_some());
    // And the bare solver on a generic Hurwitz matrix.
    let a = DMatrix::from_row_slice(3, 3, &[-2.0, 1.0, 0.0, 0.5, -3.0, 0.2, 0.0, 1.0, -1.0]);
    let p = DMatrix::identity(3, 3);
    let q = solve_lyapunov(&a, &p).unwrap();
    assert!(lyapunov_residual(&a, &p, &q) < 1e-12);
}

fn zero_error_input<const N: usize>(q: JointVector<N>) -> ControlInput<N> {
    ControlInput {
        time: 0.0,
        q,
        qd: JointVector::zeros(),
        q_ref: q,
        qd_ref: JointVector::zeros(),
        qdd_ref: JointVector::zeros(),
    }
}

fn assert_finite_at_zero_error<const N: usize>(controller: &mut dyn Controller<N>, q: JointVector<N>) {
    let mut input = zero_error_input(q);
    for k in 0..3 {
        // The same time twice (a repeated evaluation), then a step.
        input.time = if k == 2 { 1e-3 } else { 0.0 };
        for _ in 0..2 {
            let tau = controller.torque(&input);
            let d = controller.diagnostics();
            assert!(tau.iter().all(|v| v.is_finite()), "{}: tau {tau:?}", controller.name());
            assert!(
                d.rho.is_finite()
                    && d.lyapunov == 0.0
                    && d.lyapunov_rate == 0.0
                    && d.sliding.iter().all(|v| *v == 0.0)
                    && d.rho_joint.iter().all(|v| v.is_finite()),
                "{}: {d:?}",
                controller.name()
            );
            controller.advance(&input, 1e-3);
        }
    }
}

#[test]
fn no_nan_anywhere_for_zero_errors_including_the_sign_laws() {
    for law in Law::ALL {
        for epsilon in [None, Some(0.0)] {
            let overrides: Vec<(&str, f64)> = match (law, epsilon) {
                (Law::InverseDynamics | Law::Fbl, Some(_)) => continue,
                (_, Some(e)) => vec![("epsilon", e)],
                (_, None) => vec![],
            };
            let mut c2 = law.build(rr(), &overrides).unwrap();
            assert_finite_at_zero_error(c2.as_mut(), JointVector::from([0.3, -0.2]));
            let mut c4 = law.build(scara(), &overrides).unwrap();
            assert_finite_at_zero_error(c4.as_mut(), JointVector::zeros());
            let mut c6 = law.build(ur10(), &overrides).unwrap();
            assert_finite_at_zero_error(c6.as_mut(), JointVector::zeros());
        }
    }
}

#[test]
fn smc_merl_is_finite_at_exactly_zero_error() {
    let gains = SmcMerlGains::<2>::for_arm("rr");
    let controller = SmcMerl::new(rr(), gains).unwrap();
    let slope = controller.surface_slope(&JointVector::zeros());
    // μ₁ (5/3)·0 + μ₂ δ^{−2/5} with δ = 1e-3: inside the floor the k/l term is the line
    // e δ^{k/l − 1}, so its slope is δ^{−2/5} (it was (k/l) δ^{−2/5} when only the slope,
    // not the surface, was floored; src/control/smc_merl.rs says why).
    let expected = 10.0 * 1e-3f64.powf(-0.4);
    assert!(slope.iter().all(|a| (a - expected).abs() < 1e-9), "{slope:?}");
    // Exact above the floor.
    let above = controller.surface_slope(&JointVector::from([0.1, -0.1]));
    let exact = 10.0 * (5.0 / 3.0) * 0.1f64.powf(2.0 / 3.0) + 10.0 * 0.6 * 0.1f64.powf(-0.4);
    assert!((above[0] - exact).abs() < 1e-12 && (above[1] - exact).abs() < 1e-12);
    // Odd powers keep the sign: s changes sign with e (ė = 0).
    let mut c = SmcMerl::new(rr(), gains).unwrap();
    let mut input = zero_error_input(JointVector::zeros());
    input.q_ref = JointVector::from([0.2, -0.2]);
    c.torque(&input);
    let s = c.diagnostics().sliding;
    assert!(s[0] > 0.0 && s[1] < 0.0 && (s[0] + s[1]).abs() < 1e-12);
}

#[test]
fn parameter_api_is_one_source_of_truth() {
    assert_eq!(
        Law::ALL.map(Law::name),
        [
            "inverse_dynamics",
            "fbl",
            "rfbl",
            "arfbl",
            "marfbl",
            "smc",
            "smc_erl",
            "smc_merl",
            "asmc"
        ]
    );
    for law in Law::ALL {
        assert_eq!(Law::from_name(law.name()), Some(law));
        let list = law.parameters::<6>("ur10");
        let mut names: Vec<_> = list.iter().map(|p| p.name.clone()).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), list.len(), "{}: duplicate parameter names", law.name());
        // Building from the listed defaults gives the same law as building with none.
        let values: Vec<f64> = list.iter().map(|p| p.default).collect();
        assert!(law.build_from_values(ur10(), &values).is_ok());
        assert!(
            law.build_from_values(ur10(), &values[..values.len().saturating_sub(1)])
                .is_err()
                || values.is_empty()
        );
    }
    // The thesis' printed gains are the preset `design.preset = 1` (the defaults come
    // from the gain rule, checked in tests/control_gain_rule.rs).
    let value = |law: Law, arm: &str, name: &str| -> f64 {
        let list = match arm {
            "rr" => law.thesis_parameters::<2>(arm),
            "scara" => law.thesis_parameters::<4>(arm),
            _ => law.thesis_parameters::<6>(arm),
        };
        list.iter()
            .find(|p| p.name == name)
            .unwrap_or_else(|| panic!("{name}"))
            .default
    };
    // docs/interface.md.
    assert_eq!(
        (value(Law::Fbl, "rr", "kp[2]"), value(Law::Fbl, "rr", "kd[1]")),
        (120.0, 15.0)
    );
    assert_eq!(
        (value(Law::Fbl, "scara", "kp[4]"), value(Law::Fbl, "ur10", "kd[6]")),
        (1000.0, 100.0)
    );
    assert_eq!(
        [1, 2, 3, 4].map(|i| value(Law::Smc, "scara", &format!("rho[{i}]"))),
        [70.0, 30.0, 200.0, 10.0]
    );
    assert_eq!(value(Law::Smc, "scara", "epsilon"), 3.0);
    assert_eq!(
        [1, 2, 3, 4].map(|i| value(Law::Smc, "scara", &format!("lambda[{i}]"))),
        [20.0, 30.0, 50.0, 30.0]
    );
    assert_eq!(
        [1, 2, 3, 4].map(|i| value(Law::Asmc, "scara", &format!("rho0[{i}]"))),
        [10.0; 4]
    );
    assert_eq!(
        [1, 2, 3, 4, 5, 6].map(|i| value(Law::Asmc, "ur10", &format!("rho0[{i}]"))),
        [30.0, 60.0, 10.0, 10.0, 10.0, 10.0]
    );
    assert_eq!(value(Law::Asmc, "ur10", "epsilon"), 7.0);
    assert_eq!(
        [1, 2, 3, 4, 5, 6].map(|i| value(Law::Asmc, "ur10", &format!("lambda[{i}]"))),
        [20.0, 30.0, 50.0, 30.0, 30.0, 30.0]
    );
    // Overrides by name; a typo or a bad value is an error, not a silent default.
    assert!(Law::Smc.build(scara(), &[("rho[3]", 150.0)]).is_ok());
    assert!(Law::Smc.build(scara(), &[("rh0[3]", 150.0)]).is_err());
    assert!(
        Law::Rfbl
            .build(rr(), &[("rho_from_bound", 1.0), ("alpha", 1.0)])
            .is_err()
    );
    assert!(Law::Fbl.build(rr(), &[("kp[1]", -1.0)]).is_err());
}

#[test]
fn rho_from_the_bound_4_28_grows_with_the_error() {
    // The preset's illustrative bounds (α = 0.2, Φ = 5, φ_M = 2.3, D_M = 30).
    let mut c = Law::Rfbl
        .build(rr(), &[("design.preset", 1.0), ("rho_from_bound", 1.0)])
        .unwrap();
    let mut input = zero_error_input(JointVector::zeros());
    c.torque(&input);
    let at_zero = c.diagnostics().rho;
    // (α φ_M + D_M Φ)/(1 − α) with the RR defaults.
    assert!((at_zero - (0.2 * 2.3 + 30.0 * 5.0) / 0.8).abs() < 1e-9, "{at_zero}");
    input.q_ref[0] = 0.1;
    c.torque(&input);
    let k_norm = (120.0f64.powi(2) + 15.0f64.powi(2)).sqrt();
    assert!((c.diagnostics().rho - at_zero - 0.2 * k_norm * 0.1 / 0.8).abs() < 1e-9);
}
