//! Regenerates `docs/thesis_tables.md`: the thesis' tables 5.3, 5.6, 5.9 and 5.10 with
//! our numbers beside the printed ones, plus max |τ| and chattering, and a computed check
//! of the thesis' qualitative findings.
//!
//! `cargo run --release --example thesis_tables` (writes the file; `-- --stdout` prints
//! it instead; `-- --check` tests that the file is current, as the test command does). Every scenario is defined in `robofmu::scenarios`. The output is
//! deterministic: fixed formatting, no timestamps, runs in a fixed order.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use robofmu::control::Law;
use robofmu::dynamics::{JointVector, Workspace, rr, ur10};
use robofmu::findings::{self, FINDINGS, Verdict};
use robofmu::scenarios::{
    self, DISTURBANCE_OMEGA, DISTURBANCE_ROWS, PlantUncertainty, STUDY_SEEDS, Scenario, TABLE_5_3_LAWS,
    TABLE_5_3_THESIS, TABLE_5_6_LAWS, TABLE_5_6_THESIS, TABLE_5_9_EPSILONS, TABLE_5_9_LAWS, TABLE_5_10_LAWS,
};
use robofmu::simulate::SimulationResult;

const OUTPUT: &str = "docs/thesis_tables.md";

/// One finished (or failed) scenario, reduced to what the document prints.
struct Outcome {
    table: &'static str,
    row: String,
    law: Law,
    gains: Vec<(&'static str, f64)>,
    thesis_rmse: Option<f64>,
    result: Result<Summary, String>,
}

/// The numbers of one run.
struct Summary {
    rmse: f64,
    rmse_joint: Vec<f64>,
    /// Aggregate RMSE over t ≥ 1 s only: how much of the RMSE is the initial transient.
    rmse_after_1s: f64,
    /// max |e_i| over the last 2 s (the bounded error the boundary layer leaves).
    final_max_error: f64,
    max_abs_tau: f64,
    chattering: f64,
    rho: Vec<f64>,
    /// ρ_i at T.
    final_rho_joint: Vec<f64>,
}

/// Aggregate RMSE over the communication points with t ≥ `start` only.
fn rmse_after<const N: usize>(result: &SimulationResult<N>, start: f64) -> f64 {
    let h = &result.history;
    let (mut sum, mut count) = (0.0, 0usize);
    for k in 0..h.len() {
        if h.time[k] >= start - 1e-12 {
            sum += (h.q_ref[k] - h.q[k]).norm_squared();
            count += 1;
        }
    }
    (sum / (count.max(1) * N) as f64).sqrt()
}

fn summarize<const N: usize>(result: &SimulationResult<N>) -> Summary {
    let h = &result.history;
    let mut final_max = 0.0f64;
    let end = h.time.last().copied().unwrap_or(0.0);
    for k in 0..h.len() {
        if h.time[k] >= end - 2.0 - 1e-12 {
            final_max = final_max.max((h.q_ref[k] - h.q[k]).amax());
        }
    }
    Summary {
        rmse: result.metrics.rmse,
        rmse_joint: result.metrics.rmse_joint.iter().copied().collect(),
        rmse_after_1s: rmse_after(result, 1.0),
        final_max_error: final_max,
        max_abs_tau: result.metrics.max_abs_tau,
        chattering: result.metrics.chattering,
        rho: h.rho.clone(),
        final_rho_joint: result.final_diagnostics.rho_joint.iter().copied().collect(),
    }
}

/// Progress lines on stderr while the document is written (not in `--check`).
static PROGRESS: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(true);

fn run_all<const N: usize>(list: Vec<Scenario<N>>) -> Vec<Outcome> {
    list.into_iter()
        .map(|s| {
            if PROGRESS.load(std::sync::atomic::Ordering::Relaxed) {
                eprintln!("table {} | {} | {}", s.table, s.row, s.law.name());
            }
            let result = s.run().map(|r| summarize(&r)).map_err(|e| e.to_string());
            Outcome {
                table: s.table,
                row: s.row.clone(),
                law: s.law,
                gains: s.gains.clone(),
                thesis_rmse: s.thesis_rmse,
                result,
            }
        })
        .collect()
}

/// Four significant digits, fixed notation (deterministic for given bits).
fn sig(x: f64) -> String {
    if !x.is_finite() {
        return "—".into();
    }
    if x == 0.0 {
        return "0".into();
    }
    let magnitude = x.abs().log10().floor() as i32;
    let decimals = (3 - magnitude).clamp(0, 12) as usize;
    format!("{x:.decimals$}")
}

fn law_label(law: Law) -> &'static str {
    findings::label(law)
}

fn find<'a>(outcomes: &'a [Outcome], table: &str, row: &str, law: Law) -> Option<&'a Outcome> {
    outcomes
        .iter()
        .find(|o| o.table == table && o.row == row && o.law == law)
}

fn summary<'a>(outcomes: &'a [Outcome], table: &str, row: &str, law: Law) -> Option<&'a Summary> {
    find(outcomes, table, row, law).and_then(|o| o.result.as_ref().ok())
}

/// A Markdown table: rows × laws, each cell from `cell`.
fn grid(
    out: &mut String,
    outcomes: &[Outcome],
    table: &str,
    rows: &[String],
    laws: &[Law],
    cell: impl Fn(&Outcome) -> String,
) {
    let _ = write!(out, "| |");
    for law in laws {
        let _ = write!(out, " {} |", law_label(*law));
    }
    let _ = write!(out, "\n|---|");
    for _ in laws {
        let _ = write!(out, "---|");
    }
    out.push('\n');
    for row in rows {
        let _ = write!(out, "| {row} |");
        for law in laws {
            let text = find(outcomes, table, row, *law)
                .map(&cell)
                .unwrap_or_else(|| "—".into());
            let _ = write!(out, " {text} |");
        }
        out.push('\n');
    }
    out.push('\n');
}

fn failure_notes(out: &mut String, outcomes: &[Outcome], table: &str) {
    for o in outcomes.iter().filter(|o| o.table == table) {
        if let Err(e) = &o.result {
            let _ = writeln!(out, "- {} / {}: no result ({e}).", o.row, law_label(o.law));
        }
    }
}

fn rmse_cell(o: &Outcome) -> String {
    let ours = o
        .result
        .as_ref()
        .map(|s| sig(s.rmse))
        .unwrap_or_else(|_| "failed".into());
    match o.thesis_rmse {
        Some(t) => format!("{ours} ({t:.4})"),
        None => ours,
    }
}

fn table_section(
    out: &mut String,
    outcomes: &[Outcome],
    table: &str,
    title: &str,
    rows: &[String],
    laws: &[Law],
    tau_unit: &str,
) {
    let _ = writeln!(out, "## Table {table}: {title}\n");
    let _ = writeln!(
        out,
        "Aggregate RMSE `sqrt(mean_k mean_i e_ki²)` over t ∈ [0, 10] s, both ends included \
         (rad; m for SCARA's joint 3), ours and in brackets the thesis':\n"
    );
    grid(out, outcomes, table, rows, laws, rmse_cell);
    let _ = writeln!(out, "Max |τ| ({tau_unit}):\n");
    grid(out, outcomes, table, rows, laws, |o| {
        o.result
            .as_ref()
            .map(|s| sig(s.max_abs_tau))
            .unwrap_or_else(|_| "—".into())
    });
    let _ = writeln!(
        out,
        "Chattering, mean |τ_k − τ_(k−1)| per 1 ms step averaged over joints ({tau_unit}):\n"
    );
    grid(out, outcomes, table, rows, laws, |o| {
        o.result
            .as_ref()
            .map(|s| sig(s.chattering))
            .unwrap_or_else(|_| "—".into())
    });
    let _ = writeln!(
        out,
        "Aggregate RMSE over t ∈ [1, 10] s only (the initial transient removed):\n"
    );
    grid(out, outcomes, table, rows, laws, |o| {
        o.result
            .as_ref()
            .map(|s| sig(s.rmse_after_1s))
            .unwrap_or_else(|_| "—".into())
    });
    let _ = writeln!(out, "Per-joint RMSE (joint 1, 2, …):\n");
    grid(out, outcomes, table, rows, laws, |o| {
        o.result
            .as_ref()
            .map(|s| s.rmse_joint.iter().map(|v| sig(*v)).collect::<Vec<_>>().join(", "))
            .unwrap_or_else(|_| "—".into())
    });
    failure_notes(out, outcomes, table);
    out.push('\n');
}

