//! UR10 forward dynamics by two routes, timed interleaved on one core so that the noise of
//! a shared machine hits both alike:
//!
//! ```text
//! cargo build --profile fmu --example dynamics_ab
//! taskset -c 1 target/fmu/examples/dynamics_ab [rounds]
//! ```
//!
//! - `nalgebra Cholesky`: D(q) and n(q, q̇) from [`Arm::mass_matrix_and_nonlinear_effects`],
//!   then nalgebra's `Cholesky::solve` (what `Arm::forward_dynamics` did before);
//! - `forward_dynamics`: [`Arm::forward_dynamics`] (root-free L Λ Lᵀ with inverted pivots);
//! - `control`: 48 `libm::sin` calls, no dynamics: a yardstick of the machine's speed at
//!   the time, since a shared VM's speed drifts by up to 2× between minutes.
//!
//! Each round times 51 repeats of 1000 calls per route, alternating the routes repeat by
//! repeat; the table gives the median over rounds of each round's median and minimum, and
//! the median over all repeats of the time relative to `control` in the same repeat.

use std::hint::black_box;
use std::time::Instant;

use robofmu::dynamics::{Arm, JointVector, Workspace, ur10};

type Route = fn(&Arm<6>, &JointVector<6>, &JointVector<6>, &JointVector<6>, &mut Workspace<6>) -> JointVector<6>;

/// 48 `libm::sin` calls and no dynamics.
fn control(q: &JointVector<6>) -> JointVector<6> {
    let mut x = *q;
    for _ in 0..8 {
        x = x.map(|v| libm::sin(v) * 1.1 + 0.1);
    }
    x
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

fn main() {
    let rounds: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    let routes: [(&str, Route); 3] = [
        ("nalgebra Cholesky", |arm, q, qd, tau, ws| {
            let (mass_matrix, bias) = arm.mass_matrix_and_nonlinear_effects(q, qd, ws);
            mass_matrix
                .cholesky()
                .expect("D(q) positive definite")
                .solve(&(tau - bias))
        }),
        ("forward_dynamics", |arm, q, qd, tau, ws| {
            arm.forward_dynamics(q, qd, tau, ws).expect("forward dynamics")
        }),
        ("control", |_, q, _, _, _| control(q)),
    ];
    let arm = black_box(ur10());
    let mut ws = Workspace::<6>::new();
    let q = JointVector::<6>::from_fn(|i, _| 0.3 + 0.2 * i as f64);
    let qd = JointVector::<6>::from_fn(|i, _| 0.5 - 0.1 * i as f64);
    let qdd = JointVector::<6>::from_fn(|i, _| 1.0 - 0.3 * i as f64);
    let tau = arm.inverse_dynamics(&q, &qd, &qdd, &mut ws);
    for (name, route) in &routes[..2] {
        let error = (route(&arm, &q, &qd, &tau, &mut ws) - qdd).amax();
        println!("{name}: |q̈ − q̈_ref|max = {error:.1e}");
    }
    const CALLS: u32 = 1000;
    const REPEATS: usize = 51;
    let mut round_medians = vec![Vec::new(); routes.len()];
    let mut round_minima = vec![Vec::new(); routes.len()];
    // Per repeat, each route's time over the control's of the same repeat: the samples are
    // milliseconds apart, so a change of the machine's speed cancels.
    let mut ratios = vec![Vec::new(); routes.len()];
    for _ in 0..rounds {
        let mut samples = vec![Vec::with_capacity(REPEATS); routes.len()];
        for _ in 0..REPEATS {
            for (index, (_, route)) in routes.iter().enumerate() {
                let start = Instant::now();
                for _ in 0..CALLS {
                    black_box(route(&arm, black_box(&q), black_box(&qd), black_box(&tau), &mut ws));
                }
                samples[index].push(start.elapsed().as_nanos() as f64 / f64::from(CALLS));
            }
        }
        let control_index = routes.len() - 1;
        for index in 0..routes.len() {
            let relative = samples[index]
                .iter()
                .zip(&samples[control_index])
                .map(|(time, control)| time / control);
            ratios[index].extend(relative);
        }
        for (index, per_call) in samples.iter_mut().enumerate() {
            round_minima[index].push(per_call.iter().copied().fold(f64::INFINITY, f64::min));
            round_medians[index].push(median(per_call));
        }
    }
    println!("| UR10 forward dynamics, ns per call | median | min | ÷ control |\n|---|---|---|---|");
    for (index, (name, _)) in routes.iter().enumerate() {
        println!(
            "| {name} | {:.0} | {:.0} | {:.3} |",
            median(&mut round_medians[index]),
            median(&mut round_minima[index]),
            median(&mut ratios[index])
        );
    }
}
