//! The robustness bar over plant seeds: every feedback law on every arm, the tables'
//! uncertainty at ±20 % and ±30 %, every disturbance row, on the seeds given (default
//! 101..=104), through the native simulator (all cores). Prints one line per case: mean
//! and worst RMSE, worst chattering averaged over joints (`chat`) and on the worst joint
//! (`worst joint`, the bar's measure: ≤ 1 N·m per 1 ms step for every law but FBL).
//!
//!     cargo run --release --example control_bar -- [first_seed] [count]

use robofmu::control::Law;
use robofmu::scenarios::{self, Scenario};
use robofmu::uncertainty::DisturbanceKind;

#[derive(Clone, Debug)]
struct Row {
    name: String,
    seed: u64,
    size: f64,
    rmse: f64,
    chattering: f64,
    /// The worst joint's mean |Δτ| (the bar's measure).
    worst_joint: f64,
}

fn cases<const N: usize>(base: &[Scenario<N>], seeds: &[u64]) -> Vec<(Scenario<N>, u64, f64)> {
    let mut out = Vec::new();
    for s in base {
        for &size in &[0.2, 0.3] {
            for &seed in seeds {
                let mut c = s.with_seed(seed);
                if c.uncertainty.perturbation.relative_size > 0.0 {
                    c.uncertainty.perturbation.relative_size = size;
                } else if size > 0.2 {
                    continue;
                }
                out.push((c, seed, size));
            }
        }
    }
    out
}

fn run<const N: usize>(list: Vec<(Scenario<N>, u64, f64)>, rows: &mut Vec<Row>) {
    let (mut runs, labels): (Vec<Scenario<N>>, Vec<(u64, f64)>) =
        list.into_iter().map(|(s, seed, size)| (s, (seed, size))).unzip();
    for s in &mut runs {
        s.config.record_history = false;
    }
    let measures = scenarios::run_each(&runs, |s, result| {
        let (rmse, chattering, worst_joint) = match result {
            Ok(r) => (r.metrics.rmse, r.metrics.chattering, r.metrics.chattering_joint.max()),
            Err(_) => (f64::INFINITY, f64::INFINITY, f64::INFINITY),
        };
        (s.name(), rmse, chattering, worst_joint)
    });
    for ((name, rmse, chattering, worst_joint), (seed, size)) in measures.into_iter().zip(labels) {
        rows.push(Row {
            name,
            seed,
            size,
            rmse,
            chattering,
            worst_joint,
        });
    }
}

fn all_laws<const N: usize>(table: Vec<Scenario<N>>) -> Vec<Scenario<N>> {
    // every feedback law on the rows of `table`'s first law
    let first = table[0].law;
    let mut out = Vec::new();
    for s in table.iter().filter(|s| s.law == first) {
        for law in Law::ALL.into_iter().filter(|l| l.is_feedback()) {
            let mut c = s.clone();
            c.law = law;
            c.gains.clear();
            out.push(c);
        }
    }
    out
}

fn main() {
    let args: Vec<u64> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let first = args.first().copied().unwrap_or(101);
    let count = args.get(1).copied().unwrap_or(4);
    let seeds: Vec<u64> = (first..first + count).collect();
    let mut rows = Vec::new();
    run(cases(&all_laws(scenarios::table_5_3()), &seeds), &mut rows);
    run(cases(&all_laws(scenarios::table_5_6()), &seeds), &mut rows);
    run(cases(&all_laws(scenarios::table_5_10()), &seeds), &mut rows);
    let mut t59 = scenarios::table_5_9();
    t59.retain(|s| s.law == Law::Asmc);
    for s in scenarios::table_5_10()
        .into_iter()
        .filter(|s| s.law == Law::Asmc && s.uncertainty.disturbance.kind() != DisturbanceKind::None)
    {
        for eps in scenarios::TABLE_5_9_EPSILONS {
            let mut c = s.clone();
            c.gains = vec![("epsilon", eps)];
            c.row = format!("{} eps {eps}", c.row);
            t59.push(c);
        }
    }
    run(cases(&t59, &seeds), &mut rows);
    rows.sort_by(|a, b| {
        a.name
            .cmp(&b.name)
            .then(a.size.total_cmp(&b.size))
            .then(a.seed.cmp(&b.seed))
    });
    // aggregate per name/size: worst rmse, worst chattering
    let mut i = 0;
    while i < rows.len() {
        let mut j = i;
        let (mut worst, mut chat, mut joint, mut mean) = (0.0f64, 0.0f64, 0.0f64, 0.0);
        while j < rows.len() && rows[j].name == rows[i].name && rows[j].size == rows[i].size {
            worst = worst.max(rows[j].rmse);
            chat = chat.max(rows[j].chattering);
            joint = joint.max(rows[j].worst_joint);
            mean += rows[j].rmse;
            j += 1;
        }
        println!(
            "{:45} p={:.1} mean {:.4} worst {:.4} chat {:.4} worst joint {:.4}",
            rows[i].name,
            rows[i].size,
            mean / (j - i) as f64,
            worst,
            chat,
            joint
        );
        i = j;
    }
}
