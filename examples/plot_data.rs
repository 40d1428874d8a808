//! The data behind `examples/plots.py`, as CSV files in a directory (default
//! `target/plot_data`):
//!
//! - `rmse_seeds.csv`: `arm,table,row,law,seed,rmse`, every cell of the disturbance tables
//!   (5.3 RR, 5.6 SCARA, 5.10 UR10) on the interval study's plant seeds 1001–1030 (the
//!   nominal row, which has no perturbation, once with seed 0), as in `thesis_tables`;
//! - `trace_<law>.csv`: `t,q_ref1..,q1..,tau1..,rho1..` (ρ per joint) of one RR run on the time-varying
//!   disturbance row of table 5.3, for every law (laws outside that table run on the same
//!   plant, disturbance and reference with their default gains), and
//!   `trace_inverse_dynamics_nominal.csv` on the nominal row (plant = model).
//!
//! - `rho_fig_5_6.csv`: `seed,law,t,rho` of `scenarios::fig_5_6` (ARFBL, MARFBL and RFBL
//!   with ρ from the bound, law `rfbl_bound`; every 20 ms), and `rho_max,<value>` first.
//!
//! `cargo run --release --example plot_data [-- OUT_DIR]`

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use robofmu::control::Law;
use robofmu::scenarios::{self, Scenario};

/// The row of table 5.3 the per-law figures show.
const TRACE_ROW: &str = "Time-varying Error";
/// Every n-th communication point in the traces (1 ms step: 2 ms resolution).
const TRACE_STRIDE: usize = 2;

fn jobs<const N: usize>(arm: &'static str, list: &[Scenario<N>]) -> Vec<(&'static str, Scenario<N>, u64)> {
    list.iter()
        .flat_map(|s| {
            let seeds: Vec<u64> = if s.uncertainty.perturbation.relative_size > 0.0 {
                scenarios::STUDY_SEEDS.collect()
            } else {
                vec![0]
            };
            seeds.into_iter().map(move |seed| {
                let mut c = s.with_seed(seed);
                c.config.record_history = false;
                (arm, c, seed)
            })
        })
        .collect()
}

/// Runs `jobs` on every core; one CSV line per run.
fn run_parallel<const N: usize>(jobs: Vec<(&'static str, Scenario<N>, u64)>) -> Vec<String> {
    let (runs, labels): (Vec<Scenario<N>>, Vec<(&'static str, u64)>) =
        jobs.into_iter().map(|(arm, s, seed)| (s, (arm, seed))).unzip();
    let rmses = scenarios::run_each(&runs, |_, result| result.map_or(f64::NAN, |r| r.metrics.rmse));
    let mut lines: Vec<String> = runs
        .iter()
        .zip(labels)
        .zip(rmses)
        .map(|((s, (arm, seed)), rmse)| format!("{arm},{},{},{},{seed},{rmse:?}", s.table, s.row, s.law.name()))
        .collect();
    lines.sort();
    lines
}

fn write(path: &Path, text: &str) {
    let mut f = std::fs::File::create(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    f.write_all(text.as_bytes()).unwrap();
}

fn trace(out: &Path, law: Law, row: &str, file: &str) {
    let base = scenarios::table_5_3()
        .into_iter()
        .find(|s| s.row == row)
        .expect("table 5.3 has the time-varying row");
    let mut s = base.clone();
    if let Some(cell) = scenarios::table_5_3()
        .into_iter()
        .find(|c| c.row == row && c.law == law)
    {
        s = cell;
    } else {
        s.law = law;
        s.gains = Vec::new();
        s.thesis_rmse = None;
    }
    let r = s.run().unwrap_or_else(|e| panic!("{}: {e}", s.name()));
    let h = &r.history;
    let mut text = String::from("t,q_ref1,q_ref2,q1,q2,tau1,tau2,rho1,rho2\n");
    for k in (0..h.len()).step_by(TRACE_STRIDE) {
        let _ = writeln!(
            text,
            "{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?}",
            h.time[k],
            h.q_ref[k][0],
            h.q_ref[k][1],
            h.q[k][0],
            h.q[k][1],
            h.tau[k][0],
            h.tau[k][1],
            h.rho_joint[k][0],
            h.rho_joint[k][1]
        );
    }
    write(&out.join(file), &text);
    eprintln!("{}: rmse {:.5}", s.name(), r.metrics.rmse);
}

/// Every n-th communication point of the fig. 5.6 runs (1 ms step: 20 ms resolution).
const RHO_STRIDE: usize = 20;

fn rho_fig_5_6(out: &Path) {
    let runs = scenarios::fig_5_6();
    let nominal = robofmu::dynamics::rr();
    let ceiling = Law::Marfbl
        .resolved_parameters(&nominal, &[])
        .unwrap()
        .into_iter()
        .find(|p| p.name == "rho_max")
        .map_or(f64::NAN, |p| p.default);
    let parts = scenarios::run_each(&runs, |s, result| {
        let r = result.unwrap_or_else(|e| panic!("{}: {e}", s.name()));
        let law = if s.law == Law::Rfbl { "rfbl_bound" } else { s.law.name() };
        let mut text = String::new();
        for k in (0..r.history.len()).step_by(RHO_STRIDE) {
            let _ = writeln!(
                text,
                "{},{law},{:?},{:?}",
                s.uncertainty.perturbation.seed, r.history.time[k], r.history.rho[k]
            );
        }
        text
    });
    write(
        &out.join("rho_fig_5_6.csv"),
        &format!("rho_max,{ceiling:?}\nseed,law,t,rho\n{}", parts.concat()),
    );
}

fn main() {
    let out = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "target/plot_data".into()));
    std::fs::create_dir_all(&out).unwrap();
    for law in Law::ALL {
        trace(&out, law, TRACE_ROW, &format!("trace_{}.csv", law.name()));
    }
    // Open-loop inverse dynamics drifts away on the perturbed plant; run it on the exact one too.
    trace(
        &out,
        Law::InverseDynamics,
        scenarios::NOMINAL_ROW,
        "trace_inverse_dynamics_nominal.csv",
    );
    rho_fig_5_6(&out);
    let mut lines = vec!["arm,table,row,law,seed,rmse".to_owned()];
    lines.extend(run_parallel(jobs("rr", &scenarios::table_5_3())));
    eprintln!("rr done");
    lines.extend(run_parallel(jobs("scara", &scenarios::table_5_6())));
    eprintln!("scara done");
    lines.extend(run_parallel(jobs("ur10", &scenarios::table_5_10())));
    eprintln!("ur10 done");
    write(&out.join("rmse_seeds.csv"), &(lines.join("\n") + "\n"));
}
