//! `robofmu::ssp::check_ssp` (what `robofmu check-ssp` runs) accepts the packages
//! `robofmu::ssp` writes, under every variant, and refuses broken ones with a message that
//! names the element. The packages are built here from FMUs packaged with a stand-in
//! library: the check reads archives and XML, never the binary.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use robofmu::control::Law;
use robofmu::fmu::{FmuKind, Robot, package};
use robofmu::ssp::{ParameterSetName, check_ssp, write_closed_loop};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("robofmu_ssp_check_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// rr_arfbl.ssp in a fresh directory.
fn package_in(dir: &Path) -> PathBuf {
    let library = package::Contents::linux64(b"\x7fELF stand-in: check_ssp never loads it");
    for kind in [
        FmuKind::Trajectory(Robot::builtin("rr").unwrap()),
        FmuKind::Controller(Robot::builtin("rr").unwrap(), Law::Arfbl),
        FmuKind::Plant(Robot::builtin("rr").unwrap()),
    ] {
        package::write_fmu(kind.definition().unwrap().as_ref(), &library, dir).unwrap();
    }
    write_closed_loop(Robot::builtin("rr").unwrap(), Law::Arfbl, dir, dir).unwrap()
}

/// A copy of `source` with each entry passed through `edit` (None drops it).
fn rewrite(source: &Path, target: &Path, edit: impl Fn(&str, Vec<u8>) -> Option<Vec<u8>>) -> PathBuf {
    let mut archive = zip::ZipArchive::new(std::fs::File::open(source).unwrap()).unwrap();
    let mut out = zip::ZipWriter::new(std::fs::File::create(target).unwrap());
    for i in 0..archive.len() {
        let mut entry = archive.by_index(i).unwrap();
        let name = entry.name().unwrap().to_string();
        let mut bytes = Vec::new();
        entry.read_to_end(&mut bytes).unwrap();
        if let Some(bytes) = edit(&name, bytes) {
            out.start_file(name, zip::write::SimpleFileOptions::default()).unwrap();
            out.write_all(&bytes).unwrap();
        }
    }
    out.finish().unwrap();
    target.to_owned()
}

fn replace_in(entry: &'static str, from: &'static str, to: &'static str) -> impl Fn(&str, Vec<u8>) -> Option<Vec<u8>> {
    move |name, bytes| {
        if name != entry {
            return Some(bytes);
        }
        let text = String::from_utf8(bytes).unwrap();
        assert!(text.contains(from), "{entry} lacks {from}");
        Some(text.replacen(from, to, 1).into_bytes())
    }
}

/// (name, the edit that breaks the package, the SSD to check, what the message must say).
type BrokenCase = (&'static str, Edit, Option<&'static str>, &'static [&'static str]);
type Edit = Box<dyn Fn(&str, Vec<u8>) -> Option<Vec<u8>>>;

fn refusal(path: &Path, ssd: Option<&str>) -> String {
    check_ssp(path, ssd)
        .expect_err("a broken package was accepted")
        .to_string()
}

#[test]
fn accepts_every_variant_of_a_written_package() {
    let dir = scratch("accepts");
    let ssp = package_in(&dir);
    for set in ParameterSetName::ALL {
        let system = check_ssp(&ssp, Some(&set.ssd_file())).unwrap();
        assert_eq!(system.components.len(), 3);
        assert_eq!(system.connections.len(), 12); // 2 × (q, qd, q_ref, qd_ref, qdd_ref, tau)
        let plant = system.components.iter().find(|c| c.name == "plant").unwrap();
        assert_eq!(plant.source, "resources/rr_plant.fmu");
        assert!(plant.parameters.iter().any(|(name, _)| name == "seed"));
    }
}

#[test]
fn refuses_broken_packages_naming_the_element() {
    let dir = scratch("refuses");
    let ssp = package_in(&dir);
    let cases: Vec<BrokenCase> = vec![
        (
            "missing_fmu",
            Box::new(|name: &str, bytes| (name != "resources/rr_arfbl.fmu").then_some(bytes)),
            None,
            &["component controller", "resources/rr_arfbl.fmu is not in"],
        ),
        (
            "missing_ssv",
            Box::new(|name: &str, bytes| (name != "resources/constant_disturbance/plant.ssv").then_some(bytes)),
            Some("constant_disturbance.ssd"),
            &[
                "component plant, parameter binding resources/constant_disturbance/plant.ssv",
                "not in",
            ],
        ),
        (
            "connection",
            Box::new(replace_in(
                "SystemStructure.ssd",
                "startConnector=\"tau[1]\" endElement=\"plant\" endConnector=\"tau[1]\"",
                "startConnector=\"tau[1]\" endElement=\"plant\" endConnector=\"torque[1]\"",
            )),
            None,
            &[
                "connection controller.tau[1] → plant.torque[1]",
                "declares no variable torque[1]",
            ],
        ),
        (
            "connector",
            Box::new(replace_in(
                "SystemStructure.ssd",
                "<ssd:Connector name=\"seed\"",
                "<ssd:Connector name=\"sead\"",
            )),
            None,
            &["component plant, connector sead", "declares no variable sead"],
        ),
        (
            "kind",
            Box::new(replace_in(
                "SystemStructure.ssd",
                "<ssd:Connector name=\"tau[2]\" kind=\"input\">",
                "<ssd:Connector name=\"tau[2]\" kind=\"output\">",
            )),
            None,
            &["component plant, connector tau[2]", "kind output", "causality input"],
        ),
        (
            "type",
            Box::new(replace_in(
                "resources/nominal/plant.ssv",
                "<ssv:Integer value=\"0\"/>",
                "<ssv:Real value=\"0.5\"/>",
            )),
            None,
            &[
                "resources/nominal/plant.ssv, parameter seed",
                "given as Real",
                "declares seed Integer",
            ],
        ),
        (
            "unknown_parameter",
            Box::new(replace_in(
                "resources/perturbed/controller.ssv",
                "name=\"epsilon\"",
                "name=\"epsilom\"",
            )),
            Some("perturbed.ssd"),
            &[
                "resources/perturbed/controller.ssv, parameter epsilom",
                "declares no variable epsilom",
            ],
        ),
        (
            "value",
            Box::new(replace_in(
                "resources/perturbed/plant.ssv",
                "<ssv:Integer value=\"1\"/>",
                "<ssv:Integer value=\"one\"/>",
            )),
            Some("perturbed.ssd"),
            &[
                "resources/perturbed/plant.ssv, parameter seed",
                "\"one\" is not a valid Integer",
            ],
        ),
    ];
    for (name, edit, ssd, expected) in cases {
        let broken = rewrite(&ssp, &dir.join(format!("{name}.ssp")), edit);
        let message = refusal(&broken, ssd);
        for part in expected {
            assert!(message.contains(part), "{name}: {message:?} lacks {part:?}");
        }
    }
    let message = refusal(&ssp, Some("no_such_set.ssd"));
    assert!(message.contains("has no no_such_set.ssd"), "{message}");
}