/// "kp = 1000" when every joint has the same value, "lambda = (20, 30, 50, 30)" otherwise.
fn gain_list<const N: usize>(law: Law, arm: &str, overrides: &[(&'static str, f64)]) -> String {
    group_gains(law.parameters::<N>(arm).into_iter().map(|p| {
        let value = overrides
            .iter()
            .find(|(n, _)| *n == p.name)
            .map(|(_, v)| *v)
            .unwrap_or(p.default);
        (p.name, value)
    }))
}

/// The law's gains with the thesis' printed ones (`design.preset = 1`) for built-in `arm`.
fn preset_gain_list<const N: usize>(law: Law, arm: &str) -> String {
    let Some(nominal) = robofmu::control::params::builtin_arm::<N>(arm) else {
        return "—".into();
    };
    match law.resolved_parameters(&nominal, &[("design.preset", 1.0)]) {
        Ok(list) => group_gains(
            list.into_iter()
                .filter(|p| !p.name.starts_with("design."))
                .map(|p| (p.name, p.default)),
        ),
        Err(error) => format!("({error})"),
    }
}

/// A gain to four significant digits without trailing zeros (`120`, `0.01`, `3.196`).
fn gain_text(v: f64) -> String {
    let text = sig(v);
    if text.contains('.') && !text.contains('e') {
        text.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        text
    }
}

/// `name = value` per gain, a vector's entries together (`kp = (1, 2)`, or `kp = 1` when
/// all are equal), each value to four significant digits.
fn group_gains(gains: impl Iterator<Item = (String, f64)>) -> String {
    let mut groups: Vec<(String, Vec<f64>)> = Vec::new();
    for (name, value) in gains {
        let base = name.split('[').next().unwrap_or(&name).to_owned();
        match groups.iter_mut().find(|(b, _)| *b == base) {
            Some((_, values)) => values.push(value),
            None => groups.push((base, vec![value])),
        }
    }
    let parts: Vec<String> = groups
        .iter()
        .map(|(name, values)| {
            if values.iter().all(|v| *v == values[0]) {
                format!("{name} = {}", gain_text(values[0]))
            } else {
                let list: Vec<String> = values.iter().map(|v| gain_text(*v)).collect();
                format!("{name} = ({})", list.join(", "))
            }
        })
        .collect();
    if parts.is_empty() {
        "(no parameters listed)".into()
    } else {
        parts.join("; ")
    }
}

fn gains_section<const N: usize>(out: &mut String, arm: &str, laws: &[Law], outcomes: &[Outcome], table: &str) {
    let _ = writeln!(
        out,
        "Gains ({arm}; the law's defaults unless the row overrides them):\n"
    );
    for law in laws {
        let overrides = outcomes
            .iter()
            .find(|o| o.table == table && o.law == *law)
            .map(|o| o.gains.clone())
            .unwrap_or_default();
        let note = if overrides.is_empty() {
            String::new()
        } else if table == "5.9" {
            " (ε per row; the first row's shown)".to_owned()
        } else {
            let names: Vec<&str> = overrides.iter().map(|(n, _)| *n).collect();
            format!(" (ours: {} overridden)", names.join(", "))
        };
        let _ = writeln!(
            out,
            "- {}{}: {}",
            law_label(*law),
            note,
            gain_list::<N>(*law, arm, &overrides)
        );
    }
    out.push('\n');
}

fn uncertainty_line<const N: usize>(name: &str, u: &PlantUncertainty<N>) -> String {
    let list = |v: &[f64]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(", ");
    format!(
        "| {name} | ±{} %, seed {} | {} kg | {} | ({}) | ({}) · sin({} t) |",
        u.perturbation.relative_size * 100.0,
        u.perturbation.seed,
        u.payload_mass,
        list(u.friction.as_slice()),
        list(u.disturbance_amplitude.as_slice()),
        list(u.disturbance_amplitude.as_slice()),
        DISTURBANCE_OMEGA
    )
}

fn verdict(holds: bool) -> &'static str {
    if holds { "**holds**" } else { "**does not hold**" }
}

fn findings(out: &mut String, outcomes: &[Outcome]) {
    let _ = writeln!(out, "## Further claims, checked on extra runs\n");
    let _ = writeln!(
        out,
        "The comparisons between laws are judged in \"The thesis' findings, judged\" below; these \
         claims need runs of their own (RR without disturbance, the ρ histories). Each verdict is \
         computed from the runs by the generator.\n"
    );

    // 2. Sign law chatters; boundary layer removes it at the price of a bounded error.
    let _ = writeln!(
        out,
        "### 1. The sign law chatters; the boundary layer removes it at the price of a bounded error (RR, no disturbance)\n"
    );
    for (sign_row, smooth_row, name) in [
        ("RFBL sign law", "RFBL boundary layer", "RFBL"),
        ("SMC sign law", "SMC boundary layer", "SMC"),
    ] {
        match (
            summary(outcomes, "finding", sign_row, law_of(name)),
            summary(outcomes, "finding", smooth_row, law_of(name)),
        ) {
            (Some(sign), Some(smooth)) => {
                let ratio = sign.chattering / smooth.chattering.max(f64::MIN_POSITIVE);
                let chatter_removed = ratio >= 10.0;
                let price = smooth.final_max_error >= sign.final_max_error;
                let _ = writeln!(
                    out,
                    "- {name}: chattering {} (sign) vs {} (boundary layer), ratio {}: removed by ≥ 10×: {}. \
                     Max |e| over the last 2 s {} (sign) vs {} (boundary layer); RMSE {} vs {}: \
                     the boundary layer leaves the larger residual error: {}. The thesis also says the sign \
                     law drives the error to zero (fig. 5.2); ours ends below 0.01 (rad or m): {}.",
                    sig(sign.chattering),
                    sig(smooth.chattering),
                    sig(ratio),
                    verdict(chatter_removed),
                    sig(sign.final_max_error),
                    sig(smooth.final_max_error),
                    sig(sign.rmse),
                    sig(smooth.rmse),
                    verdict(price),
                    verdict(sign.final_max_error < 0.01)
                );
                if name == "RFBL" && sign.final_max_error >= 0.01 {
                    let kp = gain_value::<2>(Law::Rfbl, "rr", &[], "kp[1]").unwrap_or(f64::NAN);
                    let rho = gain_value::<2>(Law::Rfbl, "rr", &[], "rho0").unwrap_or(f64::NAN);
                    let _ = writeln!(
                        out,
                        "  Why: a steady error e needs ‖η‖ ≈ K_P |e| = {} rad/s² of unmatched acceleration \
                         (eq. 4.10), more than the default ρ = {} rad/s²; eq. 4.26 then gives no decrease of \
                         V and the sign law cannot hold z = 0. The SMC's switching term, ρ in N·m, has the \
                         authority (see the table-5.3 remark below).",
                        sig(kp * sign.final_max_error),
                        sig(rho)
                    );
                }
            }
            _ => {
                let _ = writeln!(out, "- {name}: no result (see the failures below).");
            }
        }
    }
    out.push('\n');

    // 3. ρ evolution (fig. 5.6).
    let _ = writeln!(
        out,
        "### 2. ARFBL's ρ grows monotonically; MARFBL's stays near the bound-derived value (RR, fig. 5.6)\n"
    );
    let arfbl = summary(outcomes, "finding", "ARFBL", Law::Arfbl);
    let marfbl = summary(outcomes, "finding", "MARFBL", Law::Marfbl);
    let rfbl = summary(outcomes, "finding", "RFBL rho from bound", Law::Rfbl);
    match (arfbl, marfbl, rfbl) {
        (Some(a), Some(m), Some(r)) => {
            let monotone = a.rho.windows(2).all(|w| w[1] >= w[0]);
            let grows = a.rho.last().copied().unwrap_or(0.0) > a.rho.first().copied().unwrap_or(0.0);
            let stats = |rho: &[f64]| {
                let half = &rho[rho.len() / 2..];
                let mean = half.iter().sum::<f64>() / half.len().max(1) as f64;
                let (lo, hi) = half.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(*v), hi.max(*v))
                });
                (
                    rho.first().copied().unwrap_or(0.0),
                    rho.last().copied().unwrap_or(0.0),
                    mean,
                    lo,
                    hi,
                )
            };
            let (a0, a_end, ..) = stats(&a.rho);
            let (m0, m_end, m_mean, m_lo, m_hi) = stats(&m.rho);
            let (_, _, r_mean, r_lo, r_hi) = stats(&r.rho);
            let near = r_mean > 0.0 && m_mean <= 2.0 * r_mean && m_mean >= 0.5 * r_mean;
            let _ = writeln!(
                out,
                "- ARFBL: ρ(0) = {}, ρ(10 s) = {}; never decreases: {}; grows: {}; ends above MARFBL's \
                 ρ(10 s) = {} (the escalation of fig. 5.6): {}.",
                sig(a0),
                sig(a_end),
                verdict(monotone),
                verdict(grows),
                sig(m_end),
                verdict(a_end > m_end)
            );
            let _ = writeln!(
                out,
                "- MARFBL: ρ(0) = {}, ρ(10 s) = {}, over t ∈ [5, 10] s mean {} in [{}, {}].",
                sig(m0),
                sig(m_end),
                sig(m_mean),
                sig(m_lo),
                sig(m_hi)
            );
            let _ = writeln!(
                out,
                "- The bound-derived ρ (RFBL with ρ from eq. 4.28 and the controller module's default bounds, \
                 re-evaluated from ‖ξ‖ at every step) over t ∈ [5, 10] s: mean {} in [{}, {}]. \
                 MARFBL's mean within a factor 2 of it: {} (over 10 s; over 20 s MARFBL's ρ rises on to \
                 its ceiling, 2b below).",
                sig(r_mean),
                sig(r_lo),
                sig(r_hi),
                verdict(near)
            );
        }
        _ => {
            let _ = writeln!(out, "- no result (see the failures below).");
        }
    }
    out.push('\n');

    fig_5_6_section(out);
    ur10_explanations(out, outcomes);

    let _ = writeln!(out, "Failures of the extra runs, if any:\n");
    failure_notes(out, outcomes, "finding");
    out.push('\n');
}

