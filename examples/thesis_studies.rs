//! Writes the study files of `examples/studies/` (`python -m robofmu.study`) from
//! `robofmu::scenarios`, so that the Monte Carlo studies of the thesis' tables run exactly
//! the scenarios the native table generator runs, with the plant seed varied:
//!
//! ```text
//! cargo run --release --example thesis_studies            # writes examples/studies/*.toml
//! cargo run --release --example thesis_studies -- --check # fails if a file is stale
//! ```
//!
//! - `table_5_3.toml`, `table_5_6.toml`, `table_5_10.toml`: the table's laws × its three
//!   disturbance rows (`plant.disturbance_kind` = 0, 1, 2), 30 plant seeds per cell;
//! - `table_5_9.toml`: the table's laws × ε ∈ the table's rows, 30 seeds;
//! - `rr_fbl_kp_kd.toml`: RR FBL on table 5.3's time-varying row, K_P × K_D, 10 seeds;
//! - `ur10_epsilon.toml`: UR10 SMC-ERL and ASMC on table 5.10's time-varying row, a
//!   range of boundary layers ε, 10 seeds.
//!
//! Every start value comes from the scenario: the law's gain overrides (as
//! `[controller.<law>]`), the perturbation size, payload, friction and disturbance of the
//! plant, the trajectory's sinusoids, the duration and steps. The scenario's own seed is
//! replaced by the Monte Carlo seeds.

use std::fmt::Write as _;
use std::path::Path;
use std::process::ExitCode;

use robofmu::control::Law;
use robofmu::scenarios::{self, Scenario, TABLE_5_9_EPSILONS};
use robofmu::uncertainty::Disturbance;

const OUT: &str = "examples/studies";
/// Plant seeds of the table studies: the interval study's ([`scenarios::STUDY_SEEDS`]), so
/// that every run equals its cell's run in docs/thesis_tables.md.
const TABLE_SAMPLES: u32 = 30;
const TABLE_SEED0: u64 = *scenarios::STUDY_SEEDS.start();
const SWEEP_SAMPLES: u32 = 10;
const SWEEP_SEED0: u64 = 2000;
/// The sweep over the rows of tables 5.3, 5.6 and 5.10.
const KINDS: &str = "\"plant.disturbance_kind\" = [0, 1, 2]   # No Error, Constant Error, Time-varying Error\n";

fn robot(n: usize) -> &'static str {
    match n {
        2 => "rr",
        4 => "scara",
        _ => "ur10",
    }
}

fn float(v: f64) -> String {
    // Debug keeps ".0" or an exponent: TOML reads a float, and the exact f64 back.
    format!("{v:?}")
}

/// The disturbance amplitude, ω and phase of a scenario (zeros for no disturbance).
fn disturbance<const N: usize>(d: &Disturbance<N>) -> Option<([f64; N], [f64; N], [f64; N])> {
    match d {
        Disturbance::None => None,
        Disturbance::Constant { torque } => Some(((*torque).into(), [0.0; N], [0.0; N])),
        Disturbance::Sinusoidal {
            amplitude,
            omega,
            phase,
        } => Some(((*amplitude).into(), (*omega).into(), (*phase).into())),
    }
}

