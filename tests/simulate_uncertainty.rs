//! The plant's uncertainty: seeded, platform-independent perturbation within ±p; the
//! payload at the end effector; friction; disturbance kinds.

use nalgebra::Vector3;
use robofmu::dynamics::{ArmState, JointVector, STANDARD_GRAVITY, Workspace, rr, scara, ur10};
use robofmu::uncertainty::{
    DRAWS_PER_LINK, Disturbance, DisturbanceKind, PERTURBATION_STREAM, Perturbation, PerturbationRng, PlantModel,
    Uncertainty,
};

/// PCG-XSH-RR 64/32 written from O'Neill's paper and pcg-c's `pcg32_srandom_r` /
/// `pcg32_random_r`, independently of rand_pcg.
struct ReferencePcg32 {
    state: u64,
    increment: u64,
}

impl ReferencePcg32 {
    fn new(init_state: u64, init_sequence: u64) -> Self {
        let mut rng = Self {
            state: 0,
            increment: (init_sequence << 1) | 1,
        };
        rng.next();
        rng.state = rng.state.wrapping_add(init_state);
        rng.next();
        rng
    }

    fn next(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(6364136223846793005).wrapping_add(self.increment);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        (xorshifted >> rot) | (xorshifted.wrapping_shl((!rot).wrapping_add(1) & 31))
    }

    /// The documented uniform mapping of `robofmu::uncertainty`.
    fn symmetric(&mut self) -> f64 {
        let low = self.next() as u64;
        let high = self.next() as u64;
        let u = (((high << 32) | low) >> 11) as f64 / 2f64.powi(53);
        2.0 * u - 1.0
    }
}

#[test]
fn reference_pcg32_matches_the_published_demo_output() {
    // pcg32-demo (pcg-c-basic) with seed 42, sequence 54.
    let mut rng = ReferencePcg32::new(42, 54);
    let expected = [
        0xa15c02b7u32,
        0x7b47f409,
        0xba1d3330,
        0x83d2f293,
        0xbfa4784b,
        0xcbed606e,
    ];
    for value in expected {
        assert_eq!(rng.next(), value);
    }
}

#[test]
fn perturbation_rng_is_pcg32_on_the_documented_stream() {
    let mut ours = PerturbationRng::new(2024);
    let mut reference = ReferencePcg32::new(2024, PERTURBATION_STREAM);
    for _ in 0..64 {
        assert_eq!(ours.next_u32(), reference.next());
    }
    let mut ours = PerturbationRng::new(99);
    let mut reference = ReferencePcg32::new(99, PERTURBATION_STREAM);
    for _ in 0..64 {
        assert_eq!(ours.next_symmetric().to_bits(), reference.symmetric().to_bits());
    }
}

#[test]
fn same_seed_gives_the_same_arm_known_answer() {
    let nominal = ur10();
    let uncertainty = Uncertainty::<6> {
        perturbation: Perturbation::new(0.2, 2024),
        ..Uncertainty::nominal()
    };
    let plant = uncertainty.apply(&nominal).unwrap();
    // Independent recomputation of every link's mass: draw 0 of each link's 7.
    let mut reference = ReferencePcg32::new(2024, PERTURBATION_STREAM);
    for (i, link) in plant.arm.links.iter().enumerate() {
        let x = reference.symmetric();
        let expected = nominal.links[i].mass * (1.0 + 0.2 * x);
        assert_eq!(link.mass.to_bits(), expected.to_bits(), "link {}", i + 1);
        for _ in 1..DRAWS_PER_LINK {
            reference.symmetric();
        }
    }
    // Known answer, pinned: link 1 of the UR10 (7.1 kg) with seed 2024, p = 0.2.
    assert_eq!(plant.arm.links[0].mass, KNOWN_UR10_LINK1_MASS_SEED_2024);
    assert_eq!(uncertainty.apply(&nominal).unwrap(), plant);
    let other = Uncertainty::<6> {
        perturbation: Perturbation::new(0.2, 2025),
        ..Uncertainty::nominal()
    };
    assert_ne!(
        other.apply(&nominal).unwrap().arm.links[0].mass,
        plant.arm.links[0].mass
    );
}

