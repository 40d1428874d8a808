//! A counting global allocator (allocation-counter) proves that no dynamics evaluation and no RK4 step touches
//! the heap. This binary holds this one test only, so no other thread allocates meanwhile.

use robofmu::dynamics::{Arm, ArmState, JointVector, Workspace, rr, scara, ur10};

/// Heap allocations (and reallocations) made while `f` runs, counted by the
/// allocation-counter crate's global allocator.
fn allocations_during(f: impl FnMut()) -> u64 {
    allocation_counter::measure(f).count_total
}

/// One named dynamics call on a workspace, returning a number to keep it alive.
type Case<'a, const N: usize> = (&'static str, &'a mut dyn FnMut(&mut Workspace<N>) -> f64);

fn check_arm<const N: usize>(arm: &Arm<N>) {
    let mut ws = Workspace::<N>::new();
    let q = JointVector::<N>::from_fn(|i, _| 0.1 + 0.2 * i as f64);
    let qd = JointVector::<N>::from_fn(|i, _| 0.5 - 0.1 * i as f64);
    let qdd = JointVector::<N>::from_fn(|i, _| 1.0 - 0.3 * i as f64);
    let state = ArmState::new(q, qd);
    let mut sink = 0.0;
    let cases: [Case<N>; 11] = [
        ("forward_kinematics", &mut |ws| {
            arm.forward_kinematics(&q, ws).translation.vector[0]
        }),
        ("jacobian", &mut |ws| arm.jacobian(&q, ws)[(0, 0)]),
        ("mass_matrix", &mut |ws| arm.mass_matrix(&q, ws)[(0, 0)]),
        ("coriolis_matrix", &mut |ws| arm.coriolis_matrix(&q, &qd, ws)[(0, 0)]),
        ("gravity_torque", &mut |ws| arm.gravity_torque(&q, ws)[0]),
        ("nonlinear_effects", &mut |ws| arm.nonlinear_effects(&q, &qd, ws)[0]),
        ("inverse_dynamics", &mut |ws| arm.inverse_dynamics(&q, &qd, &qdd, ws)[0]),
        ("forward_dynamics", &mut |ws| {
            arm.forward_dynamics(&q, &qd, &qdd, ws).unwrap()[0]
        }),
        ("total_energy", &mut |ws| arm.total_energy(&q, &qd, ws)),
        ("rk4_step", &mut |ws| {
            arm.rk4_step(0.0, &state, 1e-3, |_, _| qdd, ws).unwrap().q[0]
        }),
        ("integrate", &mut |ws| {
            arm.integrate(0.0, &state, 1e-2, 1e-3, |t, _| qdd * t, ws).unwrap().q[0]
        }),
    ];
    for (name, case) in cases {
        let count = allocations_during(|| sink += case(&mut ws));
        assert_eq!(count, 0, "{}: {name} allocated {count} times", arm.name);
    }
    assert!(sink.is_finite());
}

#[test]
fn no_dynamics_call_allocates() {
    check_arm(&rr());
    check_arm(&scara());
    check_arm(&ur10());
    // Placed joints (the URDF form), and an arm loaded from a file (its name on the heap).
    check_arm(&scara().to_placed());
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("arms/ur10.toml");
    let loaded = robofmu::arm_file::load_arm(&path, None).unwrap().to_arm::<6>().unwrap();
    check_arm(&loaded.to_placed());
    // The counter works: a Vec allocates.
    assert!(allocations_during(|| drop(std::hint::black_box(vec![1u8; 16]))) > 0);
}