/// `[plant]` and `[trajectory]` of a scenario, with the disturbance parameters given
/// (they hold for every row; `disturbance_kind` is swept or set by the caller).
fn plant_and_trajectory<const N: usize>(
    s: &Scenario<N>,
    amplitude: [f64; N],
    omega: [f64; N],
    phase: [f64; N],
    kind: Option<i32>,
) -> String {
    let u = &s.uncertainty;
    let mut out = String::from("[plant]\n");
    if let Some(kind) = kind {
        writeln!(out, "disturbance_kind = {kind}").unwrap();
    }
    writeln!(out, "uncertainty = {}", float(u.perturbation.relative_size)).unwrap();
    writeln!(out, "payload_mass = {}", float(u.payload_mass)).unwrap();
    writeln!(out, "internal_step = {}", float(s.config.internal_step)).unwrap();
    for (name, values) in [
        ("q0", s.initial.q.iter().copied().collect::<Vec<_>>()),
        ("qd0", s.initial.qd.iter().copied().collect()),
        ("friction", u.friction.iter().copied().collect()),
        ("disturbance_amplitude", amplitude.to_vec()),
        ("disturbance_omega", omega.to_vec()),
        ("disturbance_phase", phase.to_vec()),
    ] {
        for (i, v) in values.iter().enumerate() {
            writeln!(out, "\"{name}[{}]\" = {}", i + 1, float(*v)).unwrap();
        }
    }
    out.push_str("\n[trajectory]\n");
    for (i, j) in s.trajectory.joints.iter().enumerate() {
        for (name, v) in [
            ("amplitude", j.amplitude),
            ("omega", j.omega),
            ("phase", j.phase),
            ("offset", j.offset),
        ] {
            writeln!(out, "\"{name}[{}]\" = {}", i + 1, float(v)).unwrap();
        }
    }
    out
}

fn header(title: &str, robot: &str, laws: &[Law]) -> String {
    let names: Vec<String> = laws.iter().map(|l| format!("\"{}\"", l.name())).collect();
    format!(
        "# {title}\n# Written by `cargo run --release --example thesis_studies` from robofmu::scenarios: do not edit.\n\
         # Run: .venv/bin/python -m robofmu.study run examples/studies/<this file> --out <DIR>\n\
         name = \"{name}\"\nrobot = \"{robot}\"\nlaw = [{laws}]\nfmus = \"../../fmus\"\n",
        name = title.split(':').next().unwrap_or(title).trim(),
        laws = names.join(", "),
    )
}

fn config<const N: usize>(s: &Scenario<N>) -> String {
    format!(
        "stop_time = {}\nstep = {}\n",
        float(s.config.duration),
        float(s.config.step)
    )
}

/// `[controller.<law>]` tables: each law's gain overrides except `skip` (swept).
fn per_law<const N: usize>(scenarios: &[&Scenario<N>], skip: &str) -> Result<String, String> {
    let mut out = String::new();
    let mut seen: Vec<(Law, Vec<(&str, f64)>)> = Vec::new();
    for s in scenarios {
        let gains: Vec<(&str, f64)> = s.gains.iter().copied().filter(|(n, _)| *n != skip).collect();
        match seen.iter().find(|(law, _)| *law == s.law) {
            Some((_, g)) if *g != gains => {
                return Err(format!(
                    "law {} has different gains in different rows: one study file cannot say that",
                    s.law.name()
                ));
            }
            Some(_) => {}
            None => seen.push((s.law, gains)),
        }
    }
    for (law, gains) in seen {
        if gains.is_empty() {
            continue;
        }
        writeln!(out, "\n[controller.{}]", law.name()).unwrap();
        for (name, v) in gains {
            let key = if name.contains('[') {
                format!("\"{name}\"")
            } else {
                name.to_owned()
            };
            writeln!(out, "{key} = {}", float(v)).unwrap();
        }
    }
    Ok(out)
}

fn laws_of<const N: usize>(scenarios: &[Scenario<N>]) -> Vec<Law> {
    let mut laws = Vec::new();
    for s in scenarios {
        if !laws.contains(&s.law) {
            laws.push(s.law);
        }
    }
    laws
}