fn law_of(name: &str) -> Law {
    if name == "SMC" { Law::Smc } else { Law::Rfbl }
}

/// Ours against the thesis', cell by cell: the ratio, summarized per table.
fn differences(out: &mut String, outcomes: &[Outcome]) {
    let _ = writeln!(out, "## Where ours differ from the thesis, and why\n");
    for table in ["5.3", "5.6", "5.9", "5.10"] {
        let ratios: Vec<(String, f64)> = outcomes
            .iter()
            .filter(|o| o.table == table)
            .filter_map(|o| {
                let s = o.result.as_ref().ok()?;
                Some((format!("{} / {}", o.row, law_label(o.law)), s.rmse / o.thesis_rmse?))
            })
            .collect();
        if ratios.is_empty() {
            let _ = writeln!(out, "- Table {table}: no results.");
            continue;
        }
        let within = ratios.iter().filter(|(_, r)| (0.5..=2.0).contains(r)).count();
        let (lo, hi) = ratios.iter().fold((&ratios[0], &ratios[0]), |(lo, hi), x| {
            (if x.1 < lo.1 { x } else { lo }, if x.1 > hi.1 { x } else { hi })
        });
        let transient: Vec<f64> = outcomes
            .iter()
            .filter(|o| o.table == table)
            .filter_map(|o| o.result.as_ref().ok())
            .map(transient_share)
            .collect();
        let mean_transient = transient.iter().sum::<f64>() / transient.len().max(1) as f64;
        let _ = writeln!(
            out,
            "- Table {table}: ours / thesis RMSE from {} ({}) to {} ({}); {} of {} cells within a factor 2. \
             On average {:.0} % of our mean squared error comes from the first second (the initial error \
             q(0) = 0 ≠ q_d(0)).",
            sig(lo.1),
            lo.0,
            sig(hi.1),
            hi.0,
            within,
            ratios.len(),
            100.0 * mean_transient
        );
    }
    table_remarks(out, outcomes);
    let _ = writeln!(
        out,
        "\nWhy they can differ at all: the thesis prints neither its perturbation sizes, payload, friction \
         nor its disturbance amplitudes and frequencies, nor its initial state, step size or integrator; \
         the values used here are ours (`src/scenarios.rs`, repeated above). Every gain comes from one \
         rule (docs/control.md: ω = 20 rad/s, ζ = 1, the declared uncertainty, the sampled-loop limit), \
         listed with each table; the thesis' printed gains are the preset `design.preset = 1` (the \
         \"thesis gains\" extra runs). The absolute numbers are therefore not expected to match; the comparisons \
         between laws in the findings are the meaningful part.\n"
    );
}

