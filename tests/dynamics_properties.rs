//! Properties every correct rigid-body model has, checked on the three thesis arms over
//! many random states, plus the RR closed forms of docs/conventions.md.

use nalgebra::{Matrix2, Matrix4, SMatrix, Vector2};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use robofmu::dynamics::{Arm, ArmState, Joint, JointKind, JointMatrix, JointVector, Workspace, rr, scara, ur10};

const SAMPLES: usize = 200;

fn random_vector<const N: usize>(rng: &mut Pcg64, scale: f64) -> JointVector<N> {
    JointVector::<N>::from_fn(|_, _| rng.random_range(-scale..scale))
}

/// Runs `check` on `SAMPLES` random (q, q̇, q̈) and returns the largest value it reports.
fn worst_over_states<const N: usize>(
    seed: u64,
    mut check: impl FnMut(&JointVector<N>, &JointVector<N>, &JointVector<N>) -> f64,
) -> f64 {
    let mut rng = Pcg64::seed_from_u64(seed);
    (0..SAMPLES)
        .map(|_| {
            let q = random_vector::<N>(&mut rng, std::f64::consts::PI);
            let qd = random_vector::<N>(&mut rng, 3.0);
            let qdd = random_vector::<N>(&mut rng, 10.0);
            check(&q, &qd, &qdd)
        })
        .fold(0.0, f64::max)
}

/// The standard two-link closed forms, docs/conventions.md (the printed eq. 3.23–3.25 are garbled).
struct RrClosedForm {
    d: Matrix2<f64>,
    c: Matrix2<f64>,
    g: Vector2<f64>,
}

fn rr_closed_form(q: &JointVector<2>, qd: &JointVector<2>) -> RrClosedForm {
    let (l1, m1, m2, lc1, lc2, i1, i2, g) = (0.3, 7.848, 4.49, 0.1554, 0.0411, 0.176, 0.0411, 9.81);
    let d11 = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * q[1].cos()) + i1 + i2;
    let d12 = m2 * (lc2 * lc2 + l1 * lc2 * q[1].cos()) + i2;
    let d22 = m2 * lc2 * lc2 + i2;
    let h = -m2 * l1 * lc2 * q[1].sin();
    RrClosedForm {
        d: Matrix2::new(d11, d12, d12, d22),
        c: Matrix2::new(h * qd[1], h * (qd[0] + qd[1]), -h * qd[0], 0.0),
        g: Vector2::new(
            (m1 * lc1 + m2 * l1) * g * q[0].cos() + m2 * lc2 * g * (q[0] + q[1]).cos(),
            m2 * lc2 * g * (q[0] + q[1]).cos(),
        ),
    }
}

#[test]
fn rr_matches_the_closed_forms() {
    let arm = rr();
    let mut ws = Workspace::new();
    let worst = worst_over_states::<2>(1, |q, qd, qdd| {
        let exact = rr_closed_form(q, qd);
        let tau = exact.d * qdd + exact.c * qd + exact.g;
        [
            (arm.mass_matrix(q, &mut ws) - exact.d).abs().max(),
            (arm.coriolis_matrix(q, qd, &mut ws) - exact.c).abs().max(),
            (arm.gravity_torque(q, &mut ws) - exact.g).abs().max(),
            (arm.inverse_dynamics(q, qd, qdd, &mut ws) - tau).abs().max(),
        ]
        .into_iter()
        .fold(0.0, f64::max)
    });
    println!("rr closed forms: largest deviation {worst:.1e}");
    assert!(worst <= 1e-10, "largest deviation from the closed forms: {worst:e}");
}

fn mass_matrix_is_symmetric_positive_definite<const N: usize>(arm: &Arm<N>) {
    let mut ws = Workspace::new();
    let worst_asymmetry = worst_over_states::<N>(2, |q, _, _| {
        let d = arm.mass_matrix(q, &mut ws);
        let dynamic = nalgebra::DMatrix::from_column_slice(N, N, d.as_slice());
        let smallest = dynamic.symmetric_eigenvalues().min();
        assert!(
            smallest > 0.0,
            "{}: D(q) has eigenvalue {smallest} at q = {q:?}",
            arm.name
        );
        (d - d.transpose()).abs().max()
    });
    assert!(worst_asymmetry <= 1e-14, "{}: asymmetry {worst_asymmetry:e}", arm.name);
}