/// Computed once and cross-checked with a Python reimplementation of PCG32.
const KNOWN_UR10_LINK1_MASS_SEED_2024: f64 = 6.575343107254844;

#[test]
fn perturbation_stays_within_plus_minus_p_and_reaches_near_both_ends() {
    let nominal = scara();
    let p = 0.3;
    let (mut lowest, mut highest) = (f64::INFINITY, f64::NEG_INFINITY);
    for seed in 0..200 {
        let plant = Uncertainty::<4> {
            perturbation: Perturbation::new(p, seed),
            ..Uncertainty::nominal()
        }
        .apply(&nominal)
        .unwrap();
        for (link, base) in plant.arm.links.iter().zip(nominal.links.iter()) {
            let mut ratios = vec![link.mass / base.mass];
            for k in 0..3 {
                if base.center_of_mass[k] != 0.0 {
                    ratios.push(link.center_of_mass[k] / base.center_of_mass[k]);
                } else {
                    assert_eq!(link.center_of_mass[k], 0.0);
                }
                ratios.push(link.inertia[(k, k)] / base.inertia[(k, k)]);
            }
            for ratio in ratios {
                assert!((1.0 - p..1.0 + p).contains(&ratio), "ratio {ratio} outside ±{p}");
                lowest = lowest.min(ratio);
                highest = highest.max(ratio);
            }
            assert!(link.mass > 0.0);
            assert!(link.inertia.symmetric_eigenvalues().iter().all(|&e| e >= 0.0));
        }
        plant.arm.check().unwrap();
    }
    assert!(
        lowest < 1.0 - 0.95 * p && highest > 1.0 + 0.95 * p,
        "{lowest} {highest}"
    );
}

#[test]
fn payload_adds_a_point_mass_at_the_end_effector() {
    let nominal = rr();
    let payload = 1.5;
    let plant = Uncertainty::<2> {
        payload_mass: payload,
        ..Uncertainty::nominal()
    }
    .apply(&nominal)
    .unwrap();
    let (before, after) = (nominal.links[1], plant.arm.links[1]);
    assert_eq!(plant.arm.links[0], nominal.links[0]);
    assert!((after.mass - (before.mass + payload)).abs() < 1e-12);
    // COM moves towards the frame-2 origin (the tip): (m c + m_p · 0) / (m + m_p).
    let expected_com = before.center_of_mass * before.mass / (before.mass + payload);
    assert!((after.center_of_mass - expected_com).norm() < 1e-12);
    // Physics: at q = 0 the tip is at x = l1 + l2, so the extra gravity torque is
    // m_p g (l1 + l2) on joint 1 and m_p g l2 on joint 2.
    let mut ws = Workspace::new();
    let q = JointVector::<2>::zeros();
    let extra = plant.arm.gravity_torque(&q, &mut ws) - nominal.gravity_torque(&q, &mut ws);
    assert!((extra[0] - payload * STANDARD_GRAVITY * 0.45).abs() < 1e-9, "{extra}");
    assert!((extra[1] - payload * STANDARD_GRAVITY * 0.15).abs() < 1e-9, "{extra}");
}

#[test]
fn payload_goes_on_after_the_perturbation() {
    let nominal = ur10();
    let perturbed = Uncertainty::<6> {
        perturbation: Perturbation::new(0.1, 5),
        ..Uncertainty::nominal()
    }
    .apply(&nominal)
    .unwrap();
    let loaded = Uncertainty::<6> {
        perturbation: Perturbation::new(0.1, 5),
        payload_mass: 2.0,
        ..Uncertainty::nominal()
    }
    .apply(&nominal)
    .unwrap();
    let end = perturbed.arm.links[5].with_point_mass(2.0, Vector3::zeros());
    assert_eq!(loaded.arm.links[5], end);
    assert_eq!(loaded.arm.links[..5], perturbed.arm.links[..5]);
}

