//! Dumps our dynamics at random states, one JSON object per line, for the Pinocchio
//! oracle in `tests/python/test_dynamics_pinocchio.py`.
//!
//! ```text
//! cargo run --release --example dynamics_dump -- --arm ur10 --count 50 --seed 7
//! ```
//!
//! Each line: `{"arm", "q", "qd", "qdd", "tau", "mass_matrix", "gravity", "qdd_forward",
//! "ee_position", "jacobian", "kinetic_energy", "friction"}` where `tau` is the inverse
//! dynamics at (q, qd, qdd), `qdd_forward` the forward dynamics of that `tau`, matrices are
//! row-major nested lists and `jacobian` is 6×N (linear rows first, base frame).
//!
//! The JSON is written by hand (no JSON crate); numbers use Rust's shortest round-trip
//! exponent form, which is valid JSON. A forward-dynamics error or a non-finite number makes
//! the program exit non-zero rather than print something the oracle might misread.

use std::fmt::Write as _;
use std::process::ExitCode;

use nalgebra::SMatrix;
use robofmu::dynamics::{Arm, JointVector, Workspace};
use robofmu::fmu::Robot;

#[path = "common/splitmix.rs"]
mod splitmix;

use splitmix::SplitMix64;

fn number(out: &mut String, x: f64) -> Result<(), String> {
    if !x.is_finite() {
        return Err(format!("non-finite number {x}"));
    }
    write!(out, "{x:e}").map_err(|e| e.to_string())
}

fn vector(out: &mut String, values: impl IntoIterator<Item = f64>) -> Result<(), String> {
    out.push('[');
    for (k, x) in values.into_iter().enumerate() {
        if k > 0 {
            out.push_str(", ");
        }
        number(out, x)?;
    }
    out.push(']');
    Ok(())
}

fn matrix<const R: usize, const C: usize>(out: &mut String, m: &SMatrix<f64, R, C>) -> Result<(), String> {
    out.push('[');
    for r in 0..R {
        if r > 0 {
            out.push_str(", ");
        }
        vector(out, m.row(r).iter().copied())?;
    }
    out.push(']');
    Ok(())
}

/// Sampling box per joint: revolute joints over a full turn, the SCARA's prismatic joint 3
/// (in m) over ±0.3.
fn position_range(arm_name: &str, joint: usize) -> (f64, f64) {
    if arm_name == "scara" && joint == 2 {
        (-0.3, 0.3)
    } else {
        (-std::f64::consts::PI, std::f64::consts::PI)
    }
}

fn dump<const N: usize>(name: &str, arm: &Arm<N>, count: usize, rng: &mut SplitMix64) -> Result<(), String> {
    let mut ws = Workspace::<N>::new();
    let mut lines = String::new();
    for _ in 0..count {
        let q = JointVector::<N>::from_fn(|i, _| {
            let (lo, hi) = position_range(name, i);
            rng.uniform(lo, hi)
        });
        let qd = JointVector::<N>::from_fn(|_, _| rng.uniform(-2.0, 2.0));
        let qdd = JointVector::<N>::from_fn(|_, _| rng.uniform(-5.0, 5.0));

        let tau = arm.inverse_dynamics(&q, &qd, &qdd, &mut ws);
        let mass = arm.mass_matrix(&q, &mut ws);
        let gravity = arm.gravity_torque(&q, &mut ws);
        let qdd_forward = arm
            .forward_dynamics(&q, &qd, &tau, &mut ws)
            .map_err(|e| format!("forward dynamics failed at q = {q:?}: {e:?}"))?;
        let pose = arm.end_effector_pose(&q, &mut ws);
        let jacobian = arm.jacobian(&q, &mut ws);
        let kinetic = arm.kinetic_energy(&q, &qd, &mut ws);

        let mut line = String::new();
        write!(line, "{{\"arm\": \"{name}\", \"q\": ").map_err(|e| e.to_string())?;
        vector(&mut line, q.iter().copied())?;
        line.push_str(", \"qd\": ");
        vector(&mut line, qd.iter().copied())?;
        line.push_str(", \"qdd\": ");
        vector(&mut line, qdd.iter().copied())?;
        line.push_str(", \"tau\": ");
        vector(&mut line, tau.iter().copied())?;
        line.push_str(", \"mass_matrix\": ");
        matrix(&mut line, &mass)?;
        line.push_str(", \"gravity\": ");
        vector(&mut line, gravity.iter().copied())?;
        line.push_str(", \"qdd_forward\": ");
        vector(&mut line, qdd_forward.iter().copied())?;
        line.push_str(", \"ee_position\": ");
        vector(&mut line, pose.translation.vector.iter().copied())?;
        line.push_str(", \"jacobian\": ");
        matrix(&mut line, &jacobian)?;
        line.push_str(", \"kinetic_energy\": ");
        number(&mut line, kinetic)?;
        line.push_str(", \"friction\": ");
        vector(&mut line, arm.friction.iter().copied())?;
        line.push_str("}\n");
        lines.push_str(&line);
    }
    print!("{lines}");
    Ok(())
}

fn run() -> Result<(), String> {
    let mut arm = String::from("ur10");
    let mut count = 50usize;
    let mut seed = 7u64;
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{flag} needs a value"));
        match flag.as_str() {
            "--arm" => arm = value()?,
            "--count" => count = value()?.parse().map_err(|e| format!("--count: {e}"))?,
            "--seed" => seed = value()?.parse().map_err(|e| format!("--seed: {e}"))?,
            // Which build of the dynamics runs here (tests/python/test_cpu_dispatch.py).
            "--cpu-path" => {
                println!("{}", robofmu::dynamics::cpu_path());
                return Ok(());
            }
            "-h" | "--help" => {
                println!(
                    "usage: dynamics_dump [--arm rr|scara|ur10|<built-in arm>] [--count N] [--seed S] | --cpu-path"
                );
                return Ok(());
            }
            other => return Err(format!("unknown argument {other:?}")),
        }
    }
    let mut rng = SplitMix64(seed);
    // Any built-in arm of the registry (src/arms.rs).
    let robot = Robot::builtin(&arm).ok_or_else(|| {
        let known: Vec<&str> = Robot::all().map(Robot::name).collect();
        format!("unknown arm {arm:?} (one of {})", known.join(", "))
    })?;
    robofmu::with_joint_count!(robot.dof(), N => dump(robot.name(), &robot.arm::<N>()?, count, &mut rng),
        else Err(format!("{} joints are not supported", robot.dof())))
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("dynamics_dump: {message}");
            ExitCode::FAILURE
        }
    }
}