#[test]
fn mass_matrices_are_symmetric_positive_definite() {
    mass_matrix_is_symmetric_positive_definite(&rr());
    mass_matrix_is_symmetric_positive_definite(&scara());
    mass_matrix_is_symmetric_positive_definite(&ur10());
}

/// Ḋ − 2C is skew-symmetric, with Ḋ by central differences along q̇.
fn skew_symmetry<const N: usize>(arm: &Arm<N>) -> f64 {
    let mut ws = Workspace::new();
    let step = 1e-6;
    worst_over_states::<N>(3, |q, qd, _| {
        let d_dot: JointMatrix<N> =
            (arm.mass_matrix(&(q + qd * step), &mut ws) - arm.mass_matrix(&(q - qd * step), &mut ws)) / (2.0 * step);
        let n = d_dot - arm.coriolis_matrix(q, qd, &mut ws) * 2.0;
        (n + n.transpose()).abs().max() / (1.0 + d_dot.abs().max())
    })
}

#[test]
fn d_dot_minus_two_c_is_skew_symmetric() {
    for (name, worst) in [
        ("rr", skew_symmetry(&rr())),
        ("scara", skew_symmetry(&scara())),
        ("ur10", skew_symmetry(&ur10())),
    ] {
        println!("{name}: skew symmetry of Ḋ − 2C, largest |N + Nᵀ| relative to |Ḋ| {worst:.1e}");
        assert!(worst <= 1e-7, "{name}: |N + Nᵀ| = {worst:e}");
    }
}

/// C q̇ + F q̇ + g = n(q, q̇), and RNEA = D q̈ + n.
fn equations_of_motion_agree<const N: usize>(arm: &Arm<N>) -> f64 {
    let mut arm = arm.clone();
    arm.friction = JointVector::from_fn(|i, _| 0.1 * (i + 1) as f64);
    let mut ws = Workspace::new();
    worst_over_states::<N>(4, |q, qd, qdd| {
        let composed = arm.mass_matrix(q, &mut ws) * qdd
            + arm.coriolis_matrix(q, qd, &mut ws) * qd
            + arm.friction.component_mul(qd)
            + arm.gravity_torque(q, &mut ws);
        let rnea = arm.inverse_dynamics(q, qd, qdd, &mut ws);
        (composed - rnea).abs().max() / (1.0 + rnea.abs().max())
    })
}

#[test]
fn mass_coriolis_gravity_compose_to_rnea() {
    for (name, worst) in [
        ("rr", equations_of_motion_agree(&rr())),
        ("scara", equations_of_motion_agree(&scara())),
        ("ur10", equations_of_motion_agree(&ur10())),
    ] {
        println!("{name}: D q̈ + C q̇ + F q̇ + g vs RNEA {worst:.1e}");
        assert!(worst <= 1e-12, "{name}: {worst:e}");
    }
}

fn inverse_of_forward<const N: usize>(arm: &Arm<N>) -> f64 {
    let mut ws = Workspace::new();
    worst_over_states::<N>(5, |q, qd, tau| {
        let tau = tau * 10.0;
        let qdd = arm.forward_dynamics(q, qd, &tau, &mut ws).unwrap();
        (arm.inverse_dynamics(q, qd, &qdd, &mut ws) - tau).abs().max() / (1.0 + tau.abs().max())
    })
}

#[test]
fn inverse_dynamics_of_forward_dynamics_returns_tau() {
    for (name, worst) in [
        ("rr", inverse_of_forward(&rr())),
        ("scara", inverse_of_forward(&scara())),
        ("ur10", inverse_of_forward(&ur10())),
    ] {
        println!("{name}: ID(FD(τ)) vs τ {worst:.1e}");
        assert!(worst <= 1e-12, "{name}: {worst:e}");
    }
}

