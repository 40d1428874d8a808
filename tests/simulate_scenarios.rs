//! The scenario definitions: shapes of the tables, the thesis' values as printed, the
//! uncertainty of every cell, and a deterministic run.

use robofmu::control::Law;
use robofmu::scenarios::Scenario;
use robofmu::scenarios::{
    DISTURBANCE_ROWS, NOMINAL_ROW, TABLE_5_9_EPSILONS, rr_findings, run_each, table_5_3, table_5_6, table_5_9,
    table_5_10, ur10_findings,
};
use robofmu::uncertainty::DisturbanceKind;

fn cell<const N: usize>(list: &[Scenario<N>], row: &str, law: Law) -> Option<f64> {
    list.iter()
        .find(|s| s.row == row && s.law == law)
        .and_then(|s| s.thesis_rmse)
}

#[test]
fn tables_have_the_thesis_shapes_and_values() {
    let t53 = table_5_3();
    let t56 = table_5_6();
    let t59 = table_5_9();
    let t510 = table_5_10();
    // The thesis' rows plus one nominal row (plant = model) per disturbance table.
    assert_eq!((t53.len(), t56.len(), t59.len(), t510.len()), (24, 16, 16, 12));
    assert!(
        t53.iter()
            .filter(|s| s.row == NOMINAL_ROW)
            .all(|s| s.thesis_rmse.is_none())
    );
    assert_eq!(cell(&t53, "No Error", Law::Fbl), Some(0.0775));
    assert_eq!(cell(&t53, "Constant Error", Law::Asmc), Some(0.1722));
    assert_eq!(cell(&t53, "Time-varying Error", Law::Marfbl), Some(0.0607));
    assert_eq!(
        t56.iter()
            .find(|s| s.row == "Constant Error" && s.law == Law::Rfbl)
            .and_then(|s| s.thesis_rmse),
        Some(0.1233)
    );
    assert_eq!(cell(&t59, "ε = 0.5", Law::SmcErl), Some(0.0264));
    assert_eq!(cell(&t59, "ε = 5", Law::Asmc), Some(0.3147));
    assert_eq!(cell(&t510, "Time-varying Error", Law::SmcErl), Some(0.4249));
    assert_eq!(cell(&t510, "No Error", Law::Asmc), Some(0.3444));
}

#[test]
fn every_cell_has_its_disturbance_and_a_perturbed_plant() {
    for s in table_5_3() {
        assert_eq!(s.config.duration, 10.0);
        assert_eq!(s.config.step, 1e-3);
        if s.row == NOMINAL_ROW {
            // The nominal row: the plant is the controller's model, undisturbed.
            assert_eq!(s.uncertainty.disturbance.kind(), DisturbanceKind::None);
            assert_eq!(s.plant().unwrap().arm, (s.nominal)());
            continue;
        }
        let expected = DISTURBANCE_ROWS.iter().find(|(_, row)| *row == s.row).unwrap().0;
        assert_eq!(s.uncertainty.disturbance.kind(), expected);
        assert_ne!(s.plant().unwrap().arm, (s.nominal)());
    }
    for s in table_5_10().into_iter().filter(|s| s.row != NOMINAL_ROW) {
        let expected = DISTURBANCE_ROWS.iter().find(|(_, row)| *row == s.row).unwrap().0;
        assert_eq!(s.uncertainty.disturbance.kind(), expected);
    }
    // Disturbances scaled per joint: every joint gets the same fraction of its own peak
    // reference effort (UR10's wrist hundredths of a N·m, its shoulder tens).
    let d = robofmu::scenarios::ur10_uncertainty().disturbance_amplitude;
    let (peak, _) =
        robofmu::scenarios::peak_reference_effort(&robofmu::dynamics::ur10(), &robofmu::trajectory::thesis_ur10());
    for i in 0..6 {
        assert!(
            (d[i].abs() - robofmu::scenarios::DISTURBANCE_FRACTION * peak[i]).abs() < 1e-12,
            "{d:?}"
        );
    }
    assert!(d[1].abs() > 10.0 && d[5].abs() < 0.1, "{d:?}");
    // Names are stable and unique.
    let names: Vec<String> = table_5_3().iter().map(Scenario::name).collect();
    assert!(names.contains(&"rr.5_3.constant.fbl".to_owned()), "{names:?}");
    assert!(names.contains(&"rr.5_3.nominal.asmc".to_owned()), "{names:?}");
    let mut unique = names.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(unique.len(), names.len());
    assert_eq!(table_5_9()[0].name(), "ur10.5_9.epsilon_0.5.asmc");
    for (k, s) in table_5_9().iter().enumerate() {
        assert_eq!(s.uncertainty.disturbance.kind(), DisturbanceKind::None);
        assert_eq!(s.gains, vec![("epsilon", TABLE_5_9_EPSILONS[k / 4])]);
    }
    // One arm per robot: every cell of a table perturbs the same way.
    let plants: Vec<_> = table_5_6()
        .iter()
        .filter(|s| s.row != NOMINAL_ROW)
        .map(|s| s.plant().unwrap().arm)
        .collect();
    assert!(plants.windows(2).all(|w| w[0] == w[1]));
    assert_eq!(rr_findings().len(), 10);
    assert_eq!(ur10_findings().len(), 3);
}

#[test]
fn a_table_cell_runs_deterministically() {
    let scenario = table_5_3()
        .into_iter()
        .find(|s| s.law == Law::Fbl && s.row == "Constant Error")
        .unwrap();
    let (a, b) = (scenario.run().unwrap(), scenario.run().unwrap());
    assert_eq!(a, b);
    assert_eq!(a.history.len(), 10_001);
    // Our uncertainty makes FBL miss by a visible but bounded margin.
    assert!(a.metrics.rmse > 0.01 && a.metrics.rmse < 1.0, "{}", a.metrics.rmse);
}

#[test]
fn run_each_returns_every_measure_in_the_order_of_the_scenarios() {
    let mut list = table_5_3();
    for s in &mut list {
        s.config.duration = 0.2;
        s.config.record_history = false;
    }
    let sequential: Vec<(String, f64)> = list
        .iter()
        .map(|s| (s.name(), s.run().expect("the run").metrics.rmse))
        .collect();
    let parallel = run_each(&list, |s, result| (s.name(), result.expect("the run").metrics.rmse));
    assert_eq!(parallel, sequential);
    assert!(run_each(&list[..0], |_, _| ()).is_empty());
}
