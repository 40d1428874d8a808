//! Time per call of our UR10 forward dynamics, with the protocol of
//! `benches/pinocchio/ur10_fd.cpp` so that `scripts/bench_pinocchio.sh` can put the two
//! side by side: R repeats of N back-to-back calls at one state, min and median over the
//! repeats of the per-call time.
//!
//! ```text
//! cargo run --release --example fd_timing -- --q a,b,.. --qd .. --tau .. [--iterations N] [--repeats R]
//! ```
//!
//! Prints `qdd robofmu_fd v1 .. v6` (the result, for the script's cross-check) and
//! `time robofmu_fd MIN_NS MEDIAN_NS`.

use std::hint::black_box;
use std::process::ExitCode;
use std::time::Instant;

use robofmu::dynamics::{JointVector, Workspace, ur10};

const ROUTE: &str = "robofmu_fd";

struct Options {
    q: JointVector<6>,
    qd: JointVector<6>,
    tau: JointVector<6>,
    iterations: u32,
    repeats: usize,
}

fn parse_vector(text: &str, flag: &str) -> Result<JointVector<6>, String> {
    let values = text
        .split(',')
        .map(|item| item.trim().parse::<f64>().map_err(|e| format!("{flag}: {item:?}: {e}")))
        .collect::<Result<Vec<_>, _>>()?;
    if values.len() != 6 {
        return Err(format!("{flag} needs 6 comma-separated values, got {}", values.len()));
    }
    Ok(JointVector::<6>::from_column_slice(&values))
}

fn parse_options() -> Result<Options, String> {
    let (mut q, mut qd, mut tau) = (None, None, None);
    let (mut iterations, mut repeats) = (1000u32, 201usize);
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let value = args.next().ok_or_else(|| format!("{flag} needs a value"))?;
        match flag.as_str() {
            "--q" => q = Some(parse_vector(&value, &flag)?),
            "--qd" => qd = Some(parse_vector(&value, &flag)?),
            "--tau" => tau = Some(parse_vector(&value, &flag)?),
            "--iterations" => iterations = value.parse().map_err(|e| format!("--iterations: {e}"))?,
            "--repeats" => repeats = value.parse().map_err(|e| format!("--repeats: {e}"))?,
            other => return Err(format!("unknown argument {other:?}")),
        }
    }
    if iterations == 0 || repeats == 0 {
        return Err("--iterations and --repeats must be positive".into());
    }
    let missing = |name: &str| format!("{name} is required");
    Ok(Options {
        q: q.ok_or_else(|| missing("--q"))?,
        qd: qd.ok_or_else(|| missing("--qd"))?,
        tau: tau.ok_or_else(|| missing("--tau"))?,
        iterations,
        repeats,
    })
}

fn run() -> Result<(), String> {
    let Options {
        q,
        qd,
        tau,
        iterations,
        repeats,
    } = parse_options()?;
    let arm = ur10();
    let mut ws = Workspace::<6>::new();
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

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("fd_timing: {message}");
            ExitCode::FAILURE
        }
    }
}