/// Specific, computed remarks per table.
fn table_remarks(out: &mut String, outcomes: &[Outcome]) {
    let rmse = |table: &str, row: &str, law: Law| summary(outcomes, table, row, law).map(|s| s.rmse);
    let _ = writeln!(out, "\nSpecific differences:\n");
    // Table 5.3: the sliding laws.
    if let (Some(fbl), Some(smc), Some(rfbl)) = (
        rmse("5.3", "No Error", Law::Fbl),
        rmse("5.3", "No Error", Law::Smc),
        rmse("5.3", "No Error", Law::Rfbl),
    ) {
        let mut ws = Workspace::new();
        let d22 = rr().mass_matrix(&JointVector::<2>::zeros(), &mut ws)[(1, 1)];
        let rho2 = gain_value::<2>(Law::Smc, "rr", &[], "rho[2]").unwrap_or(f64::NAN);
        let rho_rfbl = gain_value::<2>(Law::Rfbl, "rr", &[], "rho0").unwrap_or(f64::NAN);
        let mut ours = Vec::new();
        let mut theirs = Vec::new();
        for (r, (_, row)) in DISTURBANCE_ROWS.iter().enumerate() {
            for (c, law) in [(1, Law::Rfbl), (2, Law::Arfbl), (3, Law::Marfbl)] {
                if let (Some(f), Some(v)) = (rmse("5.3", row, Law::Fbl), rmse("5.3", row, law)) {
                    ours.push(100.0 * (1.0 - v / f));
                }
                theirs.push(100.0 * (1.0 - TABLE_5_3_THESIS[r][c] / TABLE_5_3_THESIS[r][0]));
            }
        }
        let range = |v: &[f64]| {
            v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                (lo.min(*x), hi.max(*x))
            })
        };
        let (ours_lo, ours_hi) = range(&ours);
        let (theirs_lo, theirs_hi) = range(&theirs);
        let _ = writeln!(
            out,
            "- Table 5.3: our SMC ({}) is {}× below FBL ({}) and RFBL ({}); in the thesis SMC is between \
             them without disturbance and worst with a constant one. The thesis prints no RR SMC gains; \
             the controller module's default ρ_2 = {} N·m acts on joint 2 (D_22(0) = {} kg·m²) as up to \
             {} rad/s² of robust acceleration, against RFBL's ρ = {} rad/s²: the robust authority, not the \
             law's structure, separates them here. Our robust FBL family lowers FBL's RMSE by {:.1}–{:.1} %, \
             the thesis' by {:.1}–{:.1} %: its unprinted ρ and uncertainty differ from ours.",
            sig(smc),
            sig(fbl / smc),
            sig(fbl),
            sig(rfbl),
            sig(rho2),
            sig(d22),
            sig(rho2 / d22),
            sig(rho_rfbl),
            ours_lo,
            ours_hi,
            theirs_lo,
            theirs_hi
        );
    }
    // Table 5.6: the four laws agree.
    let mut spreads = Vec::new();
    for (_, row) in DISTURBANCE_ROWS {
        let values: Vec<f64> = TABLE_5_6_LAWS.iter().filter_map(|l| rmse("5.6", row, *l)).collect();
        if values.len() == TABLE_5_6_LAWS.len() {
            let (lo, hi) = values
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
            spreads.push(100.0 * (hi - lo) / lo);
        }
    }
    let ratios: Vec<f64> = outcomes
        .iter()
        .filter(|o| o.table == "5.6")
        .filter_map(|o| Some(o.thesis_rmse? / o.result.as_ref().ok()?.rmse))
        .collect();
    if !spreads.is_empty() && !ratios.is_empty() {
        let worst = spreads.iter().fold(0.0f64, |a, b| a.max(*b));
        let thesis_spread = TABLE_5_6_THESIS
            .iter()
            .map(|row| {
                let (lo, hi) = row
                    .iter()
                    .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
                100.0 * (hi - lo) / lo
            })
            .fold(0.0f64, f64::max);
        let mean_ratio = ratios.iter().sum::<f64>() / ratios.len() as f64;
        let _ = writeln!(
            out,
            "- Table 5.6: the thesis' four laws agree to {:.1} %; ours spread by up to {:.1} % within a row. \
             The thesis ran RFBL with P = I and its high K_P, whose z weights e by 1/(2k_p), so its robust \
             term was negligible beside the PD gains (its own explanation, eq. 4.32); the gain rule's \
             P = diag(K_P, I) and sampled-loop ε make the layer raise the PD gains (docs/control.md §5). \
             Our absolute values are on average {:.1}× smaller; nearly all of our error is the first \
             second's transient, so the thesis' larger common value points to a setup difference it does \
             not print (initial state, the prismatic joint's amplitude, or its integrator).",
            thesis_spread, worst, mean_ratio
        );
    }
    // Table 5.9: trends in ε.
    let mut trends = Vec::new();
    for law in TABLE_5_9_LAWS {
        let values: Vec<f64> = TABLE_5_9_EPSILONS
            .iter()
            .filter_map(|e| rmse("5.9", &format!("ε = {e}"), law))
            .collect();
        if values.len() == TABLE_5_9_EPSILONS.len() {
            let rising = values.windows(2).all(|w| w[1] >= w[0]);
            let range = values
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
            let trend = if (range.1 - range.0) < 0.01 * range.0 {
                "is flat (within 1 %)"
            } else if rising {
                "rises with ε"
            } else {
                "does not rise monotonically"
            };
            trends.push(format!(
                "{} {} ({} to {})",
                law_label(law),
                trend,
                sig(range.0),
                sig(range.1)
            ));
        }
    }
    let rule_epsilon = gain_value::<6>(Law::Rfbl, "ur10", &[], "epsilon").unwrap_or(f64::NAN);
    if !trends.is_empty() {
        let _ = writeln!(
            out,
            "- Table 5.9 (thesis: every law's RMSE rises with ε, RFBL nearly flat): ours {}. RFBL's ε is in \
             units of z = Gᵀ Q ξ; with the thesis' P = I, z weights e by 1/(2k_p) and ė by 1/(2k_d) on its \
             UR10 gains, so every ε of the table kept RFBL inside its layer with a negligible robust term: \
             flat. With the rule's P = diag(K_P, I), z = (ė + ζω e)/k_d, and the table's ε are {}–{}× the \
             rule's own ε ({}): the layer gain ρ/(ε k_d) falls as 1/ε and RFBL's RMSE rises with ε like the \
             sliding laws'. The sliding laws' ε is in units of s.",
            trends.join("; "),
            sig(TABLE_5_9_EPSILONS[0] / rule_epsilon),
            sig(TABLE_5_9_EPSILONS[TABLE_5_9_EPSILONS.len() - 1] / rule_epsilon),
            sig(rule_epsilon)
        );
    }
    if let (Some(rfbl), Some(erl), Some(asmc), Some(rfbl0), Some(erl0)) = (
        rmse("5.10", "Constant Error", Law::Rfbl),
        rmse("5.10", "Constant Error", Law::SmcErl),
        rmse("5.10", "Constant Error", Law::Asmc),
        rmse("5.10", "No Error", Law::Rfbl),
        rmse("5.10", "No Error", Law::SmcErl),
    ) {
        let _ = writeln!(
            out,
            "- Table 5.10: with a constant disturbance RFBL {} < SMC-ERL {} < ASMC {}: RFBL most resilient \
             under disturbance, as the thesis reports: {}. Without disturbance the thesis has SMC-ERL best \
             ({} vs RFBL {}); ours: SMC-ERL {} vs RFBL {} (section 3 above shows the K1 that decides it).",
            sig(rfbl),
            sig(erl),
            sig(asmc),
            verdict(rfbl < erl && erl < asmc),
            findings::thesis_value("5.10", "No Error", Law::SmcErl).map_or("—".into(), sig),
            findings::thesis_value("5.10", "No Error", Law::Rfbl).map_or("—".into(), sig),
            sig(erl0),
            sig(rfbl0)
        );
    }
}

/// The share of the mean squared error that the first second contributes.
fn transient_share(s: &Summary) -> f64 {
    let total = s.rmse * s.rmse * 10_001.0;
    let after = s.rmse_after_1s * s.rmse_after_1s * 9_001.0;
    ((total - after) / total).clamp(0.0, 1.0)
}

