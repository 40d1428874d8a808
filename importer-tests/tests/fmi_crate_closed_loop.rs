//! robofmu's FMUs imported and run by the `fmi` crate (a Rust FMI importer we did not
//! write) reproduce the native simulator: closed loops of thesis-table scenarios, 2 s at
//! h = 1 ms, τ, q, q̇, q_ref and ρ histories compared with `Scenario::run`.
//!
//! Agreement: ≤ 1e-9 relative per signal, max_k,i |fmu − native| ≤ 1e-9 · max_k,i |native|
//! (as tests/python/test_fmu_closed_loop.py); the times must be equal. The FMUs and the
//! native loop compute the same operations in the same order, so the measured difference
//! is expected to be 0; each test prints it.
//!
//! Needs the FMUs in `fmus/` (`cargo run --release --bin robofmu -- build`, which
//! scripts/test.sh runs before this test); without them every test fails and says so.

use importer_tests::{ClosedLoop, LoopFmus, Record, StartValues};
use robofmu::dynamics::JointVector;
use robofmu::scenarios::{Scenario, table_5_3, table_5_10};
use robofmu::simulate::SimulationResult;

const TOLERANCE: f64 = 1e-9;
const DURATION: f64 = 2.0;

/// The cell (`row`, `law`) of a table, shortened to [`DURATION`].
fn cell<const N: usize>(table: Vec<Scenario<N>>, row: &str, law: &str) -> Scenario<N> {
    let mut scenario = table
        .into_iter()
        .find(|s| s.row == row && s.law.name() == law)
        .unwrap_or_else(|| panic!("no cell {row} / {law}"));
    scenario.config.duration = DURATION;
    scenario
}

fn fmus<const N: usize>(arm: &str, scenario: &Scenario<N>) -> LoopFmus {
    LoopFmus::import(arm, scenario.law.name(), N).unwrap_or_else(|message| panic!("{message}"))
}

fn rows<const N: usize>(vectors: &[JointVector<N>]) -> Vec<Vec<f64>> {
    vectors.iter().map(|v| v.iter().copied().collect()).collect()
}

/// max |fmu − native| / max |native| of one signal (0 when both are all zero).
fn relative_difference(name: &str, fmu: &[Vec<f64>], native: &[Vec<f64>]) -> f64 {
    assert_eq!(fmu.len(), native.len(), "{name}: number of samples");
    let mut worst: f64 = 0.0;
    let mut scale: f64 = 0.0;
    for (a, b) in fmu.iter().zip(native) {
        assert_eq!(a.len(), b.len(), "{name}: row length");
        for (x, y) in a.iter().zip(b) {
            worst = worst.max((x - y).abs());
            scale = scale.max(y.abs());
        }
    }
    if worst == 0.0 { 0.0 } else { worst / scale }
}

/// Asserts the agreement, prints it, and returns the largest relative difference.
fn compare<const N: usize>(label: &str, fmu: &Record, native: &SimulationResult<N>) -> f64 {
    let history = &native.history;
    assert_eq!(fmu.time, history.time, "{label}: communication points");
    let rho: Vec<Vec<f64>> = history.rho.iter().map(|&r| vec![r]).collect();
    let fmu_rho: Vec<Vec<f64>> = fmu.rho.iter().map(|&r| vec![r]).collect();
    let final_q: Vec<f64> = native.final_state.q.iter().copied().collect();
    let signals = [
        ("tau", relative_difference("tau", &fmu.tau, &rows(&history.tau))),
        ("q", relative_difference("q", &fmu.q, &rows(&history.q))),
        ("qd", relative_difference("qd", &fmu.qd, &rows(&history.qd))),
        ("q_ref", relative_difference("q_ref", &fmu.q_ref, &rows(&history.q_ref))),
        ("rho", relative_difference("rho", &fmu_rho, &rho)),
        (
            "final q",
            relative_difference("final q", &fmu.q[fmu.q.len() - 1..], &[final_q]),
        ),
    ];
    let worst = signals.iter().map(|&(_, d)| d).fold(0.0, f64::max);
    let table: Vec<String> = signals.iter().map(|(name, d)| format!("{name} {d:.1e}")).collect();
    println!(
        "{label}: {} points, largest relative difference fmi crate vs native {worst:.1e} ({})",
        fmu.time.len(),
        table.join(", ")
    );
    for (name, difference) in signals {
        assert!(
            difference <= TOLERANCE,
            "{label}: {name} differs by {difference:e} relative (> {TOLERANCE:e})"
        );
    }
    // The loop did something: the plant moved and the law pushed.
    assert!(
        fmu.q.last().unwrap().iter().any(|&q| q != 0.0),
        "{label}: the plant never moved"
    );
    worst
}

fn run_and_compare<const N: usize>(arm: &str, scenario: &Scenario<N>) {
    let fmus = fmus(arm, scenario);
    let start = StartValues::of_scenario(scenario);
    let fmu = ClosedLoop::start(&fmus, "", &start, DURATION, scenario.config.step)
        .and_then(ClosedLoop::run)
        .unwrap_or_else(|message| panic!("{message}"));
    let native = scenario.run().expect("the native run");
    let label = format!("{arm} {} ({} {})", scenario.law.name(), scenario.table, scenario.row);
    compare(&label, &fmu, &native);
}

#[test]
fn rr_fbl_with_time_varying_disturbance_matches_the_native_simulator() {
    run_and_compare("rr", &cell(table_5_3(), "Time-varying Error", "fbl"));
}

#[test]
fn ur10_asmc_with_constant_disturbance_matches_the_native_simulator() {
    run_and_compare("ur10", &cell(table_5_10(), "Constant Error", "asmc"));
}

/// Two loops instantiated from the same imports (so every FMU has two instances in one
/// loaded library), stepped alternately, with different scenarios: each reproduces its own
/// native run exactly, so no instance sees another's state.
#[test]
fn two_instances_of_each_fmu_in_one_process_do_not_interfere() {
    let disturbed = cell(table_5_3(), "Time-varying Error", "arfbl");
    let mut nominal = cell(table_5_3(), "No Error", "arfbl");
    nominal.initial.q = JointVector::<2>::new(0.3, -0.2);
    let fmus = fmus("rr", &disturbed);
    let start = |scenario: &Scenario<2>, suffix: &str| {
        ClosedLoop::start(
            &fmus,
            suffix,
            &StartValues::of_scenario(scenario),
            DURATION,
            scenario.config.step,
        )
        .unwrap_or_else(|message| panic!("{message}"))
    };
    let mut first = start(&disturbed, "_a");
    let mut second = start(&nominal, "_b");
    while !first.finished() {
        first.communication_point().unwrap();
        second.communication_point().unwrap();
    }
    let first = first.finish().unwrap();
    let second = second.finish().unwrap();
    assert_ne!(first.tau, second.tau, "the two scenarios differ");
    let worst = compare(
        "rr arfbl instance a (5.3 Time-varying Error)",
        &first,
        &disturbed.run().unwrap(),
    )
    .max(compare(
        "rr arfbl instance b (5.3 No Error, q0 = (0.3, -0.2))",
        &second,
        &nominal.run().unwrap(),
    ));
    println!("two interleaved instances per FMU: largest relative difference {worst:.1e}");
}
