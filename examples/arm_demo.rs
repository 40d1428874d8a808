//! Simulates each built-in arm swinging freely under gravity for 2 s (τ = 0) with RK4 at
//! 1 ms and prints where the end effector went and how well energy was kept: a quick
//! look at the dynamics without any FMU.
//!
//! `cargo run --release --example arm_demo`

use robofmu::dynamics::{Arm, ArmState, JointVector, Workspace, rr, scara, ur10};

fn swing<const N: usize>(arm: &Arm<N>, start: ArmState<N>) {
    let mut ws = Workspace::<N>::new();
    let (dt, duration) = (1e-3, 2.0);
    let initial_energy = arm.total_energy(&start.q, &start.qd, &mut ws);
    let mut state = start;
    let steps = (duration / dt) as usize;
    let clock = std::time::Instant::now();
    for k in 0..steps {
        state = arm
            .rk4_step(k as f64 * dt, &state, dt, |_, _| JointVector::zeros(), &mut ws)
            .expect("free swing");
    }
    let elapsed = clock.elapsed();
    let end = arm.forward_kinematics(&state.q, &mut ws).translation.vector;
    let energy = arm.total_energy(&state.q, &state.qd, &mut ws);
    println!(
        "{:>5}: {} joints, end effector after {duration} s at ({:+.4}, {:+.4}, {:+.4}) m, \
         energy {:+.6} J -> {:+.6} J, {steps} RK4 steps in {:.2} ms",
        arm.name,
        N,
        end.x,
        end.y,
        end.z,
        initial_energy,
        energy,
        elapsed.as_secs_f64() * 1e3
    );
    let gravity_at_start = arm.gravity_torque(&start.q, &mut ws);
    println!("       g(q0) = {:.4?}", gravity_at_start.as_slice());
}

fn main() {
    swing(&rr(), ArmState::zeros());
    swing(
        &scara(),
        ArmState::new(JointVector::zeros(), JointVector::from_element(0.5)),
    );
    swing(
        &ur10(),
        ArmState::new(JointVector::from_fn(|i, _| 0.2 * i as f64), JointVector::zeros()),
    );
}
