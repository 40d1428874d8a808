//! One native closed loop (`robofmu::simulate`, the oracle) as JSON on stdout, for the
//! FMU-vs-native tests in `tests/python/test_fmu_closed_loop.py`.
//!
//! ```text
//! cargo run --release --example closed_loop_dump -- --arm rr --law fbl --duration 2 \
//!     [--step 1e-3] [--param plant.NAME=VALUE] [--param controller.NAME=VALUE] ...
//! ```
//!
//! `--param` names are the FMU variable names (docs/interface.md), prefixed by the FMU they belong
//! to, so that a test passes the same dictionary to the FMUs (as start values) and here:
//! - `controller.*`: any gain of [`Law::parameters`] (the controller FMU exposes that list);
//! - `plant.*`: `q0[i]`, `qd0[i]`, `internal_step` and the uncertainty of [`PLANT_NAMES`].
//!
//! Output: one JSON object: `time`, `q`, `qd`, `q_ref`, `tau` (one row per communication
//! point, t = 0 and t = T included), `rho`, `V`, `Vdot`, and the metrics. Numbers print with
//! Rust's shortest round-trip formatting, so Python parses the exact f64 back.

use std::fmt::Write as _;
use std::process::ExitCode;

use robofmu::control::Law;
use robofmu::dynamics::{Arm, ArmState, JointVector};
use robofmu::fmu::Robot;
use robofmu::simulate::{SimulationConfig, simulate};
use robofmu::trajectory::Trajectory;
use robofmu::uncertainty::{Disturbance, DisturbanceKind, Perturbation, Uncertainty};

/// The plant FMU's uncertainty parameters as this dump reads them (proposed names; the
/// plant FMU must declare exactly these, or this table changes with it):
/// `uncertainty` relative perturbation size in [0, 1), `seed` (Integer), `payload_mass` kg,
/// `friction[i]`, `disturbance_kind` (Integer 0 none / 1 constant / 2 sinusoidal),
/// `disturbance_amplitude[i]`, `disturbance_omega[i]` rad/s, `disturbance_phase[i]` rad.
pub const PLANT_NAMES: [&str; 8] = [
    "uncertainty",
    "seed",
    "payload_mass",
    "friction",
    "disturbance_kind",
    "disturbance_amplitude",
    "disturbance_omega",
    "disturbance_phase",
];

struct Args {
    arm: String,
    law: String,
    duration: f64,
    step: f64,
    plant: Vec<(String, f64)>,
    controller: Vec<(String, f64)>,
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args {
        arm: String::new(),
        law: String::new(),
        duration: 2.0,
        step: 1e-3,
        plant: Vec::new(),
        controller: Vec::new(),
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--arm" => args.arm = value()?,
            "--law" => args.law = value()?,
            "--duration" => args.duration = number(&value()?)?,
            "--step" => args.step = number(&value()?)?,
            "--param" => {
                let text = value()?;
                let (name, v) = text
                    .split_once('=')
                    .ok_or(format!("--param {text}: expected NAME=VALUE"))?;
                let v = number(v)?;
                if let Some(name) = name.strip_prefix("plant.") {
                    args.plant.push((name.to_owned(), v));
                } else if let Some(name) = name.strip_prefix("controller.") {
                    args.controller.push((name.to_owned(), v));
                } else {
                    return Err(format!("--param {name}: prefix it with plant. or controller."));
                }
            }
            other => return Err(format!("unknown argument {other}")),
        }
    }
    if args.arm.is_empty() || args.law.is_empty() {
        return Err("--arm and --law are required".into());
    }
    Ok(args)
}

fn number(text: &str) -> Result<f64, String> {
    text.parse().map_err(|e| format!("{text:?} is not a number: {e}"))
}

/// `name` or `name[i]` (1-based) split into its base and 0-based index.
fn split_index(name: &str) -> (&str, Option<usize>) {
    match name.strip_suffix(']').and_then(|s| s.split_once('[')) {
        Some((base, i)) => (base, i.parse::<usize>().ok().and_then(|i| i.checked_sub(1))),
        None => (name, None),
    }
}

/// The plant's start state, internal step and uncertainty from the `plant.*` parameters.
fn plant_setup<const N: usize>(params: &[(String, f64)]) -> Result<(ArmState<N>, f64, Uncertainty<N>), String> {
    let mut state = ArmState::<N>::zeros();
    let mut internal_step = 1e-3;
    let (mut size, mut seed, mut payload) = (0.0, 0.0, 0.0);
    let mut friction = JointVector::<N>::zeros();
    let mut kind = 0.0;
    let (mut amplitude, mut omega, mut phase) = (
        JointVector::<N>::zeros(),
        JointVector::<N>::zeros(),
        JointVector::<N>::zeros(),
    );
    for (name, value) in params {
        let (base, index) = split_index(name);
        let joint = |v: &mut JointVector<N>| -> Result<(), String> {
            match index {
                Some(i) if i < N => {
                    v[i] = *value;
                    Ok(())
                }
                _ => Err(format!("plant parameter {name}: joint index out of 1..{N}")),
            }
        };
        match base {
            "q0" => joint(&mut state.q)?,
            "qd0" => joint(&mut state.qd)?,
            "friction" => joint(&mut friction)?,
            "disturbance_amplitude" => joint(&mut amplitude)?,
            "disturbance_omega" => joint(&mut omega)?,
            "disturbance_phase" => joint(&mut phase)?,
            "internal_step" => internal_step = *value,
            "uncertainty" => size = *value,
            "seed" => seed = *value,
            "payload_mass" => payload = *value,
            "disturbance_kind" => kind = *value,
            _ => {
                return Err(format!(
                    "unknown plant parameter {name} (known: q0, qd0, internal_step, {PLANT_NAMES:?})"
                ));
            }
        }
    }
    let kind = DisturbanceKind::from_code(kind as i32).ok_or(format!("disturbance_kind {kind} is not 0, 1 or 2"))?;
    let uncertainty = Uncertainty {
        perturbation: Perturbation::new(size, seed as u64),
        payload_mass: payload,
        friction,
        disturbance: Disturbance::from_parameters(kind, amplitude, omega, phase),
    };
    Ok((state, internal_step, uncertainty))
}