/// A gain's value in a run: the override, else the law's default for the arm.
/// The value of gain `name` in effect for `overrides` (design parameters resolved).
fn gain_value<const N: usize>(law: Law, arm: &str, overrides: &[(&'static str, f64)], name: &str) -> Option<f64> {
    let nominal = robofmu::control::params::builtin_arm::<N>(arm)?;
    law.resolved_parameters(&nominal, overrides)
        .ok()?
        .into_iter()
        .find(|p| p.name == name)
        .map(|p| p.default)
}

/// Fig. 5.6 over 20 s on the table's plant and ten more: ARFBL's and MARFBL's ρ against
/// the bound-derived ρ, each claim counted over the seeds.
fn fig_5_6_section(out: &mut String) {
    let runs = scenarios::fig_5_6();
    let histories = scenarios::run_each(&runs, |s, result| {
        let r = result.unwrap_or_else(|e| panic!("{}: {e}", s.name()));
        (r.history.time.clone(), r.history.rho.clone())
    });
    let duration = scenarios::FIG_5_6_DURATION;
    let half = duration / 2.0;
    let at = |(time, rho): &(Vec<f64>, Vec<f64>), t: f64| {
        rho[time.iter().position(|x| *x >= t - 1e-9).unwrap_or(rho.len() - 1)]
    };
    let mean_after = |(time, rho): &(Vec<f64>, Vec<f64>), t: f64| {
        let values: Vec<f64> = time
            .iter()
            .zip(rho)
            .filter(|(x, _)| **x >= t - 1e-9)
            .map(|(_, r)| *r)
            .collect();
        values.iter().sum::<f64>() / values.len().max(1) as f64
    };
    let ceiling = gain_value::<2>(Law::Marfbl, "rr", &[], "rho_max").unwrap_or(f64::NAN);
    let rfbl_rho = gain_value::<2>(Law::Rfbl, "rr", &[], "rho0").unwrap_or(f64::NAN);
    let _ = writeln!(
        out,
        "### 2b. Fig. 5.6 over {duration} s on {} plants\n\n\
         ![ρ of ARFBL and MARFBL against the bound-derived ρ](img/fig_5_6.png)\n\n\
         Table 5.3's time-varying row on plant seeds {}–{} (seed 1 is the table's), {duration} s: ARFBL and \
         MARFBL on their defaults, ρ(0) = 0, free to adapt up to ρ_max = {} rad/s² (twice eq. 4.28 at ξ = 0 \
         from the declared bounds; above the sampled loop's ceiling their layer widens, so ρ is no longer \
         held at RFBL's ρ = {} rad/s²), and RFBL with ρ from eq. 4.28 at the current ‖ξ‖, the bound-derived \
         reference. ρ in rad/s²; the mean over t ∈ [{half}, {duration}] s.\n",
        scenarios::FIG_5_6_SEEDS.clone().count(),
        scenarios::FIG_5_6_SEEDS.start(),
        scenarios::FIG_5_6_SEEDS.end(),
        sig(ceiling),
        sig(rfbl_rho)
    );
    let _ = writeln!(
        out,
        "| seed | ARFBL ρ({half} s) | ARFBL ρ({duration} s) | MARFBL ρ({half} s) | MARFBL ρ({duration} s) | MARFBL mean | bound-derived mean |\n\
         |---|---|---|---|---|---|---|"
    );
    let (mut escalates, mut regulated, mut rising, mut capped, mut faster, mut count) = (0, 0, 0, 0, 0, 0);
    for (k, seed) in scenarios::FIG_5_6_SEEDS.enumerate() {
        let (a, m, b) = (&histories[3 * k], &histories[3 * k + 1], &histories[3 * k + 2]);
        let (m_mean, b_mean) = (mean_after(m, half), mean_after(b, half));
        count += 1;
        escalates += usize::from(a.1.windows(2).all(|w| w[1] >= w[0]) && at(a, duration) > at(a, half));
        let m_capped = m.1.iter().any(|r| *r >= ceiling);
        regulated += usize::from(
            m.1.windows(2).any(|w| w[1] < w[0]) && !m_capped && (0.5 * b_mean..=2.0 * b_mean).contains(&m_mean),
        );
        rising += usize::from(at(m, duration) > at(m, half));
        capped += usize::from(m_capped);
        faster += usize::from(at(m, duration) > at(a, duration));
        let _ = writeln!(
            out,
            "| {seed} | {} | {} | {} | {} | {} | {} |",
            sig(at(a, half)),
            sig(at(a, duration)),
            sig(at(m, half)),
            sig(at(m, duration)),
            sig(m_mean),
            sig(b_mean)
        );
    }
    let _ = writeln!(
        out,
        "\n- ARFBL's ρ never decreases and is still rising over the second half (the escalation of fig. \
         5.6): on {escalates} of {count} plants.\n\
         - MARFBL's ρ falls at times, stays below its ceiling ρ_max and its mean over the second half is \
         within a factor 2 of the bound-derived mean (regulated near the bound-derived ρ, as fig. 5.6 has it): on {regulated} of {count}; still rising over the second half: on \
         {rising} of {count}; reaching its ceiling ρ_max: on {capped} of {count}.\n\
         - Fig. 5.6's claim, that MARFBL's rule holds ρ near the bound-derived value while ARFBL's \
         escalates: {}. Eq. 4.35 raises ρ whenever V decays at less than half the ideal rate \
         (V̇ > V̇_id/2), and under a persistent disturbance it mostly does; it lowers ρ only when V decays \
         faster than the ideal loop (V̇ < V̇_id), which the disturbance rarely allows; ARFBL's rises only \
         while V grows. MARFBL's ρ({duration} s) above ARFBL's: on {faster} of {count}.\n",
        verdict(escalates == count && regulated == count)
    );
}

/// Explanations of the UR10 differences, each computed from runs.
fn ur10_explanations(out: &mut String, outcomes: &[Outcome]) {
    let _ = writeln!(
        out,
        "### 3. Why ASMC and SMC-ERL do what they do on our UR10
"
    );
    let mut ws = Workspace::new();
    let inertia = ur10().mass_matrix(&JointVector::<6>::zeros(), &mut ws);
    let diagonal: Vec<String> = (0..6).map(|i| sig(inertia[(i, i)])).collect();
    let _ = writeln!(
        out,
        "ASMC adds ρ ∘ sat(s/ε) to τ directly (N·m, not scaled by D̂). Inside the layer that is a \
         feedback on s with gain ρ_i/(ε D_ii), sampled every h = 1 ms with τ held: it is stable only \
         while ρ_i h/(ε D_ii) < 2 and free of sign alternation below 1 (docs/control.md §6); the law \
         keeps ρ_i ≤ ½ ε/(h (D̂⁻¹)_ii). The nominal UR10's D_ii at q = 0 are ({}) kg·m²: the wrist \
         joints are very light.\n",
        diagonal.join(", ")
    );
    let mut rows: Vec<(&str, String)> = TABLE_5_9_EPSILONS.iter().map(|e| ("5.9", format!("ε = {e}"))).collect();
    rows.extend(DISTURBANCE_ROWS.iter().map(|(_, r)| ("5.10", r.to_string())));
    rows.push(("finding", "ASMC thesis gains".to_owned()));
    for (table, row) in rows {
        let Some(o) = find(outcomes, table, &row, Law::Asmc) else {
            continue;
        };
        let Ok(s) = &o.result else {
            continue;
        };
        let epsilon = gain_value::<6>(Law::Asmc, "ur10", &o.gains, "epsilon").unwrap_or(f64::NAN);
        let (worst, joint) = s
            .final_rho_joint
            .iter()
            .enumerate()
            .map(|(i, rho)| (rho * 1e-3 / (epsilon * inertia[(i, i)]), i + 1))
            .fold((0.0, 0), |best, x| if x.0 > best.0 { x } else { best });
        let rho: Vec<String> = s.final_rho_joint.iter().map(|v| sig(*v)).collect();
        let _ = writeln!(
            out,
            "- ASMC, {} {row}: ε = {epsilon}, ρ(10 s) = ({}); largest ρ_i h/(ε D_ii) = {} (joint {joint}): \
             {}; RMSE {}, chattering {}.",
            if table == "finding" { "extra run," } else { table },
            rho.join(", "),
            sig(worst),
            if worst < 2.0 {
                "sampled-data stable"
            } else {
                "**beyond the sampled-data bound**"
            },
            sig(s.rmse),
            sig(s.chattering)
        );
    }
    if let (Some(default), Some(stiff)) = (
        summary(outcomes, "5.10", "No Error", Law::SmcErl),
        summary(outcomes, "finding", "SMC-ERL K1 = 50", Law::SmcErl),
    ) {
        let rfbl = summary(outcomes, "5.10", "No Error", Law::Rfbl)
            .map(|s| s.rmse)
            .unwrap_or(f64::NAN);
        let _ = writeln!(
            out,
            "- SMC-ERL (eq. 4.40) closes ë + (λ + K1) ė + λ K1 e ≈ 0 outside the layer: with the rule's \
             K1 = λ = ω its RMSE without disturbance is {} against RFBL's {}. With K1 = {} it is {} \
             (chattering {} vs {}): inside the layer the sampled-loop rate, not K1, sets the stiffness.",
            sig(default.rmse),
            sig(rfbl),
            scenarios::UR10_STIFF_ERL_K1,
            sig(stiff.rmse),
            sig(stiff.chattering),
            sig(default.chattering)
        );
    }
    out.push('\n');
}

/// Student's t, 97.5 % quantile, 29 degrees of freedom: the 95 % interval of a mean of 30.
const T_975_29: f64 = 2.045;

/// RMSE over the seeds of one cell.
#[derive(Clone, Debug)]
struct Interval {
    mean: f64,
    /// Half-width of the 95 % interval of the mean.
    half: f64,
    seeds: usize,
    /// The RMSE of each plant seed, in the order of [`STUDY_SEEDS`] (one value for a row
    /// without perturbation): what the paired comparisons of the findings read.
    by_seed: Vec<f64>,
}

impl Interval {
    fn of(values: &[f64]) -> Self {
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let variance = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
        Self {
            mean,
            half: if values.len() > 1 {
                T_975_29 * (variance / n).sqrt()
            } else {
                0.0
            },
            seeds: values.len(),
            by_seed: Vec::new(),
        }
    }
}

type Study = BTreeMap<(String, String, &'static str), Interval>;

/// Every cell of `list` on each plant seed of [`STUDY_SEEDS`] (the nominal row, which has
/// no perturbation, once), on every core: (table, row, law) → RMSE interval.
fn seed_study<const N: usize>(list: &[Scenario<N>]) -> Study {
    let jobs: Vec<(usize, Scenario<N>)> = list
        .iter()
        .enumerate()
        .flat_map(|(k, s)| {
            let seeds: Vec<u64> = if s.uncertainty.perturbation.relative_size > 0.0 {
                STUDY_SEEDS.collect()
            } else {
                vec![0]
            };
            seeds.into_iter().map(move |seed| {
                let mut c = s.with_seed(seed);
                c.config.record_history = false;
                (k, c)
            })
        })
        .collect();
    let (cells, runs): (Vec<usize>, Vec<Scenario<N>>) = jobs.into_iter().unzip();
    let rmses = scenarios::run_each(&runs, |_, result| result.map_or(f64::NAN, |r| r.metrics.rmse));
    let mut results = vec![Vec::new(); list.len()];
    for (k, rmse) in cells.into_iter().zip(rmses) {
        results[k].push(rmse);
    }
    list.iter()
        .zip(results)
        .map(|(s, by_seed)| {
            // The statistics from the sorted values: a sum in a fixed order of the values.
            let mut values = by_seed.clone();
            values.sort_by(f64::total_cmp);
            (
                (s.table.to_owned(), s.row.clone(), law_label(s.law)),
                Interval {
                    by_seed,
                    ..Interval::of(&values)
                },
            )
        })
        .collect()
}

fn cell<'a>(study: &'a Study, table: &str, row: &str, law: Law) -> Option<&'a Interval> {
    study.get(&(table.to_owned(), row.to_owned(), law_label(law)))
}

fn interval_text(i: Option<&Interval>) -> String {
    match i {
        Some(i) if i.mean.is_finite() && i.seeds > 1 => format!("{} ± {}", sig(i.mean), sig(i.half)),
        Some(i) if i.mean.is_finite() => sig(i.mean),
        _ => "—".into(),
    }
}

fn interval_grid(out: &mut String, study: &Study, table: &str, rows: &[String], laws: &[Law]) {
    let header: Vec<&str> = laws.iter().map(|l| law_label(*l)).collect();
    let _ = writeln!(out, "| | {} |\n|---|{}", header.join(" | "), "---|".repeat(laws.len()));
    for row in rows {
        let cells: Vec<String> = laws
            .iter()
            .map(|l| interval_text(cell(study, table, row, *l)))
            .collect();
        let _ = writeln!(out, "| {row} | {} |", cells.join(" | "));
    }
    out.push('\n');
}

fn best<'a>(study: &'a Study, table: &str, row: &str, laws: &[Law]) -> Option<(Law, &'a Interval)> {
    laws.iter()
        .filter_map(|l| cell(study, table, row, *l).map(|i| (*l, i)))
        .min_by(|a, b| a.1.mean.total_cmp(&b.1.mean))
}

