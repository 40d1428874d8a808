//! Loads an arm (a URDF or an arm file) and dumps its dynamics at random states, one JSON
//! object per line, for the Pinocchio oracle in `tests/python/test_urdf_pinocchio.py`.
//!
//! ```text
//! cargo run --example urdf_dump -- --arm FILE [--tip LINK] [--count N] [--seed S]
//! ```
//!
//! The first line describes the loaded chain: `{"name", "joints": [names], "kinds",
//! "friction", "coulomb_friction", "coulomb_smoothing_speed", "lower", "upper"}` (an
//! infinite limit is printed as null). Then one line per
//! state: `{"q", "qd", "qdd", "tau", "mass_matrix", "nonlinear_effects", "gravity",
//! "qdd_forward"}`, where `tau` is the inverse dynamics at (q, qd, qdd) and `qdd_forward`
//! the forward dynamics of `tau`; both, and `nonlinear_effects`, include the friction
//! F q̇ + F_c tanh(q̇ / v_s). q is uniform within finite position limits, else in [−π, π]; q̇ in
//! [−2, 2], q̈ in [−5, 5].

use std::path::PathBuf;
use std::process::ExitCode;

use robofmu::arm_file::load_arm;
use robofmu::dynamics::description::{ArmDescription, MAX_JOINTS};
use robofmu::dynamics::{JointKind, JointVector, Workspace};

#[path = "common/splitmix.rs"]
mod splitmix;

use splitmix::SplitMix64;

/// A JSON number list; non-finite numbers are an error (`null` where `allow_infinite`).
fn list(values: impl IntoIterator<Item = f64>, allow_infinite: bool) -> Result<String, String> {
    let mut items = Vec::new();
    for x in values {
        if x.is_finite() {
            items.push(format!("{x:e}"));
        } else if allow_infinite && x.is_infinite() {
            items.push("null".into());
        } else {
            return Err(format!("non-finite number {x}"));
        }
    }
    Ok(format!("[{}]", items.join(", ")))
}

fn dump<const N: usize>(description: &ArmDescription, count: usize, seed: u64) -> Result<(), String> {
    let arm = description.to_arm::<N>().map_err(|e| e.to_string())?;
    let joints = &description.joints;
    let names: Vec<String> = joints.iter().map(|j| format!("{:?}", j.name)).collect();
    let kinds: Vec<&str> = joints
        .iter()
        .map(|j| match j.joint.kind() {
            JointKind::Revolute => "\"revolute\"",
            JointKind::Prismatic => "\"prismatic\"",
        })
        .collect();
    println!(
        "{{\"name\": {:?}, \"joints\": [{}], \"kinds\": [{}], \"friction\": {}, \"coulomb_friction\": {}, \"coulomb_smoothing_speed\": {}, \"lower\": {}, \"upper\": {}}}",
        description.name,
        names.join(", "),
        kinds.join(", "),
        list(joints.iter().map(|j| j.friction), false)?,
        list(joints.iter().map(|j| j.coulomb_friction), false)?,
        robofmu::dynamics::COULOMB_SMOOTHING_SPEED,
        list(joints.iter().map(|j| j.limits.lower), true)?,
        list(joints.iter().map(|j| j.limits.upper), true)?,
    );
    let mut rng = SplitMix64(seed);
    let mut ws = Workspace::<N>::new();
    for _ in 0..count {
        let q = JointVector::<N>::from_fn(|i, _| {
            let limits = &joints[i].limits;
            if limits.lower.is_finite() && limits.upper.is_finite() {
                rng.uniform(limits.lower, limits.upper)
            } else {
                rng.uniform(-std::f64::consts::PI, std::f64::consts::PI)
            }
        });
        let qd = JointVector::<N>::from_fn(|_, _| rng.uniform(-2.0, 2.0));
        let qdd = JointVector::<N>::from_fn(|_, _| rng.uniform(-5.0, 5.0));
        let tau = arm.inverse_dynamics(&q, &qd, &qdd, &mut ws);
        let (mass, bias) = arm.mass_matrix_and_nonlinear_effects(&q, &qd, &mut ws);
        let gravity = arm.gravity_torque(&q, &mut ws);
        let qdd_forward = arm
            .forward_dynamics(&q, &qd, &tau, &mut ws)
            .map_err(|e| format!("forward dynamics failed at q = {q:?}: {e}"))?;
        let rows: Vec<String> = (0..N)
            .map(|r| list(mass.row(r).iter().copied(), false))
            .collect::<Result<_, _>>()?;
        println!(
            "{{\"q\": {}, \"qd\": {}, \"qdd\": {}, \"tau\": {}, \"mass_matrix\": [{}], \"nonlinear_effects\": {}, \"gravity\": {}, \"qdd_forward\": {}}}",
            list(q.iter().copied(), false)?,
            list(qd.iter().copied(), false)?,
            list(qdd.iter().copied(), false)?,
            list(tau.iter().copied(), false)?,
            rows.join(", "),
            list(bias.iter().copied(), false)?,
            list(gravity.iter().copied(), false)?,
            list(qdd_forward.iter().copied(), false)?,
        );
    }
    Ok(())
}

/// Runs `dump::<N>` for the description's joint count, N = 1 ..= MAX_JOINTS.
macro_rules! dispatch {
    ($description:expr, $count:expr, $seed:expr, $($n:literal)*) => {
        match $description.dof() {
            $($n => dump::<$n>($description, $count, $seed),)*
            other => Err(format!("{other} joints: at most {MAX_JOINTS} are supported")),
        }
    };
}

fn run() -> Result<(), String> {
    let mut path: Option<PathBuf> = None;
    let mut tip: Option<String> = None;
    let mut count = 20usize;
    let mut seed = 7u64;
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{flag} needs a value"));
        match flag.as_str() {
            "--arm" => path = Some(value()?.into()),
            "--tip" => tip = Some(value()?),
            "--count" => count = value()?.parse().map_err(|e| format!("--count: {e}"))?,
            "--seed" => seed = value()?.parse().map_err(|e| format!("--seed: {e}"))?,
            "-h" | "--help" => {
                println!("usage: urdf_dump --arm FILE [--tip LINK] [--count N] [--seed S]");
                return Ok(());
            }
            other => return Err(format!("unknown argument {other:?}")),
        }
    }
    let path = path.ok_or("--arm FILE is required")?;
    let description = load_arm(&path, tip.as_deref()).map_err(|e| e.to_string())?;
    dispatch!(&description, count, seed, 1 2 3 4 5 6 7 8 9 10 11 12)
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("urdf_dump: {message}");
            ExitCode::FAILURE
        }
    }
}
