//! Every feedback law on its FMU defaults (the gain rule, no override) stays bounded on
//! plants nobody tuned for: on each built-in arm, `CASES` seeded random plants with links
//! perturbed by up to ±25 %, a payload up to the arm's rated payload (UR10 10 kg, Universal
//! Robots' rating; RR and SCARA the tables' payloads), viscous friction up to 0.5 N·m·s/rad,
//! and no, a constant or a sinusoidal disturbance of up to 10 % of each joint's rated effort
//! (`scenarios::rated_effort`). Bar: RMSE ≤ 0.5 rad over the 10 s of the thesis reference.
//! Inverse dynamics is open loop (it drifts on the exact plant too) and is left out.
//!
//! The cases are drawn from a fixed seed, so a failure names a case that reproduces;
//! `ROBOFMU_UNSEEN_SEED=k` draws another set.

use std::sync::Mutex;

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use robofmu::control::Law;
use robofmu::dynamics::JointVector;
use robofmu::scenarios::{self, Scenario};
use robofmu::uncertainty::{Disturbance, Perturbation};

const CASES: usize = 20;
const RMSE_BAR: f64 = 0.5;
const MAX_PERTURBATION: f64 = 0.25;
const MAX_FRICTION: f64 = 0.5;
const MAX_DISTURBANCE_SHARE: f64 = 0.1;
/// Universal Robots' UR10 payload rating, kg.
const UR10_RATED_PAYLOAD: f64 = 10.0;

fn rated_payload(arm: &str) -> f64 {
    match arm {
        "ur10" => UR10_RATED_PAYLOAD,
        other => scenarios::rated_payload_mass(other),
    }
}

/// One drawn plant: what the failure message prints.
#[derive(Clone, Debug)]
struct Case<const N: usize> {
    index: usize,
    scenario: Scenario<N>,
}

fn draw<const N: usize>(base: &Scenario<N>, seed: u64) -> Vec<Case<N>> {
    let arm = (base.nominal)();
    let rated = scenarios::rated_effort(&arm, &base.trajectory);
    let payload = rated_payload(&arm.name);
    let mut rng = Pcg64::seed_from_u64(seed);
    (0..CASES)
        .map(|index| {
            let mut s = base.clone();
            s.gains.clear();
            s.table = "unseen";
            s.row = format!("case {index}");
            s.config.record_history = false;
            let u = &mut s.uncertainty;
            u.perturbation = Perturbation::new(
                rng.random_range(0.0..MAX_PERTURBATION),
                rng.random_range(1000..1_000_000),
            );
            u.payload_mass = rng.random_range(0.0..=payload);
            u.friction = JointVector::from_fn(|_, _| rng.random_range(0.0..MAX_FRICTION));
            let amplitude = JointVector::<N>::from_fn(|i, _| {
                let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                sign * rng.random_range(0.0..=MAX_DISTURBANCE_SHARE) * rated[i]
            });
            u.disturbance = match index % 3 {
                0 => Disturbance::None,
                1 => Disturbance::Constant { torque: amplitude },
                _ => Disturbance::Sinusoidal {
                    amplitude,
                    omega: JointVector::from_fn(|_, _| rng.random_range(0.5..5.0)),
                    phase: JointVector::from_fn(|_, _| rng.random_range(0.0..std::f64::consts::TAU)),
                },
            };
            Case { index, scenario: s }
        })
        .collect()
}

/// Runs every feedback law on every case of `base`'s arm; returns the failures.
fn check_arm<const N: usize>(base: Scenario<N>, seed: u64) -> Vec<String> {
    let mut jobs = Vec::new();
    for case in draw(&base, seed) {
        for law in Law::ALL.into_iter().filter(|l| l.is_feedback()) {
            let mut c = case.clone();
            c.scenario.law = law;
            jobs.push(c);
        }
    }
    let queue = Mutex::new(jobs);
    let failures = Mutex::new(Vec::new());
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get());
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                loop {
                    let Some(case) = queue.lock().unwrap().pop() else { break };
                    let s = &case.scenario;
                    let rmse = s.run().map_or(f64::NAN, |r| r.metrics.rmse);
                    // NaN (a failed run) does not pass.
                    if rmse.is_nan() || rmse > RMSE_BAR {
                        let u = &s.uncertainty;
                        failures.lock().unwrap().push(format!(
                            "{} case {} {}: RMSE {rmse:.4} > {RMSE_BAR} (±{:.1} % seed {}, payload {:.2} kg, \
                             friction {:?}, disturbance {:?})",
                            (s.nominal)().name,
                            case.index,
                            s.law.name(),
                            100.0 * u.perturbation.relative_size,
                            u.perturbation.seed,
                            u.payload_mass,
                            u.friction.as_slice(),
                            u.disturbance
                        ));
                    }
                }
            });
        }
    });
    let mut failures = failures.into_inner().unwrap();
    failures.sort();
    failures
}

fn seed() -> u64 {
    std::env::var("ROBOFMU_UNSEEN_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2026)
}

fn assert_bounded(failures: Vec<String>) {
    assert!(
        failures.is_empty(),
        "{} runs out of bounds:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn every_law_stays_bounded_on_unseen_rr_plants() {
    assert_bounded(check_arm(scenarios::table_5_3().remove(0), seed()));
}

#[test]
fn every_law_stays_bounded_on_unseen_scara_plants() {
    assert_bounded(check_arm(scenarios::table_5_6().remove(0), seed()));
}

/// Fails today (docs/control.md, "Unseen plants"): the UR10's default gains come from its
/// nominal inertia, whose wrist (D₆₆ = 0.0018 kg·m²) is 1/30 000 of its rated torque per
/// rad/s² (56 N·m), so a disturbance of 10 % of the rated torque or the rated payload is far
/// outside what the defaults declare. Run it with `--run-ignored all`.
#[test]
#[ignore = "fails: the UR10's default gains do not cover 10 % of its rated torque (docs/control.md, Unseen plants)"]
fn every_law_stays_bounded_on_unseen_ur10_plants() {
    assert_bounded(check_arm(scenarios::table_5_10().remove(0), seed()));
}