/// From when the torque-limit row is judged again: after the start-up clipping.
const AFTER_START_UP: f64 = 3.0;

/// Writes one table's torque-limit start-up line (`torque_limit_start_up` on that table).
type StartUpLine<'a> = &'a dyn Fn(&mut String);

/// What the rated torque limit does to each law of `table` on the table's own plant seed:
/// the largest |τ_i|/limit_i commanded, the last time any joint is clipped, and the RMSE
/// over t ≥ [`AFTER_START_UP`] with and without the limit. The loss of the torque-limit row
/// is where the limit bites; this says when that is.
fn torque_limit_start_up<const N: usize>(out: &mut String, table: Vec<Scenario<N>>, laws: &[Law]) {
    let base_row = scenarios::DISTURBANCE_ROWS[0].1;
    let limited = scenarios::imperfection_rows(&table);
    let mut parts = Vec::new();
    let mut back = true;
    let mut last_clip = 0.0f64;
    // Per law, the run without and with the limit (full histories), all on every core.
    let mut pairs = Vec::new();
    for law in laws {
        let pick = |list: &[Scenario<N>], row: &str| list.iter().find(|s| s.row == row && s.law == *law).cloned();
        if let (Some(free), Some(held)) = (pick(&table, base_row), pick(&limited, scenarios::TORQUE_LIMIT_ROW)) {
            pairs.extend([free, held]);
        }
    }
    for s in &mut pairs {
        s.config.record_history = true;
    }
    let results = scenarios::run_each(&pairs, |_, result| result.ok());
    for (runs, results) in pairs.chunks(2).zip(results.chunks(2)) {
        let (law, limit) = (&runs[1].law, runs[1].imperfections.torque_limit);
        let (Some(a), Some(b)) = (&results[0], &results[1]) else {
            continue;
        };
        let (mut peak, mut clipped_until) = (0.0f64, 0.0f64);
        for (t, tau) in b.history.time.iter().zip(&b.history.tau) {
            for i in 0..N {
                if limit[i] > 0.0 {
                    let ratio = tau[i].abs() / limit[i];
                    peak = peak.max(ratio);
                    if ratio > 1.0 {
                        clipped_until = clipped_until.max(*t);
                    }
                }
            }
        }
        let (free_late, held_late) = (rmse_after(a, AFTER_START_UP), rmse_after(b, AFTER_START_UP));
        back &= held_late <= 1.1 * free_late + 1e-4 && clipped_until < AFTER_START_UP;
        last_clip = last_clip.max(clipped_until);
        let clipping = if clipped_until > 0.0 {
            format!("clipped until t = {clipped_until:.2} s")
        } else if peak > 1.0 {
            "clipped at t = 0 only".to_owned()
        } else {
            "never clipped".to_owned()
        };
        parts.push(format!(
            "{} commands up to {:.1}× the limit, {clipping}, RMSE over t ≥ {AFTER_START_UP} s {} (without the limit {})",
            law_label(*law),
            peak,
            sig(held_late),
            sig(free_late)
        ));
    }
    let start_offset = (table[0].trajectory.sample(0.0).q - table[0].initial.q).amax();
    let verdict = if back {
        format!(
            "every law is clipped only in the start-up (until t ≤ {last_clip:.2} s) and tracks as without the \
             limit after it: what the rated torques slow down is the start from the initial state, up to \
             {start_offset:.2} rad off q_d(0), not the tracking."
        )
    } else {
        "the limit also costs tracking after the start-up for some law (numbers above).".to_owned()
    };
    let _ = writeln!(
        out,
        "- Where the torque limit bites (table seed): {}; {verdict}",
        parts.join("; ")
    );
}

/// The rest of the thesis' uncertainty (§4): each table's "No Error" row again with the
/// rated torque limit, measurement noise and a delay, over the same seeds.
fn imperfection_section(out: &mut String, study: &Study, imperfect: &Study) {
    let base = scenarios::DISTURBANCE_ROWS[0].1;
    let rows = [scenarios::TORQUE_LIMIT_ROW, scenarios::NOISE_ROW, scenarios::DELAY_ROW];
    let _ = writeln!(
        out,
        "## Actuator saturation, measurement noise and delay (§4), over the same seeds\n\n\
         The \"{base}\" row of tables 5.3, 5.6 and 5.10 again, with one imperfection switched on each \
         (src/scenarios.rs): the rated torque limit (UR10: {:?} N·m; RR and SCARA: {}× the peak effort of \
         the nominal arm carrying the tables' payload along the reference, RR {:.3?} N·m, SCARA {:.3?} N·m \
         / N), Gaussian noise on the measured q and q̇ (σ = {} rad, {} rad/s on \
         every joint, seed {}), and a measurement delay of k = {} communication steps. Aggregate RMSE, \
         mean ± 95 % interval over the plant seeds; the first row repeats the one without imperfection.\n",
        scenarios::UR10_RATED_TORQUE,
        scenarios::RATED_EFFORT_FACTOR,
        scenarios::rated_effort(&robofmu::dynamics::rr(), &robofmu::trajectory::thesis_rr()).as_slice(),
        scenarios::rated_effort(&robofmu::dynamics::scara(), &robofmu::trajectory::thesis_scara()).as_slice(),
        scenarios::NOISE_Q_STD,
        scenarios::NOISE_QD_STD,
        scenarios::NOISE_SEED,
        scenarios::DELAY_STEPS,
    );
    let mut merged = study.clone();
    merged.extend(imperfect.iter().map(|(k, v)| (k.clone(), v.clone())));
    let all_rows: Vec<String> = std::iter::once(base).chain(rows).map(str::to_owned).collect();
    let tables: [(&str, &str, &[Law], StartUpLine); 3] = [
        ("5.3", "RR", &TABLE_5_3_LAWS, &|out| {
            torque_limit_start_up(out, scenarios::table_5_3(), &TABLE_5_3_LAWS)
        }),
        ("5.6", "SCARA", &TABLE_5_6_LAWS, &|out| {
            torque_limit_start_up(out, scenarios::table_5_6(), &TABLE_5_6_LAWS)
        }),
        ("5.10", "UR10", &TABLE_5_10_LAWS, &|out| {
            torque_limit_start_up(out, scenarios::table_5_10(), &TABLE_5_10_LAWS)
        }),
    ];
    for (table, title, laws, start_up) in tables {
        let _ = writeln!(out, "### Table {table}: {title}\n");
        interval_grid(out, &merged, table, &all_rows, laws);
        for row in rows {
            // Per law: the change against the row without imperfection; "copes" = the mean
            // RMSE rises by at most 10 %.
            let mut coping = Vec::new();
            let mut suffering = Vec::new();
            for law in laws {
                if let (Some(b), Some(i)) = (cell(&merged, table, base, *law), cell(&merged, table, row, *law)) {
                    let change = 100.0 * (i.mean / b.mean - 1.0);
                    let text = format!("{} {:+.1} %", law_label(*law), change);
                    if i.mean.is_finite() && change <= 10.0 {
                        coping.push(text);
                    } else {
                        suffering.push(text);
                    }
                }
            }
            let lowest = best(&merged, table, row, laws).map_or("—".into(), |(l, i)| {
                format!("{} {}", law_label(l), interval_text(Some(i)))
            });
            let _ = writeln!(
                out,
                "- {row}: copes (RMSE up ≤ 10 %): {}; suffers: {}; lowest: {lowest}.",
                if coping.is_empty() {
                    "none".into()
                } else {
                    coping.join(", ")
                },
                if suffering.is_empty() {
                    "none".into()
                } else {
                    suffering.join(", ")
                },
            );
            if row == scenarios::TORQUE_LIMIT_ROW {
                start_up(out);
            }
        }
        out.push('\n');
    }
}

