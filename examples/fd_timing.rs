//! Time per call of our forward dynamics, with the protocol of
//! `benches/pinocchio/forward_dynamics.cpp` so that `scripts/bench_pinocchio.sh` can put
//! the two side by side: R repeats of N back-to-back calls at one state, min and median
//! over the repeats of the per-call time.
//!
//! ```text
//! cargo run --release --example fd_timing -- [--arm FILE [--tip LINK]] --q a,b,.. --qd .. --tau .. [--iterations N] [--repeats R]
//! ```
//!
//! Without `--arm` the arm is the built-in `ur10()`; with it, the arm that
//! `robofmu::arm_file::load_arm` reads from FILE (a URDF: the chain to LINK). Prints
//! `qdd robofmu_fd v1 .. vn` (the result, for the script's cross-check) and
//! `time robofmu_fd MIN_NS MEDIAN_NS`.

use std::hint::black_box;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use robofmu::arm_file::load_arm;
use robofmu::dynamics::description::ArmDescription;
use robofmu::dynamics::{Arm, JointVector, Workspace, ur10};

const ROUTE: &str = "robofmu_fd";

struct Options {
    arm: Option<(PathBuf, Option<String>)>,
    q: Vec<f64>,
    qd: Vec<f64>,
    tau: Vec<f64>,
    iterations: u32,
    repeats: usize,
}

fn parse_values(text: &str, flag: &str) -> Result<Vec<f64>, String> {
    text.split(',')
        .map(|item| item.trim().parse::<f64>().map_err(|e| format!("{flag}: {item:?}: {e}")))
        .collect()
}

fn parse_options() -> Result<Options, String> {
    let (mut path, mut tip) = (None, None);
    let (mut q, mut qd, mut tau) = (None, None, None);
    let (mut iterations, mut repeats) = (1000u32, 201usize);
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let value = args.next().ok_or_else(|| format!("{flag} needs a value"))?;
        match flag.as_str() {
            "--arm" => path = Some(PathBuf::from(value)),
            "--tip" => tip = Some(value),
            "--q" => q = Some(parse_values(&value, &flag)?),
            "--qd" => qd = Some(parse_values(&value, &flag)?),
            "--tau" => tau = Some(parse_values(&value, &flag)?),
            "--iterations" => iterations = value.parse().map_err(|e| format!("--iterations: {e}"))?,
            "--repeats" => repeats = value.parse().map_err(|e| format!("--repeats: {e}"))?,
            other => return Err(format!("unknown argument {other:?}")),
        }
    }
    if iterations == 0 || repeats == 0 {
        return Err("--iterations and --repeats must be positive".into());
    }
    if path.is_none() && tip.is_some() {
        return Err("--tip needs --arm".into());
    }
    let missing = |name: &str| format!("{name} is required");
    Ok(Options {
        arm: path.map(|path| (path, tip)),
        q: q.ok_or_else(|| missing("--q"))?,
        qd: qd.ok_or_else(|| missing("--qd"))?,
        tau: tau.ok_or_else(|| missing("--tau"))?,
        iterations,
        repeats,
    })
}

fn joint_vector<const N: usize>(values: &[f64], flag: &str) -> Result<JointVector<N>, String> {
    if values.len() != N {
        return Err(format!("{flag} needs {N} comma-separated values, got {}", values.len()));
    }
    Ok(JointVector::<N>::from_column_slice(values))
}

fn time_forward_dynamics<const N: usize>(arm: &Arm<N>, options: &Options) -> Result<(), String> {
    let q = joint_vector::<N>(&options.q, "--q")?;
    let qd = joint_vector::<N>(&options.qd, "--qd")?;
    let tau = joint_vector::<N>(&options.tau, "--tau")?;
    let (iterations, repeats) = (options.iterations, options.repeats);
    let mut ws = Workspace::<N>::new();
    let qdd = arm
        .forward_dynamics(&q, &qd, &tau, &mut ws)
        .map_err(|e| format!("forward dynamics: {e}"))?;
    let printed: Vec<String> = qdd.iter().map(|v| format!("{v:e}")).collect();
    println!("qdd {ROUTE} {}", printed.join(" "));

    // black_box on the inputs and the result: as opaque to the optimiser as the C++ side's
    // asm barrier, so no call is hoisted out of the loop or dropped.
    let mut call = || {
        let _ = black_box(arm.forward_dynamics(black_box(&q), black_box(&qd), black_box(&tau), &mut ws));
    };
    for _ in 0..iterations {
        call(); // warm caches and branch predictors
    }
    let mut per_call_ns: Vec<f64> = (0..repeats)
        .map(|_| {
            let start = Instant::now();
            for _ in 0..iterations {
                call();
            }
            start.elapsed().as_secs_f64() * 1e9 / f64::from(iterations)
        })
        .collect();
    per_call_ns.sort_by(f64::total_cmp);
    println!("time {ROUTE} {:.1} {:.1}", per_call_ns[0], per_call_ns[repeats / 2]);
    Ok(())
}

/// A loaded arm of 6 or 7 joints (the benchmarked ones: UR5, Panda): every other joint
/// count would be one more copy of the dynamics to compile under the `fmu` profile's
/// fat LTO (scripts/bench_pinocchio.sh builds it so, to time the shipped code generation).
fn time_loaded(description: &ArmDescription, options: &Options) -> Result<(), String> {
    match description.dof() {
        6 => time_forward_dynamics(&description.to_arm::<6>().map_err(|e| e.to_string())?, options),
        7 => time_forward_dynamics(&description.to_arm::<7>().map_err(|e| e.to_string())?, options),
        other => Err(format!("{other} joints: fd_timing times arms of 6 or 7")),
    }
}

fn run() -> Result<(), String> {
    let options = parse_options()?;
    match &options.arm {
        None => time_forward_dynamics(&ur10(), &options),
        Some((path, tip)) => {
            let description = load_arm(path, tip.as_deref()).map_err(|e| e.to_string())?;
            time_loaded(&description, &options)
        }
    }
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("fd_timing: {message}");
            ExitCode::FAILURE
        }
    }
}
