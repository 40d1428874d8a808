//! The `.fmu` files: layout, modelDescription agreeing with the binary, documentation.

use std::io::Read;

use robofmu::fmu::noop::{NOOP_MARKER, NOOP_MARKER_TEXT};
use robofmu::fmu::{FmuKind, ModelVariant, package, runtime_description};

/// Stand-in library bytes: packaging copies them verbatim, whatever they are (the real
/// library is exercised by the ABI tests; deflating its debug build here would be slow).
fn library() -> Vec<u8> {
    let mut bytes = b"\x7fELF".to_vec();
    bytes.extend((0..65_536u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 24) as u8));
    bytes
}

fn entry(archive: &mut zip::ZipArchive<std::fs::File>, name: &str) -> Vec<u8> {
    let mut file = archive.by_name(name).unwrap_or_else(|e| panic!("{name}: {e}"));
    let mut bytes = Vec::new();
    file.read_to_end(&mut bytes).unwrap();
    bytes
}

#[test]
fn every_implemented_fmu_packages_with_matching_description_and_binary() {
    let out = std::env::temp_dir().join(format!("robofmu-package-test-{}", std::process::id()));
    std::fs::create_dir_all(&out).unwrap();
    let library = library();
    let mut packaged = 0;
    for kind in FmuKind::all() {
        let Some(definition) = kind.definition() else {
            continue;
        };
        let id = kind.model_identifier();
        let path = package::write_fmu(definition.as_ref(), &library, &out).unwrap();
        assert_eq!(path.file_name().unwrap().to_str().unwrap(), format!("{id}.fmu"));
        let mut archive = zip::ZipArchive::new(std::fs::File::open(&path).unwrap()).unwrap();

        let xml = String::from_utf8(entry(&mut archive, "modelDescription.xml")).unwrap();
        let description = modeldesc::from_xml(&xml).unwrap();
        assert_eq!(description.co_simulation.model_identifier, id);
        assert!(description.co_simulation.can_get_and_set_fmu_state);
        assert!(description.co_simulation.can_serialize_fmu_state);
        // The GUID in the XML is the one fmi2Instantiate accepts.
        let runtime = runtime_description(definition.as_ref()).unwrap();
        assert_eq!(description.guid, runtime.guid, "{id}");
        assert_eq!(description.model_variables, runtime.model_variables);
        let categories: Vec<String> = description
            .log_categories
            .unwrap()
            .categories
            .into_iter()
            .map(|c| c.name)
            .collect();
        let expected: Vec<&str> = robofmu::fmu::LOG_CATEGORIES.iter().map(|c| c.0).collect();
        assert_eq!(categories, expected);

        assert_eq!(entry(&mut archive, &format!("binaries/linux64/{id}.so")), library);

        let html = String::from_utf8(entry(&mut archive, "documentation/index.html")).unwrap();
        for variable in &runtime.model_variables.variables {
            assert!(
                html.contains(&format!("<code>{}</code>", variable.name)),
                "{id}: {}",
                variable.name
            );
        }
        assert!(html.contains("<h2>Example</h2>") && html.contains("simulate_fmu"));
        assert!(html.contains("rad/s"), "units are listed");
        packaged += 1;
    }
    assert_eq!(packaged, 33);
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn trajectory_declarations_follow_spec_section_4() {
    for (kind, n) in [
        (FmuKind::Trajectory(robofmu::fmu::Robot::Rr), 2),
        (FmuKind::Trajectory(robofmu::fmu::Robot::Scara), 4),
        (FmuKind::Trajectory(robofmu::fmu::Robot::Ur10), 6),
    ] {
        let description = runtime_description(kind.definition().unwrap().as_ref()).unwrap();
        for i in 1..=n {
            for output in ["q_ref", "qd_ref", "qdd_ref"] {
                let v = description.variable(&format!("{output}[{i}]")).unwrap();
                assert_eq!(v.causality, modeldesc::Causality::Output);
            }
            for parameter in ["amplitude", "omega", "phase", "offset"] {
                let v = description.variable(&format!("{parameter}[{i}]")).unwrap();
                assert_eq!(v.causality, modeldesc::Causality::Parameter);
                assert_eq!(v.variability, modeldesc::Variability::Fixed);
            }
        }
        assert!(description.variable(&format!("q_ref[{}]", n + 1)).is_none());
        // Outputs depend on time only: dependencies="" for every output.
        let outputs = description.model_structure.outputs.as_ref().unwrap();
        assert_eq!(outputs.unknowns.len(), 3 * n);
        assert!(outputs.unknowns.iter().all(|u| u.dependencies == Some(vec![])));
    }
    // SCARA joint 3 is prismatic: metres.
    let scara = runtime_description(
        FmuKind::Trajectory(robofmu::fmu::Robot::Scara)
            .definition()
            .unwrap()
            .as_ref(),
    )
    .unwrap();
    let q3 = scara.variable("q_ref[3]").unwrap();
    assert_eq!(package::unit_of(&scara, q3), "m");
    assert_eq!(package::unit_of(&scara, scara.variable("q_ref[2]").unwrap()), "rad");
}

#[test]
fn noop_variants_share_description_and_library_and_carry_the_marker() {
    let base = std::env::temp_dir().join(format!("robofmu-noop-package-test-{}", std::process::id()));
    let (real_dir, noop_dir) = (base.join("real"), base.join("noop"));
    std::fs::create_dir_all(&real_dir).unwrap();
    std::fs::create_dir_all(&noop_dir).unwrap();
    let library = library();
    for kind in [
        FmuKind::Plant(robofmu::fmu::Robot::Ur10),
        FmuKind::Controller(robofmu::fmu::Robot::Rr, robofmu::fmu::Law::Asmc),
    ] {
        let definition = kind.definition().unwrap();
        let real = package::write_fmu(definition.as_ref(), &library, &real_dir).unwrap();
        let noop = package::write_fmu_as(definition.as_ref(), &library, &noop_dir, ModelVariant::Noop).unwrap();
        assert_eq!(real.file_name(), noop.file_name());
        let mut real = zip::ZipArchive::new(std::fs::File::open(&real).unwrap()).unwrap();
        let mut noop = zip::ZipArchive::new(std::fs::File::open(&noop).unwrap()).unwrap();
        assert_eq!(
            entry(&mut real, "modelDescription.xml"),
            entry(&mut noop, "modelDescription.xml"),
            "{kind}: byte-identical modelDescription.xml"
        );
        let so = format!("binaries/linux64/{}.so", kind.model_identifier());
        assert_eq!(entry(&mut noop, &so), library);
        assert_eq!(
            entry(&mut noop, &format!("resources/{NOOP_MARKER}")),
            NOOP_MARKER_TEXT.as_bytes()
        );
        assert!(
            real.by_name(&format!("resources/{NOOP_MARKER}")).is_err(),
            "{kind}: the real FMU has no marker"
        );
        let html = String::from_utf8(entry(&mut noop, "documentation/index.html")).unwrap();
        assert!(html.contains("No-op FMU"), "{kind}: the documentation says what it is");
    }
    std::fs::remove_dir_all(&base).unwrap();
}
