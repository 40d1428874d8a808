//! ARFBL's ρ (eq. 4.34) and MARFBL's (eq. 4.35) free to adapt, on their defaults: from
//! ρ(0) = 0, over 20 s of the thesis' RR scenario (table 5.3's payload, friction and
//! time-varying disturbance) on three plant seeds.
//!
//! - Both rise above the ρ that RFBL's defaults hold (the sampled-loop ceiling of the layer
//!   at 1 ms, where both used to stop) and stay at or below their ceiling ρ_max;
//! - ARFBL's ρ never decreases and is still rising over [10, 20] s (fig. 5.6's escalation);
//! - above the ceiling the layer widens (`RobustFblCore::adaptive_layer`), so the loop stays
//!   as smooth as with ρ held there: the worst joint's chattering ≤ 1 N·m per step, the bar
//!   of tests/control_bar.rs.
//!
//! Whether MARFBL's ρ is regulated near the bound-derived ρ, as fig. 5.6 has it, is judged
//! in docs/thesis_tables.md on eleven seeds (it is not: it rises as ARFBL's does, faster).

use robofmu::control::Law;
use robofmu::scenarios::{self, Scenario};

const DURATION: f64 = scenarios::FIG_5_6_DURATION;
/// Three of `scenarios::fig_5_6`'s seeds.
const SEEDS: [u64; 3] = [1, 2, 3];
const CHATTERING_BAR: f64 = 1.0;

fn default_gain(base: &Scenario<2>, law: Law, name: &str) -> f64 {
    law.resolved_parameters(&(base.nominal)(), &[])
        .unwrap()
        .into_iter()
        .find(|p| p.name == name)
        .unwrap_or_else(|| panic!("{} has no {name}", law.name()))
        .default
}

#[test]
fn adaptive_rho_rises_past_the_old_cap_and_stays_below_its_ceiling() {
    let runs: Vec<Scenario<2>> = scenarios::fig_5_6()
        .into_iter()
        .filter(|s| s.law != Law::Rfbl && SEEDS.contains(&s.uncertainty.perturbation.seed))
        .collect();
    let rfbl_rho = default_gain(&runs[0], Law::Rfbl, "rho0");
    let failures = std::sync::Mutex::new(Vec::new());
    let results = scenarios::run_each(&runs, |s, result| {
        let result = result.unwrap_or_else(|e| panic!("{}: {e}", s.name()));
        let rho = &result.history.rho;
        let time = &result.history.time;
        let at = |t: f64| rho[time.iter().position(|x| *x >= t - 1e-9).unwrap_or(rho.len() - 1)];
        let rho_max = default_gain(s, s.law, "rho_max");
        let label = format!("{} seed {}", s.law.name(), s.uncertainty.perturbation.seed);
        let mut checks = vec![
            (
                at(DURATION) > rfbl_rho,
                format!("rho(20 s) = {} not above RFBL's rho {rfbl_rho}", at(DURATION)),
            ),
            (
                rho.iter().all(|r| *r <= rho_max),
                format!("rho above its ceiling {rho_max}"),
            ),
            (
                result.metrics.chattering_joint.max() <= CHATTERING_BAR,
                format!(
                    "worst joint's chattering {} N·m per step",
                    result.metrics.chattering_joint.max()
                ),
            ),
        ];
        if s.law == Law::Arfbl {
            checks.push((rho.windows(2).all(|w| w[1] >= w[0]), "rho decreased".into()));
            checks.push((
                at(DURATION) > at(DURATION / 2.0),
                "rho not rising over [10, 20] s".into(),
            ));
        }
        for (holds, what) in checks {
            if !holds {
                failures.lock().unwrap().push(format!("{label}: {what}"));
            }
        }
        format!(
            "{label}: rho(10 s) {:.0}, rho(20 s) {:.0}, ceiling {rho_max:.0}",
            at(10.0),
            at(DURATION)
        )
    });
    let failures = failures.into_inner().unwrap();
    assert!(failures.is_empty(), "{}\n{}", failures.join("\n"), results.join("\n"));
}