/// A table whose rows are the three disturbance kinds (`sweep` None), or one row of it
/// (`kind`) with another sweep.
#[allow(clippy::too_many_arguments)]
fn disturbance_table<const N: usize>(
    title: &str,
    scenarios: &[Scenario<N>],
    laws: &[Law],
    samples: u32,
    seed0: u64,
    kind: Option<i32>,
    sweep: &str,
) -> Result<String, String> {
    let first = scenarios.first().ok_or("no scenarios")?;
    let amplitude = scenarios
        .iter()
        .find_map(|s| disturbance(&s.uncertainty.disturbance))
        .map_or([0.0; N], |d| d.0);
    let (omega, phase) = scenarios
        .iter()
        .find_map(|s| match &s.uncertainty.disturbance {
            Disturbance::Sinusoidal { omega, phase, .. } => Some(((*omega).into(), (*phase).into())),
            _ => None,
        })
        .unwrap_or(([0.0; N], [0.0; N]));
    for s in scenarios {
        let consistent = match &s.uncertainty.disturbance {
            Disturbance::None => true,
            Disturbance::Constant { torque } => <[f64; N]>::from(*torque) == amplitude,
            Disturbance::Sinusoidal {
                amplitude: a,
                omega: w,
                phase: p,
            } => <[f64; N]>::from(*a) == amplitude && <[f64; N]>::from(*w) == omega && <[f64; N]>::from(*p) == phase,
        };
        if !consistent {
            return Err(format!(
                "{title}: rows use different disturbance amplitudes: one study cannot sweep the kind"
            ));
        }
        let same = s.uncertainty.perturbation.relative_size == first.uncertainty.perturbation.relative_size
            && s.uncertainty.payload_mass == first.uncertainty.payload_mass
            && s.uncertainty.friction == first.uncertainty.friction
            && s.trajectory == first.trajectory
            && s.config.duration == first.config.duration;
        if !same {
            return Err(format!("{title}: rows differ in more than the disturbance kind"));
        }
    }
    let kept: Vec<&Scenario<N>> = scenarios.iter().filter(|s| laws.contains(&s.law)).collect();
    let mut out = header(title, robot(N), laws);
    out += &config(first);
    out += &format!("\n[monte_carlo]\nsamples = {samples}\nseed0 = {seed0}\n\n");
    out += &plant_and_trajectory(first, amplitude, omega, phase, kind);
    out += &per_law(&kept, "")?;
    out += "\n[sweep]\n";
    out += sweep;
    Ok(out)
}

fn epsilon_table<const N: usize>(
    title: &str,
    scenarios: &[&Scenario<N>],
    laws: &[Law],
    epsilons: &[f64],
    samples: u32,
    seed0: u64,
    kind: i32,
) -> Result<String, String> {
    let first = scenarios.first().ok_or("no scenarios")?;
    let (a, w, p) = disturbance(&first.uncertainty.disturbance).unwrap_or(([0.0; N], [0.0; N], [0.0; N]));
    let mut out = header(title, robot(N), laws);
    out += &config(first);
    out += &format!("\n[monte_carlo]\nsamples = {samples}\nseed0 = {seed0}\n\n");
    out += &plant_and_trajectory(first, a, w, p, Some(kind));
    out += &per_law(scenarios, "epsilon")?;
    let list: Vec<String> = epsilons.iter().map(|e| float(*e)).collect();
    writeln!(out, "\n[sweep]\n\"controller.epsilon\" = [{}]", list.join(", ")).unwrap();
    Ok(out)
}

fn without_nominal_row<const N: usize>(table: Vec<Scenario<N>>) -> Vec<Scenario<N>> {
    table.into_iter().filter(|s| s.row != scenarios::NOMINAL_ROW).collect()
}

