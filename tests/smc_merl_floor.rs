//! SMC-MERL's finite-time surface (eq. 4.37) acts after the transient: on its defaults the
//! error floor δ, below which the k/l < 1 term is held linear (src/control/smc_merl.rs), is
//! below the errors the loop keeps in steady state, so the nonlinear part of the surface is
//! active there. Checked on the disturbance rows (none, constant, time-varying) of tables 5.3
//! (RR) and 5.10 (UR10): their
//! plants, disturbances and reference, over t ∈ [2, 10] s: at most of the communication
//! points some joint's |e_i| is above δ, where the k/l term is the finite-time sig(e)^{k/l}.

use robofmu::control::Law;
use robofmu::scenarios::{self, NOMINAL_ROW, Scenario};

/// The share of the points after the transient where the surface must be nonlinear.
const ACTIVE_SHARE: f64 = 0.5;
const AFTER: f64 = 2.0;

fn error_floor<const N: usize>(s: &Scenario<N>) -> f64 {
    Law::SmcMerl
        .resolved_parameters(&(s.nominal)(), &[])
        .unwrap()
        .into_iter()
        .find(|p| p.name == "error_floor")
        .unwrap()
        .default
}

/// (share of points with some |e_i| > δ, RMSE over t ≥ AFTER) of every disturbed row.
fn active_share<const N: usize>(table: Vec<Scenario<N>>) -> Vec<(String, f64, f64)> {
    let runs: Vec<Scenario<N>> = table
        .into_iter()
        .filter(|s| s.row != NOMINAL_ROW)
        .map(|mut s| {
            s.law = Law::SmcMerl;
            s.gains.clear();
            s
        })
        .collect();
    scenarios::run_each(&runs, |s, result| {
        let r = result.unwrap_or_else(|e| panic!("{}: {e}", s.name()));
        let delta = error_floor(s);
        let h = &r.history;
        let after: Vec<usize> = (0..h.len()).filter(|k| h.time[*k] >= AFTER).collect();
        let active = after
            .iter()
            .filter(|k| (h.q_ref[**k] - h.q[**k]).amax() > delta)
            .count();
        let sum: f64 = after.iter().map(|k| (h.q_ref[*k] - h.q[*k]).norm_squared()).sum();
        let rmse = (sum / (after.len() * N) as f64).sqrt();
        (s.name(), active as f64 / after.len() as f64, rmse)
    })
}

#[test]
fn the_finite_time_surface_is_active_in_steady_state() {
    let mut rows = Vec::new();
    let first_rr = scenarios::table_5_3()[0].law;
    let first_ur10 = scenarios::table_5_10()[0].law;
    rows.extend(active_share(
        scenarios::table_5_3()
            .into_iter()
            .filter(|s| s.law == first_rr)
            .collect(),
    ));
    rows.extend(active_share(
        scenarios::table_5_10()
            .into_iter()
            .filter(|s| s.law == first_ur10)
            .collect(),
    ));
    let report: Vec<String> = rows
        .iter()
        .map(|(name, share, rmse)| {
            format!(
                "{name}: |e| above the floor at {:.0} % of t ≥ {AFTER} s (RMSE there {rmse:.4})",
                100.0 * share
            )
        })
        .collect();
    assert_eq!(rows.len(), 2 * scenarios::DISTURBANCE_ROWS.len(), "{report:?}");
    assert!(
        rows.iter().all(|(_, share, _)| *share >= ACTIVE_SHARE),
        "{}",
        report.join("\n")
    );
}
