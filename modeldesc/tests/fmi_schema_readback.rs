//! Every sample description is read back by an independent parser, `fmi-schema` 0.8 (the
//! `fmi` crate family), and checked field by field against what was declared.

mod common;

use std::str::FromStr;

use fmi_schema::fmi2::{
    Causality, Fmi2ModelDescription, Initial, ScalarVariableElement, SimpleTypeElement, Variability,
};

fn read_back(declaration: modeldesc::ModelDeclaration) -> (String, Fmi2ModelDescription) {
    let xml = declaration.build().unwrap().to_xml().unwrap();
    let parsed = Fmi2ModelDescription::from_str(&xml)
        .unwrap_or_else(|error| panic!("fmi-schema rejects the XML: {error}\n{xml}"));
    (xml, parsed)
}

#[test]
fn plant_root_attributes_and_capabilities() {
    let (_, md) = read_back(common::rr_plant());
    assert_eq!(md.fmi_version, "2.0");
    assert_eq!(md.model_name, "rr_plant");
    assert_eq!(md.author.as_deref(), Some("robofmu"));
    assert_eq!(md.version.as_deref(), Some("0.1.0"));
    assert_eq!(md.variable_naming_convention.as_deref(), Some("structured"));
    assert_eq!(md.number_of_event_indicators, Some(0));
    assert_eq!(md.generation_date_and_time.as_deref(), Some(common::STAMP));
    assert!(md.generation_tool.unwrap().starts_with("robofmu"));
    assert!(md.model_exchange.is_none());

    let cs = md.co_simulation.expect("CoSimulation element");
    assert_eq!(cs.model_identifier, "rr_plant");
    // Every flag is present (Some), not left to the standard's default.
    assert_eq!(cs.needs_execution_tool, Some(false));
    assert_eq!(cs.can_handle_variable_communication_step_size, Some(true));
    assert_eq!(cs.can_interpolate_inputs, Some(false));
    assert_eq!(cs.max_output_derivative_order, Some(0));
    assert_eq!(cs.can_run_asynchronuously, Some(false));
    assert_eq!(cs.can_be_instantiated_only_once_per_process, Some(false));
    assert_eq!(cs.can_not_use_memory_management_functions, Some(true));
    assert_eq!(cs.can_get_and_set_fmu_state, Some(false));
    assert_eq!(cs.can_serialize_fmu_state, Some(false));
    assert_eq!(cs.provides_directional_derivative, Some(false));

    let experiment = md.default_experiment.expect("DefaultExperiment");
    assert_eq!(experiment.start_time, Some(0.0));
    assert_eq!(experiment.stop_time, Some(10.0));
    assert_eq!(experiment.step_size, Some(1e-3));

    let categories = md.log_categories.expect("LogCategories").categories;
    assert!(categories.iter().any(|c| c.name == "logAll"));
    assert!(categories.iter().all(|c| c.description.is_some()));
}

#[test]
fn plant_variables_match_the_declaration() {
    let declaration = common::rr_plant();
    let built = declaration.build().unwrap();
    let (_, md) = read_back(declaration.clone());
    let variables = &md.model_variables.variables;
    assert_eq!(variables.len(), declaration.variables.len());
    for (position, (parsed, declared)) in variables.iter().zip(&declaration.variables).enumerate() {
        assert_eq!(parsed.name, declared.name);
        // Default value references are the declaration positions, and the ABI's lookup agrees.
        assert_eq!(parsed.value_reference, position as u32);
        assert_eq!(built.value_reference(&parsed.name), Some(position as u32));
        assert_eq!(parsed.description, declared.description);
    }

    let by_name = |name: &str| md.model_variable_by_name(name).unwrap();
    let tau = by_name("tau[2]");
    assert_eq!(tau.causality, Causality::Input);
    assert_eq!(tau.variability, Some(Variability::Continuous));
    assert_eq!(tau.initial, None);
    let ScalarVariableElement::Real(real) = &tau.elem else {
        panic!("tau[2] is Real")
    };
    assert_eq!(real.declared_type.as_deref(), Some("Torque"));
    assert_eq!(real.start, Some(0.0));

    let q = by_name("q[1]");
    assert_eq!(q.causality, Causality::Output);
    assert_eq!(q.initial, Some(Initial::Calculated));
    let ScalarVariableElement::Real(real) = &q.elem else {
        panic!("q[1] is Real")
    };
    assert_eq!(real.start, None);

    let q0 = by_name("q0[1]");
    assert_eq!(q0.causality, Causality::Parameter);
    assert_eq!(q0.variability, Some(Variability::Fixed));
    assert_eq!(q0.initial, Some(Initial::Exact));

    let step = by_name("internal_step");
    let ScalarVariableElement::Real(real) = &step.elem else {
        panic!("internal_step is Real")
    };
    assert_eq!(real.start, Some(1e-3));

    let seed = by_name("seed");
    let ScalarVariableElement::Integer(integer) = &seed.elem else {
        panic!("seed is Integer")
    };
    assert_eq!(integer.start, Some(0));
}