#[test]
fn friction_is_added_per_joint() {
    let plant = Uncertainty::<2> {
        friction: JointVector::<2>::new(0.5, 0.25),
        ..Uncertainty::nominal()
    }
    .apply(&rr())
    .unwrap();
    assert_eq!(plant.arm.friction, JointVector::<2>::new(0.5, 0.25));
    let mut ws = Workspace::new();
    let (q, qd) = (JointVector::<2>::new(0.3, -0.2), JointVector::<2>::new(2.0, -4.0));
    let difference = plant.arm.nonlinear_effects(&q, &qd, &mut ws) - rr().nonlinear_effects(&q, &qd, &mut ws);
    assert!((difference - JointVector::<2>::new(1.0, -1.0)).norm() < 1e-12);
}

#[test]
fn disturbance_kinds_evaluate_as_documented() {
    let amplitude = JointVector::<2>::new(3.0, -1.0);
    let omega = JointVector::<2>::new(2.0, 5.0);
    let phase = JointVector::<2>::new(0.0, 0.5);
    let none = Disturbance::from_parameters(DisturbanceKind::None, amplitude, omega, phase);
    let constant = Disturbance::from_parameters(DisturbanceKind::Constant, amplitude, omega, phase);
    let sinusoidal = Disturbance::from_parameters(DisturbanceKind::Sinusoidal, amplitude, omega, phase);
    assert_eq!(DisturbanceKind::from_code(2), Some(DisturbanceKind::Sinusoidal));
    assert_eq!(DisturbanceKind::from_code(3), None);
    for t in [0.0, 0.37, 4.2] {
        assert_eq!(none.at(t), JointVector::<2>::zeros());
        assert_eq!(constant.at(t), amplitude);
        let expected = JointVector::<2>::new(3.0 * (2.0 * t).sin(), -(5.0 * t + 0.5).sin());
        assert!((sinusoidal.at(t) - expected).norm() < 1e-15);
    }
}

#[test]
fn a_constant_disturbance_acts_exactly_like_extra_torque() {
    let d = JointVector::<2>::new(2.0, -0.5);
    let disturbed = PlantModel {
        arm: rr(),
        disturbance: Disturbance::Constant { torque: d },
    };
    let undisturbed = PlantModel::nominal(rr());
    let mut ws = Workspace::new();
    let start = ArmState::new(JointVector::<2>::new(0.1, 0.2), JointVector::<2>::zeros());
    let a = disturbed
        .advance(0.0, &start, 0.01, 1e-3, &JointVector::zeros(), &mut ws)
        .unwrap();
    let b = undisturbed.advance(0.0, &start, 0.01, 1e-3, &d, &mut ws).unwrap();
    assert_eq!(a, b);
}

#[test]
fn a_sinusoidal_disturbance_is_evaluated_at_the_stage_times_not_held() {
    let disturbance = Disturbance::Sinusoidal {
        amplitude: JointVector::<2>::new(5.0, 5.0),
        omega: JointVector::<2>::new(40.0, 40.0),
        phase: JointVector::<2>::zeros(),
    };
    let plant = PlantModel { arm: rr(), disturbance };
    let mut ws = Workspace::new();
    let start = ArmState::new(JointVector::<2>::new(0.1, 0.2), JointVector::<2>::zeros());
    let t0 = 0.1;
    let stepped = plant
        .advance(t0, &start, 0.02, 1e-3, &JointVector::zeros(), &mut ws)
        .unwrap();
    let held = disturbance.at(t0);
    let held_run = plant
        .arm
        .integrate(t0, &start, 0.02, 1e-3, |_, _| held, &mut ws)
        .unwrap();
    let by_hand = plant
        .arm
        .integrate(t0, &start, 0.02, 1e-3, |t, _| disturbance.at(t), &mut ws)
        .unwrap();
    assert_eq!(stepped, by_hand);
    assert!((stepped.q - held_run.q).norm() > 1e-6);
}