/// The plain product of eq. 3.1 matrices, written out independently of the library.
fn plain_forward_kinematics<const N: usize>(arm: &Arm<N>, q: &JointVector<N>) -> Matrix4<f64> {
    let mut total = Matrix4::identity();
    for (joint, &qi) in arm.joints.iter().zip(q.iter()) {
        let Joint::Dh(row) = joint else {
            panic!("the thesis arms are DH arms");
        };
        let (theta, d) = match row.kind {
            JointKind::Revolute => (row.theta + qi, row.d),
            JointKind::Prismatic => (row.theta, row.d + qi),
        };
        let (st, ct, sa, ca) = (theta.sin(), theta.cos(), row.alpha.sin(), row.alpha.cos());
        #[rustfmt::skip]
        let a = Matrix4::new(
            ct, -st * ca,  st * sa, row.a * ct,
            st,  ct * ca, -ct * sa, row.a * st,
            0.0,      sa,       ca,          d,
            0.0,     0.0,      0.0,        1.0,
        );
        total *= a;
    }
    total
}

fn kinematics_errors<const N: usize>(arm: &Arm<N>) -> (f64, f64) {
    let mut ws = Workspace::new();
    let mut worst_pose: f64 = 0.0;
    let worst_jacobian = worst_over_states::<N>(6, |q, qd, _| {
        let pose = arm.forward_kinematics(q, &mut ws).to_homogeneous();
        worst_pose = worst_pose.max((pose - plain_forward_kinematics(arm, q)).abs().max());
        // Jacobian times q̇ against the finite-difference velocity of the end-effector
        // origin and the angular velocity from the rotation's rate, Ṙ Rᵀ.
        let step = 1e-6;
        let ahead = plain_forward_kinematics(arm, &(q + qd * step));
        let behind = plain_forward_kinematics(arm, &(q - qd * step));
        let linear = (ahead.fixed_view::<3, 1>(0, 3) - behind.fixed_view::<3, 1>(0, 3)) / (2.0 * step);
        let rotation_rate = (ahead.fixed_view::<3, 3>(0, 0) - behind.fixed_view::<3, 3>(0, 0)) / (2.0 * step);
        let omega_hat = rotation_rate * pose.fixed_view::<3, 3>(0, 0).transpose();
        let angular = nalgebra::Vector3::new(omega_hat[(2, 1)], omega_hat[(0, 2)], omega_hat[(1, 0)]);
        let twist: SMatrix<f64, 6, 1> = arm.jacobian(q, &mut ws) * qd;
        (twist.fixed_rows::<3>(0) - linear)
            .abs()
            .max()
            .max((twist.fixed_rows::<3>(3) - angular).abs().max())
    });
    (worst_pose, worst_jacobian)
}

#[test]
fn kinematics_match_the_plain_dh_product_and_its_derivative() {
    for (name, (pose, jacobian)) in [
        ("rr", kinematics_errors(&rr())),
        ("scara", kinematics_errors(&scara())),
        ("ur10", kinematics_errors(&ur10())),
    ] {
        println!("{name}: pose vs plain DH product {pose:.1e}, Jacobian vs finite differences {jacobian:.1e}");
        assert!(pose <= 1e-14, "{name}: pose error {pose:e}");
        assert!(jacobian <= 1e-7, "{name}: Jacobian error {jacobian:e}");
    }
}

#[test]
fn thesis_jacobians_of_rr_and_scara() {
    // eq. 3.22 for RR and the structure of eq. 3.26 for SCARA (z0 = z1 = z2 = z3 = +k
    // with table 5.4's α = 0, so the prismatic column is +k and ω has +1 for joint 4).
    let mut ws = Workspace::new();
    let q = JointVector::<2>::new(0.4, -0.9);
    let j = rr().jacobian(&q, &mut ws);
    let (l1, l2) = (0.3, 0.15);
    let (s1, c1, s12, c12) = (q[0].sin(), q[0].cos(), (q[0] + q[1]).sin(), (q[0] + q[1]).cos());
    #[rustfmt::skip]
    let expected = SMatrix::<f64, 6, 2>::new(
        -l1 * s1 - l2 * s12, -l2 * s12,
         l1 * c1 + l2 * c12,  l2 * c12,
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        1.0, 1.0,
    );
    assert!((j - expected).abs().max() < 1e-15);
    let j = scara().jacobian(&JointVector::<4>::new(0.3, 0.5, 0.1, -0.7), &mut Workspace::new());
    assert!(
        (j.column(2) - SMatrix::<f64, 6, 1>::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0))
            .abs()
            .max()
            < 1e-15
    );
    assert!((j.fixed_view::<3, 1>(3, 3) - nalgebra::Vector3::z()).abs().max() < 1e-15);
}