fn seed_section(out: &mut String, study: &Study, disturbance_rows: &[String], epsilon_rows: &[String]) {
    let _ = writeln!(
        out,
        "## Over {} plant seeds: mean ± 95 % interval\n\n\
         Every cell again on plant seeds {}–{} (the perturbation re-drawn; payload, friction and the \
         per-joint disturbance as above; the nominal row has no perturbation and runs once). Aggregate \
         RMSE, mean ± the half-width of the 95 % interval of the mean (t = {T_975_29}, 29 degrees of \
         freedom). Gains: every law's defaults, the gain rule of docs/control.md.\n",
        STUDY_SEEDS.clone().count(),
        STUDY_SEEDS.start(),
        STUDY_SEEDS.end()
    );
    for (table, title, rows, laws) in [
        ("5.3", "RR", disturbance_rows, &TABLE_5_3_LAWS[..]),
        ("5.6", "SCARA", disturbance_rows, &TABLE_5_6_LAWS[..]),
        ("5.9", "UR10, ε", epsilon_rows, &TABLE_5_9_LAWS[..]),
        ("5.10", "UR10", disturbance_rows, &TABLE_5_10_LAWS[..]),
    ] {
        let _ = writeln!(out, "### Table {table}: {title}\n");
        interval_grid(out, study, table, rows, laws);
    }
}

/// Every finding of `robofmu::findings`, judged by its rule on the thesis' printed table, on
/// our tables' runs and on the means over the plant seeds.
fn judged_findings(out: &mut String, outcomes: &[Outcome], study: &Study, preset: &Study) {
    let _ = writeln!(out, "## The thesis' findings, judged\n");
    let _ = writeln!(
        out,
        "Each finding of chapter 5 once, with the rule that decides it (`src/findings.rs`, where \
         the rules are unit-tested), judged by that rule on four sets of cells: the thesis' printed \
         table, our tables above (each table's own plant seed), the means over the {n} plant seeds \
         above (the gain rule's gains) and the means over the same seeds with the thesis' printed \
         gains (`design.preset = 1`); beside a mean's verdict, on how many seeds the rule holds \
         when judged on that seed's cells alone (a paired comparison). A finding that fails on the thesis' own table is a \
         contradiction inside the thesis: its text says what its table does not. Where a verdict \
         differs between the last two columns, the gains decide it; where it is the same, they do \
         not explain a difference from the thesis.\n",
        n = STUDY_SEEDS.clone().count()
    );
    let _ = writeln!(
        out,
        "| table | the thesis says | rule | on the thesis' table | on our tables | on our {n}-seed means | \
         the same, thesis' gains |\n|---|---|---|---|---|---|---|",
        n = STUDY_SEEDS.clone().count()
    );
    for f in FINDINGS {
        let thesis = findings::judge(f, |row, law| findings::thesis_value(f.table, row, law));
        let ours = findings::judge(f, |row, law| summary(outcomes, f.table, row, law).map(|s| s.rmse));
        let seeds = findings::judge(f, |row, law| cell(study, f.table, row, law).map(|i| i.mean));
        let with_preset = findings::judge(f, |row, law| cell(preset, f.table, row, law).map(|i| i.mean));
        let seeds = format!("{}; {}", verdict_text(&seeds), seeds_holding(f, study));
        let with_preset = format!("{}; {}", verdict_text(&with_preset), seeds_holding(f, preset));
        let _ = writeln!(
            out,
            "| {} | {} | {}; rows: {} | {} | {} | {} | {} |",
            f.table,
            f.statement,
            f.claim.describe(),
            f.rows.join(", "),
            verdict_text(&thesis),
            verdict_text(&ours),
            seeds,
            with_preset
        );
    }
    out.push('\n');
}

/// Every scenario of `list` with the thesis' printed gains.
fn thesis_gains<const N: usize>(list: Vec<Scenario<N>>) -> Vec<Scenario<N>> {
    list.iter().map(Scenario::with_thesis_gains).collect()
}

/// The tables again over the plant seeds with the thesis' printed gains, each cell beside
/// the thesis' value and the gain rule's mean.
fn preset_section(
    out: &mut String,
    preset: &Study,
    rule: &Study,
    disturbance_rows: &[String],
    epsilon_rows: &[String],
) {
    let _ = writeln!(
        out,
        "## With the thesis' printed gains, over the same {} plant seeds\n\n\
         Every cell of the seed study again with `design.preset = 1`: each law's gains as the thesis \
         prints them (listed below each table; a gain it does not print is the preset's stated \
         choice, src/control), the plants, disturbances and seeds unchanged. Cell: mean ± 95 % interval with the \
         thesis' gains; in brackets the thesis' value and the gain rule's mean from the section above.\n",
        STUDY_SEEDS.clone().count()
    );
    for (table, title, rows, laws) in [
        ("5.3", "RR", disturbance_rows, &TABLE_5_3_LAWS[..]),
        ("5.6", "SCARA", disturbance_rows, &TABLE_5_6_LAWS[..]),
        ("5.9", "UR10, ε", epsilon_rows, &TABLE_5_9_LAWS[..]),
        ("5.10", "UR10", disturbance_rows, &TABLE_5_10_LAWS[..]),
    ] {
        let _ = writeln!(out, "### Table {table}: {title}, the thesis' gains\n");
        let header: Vec<&str> = laws.iter().map(|l| law_label(*l)).collect();
        let _ = writeln!(out, "| | {} |\n|---|{}", header.join(" | "), "---|".repeat(laws.len()));
        for row in rows {
            let cells: Vec<String> = laws
                .iter()
                .map(|l| {
                    let thesis = findings::thesis_value(table, row, *l).map_or("—".into(), |v| format!("{v:.4}"));
                    let ours = cell(rule, table, row, *l)
                        .filter(|i| i.mean.is_finite())
                        .map_or("—".into(), |i| sig(i.mean));
                    format!(
                        "{} ({thesis}; rule {ours})",
                        interval_text(cell(preset, table, row, *l))
                    )
                })
                .collect();
            let _ = writeln!(out, "| {row} | {} |", cells.join(" | "));
        }
        let _ = writeln!(out, "\nThe thesis' gains (ε per row in table 5.9):\n");
        for law in laws {
            let gains = match table {
                "5.3" => preset_gain_list::<2>(*law, "rr"),
                "5.6" => preset_gain_list::<4>(*law, "scara"),
                _ => preset_gain_list::<6>(*law, "ur10"),
            };
            let _ = writeln!(out, "- {}: {gains}", law_label(*law));
        }
        out.push('\n');
    }
}

