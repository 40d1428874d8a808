//! The SSP parameter sets (`robofmu::ssp`) are the scenarios of `robofmu::scenarios`: for
//! every cell of tables 5.3, 5.6 and 5.10, the set of its row holds the cell's gains and
//! plant uncertainty, read back the way the plant FMU reads its parameters; the nominal set
//! holds the nominal arm. And every package document is written the same on every call.

use robofmu::control::Law;
use robofmu::dynamics::JointVector;
use robofmu::fmu::Robot;
use robofmu::scenarios::{self, Scenario};
use robofmu::ssp::{LoopValues, ParameterSetName, loop_values, package_documents};
use robofmu::uncertainty::{Disturbance, DisturbanceKind, Perturbation, Uncertainty};

fn value(values: &[(String, f64)], name: &str) -> f64 {
    values
        .iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("the set has no {name}"))
        .1
}

fn vector<const N: usize>(values: &[(String, f64)], name: &str) -> JointVector<N> {
    JointVector::from_fn(|i, _| value(values, &format!("{name}[{}]", i + 1)))
}

/// The plant's uncertainty as the plant FMU builds it from its parameters.
fn plant_uncertainty<const N: usize>(values: &LoopValues) -> Uncertainty<N> {
    let p = &values.plant;
    let kind = DisturbanceKind::from_code(value(p, "disturbance_kind") as i32).expect("a valid disturbance_kind");
    Uncertainty {
        perturbation: Perturbation::new(value(p, "uncertainty"), value(p, "seed") as u64),
        payload_mass: value(p, "payload_mass"),
        friction: vector(p, "friction"),
        disturbance: Disturbance::from_parameters(
            kind,
            vector(p, "disturbance_amplitude"),
            vector(p, "disturbance_omega"),
            vector(p, "disturbance_phase"),
        ),
    }
}

fn set_of_row(row: &str) -> ParameterSetName {
    match row {
        scenarios::NOMINAL_ROW => ParameterSetName::Nominal,
        "No Error" => ParameterSetName::Perturbed,
        "Constant Error" => ParameterSetName::ConstantDisturbance,
        "Time-varying Error" => ParameterSetName::TimeVaryingDisturbance,
        other => panic!("unexpected row {other}"),
    }
}

fn check_table<const N: usize>(robot: Robot, table: Vec<Scenario<N>>) -> usize {
    for scenario in &table {
        let set = set_of_row(&scenario.row);
        let values = loop_values(robot, scenario.law, set).unwrap();
        let gains: Vec<(String, f64)> = scenario.gains.iter().map(|(n, v)| ((*n).to_owned(), *v)).collect();
        assert_eq!(
            values.controller,
            gains,
            "{} {:?} {}",
            robot.name(),
            scenario.law,
            scenario.row
        );
        assert_eq!(
            plant_uncertainty::<N>(&values),
            scenario.uncertainty,
            "{} {:?} {}",
            robot.name(),
            scenario.law,
            scenario.row
        );
        for (i, joint) in scenario.trajectory.joints.iter().enumerate() {
            assert_eq!(
                value(&values.trajectory, &format!("amplitude[{}]", i + 1)),
                joint.amplitude
            );
            assert_eq!(value(&values.trajectory, &format!("omega[{}]", i + 1)), joint.omega);
            assert_eq!(value(&values.trajectory, &format!("phase[{}]", i + 1)), joint.phase);
            assert_eq!(value(&values.trajectory, &format!("offset[{}]", i + 1)), joint.offset);
        }
        assert_eq!(value(&values.plant, "internal_step"), scenario.config.internal_step);
        assert_eq!(vector::<N>(&values.plant, "q0"), scenario.initial.q);
        // The nominal set: the same controller and trajectory on the nominal arm.
        let nominal = loop_values(robot, scenario.law, ParameterSetName::Nominal).unwrap();
        assert_eq!(plant_uncertainty::<N>(&nominal), Uncertainty::nominal());
        assert_eq!(nominal.controller, values.controller);
        assert_eq!(nominal.trajectory, values.trajectory);
    }
    table.len()
}

#[test]
fn every_table_cell_is_a_parameter_set() {
    let cells = check_table(Robot::builtin("rr").unwrap(), scenarios::table_5_3())
        + check_table(Robot::builtin("scara").unwrap(), scenarios::table_5_6())
        + check_table(Robot::builtin("ur10").unwrap(), scenarios::table_5_10());
    // Four rows per table: the nominal row and the three disturbance rows.
    assert_eq!(cells, 24 + 16 + 12);
}

#[test]
fn laws_outside_the_tables_get_their_default_gains_on_the_tables_plant() {
    // RR SMC-ERL is in no RR table: the table's plant, no gain override.
    let values = loop_values(
        Robot::builtin("rr").unwrap(),
        Law::SmcErl,
        ParameterSetName::ConstantDisturbance,
    )
    .unwrap();
    assert!(values.controller.is_empty());
    assert_eq!(
        plant_uncertainty::<2>(&values),
        scenarios::rr_uncertainty().with_disturbance(DisturbanceKind::Constant)
    );
}

#[test]
fn documents_are_deterministic_and_name_their_sets() {
    let first = package_documents(Robot::builtin("scara").unwrap(), Law::Asmc).unwrap();
    assert_eq!(
        first,
        package_documents(Robot::builtin("scara").unwrap(), Law::Asmc).unwrap()
    );
    for set in ParameterSetName::ALL {
        assert_eq!(ParameterSetName::from_name(set.name()), Some(set));
        let (_, ssd) = first
            .iter()
            .find(|(name, _)| *name == set.ssd_file())
            .expect("the set's SSD");
        assert!(ssd.contains(&format!("source=\"resources/{}/plant.ssv\"", set.name())));
        let (_, ssv) = first
            .iter()
            .find(|(name, _)| *name == format!("resources/{}/plant.ssv", set.name()))
            .expect("the set's plant SSV");
        assert!(ssv.contains(&format!("name=\"{}\"", set.name())));
    }
}