/// g(q) = ∂P/∂q by central differences.
fn gravity_is_gradient_of_potential<const N: usize>(arm: &Arm<N>) -> f64 {
    let mut ws = Workspace::new();
    let step = 1e-6;
    worst_over_states::<N>(7, |q, _, _| {
        let g = arm.gravity_torque(q, &mut ws);
        let gradient = JointVector::<N>::from_fn(|i, _| {
            let mut e = JointVector::<N>::zeros();
            e[i] = step;
            (arm.potential_energy(&(q + e), &mut ws) - arm.potential_energy(&(q - e), &mut ws)) / (2.0 * step)
        });
        (g - gradient).abs().max() / (1.0 + g.abs().max())
    })
}

#[test]
fn gravity_is_the_gradient_of_the_potential_energy() {
    for (name, worst) in [
        ("rr", gravity_is_gradient_of_potential(&rr())),
        ("scara", gravity_is_gradient_of_potential(&scara())),
        ("ur10", gravity_is_gradient_of_potential(&ur10())),
    ] {
        println!("{name}: g vs finite-difference gradient of P {worst:.1e}");
        assert!(worst <= 1e-8, "{name}: {worst:e}");
    }
}

#[test]
fn kinetic_energy_is_half_qd_d_qd() {
    fn check<const N: usize>(arm: &Arm<N>) -> f64 {
        let mut ws = Workspace::new();
        worst_over_states::<N>(8, |q, qd, _| {
            let quadratic = 0.5 * (qd.transpose() * arm.mass_matrix(q, &mut ws) * qd)[0];
            (arm.kinetic_energy(q, qd, &mut ws) - quadratic).abs() / (1.0 + quadratic)
        })
    }
    assert!(check(&rr()) <= 1e-13 && check(&scara()) <= 1e-13 && check(&ur10()) <= 1e-13);
}

/// Relative drift of K + P over 2 s of free motion (τ = 0, F = 0) with RK4 at `dt`.
pub fn energy_drift<const N: usize>(arm: &Arm<N>, start: ArmState<N>, dt: f64) -> f64 {
    let mut ws = Workspace::new();
    let initial = arm.total_energy(&start.q, &start.qd, &mut ws);
    let kinetic = arm.kinetic_energy(&start.q, &start.qd, &mut ws);
    let mut state = start;
    let steps = (2.0 / dt).round() as usize;
    let mut worst: f64 = 0.0;
    for k in 0..steps {
        state = arm
            .rk4_step(k as f64 * dt, &state, dt, |_, _| JointVector::zeros(), &mut ws)
            .unwrap();
        let energy = arm.total_energy(&state.q, &state.qd, &mut ws);
        // Relative to the energy in motion, so that a potential offset cannot hide drift.
        worst = worst.max((energy - initial).abs() / kinetic.max(1.0));
    }
    worst
}

#[test]
fn rk4_conserves_energy_of_free_motion() {
    // Large motions: 2-3 rad/s on every joint, released from a bent pose.
    let rr_drift = energy_drift(
        &rr(),
        ArmState::new(JointVector::<2>::new(0.3, -1.0), JointVector::<2>::new(3.0, -3.0)),
        1e-4,
    );
    let scara_drift = energy_drift(
        &scara(),
        ArmState::new(
            JointVector::<4>::new(0.2, 1.0, 0.1, -0.5),
            JointVector::<4>::new(2.0, -3.0, 0.5, 3.0),
        ),
        1e-4,
    );
    let ur10_drift = energy_drift(
        &ur10(),
        ArmState::new(
            JointVector::from_fn(|i, _| 0.3 * i as f64 - 0.7),
            JointVector::from_fn(|i, _| 2.0 - 0.5 * i as f64),
        ),
        1e-4,
    );
    for (name, drift) in [("rr", rr_drift), ("scara", scara_drift), ("ur10", ur10_drift)] {
        println!("{name}: relative energy drift over 2 s {drift:.1e}");
        assert!(drift <= 1e-8, "{name}: relative energy drift {drift:e}");
    }
}
