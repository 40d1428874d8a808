//! The measurement behind the reaching laws' layer rate (docs/control.md §3,
//! `REACHING_LAYER_SHARE`): UR10 SMC-ERL and SMC-MERL on table 5.10's "No Error" and
//! time-varying rows, plant seeds 101–140 at ±20 % and ±30 %, with ε set to f times the
//! ε whose layer runs at the full sampled-loop rate g, and with the rule's own ε. Prints
//! first the start-up of one such plant (seed 104, ±30 %, "No Error", SMC-ERL at g: the
//! shoulder's torque), then the worst joint's mean |τ_k − τ_{k−1}| (N·m per step) and the
//! worst RMSE per setting.
//!
//!     cargo run --release --example reaching_layer

use robofmu::control::smc_merl::FLOOR_SLOPE_SHARE;
use robofmu::control::{DesignSpec, GainRule, Law};
use robofmu::dynamics::ur10;
use robofmu::scenarios::{self, Scenario};

const SEEDS: std::ops::Range<u64> = 101..141;
const FACTORS: [f64; 4] = [1.0, 1.5, 2.0, 3.0];

/// (worst joint's chattering, worst RMSE) over the seeds and sizes.
fn worst(base: &Scenario<6>, law: Law, epsilon: Option<f64>) -> (f64, f64) {
    let mut cases = Vec::new();
    for seed in SEEDS {
        for size in [0.2, 0.3] {
            let mut s = base.with_seed(seed);
            s.law = law;
            s.gains.clear();
            if let Some(e) = epsilon {
                s.gains.push(("epsilon", e));
            }
            s.uncertainty.perturbation.relative_size = size;
            s.config.record_history = false;
            cases.push(s);
        }
    }
    scenarios::run_each(&cases, |_, result| match result {
        Ok(r) => (r.metrics.chattering_joint.max(), r.metrics.rmse),
        Err(_) => (f64::INFINITY, f64::INFINITY),
    })
    .into_iter()
    .fold((0.0f64, 0.0f64), |(chattering, rmse), (c, r)| {
        (chattering.max(c), rmse.max(r))
    })
}

/// The shoulder's start-up under SMC-ERL with the layer at g, and the same plant's joint-2
/// chattering under SMC-ERL, FBL and RFBL on their defaults.
fn start_up(table: &[Scenario<6>], epsilon_at_g: f64) {
    let base = table
        .iter()
        .find(|s| s.law == Law::SmcErl && s.name().contains(".none."))
        .expect("table 5.10 has a No Error row");
    let run = |law: Law, epsilon: Option<f64>| {
        let mut s = base.with_seed(104);
        s.law = law;
        s.gains = epsilon.map(|e| vec![("epsilon", e)]).unwrap_or_default();
        s.uncertainty.perturbation.relative_size = 0.3;
        s.config.record_history = true;
        s.run().expect("the run")
    };
    let at_g = run(Law::SmcErl, Some(epsilon_at_g));
    let tau: Vec<f64> = at_g.history.tau.iter().map(|t| t[1]).collect();
    let first = 40; // 40 ms
    let (peak, peak_k) = tau[..first]
        .iter()
        .enumerate()
        .fold((f64::MIN, 0), |m, (k, t)| if *t > m.0 { (*t, k) } else { m });
    let (low, low_k) = tau[..first]
        .iter()
        .enumerate()
        .fold((f64::MAX, 0), |m, (k, t)| if *t < m.0 { (*t, k) } else { m });
    let early: f64 = tau[..first].windows(2).map(|w| (w[1] - w[0]).abs()).sum();
    let alternations = tau[..first]
        .windows(3)
        .filter(|w| (w[1] - w[0]) * (w[2] - w[1]) < 0.0)
        .count();
    println!(
        "seed 104, ±30 %, No Error, SMC-ERL at g (ε = {epsilon_at_g:.3}): shoulder τ from {:.0} N·m to {peak:.0} at {peak_k} ms, \
         {low:.0} at {low_k} ms; Σ|Δτ| over the first {first} ms {early:.0} N·m ({alternations} sign changes of Δτ); \
         joint 2's mean |Δτ| over the run: SMC-ERL at g {:.2}, the rule's SMC-ERL {:.2}, FBL {:.2}, RFBL {:.2} N·m per step\n",
        tau[0],
        at_g.metrics.chattering_joint[1],
        run(Law::SmcErl, None).metrics.chattering_joint[1],
        run(Law::Fbl, None).metrics.chattering_joint[1],
        run(Law::Rfbl, None).metrics.chattering_joint[1],
    );
}

fn main() {
    let rule = GainRule::new(&ur10(), DesignSpec::default_for(&ur10())).expect("the default design");
    let k2_max = rule.acceleration_bound.max();
    let slope = FLOOR_SLOPE_SHARE * rule.layer_rate();
    // ε of the layer at the full rate g (the rule's choice before REACHING_LAYER_SHARE).
    let at_g = [
        (Law::SmcErl, k2_max / (rule.layer_rate() - rule.lambda)),
        (Law::SmcMerl, k2_max / (rule.layer_rate() - rule.lambda - slope)),
    ];
    let table = scenarios::table_5_10();
    start_up(&table, at_g[0].1);
    let rows: Vec<&Scenario<6>> = table
        .iter()
        .filter(|s| s.law == Law::SmcErl && (s.name().contains(".none.") || s.name().contains(".sinusoidal.")))
        .collect();
    println!(
        "| f (ε = f · ε at g) | SMC-ERL worst joint, N·m per step | worst RMSE | SMC-MERL worst joint | worst RMSE |"
    );
    println!("|---|---|---|---|---|");
    let settings: Vec<(String, Option<f64>)> = FACTORS
        .iter()
        .map(|f| (format!("{f}"), Some(*f)))
        .chain(std::iter::once(("the rule".to_owned(), None)))
        .collect();
    for (label, factor) in settings {
        let mut cells = Vec::new();
        for (law, epsilon_at_g) in at_g {
            let (mut chattering, mut rmse) = (0.0f64, 0.0f64);
            for base in &rows {
                let (c, r) = worst(base, law, factor.map(|f| f * epsilon_at_g));
                chattering = chattering.max(c);
                rmse = rmse.max(r);
            }
            cells.push(format!("{chattering:.2} | {rmse:.3}"));
        }
        println!("| {label} | {} |", cells.join(" | "));
    }
    println!(
        "\nε at g: SMC-ERL {:.3}, SMC-MERL {:.3}; the rule's: SMC-ERL {:.3}, SMC-MERL {:.3}",
        at_g[0].1,
        at_g[1].1,
        rule.reaching_layer(rule.lambda, &rule.acceleration_bound),
        rule.reaching_layer(rule.lambda + slope, &rule.acceleration_bound)
    );
}
