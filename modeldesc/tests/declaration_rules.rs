//! Declarations that break an FMI 2.0 rule are rejected with a message naming the variable.

use modeldesc::{Dependencies, Initial, ModelDeclaration, Variability, VariableDecl};

fn rejects(declaration: ModelDeclaration, expected_fragment: &str) {
    match declaration.build() {
        Ok(_) => panic!("accepted; expected an error mentioning {expected_fragment:?}"),
        Err(error) => {
            let message = error.to_string();
            assert!(
                message.contains(expected_fragment),
                "{message:?} lacks {expected_fragment:?}"
            );
        }
    }
}

fn with(variables: Vec<VariableDecl>) -> ModelDeclaration {
    ModelDeclaration::new("test").variables(variables)
}

#[test]
fn accepts_a_minimal_valid_declaration() {
    let built = with(vec![
        VariableDecl::input("u", 0.0),
        VariableDecl::output("y").depends_on(["u"]),
    ])
    .build()
    .unwrap();
    assert_eq!(built.value_reference("y"), Some(1));
    assert_eq!(built.index_of("y"), Some(2));
    assert!(built.unit_definitions.is_none() && built.type_definitions.is_none());
}

#[test]
fn rejects_duplicate_names_and_value_references() {
    rejects(
        with(vec![VariableDecl::output("y"), VariableDecl::output("y")]),
        "declared twice",
    );
    rejects(
        with(vec![
            VariableDecl::output("a").value_reference(1),
            VariableDecl::output("b"),
        ]),
        "value reference 1",
    );
    // Value references are unique per base type only.
    with(vec![
        VariableDecl::output("a").value_reference(0),
        VariableDecl::parameter("n", 0.0)
            .integer(Some(1), None, None)
            .value_reference(0),
    ])
    .build()
    .unwrap();
}

#[test]
fn enforces_start_value_rules() {
    rejects(
        with(vec![VariableDecl::output("y").start(1.0)]),
        "must not have a start",
    );
    rejects(
        with(vec![VariableDecl::output("y").initial(Initial::Exact)]),
        "needs a start",
    );
    let mut input_without_start = VariableDecl::input("u", 0.0);
    input_without_start.value = modeldesc::VariableValue::Real(Default::default());
    rejects(with(vec![input_without_start]), "needs a start");
}

#[test]
fn enforces_the_causality_variability_table() {
    rejects(
        with(vec![
            VariableDecl::parameter("p", 1.0).variability(Variability::Continuous),
        ]),
        "not allowed by FMI 2.0",
    );
    rejects(
        with(vec![VariableDecl::input("u", 0.0).variability(Variability::Fixed)]),
        "not allowed by FMI 2.0",
    );
    rejects(
        with(vec![VariableDecl::parameter("p", 1.0).initial(Initial::Calculated)]),
        "initial Calculated is not allowed",
    );
    rejects(
        with(vec![VariableDecl::input("u", 0.0).initial(Initial::Exact)]),
        "initial Exact is not allowed",
    );
    rejects(
        with(vec![
            VariableDecl::output("n")
                .integer(None, None, None)
                .variability(Variability::Continuous),
        ]),
        "only Real variables can be continuous",
    );
}

#[test]
fn checks_units_types_and_bounds() {
    rejects(with(vec![VariableDecl::output("y").unit("furlong")]), "furlong");
    rejects(with(vec![VariableDecl::output("y").declared_type("Nope")]), "Nope");
    rejects(
        with(vec![VariableDecl::output("y").unit("m").display_unit("deg")]),
        "display unit \"deg\"",
    );
    with(vec![VariableDecl::output("y").unit("rad").display_unit("deg")])
        .build()
        .unwrap();
    rejects(
        with(vec![VariableDecl::parameter("p", 5.0).min(0.0).max(1.0)]),
        "outside [min, max]",
    );
    rejects(
        with(vec![VariableDecl::parameter("p", 0.0).max(f64::INFINITY)]),
        "must be finite",
    );
    rejects(
        with(vec![VariableDecl::parameter("p", 0.5).min(1.0).max(0.0)]),
        "min 1 > max 0",
    );
}

#[test]
fn checks_dependencies() {
    rejects(
        with(vec![VariableDecl::output("y").depends_on(["ghost"])]),
        "undeclared variable \"ghost\"",
    );
    rejects(
        with(vec![
            VariableDecl::output("x"),
            VariableDecl::output("y").depends_on(["x"]),
        ]),
        "cannot be a Known",
    );
    rejects(
        with(vec![VariableDecl::input("u", 0.0).depends_on_nothing()]),
        "only outputs",
    );
    rejects(
        with(vec![
            VariableDecl::parameter("p", 0.0),
            VariableDecl::output("y").depends_on(["p"]),
        ]),
        "cannot be a Known",
    );
    // Dependencies come out sorted and without repeats.
    let built = with(vec![
        VariableDecl::input("a", 0.0),
        VariableDecl::input("b", 0.0),
        VariableDecl::output("y").depends_on(["b", "a", "b"]),
        VariableDecl::parameter("p", 0.0),
        VariableDecl::calculated_parameter("c").initial_dependencies(Dependencies::On(vec!["p".to_owned()])),
    ])
    .build()
    .unwrap();
    let structure = &built.model_structure;
    assert_eq!(
        structure.outputs.as_ref().unwrap().unknowns[0].dependencies,
        Some(vec![1, 2])
    );
    let initial: Vec<_> = structure
        .initial_unknowns
        .as_ref()
        .unwrap()
        .unknowns
        .iter()
        .map(|unknown| (unknown.index, unknown.dependencies.clone()))
        .collect();
    assert_eq!(initial, [(3, None), (5, Some(vec![4]))]);
}

#[test]
fn initial_unknowns_follow_the_standard() {
    // Outputs with initial="exact" are Knowns, not InitialUnknowns.
    let built = with(vec![
        VariableDecl::output("exact").initial(Initial::Exact).start(0.0),
        VariableDecl::output("approx").initial(Initial::Approx).start(0.0),
        VariableDecl::output("calculated"),
        VariableDecl::local("internal"),
    ])
    .build()
    .unwrap();
    let indices: Vec<_> = built
        .model_structure
        .initial_unknowns
        .unwrap()
        .unknowns
        .iter()
        .map(|unknown| unknown.index)
        .collect();
    assert_eq!(indices, [2, 3]);
    rejects(
        with(vec![
            VariableDecl::output("exact")
                .initial(Initial::Exact)
                .start(0.0)
                .initial_dependencies(Dependencies::Nothing),
        ]),
        "not an initial unknown",
    );
}