#[test]
fn units_and_types_are_defined_and_consistent() {
    let (_, md) = read_back(common::rr_plant());
    let units = md.unit_definitions.expect("UnitDefinitions").units;
    let unit = |name: &str| {
        units
            .iter()
            .find(|unit| unit.name == name)
            .unwrap_or_else(|| panic!("unit {name} defined"))
    };
    let rad = unit("rad");
    assert_eq!(rad.base_unit.as_ref().unwrap().rad, Some(1));
    assert_eq!(rad.display_unit[0].name, "deg");
    assert_eq!(rad.display_unit[0].factor, Some(180.0 / std::f64::consts::PI));
    let rad_per_s = unit("rad/s");
    assert_eq!(rad_per_s.base_unit.as_ref().unwrap().s, Some(-1));
    assert_eq!(rad_per_s.display_unit[0].name, "deg/s");
    let torque = unit("N.m").base_unit.as_ref().unwrap();
    assert_eq!((torque.kg, torque.m, torque.s), (Some(1), Some(2), Some(-2)));
    assert_eq!(unit("s").base_unit.as_ref().unwrap().s, Some(1));
    // Only units in use are written: the plant has no forces, masses or gains.
    for unused in ["N", "kg", "kg.m2", "1/s", "m"] {
        assert!(units.iter().all(|unit| unit.name != unused), "{unused}");
    }

    let types = md.type_definitions.expect("TypeDefinitions").types;
    let names: Vec<_> = types.iter().map(|t| t.name.as_str()).collect();
    assert_eq!(names, ["Angle", "AngularVelocity", "Torque"]);
    for simple_type in &types {
        let SimpleTypeElement::Real(real) = &simple_type.elem else {
            panic!("{} is Real", simple_type.name)
        };
        let type_unit = real.unit.as_deref().unwrap();
        assert!(units.iter().any(|unit| unit.name == type_unit));
        if simple_type.name == "Angle" {
            assert_eq!(real.display_unit.as_deref(), Some("deg"));
            assert_eq!(real.quantity.as_deref(), Some("Angle"));
        }
    }
}

#[test]
fn plant_outputs_have_no_feedthrough() {
    let (xml, md) = read_back(common::rr_plant());
    let outputs = &md.model_structure.outputs.unknowns;
    let output_names: Vec<_> = outputs
        .iter()
        .map(|unknown| &md.model_variables.variables[unknown.index as usize - 1].name)
        .collect();
    assert_eq!(output_names, ["q[1]", "q[2]", "qd[1]", "qd[2]"]);
    assert!(outputs.iter().all(|unknown| unknown.dependencies.is_empty()));
    // fmi-schema reads "absent" and "empty" alike; the text must say "empty".
    for unknown in outputs {
        let element = format!(r#"<Unknown index="{}" dependencies=""/>"#, unknown.index);
        assert!(xml.contains(&element), "missing {element}");
    }
    assert!(md.model_structure.derivatives.unknowns.is_empty());

    // Outputs are calculated during initialization, each from its own start parameter.
    let initial = &md.model_structure.initial_unknowns.unknowns;
    let index = |name: &str| {
        md.model_variables
            .variables
            .iter()
            .position(|v| v.name == name)
            .unwrap() as u32
            + 1
    };
    let pairs: Vec<_> = initial
        .iter()
        .map(|unknown| (unknown.index, unknown.dependencies.clone()))
        .collect();
    assert_eq!(
        pairs,
        [
            (index("q[1]"), vec![index("q0[1]")]),
            (index("q[2]"), vec![index("q0[2]")]),
            (index("qd[1]"), vec![index("qd0[1]")]),
            (index("qd[2]"), vec![index("qd0[2]")]),
        ]
    );
}

#[test]
fn controller_tau_depends_on_every_input() {
    let (xml, md) = read_back(common::rr_fbl());
    let input_indices: Vec<u32> = md
        .model_variables
        .variables
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Input)
        .map(|(position, _)| position as u32 + 1)
        .collect();
    assert_eq!(input_indices.len(), common::controller_inputs().len());

    let outputs = &md.model_structure.outputs.unknowns;
    assert_eq!(outputs.len(), common::JOINTS);
    for unknown in outputs {
        let variable = &md.model_variables.variables[unknown.index as usize - 1];
        assert!(variable.name.starts_with("tau["));
        assert_eq!(unknown.dependencies, input_indices);
    }
    // tau's initial value depends on every Known: the attribute is absent, not empty.
    let initial = &md.model_structure.initial_unknowns.unknowns;
    assert_eq!(initial.len(), common::JOINTS);
    for unknown in initial {
        assert!(xml.contains(&format!(r#"<Unknown index="{}"/>"#, unknown.index)));
    }

    let units = md.unit_definitions.unwrap().units;
    let names: Vec<_> = units.iter().map(|u| u.name.as_str()).collect();
    assert_eq!(names, ["rad", "rad/s", "rad/s2", "N.m", "1/s", "1/s2"]);
}
