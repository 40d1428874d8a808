//! The bar of docs/control.md §7 on plants nobody tuned for: every feedback law with its
//! default gains (the gain rule) on every arm, the tables' payload, friction and per-joint
//! disturbances (none, constant, sinusoidal) on plant seeds the tables do not use, at
//! ±20 % and ±30 %; UR10 ASMC at ε ∈ {0.5, 1, 3, 5}. Native simulator (the FMUs reproduce
//! it bit for bit, tests/python/test_fmu_closed_loop.py); `ROBOFMU_BAR_SEEDS=a,b` checks
//! other seeds.
//!
//! Bar: RMSE ≤ 0.5 rad; every boundary-layer law's chattering ≤ 1 N·m **on every joint**:
//! the worst joint's mean |τ_k − τ_{k−1}| per 1 ms step (the mean over joints, the tables'
//! measure, is printed beside it; on the UR10 shoulder the smooth torque profile alone is
//! ~0.4 N·m per step); the best of RFBL/ARFBL/MARFBL ≥ 20 % better than FBL on RR and UR10,
//! not worse on SCARA; UR10 ASMC RMSE ≤ 0.15 at every ε.

use std::sync::Mutex;

use robofmu::control::Law;
use robofmu::scenarios::{self, NOMINAL_ROW, Scenario, TABLE_5_9_EPSILONS};

const RMSE_BAR: f64 = 0.5;
const CHATTERING_BAR: f64 = 1.0;
const ASMC_UR10_BAR: f64 = 0.15;

/// `value ≤ bar`, false for NaN (a failed run must not pass).
fn within(value: f64, bar: f64) -> bool {
    value <= bar
}

fn seeds() -> Vec<(u64, f64)> {
    match std::env::var("ROBOFMU_BAR_SEEDS") {
        Ok(list) => list
            .split(',')
            .filter_map(|s| s.trim().parse().ok())
            .flat_map(|seed| [(seed, 0.2), (seed, 0.3)])
            .collect(),
        // Seed 7 at ±20 %, seed 8 at ±30 % (the tables use seeds 1–3).
        Err(_) => vec![(7, 0.2), (8, 0.3)],
    }
}

#[derive(Clone, Debug)]
struct Outcome {
    arm: &'static str,
    row: String,
    law: Law,
    seed: u64,
    size: f64,
    epsilon: Option<f64>,
    rmse: f64,
    chattering: f64,
    worst_joint_chattering: f64,
}

/// Every feedback law with no override on the disturbance rows of `table` (nominal row
/// left out: it has no uncertainty to survive), each seed and size; plus `extra`.
fn cases<const N: usize>(table: Vec<Scenario<N>>) -> Vec<(Scenario<N>, u64, f64)> {
    let first = table[0].law;
    let mut out = Vec::new();
    for base in table.iter().filter(|s| s.law == first && s.row != NOMINAL_ROW) {
        for law in Law::ALL.into_iter().filter(|l| l.is_feedback()) {
            for (seed, size) in seeds() {
                let mut s = base.with_seed(seed);
                s.uncertainty.perturbation.relative_size = size;
                s.law = law;
                s.gains.clear();
                s.config.record_history = false;
                out.push((s, seed, size));
            }
        }
    }
    out
}

fn run_all<const N: usize>(arm: &'static str, list: Vec<(Scenario<N>, u64, f64)>, out: &Mutex<Vec<Outcome>>) {
    let queue = Mutex::new(list);
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get());
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                while let Some((s, seed, size)) = queue.lock().unwrap().pop() {
                    let result = s.run().unwrap_or_else(|e| panic!("{}: {e}", s.name()));
                    let epsilon = s.gains.iter().find(|(n, _)| *n == "epsilon").map(|(_, v)| *v);
                    out.lock().unwrap().push(Outcome {
                        arm,
                        row: s.row.clone(),
                        law: s.law,
                        seed,
                        size,
                        epsilon,
                        rmse: result.metrics.rmse,
                        chattering: result.metrics.chattering,
                        worst_joint_chattering: result.metrics.chattering_joint.max(),
                    });
                }
            });
        }
    });
}

#[test]
fn every_law_holds_the_bar_on_unseen_plants() {
    let outcomes = Mutex::new(Vec::new());
    run_all("rr", cases(scenarios::table_5_3()), &outcomes);
    run_all("scara", cases(scenarios::table_5_6()), &outcomes);
    run_all("ur10", cases(scenarios::table_5_10()), &outcomes);
    // UR10 ASMC over the ε of table 5.9, with each disturbance.
    let mut asmc = Vec::new();
    for (s, seed, size) in cases(scenarios::table_5_10()) {
        if s.law != Law::Asmc || seed != seeds()[0].0 {
            continue;
        }
        for epsilon in TABLE_5_9_EPSILONS {
            let mut c = s.clone();
            c.gains = vec![("epsilon", epsilon)];
            asmc.push((c, seed, size));
        }
    }
    run_all("ur10", asmc, &outcomes);
    let outcomes = outcomes.into_inner().unwrap();

    let mut failures = Vec::new();
    for o in &outcomes {
        let label = format!(
            "{} {} {} seed {} ±{:.0} %{}",
            o.arm,
            o.row,
            o.law.name(),
            o.seed,
            100.0 * o.size,
            o.epsilon.map_or(String::new(), |e| format!(" ε = {e}"))
        );
        println!(
            "{label}: rmse {:.4}, chattering worst joint {:.4} N·m (mean over joints {:.4})",
            o.rmse, o.worst_joint_chattering, o.chattering
        );
        if !within(o.rmse, RMSE_BAR) {
            failures.push(format!("{label}: rmse {} > {RMSE_BAR}", o.rmse));
        }
        // Every boundary-layer law (all feedback laws but FBL), on its worst joint.
        if o.law != Law::Fbl && !within(o.worst_joint_chattering, CHATTERING_BAR) {
            failures.push(format!(
                "{label}: worst joint's chattering {} > {CHATTERING_BAR} N·m",
                o.worst_joint_chattering
            ));
        }
        if o.arm == "ur10" && o.law == Law::Asmc && !within(o.rmse, ASMC_UR10_BAR) {
            failures.push(format!("{label}: rmse {} > {ASMC_UR10_BAR}", o.rmse));
        }
    }
    // Robust FBL against FBL, per arm, row, seed and size.
    for o in outcomes.iter().filter(|o| o.law == Law::Fbl) {
        let best = outcomes
            .iter()
            .filter(|r| {
                matches!(r.law, Law::Rfbl | Law::Arfbl | Law::Marfbl)
                    && r.arm == o.arm
                    && r.row == o.row
                    && r.seed == o.seed
                    && r.size == o.size
                    && r.epsilon.is_none()
            })
            .map(|r| r.rmse)
            .fold(f64::INFINITY, f64::min);
        let bound = if o.arm == "scara" { o.rmse } else { 0.8 * o.rmse };
        println!(
            "{} {} seed {}: best robust FBL {best:.4} vs FBL {:.4} ({:+.0} %)",
            o.arm,
            o.row,
            o.seed,
            o.rmse,
            100.0 * (best / o.rmse - 1.0)
        );
        if !within(best, bound) {
            failures.push(format!(
                "{} {} seed {}: best robust FBL {best} > {bound} (FBL {})",
                o.arm, o.row, o.seed, o.rmse
            ));
        }
    }
    assert!(outcomes.len() >= 3 * 3 * 8 * 2, "{} runs", outcomes.len());
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