/// The signals of one run, row per communication point.
#[derive(Default)]
struct Record {
    time: Vec<f64>,
    q: Vec<Vec<f64>>,
    qd: Vec<Vec<f64>>,
    q_ref: Vec<Vec<f64>>,
    tau: Vec<Vec<f64>>,
    rho: Vec<f64>,
    v: Vec<f64>,
    vdot: Vec<f64>,
    rmse: f64,
    rmse_joint: Vec<f64>,
    max_abs_tau: f64,
    chattering: f64,
}

fn row<const N: usize>(v: &JointVector<N>) -> Vec<f64> {
    v.iter().copied().collect()
}

fn run<const N: usize>(nominal: Arm<N>, trajectory: Trajectory<N>, args: &Args) -> Result<Record, String> {
    let law = Law::from_name(&args.law).ok_or(format!("unknown law {}", args.law))?;
    let overrides: Vec<(&str, f64)> = args.controller.iter().map(|(n, v)| (n.as_str(), *v)).collect();
    let mut controller = law.build(nominal.clone(), &overrides).map_err(|e| e.to_string())?;
    let (initial, internal_step, uncertainty) = plant_setup::<N>(&args.plant)?;
    let plant = uncertainty.apply(&nominal).map_err(|e| e.to_string())?;
    let config = SimulationConfig {
        duration: args.duration,
        step: args.step,
        internal_step,
        ..SimulationConfig::default()
    };
    let result = simulate(&plant, controller.as_mut(), &trajectory, initial, &config).map_err(|e| e.to_string())?;
    let h = &result.history;
    let m = &result.metrics;
    Ok(Record {
        time: h.time.clone(),
        q: h.q.iter().map(row).collect(),
        qd: h.qd.iter().map(row).collect(),
        q_ref: h.q_ref.iter().map(row).collect(),
        tau: h.tau.iter().map(row).collect(),
        rho: h.rho.clone(),
        v: h.lyapunov.clone(),
        vdot: h.lyapunov_rate.clone(),
        rmse: m.rmse,
        rmse_joint: row(&m.rmse_joint),
        max_abs_tau: m.max_abs_tau,
        chattering: m.chattering,
    })
}

fn json_number(out: &mut String, v: f64) {
    if v.is_finite() {
        // `{:?}` keeps a ".0" or exponent, so JSON reads a float; it round-trips exactly.
        write!(out, "{v:?}").unwrap();
    } else {
        out.push_str("null");
    }
}

fn json_vec(out: &mut String, values: &[f64]) {
    out.push('[');
    for (i, v) in values.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        json_number(out, *v);
    }
    out.push(']');
}

fn json_rows(out: &mut String, rows: &[Vec<f64>]) {
    out.push('[');
    for (i, r) in rows.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        json_vec(out, r);
    }
    out.push(']');
}

fn to_json(args: &Args, r: &Record) -> String {
    let mut out = String::with_capacity(64 * r.time.len());
    write!(out, "{{\"arm\":\"{}\",\"law\":\"{}\",", args.arm, args.law).unwrap();
    for (key, v) in [
        ("time", &r.time),
        ("rho", &r.rho),
        ("V", &r.v),
        ("Vdot", &r.vdot),
        ("rmse_joint", &r.rmse_joint),
    ] {
        write!(out, "\"{key}\":").unwrap();
        json_vec(&mut out, v);
        out.push(',');
    }
    for (key, rows) in [("q", &r.q), ("qd", &r.qd), ("q_ref", &r.q_ref), ("tau", &r.tau)] {
        write!(out, "\"{key}\":").unwrap();
        json_rows(&mut out, rows);
        out.push(',');
    }
    for (key, v) in [
        ("rmse", r.rmse),
        ("max_abs_tau", r.max_abs_tau),
        ("chattering", r.chattering),
    ] {
        write!(out, "\"{key}\":").unwrap();
        json_number(&mut out, v);
        out.push(',');
    }
    out.pop();
    out.push('}');
    out
}

fn main() -> ExitCode {
    let result = parse_args().and_then(|args| {
        // Any built-in arm of the registry (src/arms.rs), with its reference.
        let robot = Robot::builtin(&args.arm).ok_or(format!("unknown arm {}", args.arm))?;
        let reference = robot.reference();
        let record = robofmu::with_joint_count!(robot.dof(), N => run(
            robot.arm::<N>()?,
            Trajectory::new(std::array::from_fn(|i| reference[i])),
            &args,
        ), else Err(format!("{} joints are not supported", robot.dof())))?;
        Ok(to_json(&args, &record))
    });
    match result {
        Ok(json) => {
            println!("{json}");
            ExitCode::SUCCESS
        }
        Err(message) => {
            eprintln!("closed_loop_dump: {message}");
            ExitCode::FAILURE
        }
    }
}
