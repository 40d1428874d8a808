//! Any communication step a master gives (docs/interface.md, "Any communication step a
//! master gives"): a master of ours steps every arm × law loop (every plant, trajectory and
//! controller FMU of the registry) with h ∈ {1e-13 s, 1e-9 s, 0.37 ms, 1 ms, 2.5 ms} in
//! mixed order, as OMSimulator's time arithmetic and variable-step masters do. Every call
//! returns fmi2OK, every output stays finite, a step of 1e-9 s or less moves nothing by more
//! than it can, and the loop tracks as well as at a uniform 1 ms, give or take what the
//! longer steps cost.

mod common;

use common::*;
use robofmu::control::Law;
use robofmu::fmu::Robot;

/// The steps of the mixed schedule, cycled: each length follows each other one.
const MIXED: [f64; 10] = [1e-3, 1e-13, 3.7e-4, 2.5e-3, 1e-9, 1e-3, 2.5e-3, 1e-13, 3.7e-4, 1e-9];
const DURATION: f64 = 0.6;

struct Run {
    /// Per communication point: (t, h of the step that led there, (q, q̇), τ read there).
    points: Vec<(f64, f64, Vec<f64>, Vec<f64>)>,
    max_error: f64,
    warnings: usize,
}

/// The Gauss–Seidel master of docs/interface.md with the steps of `schedule`, cycled.
fn run(robot: Robot, law: Law, schedule: &[f64]) -> Run {
    let n = robot.dof();
    let arm = robot.name();
    let fmus = LoopFmus::new(arm, law.name(), n);
    fmus.initialize();
    for fmu in fmus.all() {
        fmu.clear_log();
    }
    let diagnostics: Vec<String> = if law.is_feedback() {
        ["rho", "V", "Vdot"]
            .iter()
            .map(|s| s.to_string())
            .chain(joint_names("s", n))
            .collect()
    } else {
        Vec::new()
    };
    let diagnostic_names: Vec<&str> = diagnostics.iter().map(String::as_str).collect();
    let mut points = Vec::new();
    let (mut t, mut h_before, mut max_error) = (0.0_f64, 0.0, 0.0_f64);
    let mut k = 0;
    loop {
        let point = fmus.exchange();
        let shown = fmus.controller.get(&diagnostic_names);
        let context = format!("{arm} {} at t = {t:e} after h = {h_before:e}: ", law.name());
        for (name, value) in fmus
            .plant_outputs
            .iter()
            .chain(&fmus.references)
            .chain(&fmus.tau)
            .chain(&diagnostics)
            .zip(
                point
                    .measured
                    .iter()
                    .chain(&point.reference)
                    .chain(&point.effort)
                    .chain(&shown),
            )
        {
            assert!(value.is_finite(), "{context}{name} = {value}");
        }
        for i in 0..n {
            max_error = max_error.max((point.measured[i] - point.reference[i]).abs());
        }
        points.push((t, h_before, point.measured, point.effort));
        if t >= DURATION {
            break;
        }
        let h = schedule[k % schedule.len()];
        fmus.step(t, h, &context);
        t += h;
        h_before = h;
        k += 1;
    }
    let warnings = fmus
        .all()
        .iter()
        .map(|fmu| fmu.messages().iter().filter(|m| m.status == WARNING).count())
        .sum();
    Run {
        points,
        max_error,
        warnings,
    }
}

#[test]
fn every_loop_takes_any_step_with_ok_and_stays_continuous() {
    let mut worst_ratio: (f64, String) = (0.0, String::new());
    for robot in Robot::all() {
        for law in Law::ALL {
            let name = format!("{}_{}", robot.name(), law.name());
            let uniform = run(robot, law, &[1e-3]);
            let mixed = run(robot, law, &MIXED);
            assert!(uniform.warnings == 0, "{name}: the defaults warn at 1 ms");
            // A longer step than the design's may be reported, once per instance.
            assert!(mixed.warnings <= 1, "{name}: {} warnings", mixed.warnings);
            // Continuity: over a step of 1e-9 s or less, q moves by at most what its
            // speed allows and τ by what that motion explains (no jump from a difference
            // quotient over the step, nor from a ceiling or check at that h).
            for pair in mixed.points.windows(2) {
                let ((_, _, q0, tau0), (t1, h, q1, tau1)) = (&pair[0], &pair[1]);
                if *h > 1e-9 {
                    continue;
                }
                let n = tau0.len();
                for i in 0..n {
                    let speed = q0[n + i].abs().max(q1[n + i].abs());
                    assert!(
                        (q1[i] - q0[i]).abs() <= 1.01 * speed * h + 1e-14 * (1.0 + q0[i].abs()),
                        "{name} at t = {t1}: q[{}] jumped {} over h = {h:e}",
                        i + 1,
                        q1[i] - q0[i]
                    );
                    let scale = 1.0 + tau0.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
                    assert!(
                        (tau1[i] - tau0[i]).abs() <= 1e-5 * scale,
                        "{name} at t = {t1}: tau[{}] jumped {} -> {} over h = {h:e}",
                        i + 1,
                        tau0[i],
                        tau1[i]
                    );
                }
            }
            // Bounded: the mixed schedule (a mean step of 0.86 ms, with 2.5 ms steps among
            // them) tracks within a small margin of the uniform 1 ms run.
            let ratio = mixed.max_error / uniform.max_error;
            assert!(
                mixed.max_error <= 1.5 * uniform.max_error + 1e-3,
                "{name}: max |e| {} with mixed steps against {} at 1 ms",
                mixed.max_error,
                uniform.max_error
            );
            if ratio > worst_ratio.0 {
                worst_ratio = (ratio, name);
            }
        }
    }
    println!(
        "largest max |e| ratio, mixed steps / uniform 1 ms: {:.4} ({})",
        worst_ratio.0, worst_ratio.1
    );
}
