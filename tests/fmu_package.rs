//! The `.fmu` files: layout, modelDescription agreeing with the binary, documentation.

use std::io::Read;

use robofmu::fmu::noop::{NOOP_MARKER, NOOP_MARKER_TEXT};
use robofmu::fmu::package::{Contents, Platform};
use robofmu::fmu::{FmuKind, ModelVariant, package, runtime_description};

/// Stand-in library bytes: packaging copies them verbatim, whatever they are (the real
/// library is exercised by the ABI tests; deflating its debug build here would be slow).
fn library() -> Vec<u8> {
    let mut bytes = b"\x7fELF".to_vec();
    bytes.extend((0..65_536u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 24) as u8));
    bytes
}

/// Stand-in libraries for two platforms and a fixed generation date.
fn contents() -> Contents {
    let mut dll = b"MZ".to_vec();
    dll.extend((0..4096u32).map(|i| (i.wrapping_mul(40_503) >> 8) as u8));
    Contents {
        libraries: vec![(Platform::Linux64, library()), (Platform::Win64, dll)],
        generation_date_and_time: Some("2026-12-15T21:00:00Z".to_owned()),
    }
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
    let contents = contents();
    let mut packaged = 0;
    for kind in FmuKind::all() {
        let Some(definition) = kind.definition() else {
            continue;
        };
        let id = kind.model_identifier();
        let path = package::write_fmu(definition.as_ref(), &contents, &out).unwrap();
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

        // As tools show the package: date, version, author, license, copyright, icon.
        assert_eq!(
            description.generation_date_and_time.as_deref(),
            Some("2026-12-15T21:00:00Z")
        );
        assert_eq!(description.version.as_deref(), Some(env!("CARGO_PKG_VERSION")));
        assert_eq!(description.license.as_deref(), Some("MIT"));
        assert!(description.author.as_deref().is_some_and(|a| a.contains("robofmu")));
        assert!(
            description
                .copyright
                .as_deref()
                .is_some_and(|c| c.starts_with("Copyright"))
        );
        assert!(entry(&mut archive, "model.png").starts_with(b"\x89PNG\r\n\x1a\n"));

        assert_eq!(
            entry(&mut archive, &format!("binaries/linux64/{id}.so")),
            contents.libraries[0].1
        );
        assert_eq!(
            entry(&mut archive, &format!("binaries/win64/{id}.dll")),
            contents.libraries[1].1
        );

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
    assert_eq!(packaged, FmuKind::all().len());
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_rebuild_of_the_same_contents_is_byte_identical_and_the_date_leaves_the_guid() {
    let base = std::env::temp_dir().join(format!("robofmu-reproducible-test-{}", std::process::id()));
    let (first, second, later) = (base.join("1"), base.join("2"), base.join("3"));
    let definition = FmuKind::Plant(robofmu::fmu::Robot::builtin("scara").unwrap())
        .definition()
        .unwrap();
    let mut contents = contents();
    for dir in [&first, &second] {
        std::fs::create_dir_all(dir).unwrap();
        package::write_fmu(definition.as_ref(), &contents, dir).unwrap();
    }
    let read = |dir: &std::path::Path| std::fs::read(dir.join("scara_plant.fmu")).unwrap();
    assert_eq!(read(&first), read(&second));
    contents.generation_date_and_time = Some("2030-01-02T03:04:05Z".to_owned());
    std::fs::create_dir_all(&later).unwrap();
    package::write_fmu(definition.as_ref(), &contents, &later).unwrap();
    let description = |dir: &std::path::Path| {
        let mut archive = zip::ZipArchive::new(std::fs::File::open(dir.join("scara_plant.fmu")).unwrap()).unwrap();
        modeldesc::from_xml(&String::from_utf8(entry(&mut archive, "modelDescription.xml")).unwrap()).unwrap()
    };
    let (before, after) = (description(&first), description(&later));
    assert_ne!(before.generation_date_and_time, after.generation_date_and_time);
    assert_eq!(before.guid, after.guid);
    std::fs::remove_dir_all(&base).unwrap();
}

#[test]
fn platforms_are_read_from_library_headers() {
    let mut elf = vec![0u8; 64];
    elf[..4].copy_from_slice(b"\x7fELF");
    elf[4] = 2; // 64-bit
    elf[18] = 0x3e; // x86-64
    assert_eq!(Platform::of_library(&elf), Some(Platform::Linux64));
    elf[4] = 1;
    assert_eq!(Platform::of_library(&elf), None, "32-bit ELF");

    let mut pe = vec![0u8; 0x100];
    pe[..2].copy_from_slice(b"MZ");
    pe[0x3c] = 0x80;
    pe[0x80..0x84].copy_from_slice(b"PE\0\0");
    pe[0x84..0x86].copy_from_slice(&0x8664u16.to_le_bytes());
    assert_eq!(Platform::of_library(&pe), Some(Platform::Win64));
    pe[0x84..0x86].copy_from_slice(&0x014cu16.to_le_bytes());
    assert_eq!(Platform::of_library(&pe), None, "32-bit PE");

    let mut mach_o = 0xfeed_facfu32.to_le_bytes().to_vec();
    mach_o.extend(0x0100_0007u32.to_le_bytes());
    assert_eq!(Platform::of_library(&mach_o), Some(Platform::Darwin64));
    assert_eq!(Platform::of_library(b"#!/bin/sh"), None);
    for platform in Platform::ALL {
        assert!(platform.cdylib_file_name().ends_with(platform.library_extension()));
    }
}

#[test]
fn trajectory_declarations_follow_the_interface_document() {
    for (kind, n) in [
        (FmuKind::Trajectory(robofmu::fmu::Robot::builtin("rr").unwrap()), 2),
        (FmuKind::Trajectory(robofmu::fmu::Robot::builtin("scara").unwrap()), 4),
        (FmuKind::Trajectory(robofmu::fmu::Robot::builtin("ur10").unwrap()), 6),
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
        FmuKind::Trajectory(robofmu::fmu::Robot::builtin("scara").unwrap())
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
    let contents = Contents::linux64(&library());
    let library = library();
    for kind in [
        FmuKind::Plant(robofmu::fmu::Robot::builtin("ur10").unwrap()),
        FmuKind::Controller(robofmu::fmu::Robot::builtin("rr").unwrap(), robofmu::fmu::Law::Asmc),
    ] {
        let definition = kind.definition().unwrap();
        let real = package::write_fmu(definition.as_ref(), &contents, &real_dir).unwrap();
        let noop = package::write_fmu_as(definition.as_ref(), &contents, &noop_dir, ModelVariant::Noop).unwrap();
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