/// The paired comparison: on how many plant seeds the rule holds when it is judged on that
/// seed's cells alone (a row without perturbation has one run, the same for every seed).
fn seeds_holding(f: &findings::Finding, study: &Study) -> String {
    let count = STUDY_SEEDS.clone().count();
    let holding = (0..count)
        .filter(|&k| {
            findings::judge(f, |row, law| {
                cell(study, f.table, row, law).and_then(|i| i.by_seed.get(k).or(i.by_seed.first()).copied())
            })
            .holds()
        })
        .count();
    format!("on {holding} of {count} seeds")
}

fn verdict_text(v: &Verdict) -> String {
    match v {
        Verdict::Holds => "**holds**".into(),
        // The first few failing comparisons: enough to see why, short enough for a table cell.
        Verdict::Fails(why) if why.len() > 4 => {
            format!("**does not hold**: {}; and {} more", why[..4].join("; "), why.len() - 4)
        }
        Verdict::Fails(why) => format!("**does not hold**: {}", why.join("; ")),
        Verdict::Missing(what) => format!("no result ({what})"),
    }
}

/// The rows of tables 5.3, 5.6 and 5.10 as the document prints them: the nominal row first.
fn disturbance_rows() -> Vec<String> {
    std::iter::once(scenarios::NOMINAL_ROW.to_string())
        .chain(DISTURBANCE_ROWS.iter().map(|(_, r)| r.to_string()))
        .collect()
}

/// `--check`: a cheap test that docs/thesis_tables.md is current. Tables 5.3 (RR) and 5.10
/// (UR10) run again (36 runs of 10 s, about a second in a dev build) and their sections, every
/// number of the two tables, must appear in the file exactly as written; the whole file is
/// regenerated by the command in its header (about 40 s in a release build).
fn check_current() -> std::process::ExitCode {
    PROGRESS.store(false, std::sync::atomic::Ordering::Relaxed);
    let document = std::fs::read_to_string(OUTPUT).unwrap_or_default();
    let mut outcomes = run_all(scenarios::table_5_3());
    outcomes.extend(run_all(scenarios::table_5_10()));
    let rows = disturbance_rows();
    let mut stale = Vec::new();
    for (table, title, laws) in [
        ("5.3", "RR", &TABLE_5_3_LAWS[..]),
        ("5.10", "UR10", &TABLE_5_10_LAWS[..]),
    ] {
        let mut section = String::new();
        table_section(&mut section, &outcomes, table, title, &rows, laws, "N·m");
        if !document.contains(&section) {
            stale.push(table);
        }
    }
    if stale.is_empty() {
        eprintln!("{OUTPUT}: tables 5.3 and 5.10 are current");
        std::process::ExitCode::SUCCESS
    } else {
        eprintln!(
            "{OUTPUT} is stale: table {} differs from a run of today's code; \
             regenerate it with `cargo run --release --example thesis_tables`",
            stale.join(" and ")
        );
        std::process::ExitCode::FAILURE
    }
}

fn main() -> std::process::ExitCode {
    if std::env::args().any(|a| a == "--check") {
        return check_current();
    }
    let to_stdout = std::env::args().any(|a| a == "--stdout");
    let mut outcomes = Vec::new();
    outcomes.extend(run_all(scenarios::table_5_3()));
    outcomes.extend(run_all(scenarios::rr_findings()));
    outcomes.extend(run_all(scenarios::table_5_6()));
    outcomes.extend(run_all(scenarios::table_5_9()));
    outcomes.extend(run_all(scenarios::table_5_10()));
    outcomes.extend(run_all(scenarios::ur10_findings()));

    let mut out = String::new();
    let _ = writeln!(out, "# The thesis' tables, regenerated\n");
    let _ = writeln!(
        out,
        "Generated by `cargo run --release --example thesis_tables` from the scenarios of \
         `src/scenarios.rs`; do not edit by hand.\n"
    );
    let _ = writeln!(
        out,
        "Setup (docs/conventions.md): t ∈ [0, 10] s, q(0) = q̇(0) = 0, communication step h = 1 ms with τ held, \
         plant RK4 sub-steps of 1 ms, the thesis' reference sinusoids. Every table number is the \
         aggregate RMSE `sqrt(mean_k mean_i e_ki²)`, e = q_d − q at the 10 001 communication points \
         (t = 0 and t = 10 s included). The controller holds the nominal arm; the plant simulates the \
         perturbed arm below. **These uncertainty and disturbance values are ours**: the thesis does \
         not print its own.\n"
    );
    let _ = writeln!(
        out,
        "| robot | link perturbation (mass, COM, inertia) | payload at the end effector | viscous friction | constant d | time-varying d |\n|---|---|---|---|---|---|"
    );
    let _ = writeln!(out, "{}", uncertainty_line("RR", &scenarios::rr_uncertainty()));
    let _ = writeln!(out, "{}", uncertainty_line("SCARA", &scenarios::scara_uncertainty()));
    let _ = writeln!(out, "{}\n", uncertainty_line("UR10", &scenarios::ur10_uncertainty()));

    let disturbance_rows = disturbance_rows();
    table_section(
        &mut out,
        &outcomes,
        "5.3",
        "RR",
        &disturbance_rows,
        &TABLE_5_3_LAWS,
        "N·m",
    );
    gains_section::<2>(&mut out, "rr", &TABLE_5_3_LAWS, &outcomes, "5.3");
    table_section(
        &mut out,
        &outcomes,
        "5.6",
        "SCARA",
        &disturbance_rows,
        &TABLE_5_6_LAWS,
        "N·m; N for joint 3",
    );
    gains_section::<4>(&mut out, "scara", &TABLE_5_6_LAWS, &outcomes, "5.6");
    let epsilon_rows: Vec<String> = TABLE_5_9_EPSILONS.iter().map(|e| format!("ε = {e}")).collect();
    table_section(
        &mut out,
        &outcomes,
        "5.9",
        "UR10, boundary layer ε (no external disturbance)",
        &epsilon_rows,
        &TABLE_5_9_LAWS,
        "N·m",
    );
    gains_section::<6>(&mut out, "ur10", &TABLE_5_9_LAWS, &outcomes, "5.9");
    table_section(
        &mut out,
        &outcomes,
        "5.10",
        "UR10",
        &disturbance_rows,
        &TABLE_5_10_LAWS,
        "N·m",
    );
    gains_section::<6>(&mut out, "ur10", &TABLE_5_10_LAWS, &outcomes, "5.10");
    findings(&mut out, &outcomes);
    differences(&mut out, &outcomes);

    let mut study = BTreeMap::new();
    study.extend(seed_study(&scenarios::table_5_3()));
    study.extend(seed_study(&scenarios::table_5_6()));
    study.extend(seed_study(&scenarios::table_5_9()));
    study.extend(seed_study(&scenarios::table_5_10()));
    seed_section(&mut out, &study, &disturbance_rows, &epsilon_rows);
    let mut preset = BTreeMap::new();
    preset.extend(seed_study(&thesis_gains(scenarios::table_5_3())));
    preset.extend(seed_study(&thesis_gains(scenarios::table_5_6())));
    preset.extend(seed_study(&thesis_gains(scenarios::table_5_9())));
    preset.extend(seed_study(&thesis_gains(scenarios::table_5_10())));
    preset_section(&mut out, &preset, &study, &disturbance_rows, &epsilon_rows);
    judged_findings(&mut out, &outcomes, &study, &preset);
    let mut imperfect = BTreeMap::new();
    imperfect.extend(seed_study(&scenarios::imperfection_rows(&scenarios::table_5_3())));
    imperfect.extend(seed_study(&scenarios::imperfection_rows(&scenarios::table_5_6())));
    imperfect.extend(seed_study(&scenarios::imperfection_rows(&scenarios::table_5_10())));
    imperfection_section(&mut out, &study, &imperfect);

    if to_stdout {
        print!("{out}");
    } else {
        std::fs::create_dir_all("docs").expect("create docs/");
        std::fs::write(OUTPUT, &out).expect("write docs/thesis_tables.md");
        eprintln!("wrote {OUTPUT}");
    }
    std::process::ExitCode::SUCCESS
}