fn studies() -> Result<Vec<(&'static str, String)>, String> {
    // The nominal row (plant = model) has no plant seed to vary: the Monte Carlo studies
    // cover the three disturbance rows, whose plant is the table's perturbed arm.
    let t53 = without_nominal_row(scenarios::table_5_3());
    let t56 = without_nominal_row(scenarios::table_5_6());
    let t59 = scenarios::table_5_9();
    let t510 = without_nominal_row(scenarios::table_5_10());
    let t53_laws = laws_of(&t53);
    let mut files = vec![
        (
            "table_5_3.toml",
            disturbance_table(
                "table_5_3: thesis table 5.3 (RR) over plant seeds",
                &t53,
                &t53_laws,
                TABLE_SAMPLES,
                TABLE_SEED0,
                None,
                KINDS,
            )?,
        ),
        (
            "table_5_6.toml",
            disturbance_table(
                "table_5_6: thesis table 5.6 (SCARA) over plant seeds",
                &t56,
                &laws_of(&t56),
                TABLE_SAMPLES,
                TABLE_SEED0,
                None,
                KINDS,
            )?,
        ),
        (
            "table_5_10.toml",
            disturbance_table(
                "table_5_10: thesis table 5.10 (UR10) over plant seeds",
                &t510,
                &laws_of(&t510),
                TABLE_SAMPLES,
                TABLE_SEED0,
                None,
                KINDS,
            )?,
        ),
    ];
    let t59_refs: Vec<&Scenario<6>> = t59.iter().collect();
    files.push((
        "table_5_9.toml",
        epsilon_table(
            "table_5_9: thesis table 5.9 (UR10, no disturbance) over plant seeds",
            &t59_refs,
            &laws_of(&t59),
            &TABLE_5_9_EPSILONS,
            TABLE_SAMPLES,
            TABLE_SEED0,
            0,
        )?,
    ));

    // RR FBL on table 5.3's time-varying row: K_P × K_D.
    let fbl: Vec<Scenario<2>> = t53
        .iter()
        .filter(|s| s.law == Law::Fbl && s.row == "Time-varying Error")
        .cloned()
        .collect();
    let sweep = "\"controller.kp\" = [30.0, 60.0, 120.0, 240.0, 480.0]\n\"controller.kd\" = [5.0, 10.0, 20.0, 40.0]\n";
    let kpkd = disturbance_table(
        "rr_fbl_kp_kd: RR FBL, K_P × K_D on table 5.3's time-varying row",
        &fbl,
        &[Law::Fbl],
        SWEEP_SAMPLES,
        SWEEP_SEED0,
        Some(2),
        sweep,
    )?;
    files.push(("rr_fbl_kp_kd.toml", kpkd));

    // UR10 SMC-ERL and ASMC on table 5.10's time-varying row: ε.
    let eps: Vec<&Scenario<6>> = t510
        .iter()
        .filter(|s| matches!(s.law, Law::SmcErl | Law::Asmc) && s.row == "Time-varying Error")
        .collect();
    files.push((
        "ur10_epsilon.toml",
        epsilon_table(
            "ur10_epsilon: UR10 SMC-ERL and ASMC, boundary layer ε on table 5.10's time-varying row",
            &eps,
            &[Law::SmcErl, Law::Asmc],
            &[0.1, 0.25, 0.5, 1.0, 2.0, 3.0, 5.0, 8.0],
            SWEEP_SAMPLES,
            SWEEP_SEED0,
            2,
        )?,
    ));
    Ok(files)
}

fn main() -> ExitCode {
    let check = std::env::args().any(|a| a == "--check");
    let files = match studies() {
        Ok(files) => files,
        Err(e) => {
            eprintln!("thesis_studies: {e}");
            return ExitCode::FAILURE;
        }
    };
    let mut stale = Vec::new();
    for (name, text) in files {
        let path = Path::new(OUT).join(name);
        if check {
            if std::fs::read_to_string(&path).ok().as_deref() != Some(text.as_str()) {
                stale.push(path.display().to_string());
            }
        } else if let Err(e) = std::fs::create_dir_all(OUT).and_then(|()| std::fs::write(&path, text)) {
            eprintln!("thesis_studies: {}: {e}", path.display());
            return ExitCode::FAILURE;
        } else {
            println!("{}", path.display());
        }
    }
    if !stale.is_empty() {
        eprintln!(
            "thesis_studies: stale (rerun `cargo run --release --example thesis_studies`): {}",
            stale.join(", ")
        );
        return ExitCode::FAILURE;
    }
    ExitCode::SUCCESS
}
