//! `robofmu build --arm` on bad input, through the command line: every class of refusal
//! exits non-zero with a message naming the element (and its line where the parser knows
//! it), and leaves `--out` exactly as it was. The loader's refusals themselves are in
//! `tests/urdf_loader.rs`; the FMUs of good arms in `tests/python/test_byo_arm.py`.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

fn link(name: &str, inertial: &str) -> String {
    format!("  <link name=\"{name}\">\n{inertial}  </link>\n")
}

fn inertial(mass: &str, inertia: &str) -> String {
    format!(
        "    <inertial>\n      <origin xyz=\"0.1 0 0\" rpy=\"0 0 0\"/>\n      <mass value=\"{mass}\"/>\n      <inertia {inertia}/>\n    </inertial>\n"
    )
}

const GOOD_INERTIA: &str = "ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.02\" iyz=\"0\" izz=\"0.03\"";

fn joint(name: &str, kind: &str, parent: &str, child: &str, axis: &str) -> String {
    format!(
        "  <joint name=\"{name}\" type=\"{kind}\">\n    <origin xyz=\"0 0 0.1\" rpy=\"0 0 0\"/>\n    <parent link=\"{parent}\"/>\n    <child link=\"{child}\"/>\n    <axis xyz=\"{axis}\"/>\n    <limit lower=\"-2\" upper=\"2\" effort=\"10\" velocity=\"3\"/>\n  </joint>\n"
    )
}

fn robot(body: &str) -> String {
    format!("<?xml version=\"1.0\"?>\n<robot name=\"test\">\n  <link name=\"base\"/>\n{body}</robot>\n")
}

/// base → link1 → link2, with link2's inertial, joint2's type and axis given.
fn two_link(link2_inertial: &str, joint2_type: &str, joint2_axis: &str) -> String {
    robot(
        &[
            link("link1", &inertial("1.0", GOOD_INERTIA)),
            link("link2", link2_inertial),
            joint("joint1", "revolute", "base", "link1", "0 0 1"),
            joint("joint2", joint2_type, "link1", "link2", joint2_axis),
        ]
        .concat(),
    )
}

/// A chain of `n` revolute joints.
fn chain(n: usize) -> String {
    let mut body = String::new();
    for i in 1..=n {
        body += &link(&format!("link{i}"), &inertial("1.0", GOOD_INERTIA));
        let parent = if i == 1 {
            "base".to_owned()
        } else {
            format!("link{}", i - 1)
        };
        body += &joint(&format!("joint{i}"), "revolute", &parent, &format!("link{i}"), "0 0 1");
    }
    robot(&body)
}

struct Sandbox {
    root: PathBuf,
}

impl Sandbox {
    fn new(label: &str) -> Self {
        let root = std::env::temp_dir().join(format!("robofmu_byo_arm_cli_{}_{label}", std::process::id()));
        let _ = fs::remove_dir_all(&root);
        fs::create_dir_all(root.join("out")).unwrap();
        fs::write(root.join("out/keep.txt"), "untouched").unwrap();
        Self { root }
    }

    /// The listing of `out/` with each file's contents.
    fn out_listing(&self) -> Vec<(String, Vec<u8>)> {
        let mut entries: Vec<(String, Vec<u8>)> = fs::read_dir(self.root.join("out"))
            .unwrap()
            .map(|entry| {
                let entry = entry.unwrap();
                (
                    entry.file_name().to_string_lossy().into_owned(),
                    fs::read(entry.path()).unwrap_or_default(),
                )
            })
            .collect();
        entries.sort();
        entries
    }

    /// Runs `robofmu build --arm FILE --out out/ EXTRA...` on `text` saved as `file_name`;
    /// returns stderr after checking the refusal and the untouched `out/`.
    fn refuse(&self, file_name: &str, text: &str, extra: &[&str]) -> String {
        let file = self.root.join(file_name);
        fs::write(&file, text).unwrap();
        let before = self.out_listing();
        let output = Command::new(env!("CARGO_BIN_EXE_robofmu"))
            .args(["build", "--arm"])
            .arg(&file)
            .arg("--out")
            .arg(self.root.join("out"))
            .args(["--platforms", "linux64"])
            .args(extra)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
        println!("{file_name} {extra:?}: {stderr}");
        assert!(!output.status.success(), "{file_name} was accepted");
        assert_eq!(self.out_listing(), before, "{file_name}: --out changed");
        stderr
    }
}

impl Drop for Sandbox {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.root);
    }
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

#[test]
fn every_refusal_names_the_element_and_writes_nothing() {
    let sandbox = Sandbox::new("refusals");
    let good = two_link(&inertial("1.0", GOOD_INERTIA), "revolute", "0 1 0");

    let malformed = good.replace("</robot>", "<link name=\"broken\">\n</robot>");
    let message = sandbox.refuse("malformed.urdf", &malformed, &[]);
    assert!(message.contains("line"), "{message}");

    let message = sandbox.refuse("no_inertial.urdf", &two_link("", "revolute", "0 1 0"), &[]);
    assert!(message.contains("link \"link2\""), "{message}");

    let xml = two_link(&inertial("-1", GOOD_INERTIA), "revolute", "0 1 0");
    let message = sandbox.refuse("negative_mass.urdf", &xml, &[]);
    assert!(
        message.contains("link \"link2\"") && message.contains("mass"),
        "{message}"
    );

    let indefinite = "ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.02\" iyz=\"0\" izz=\"-0.03\"";
    let xml = two_link(&inertial("1.0", indefinite), "revolute", "0 1 0");
    let message = sandbox.refuse("indefinite.urdf", &xml, &[]);
    assert!(
        message.contains("link \"link2\"") && message.contains("positive semi-definite"),
        "{message}"
    );

    let xml = two_link(&inertial("1.0", GOOD_INERTIA), "revolute", "0 0 0");
    let message = sandbox.refuse("zero_axis.urdf", &xml, &[]);
    assert!(message.contains("joint \"joint2\""), "{message}");

    let xml = two_link(&inertial("1.0", GOOD_INERTIA), "hinge", "0 1 0");
    let message = sandbox.refuse("unknown_type.urdf", &xml, &[]);
    assert!(
        message.contains("joint2") && message.contains(&format!("line {}", line_of(&xml, "hinge"))),
        "{message}"
    );

    let message = sandbox.refuse("tip.urdf", &good, &["--tip", "no_such_link"]);
    assert!(message.contains("no_such_link"), "{message}");

    let message = sandbox.refuse("thirteen.urdf", &chain(13), &[]);
    assert!(message.contains("13") && message.contains("12"), "{message}");

    let xml = two_link(&inertial("1.0", GOOD_INERTIA), "floating", "0 1 0");
    let message = sandbox.refuse("floating.urdf", &xml, &[]);
    assert!(message.contains("joint \"joint2\""), "{message}");

    let mimic = good.replace(
        "<limit lower=\"-2\" upper=\"2\" effort=\"10\" velocity=\"3\"/>\n  </joint>\n</robot>",
        "<limit lower=\"-2\" upper=\"2\" effort=\"10\" velocity=\"3\"/>\n    <mimic joint=\"joint1\"/>\n  </joint>\n</robot>",
    );
    assert_ne!(mimic, good);
    let message = sandbox.refuse("mimic.urdf", &mimic, &[]);
    assert!(message.contains("joint \"joint2\""), "{message}");

    // An arm file of ours with a bad link, and a name that cannot be a model identifier.
    let arm_file = "name = \"two\"\ngravity = [0.0, 0.0, -9.81]\n\n[[joints]]\nname = \"only\"\ntype = \"revolute\"\n\
                    dh = { theta = 0.0, d = 0.0, a = 0.5, alpha = 0.0 }\n\
                    link = { mass = 0.0, center_of_mass = [0, 0, 0], cylinder = { radius = 0.05, length = 0.5 } }\n";
    let message = sandbox.refuse("zero_mass.toml", arm_file, &[]);
    assert!(
        message.contains("joint \"only\"") && message.contains("mass"),
        "{message}"
    );
    let message = sandbox.refuse("bad_name.urdf", &good, &["--name", "not-an-identifier"]);
    assert!(message.contains("not-an-identifier"), "{message}");
    let message = sandbox.refuse("builtin_name.urdf", &good, &["--name", "ur10"]);
    assert!(message.contains("built-in"), "{message}");
}

#[test]
fn a_refusal_does_not_create_a_missing_out_directory() {
    let sandbox = Sandbox::new("missing_out");
    let file = sandbox.root.join("bad.urdf");
    fs::write(&file, "<robot name=\"r\">").unwrap();
    let out = sandbox.root.join("never");
    let output = Command::new(env!("CARGO_BIN_EXE_robofmu"))
        .args(["build", "--arm"])
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!output.status.success());
    assert!(!Path::new(&out).exists());
}

/// A `--profile` that is no cargo profile name is refused before anything is built or
/// written, naming the option (it would otherwise become a path under target/).
#[test]
fn build_refuses_a_bad_profile_name() {
    let sandbox = Sandbox::new("bad_profile");
    let out = sandbox.root.join("never");
    for profile in ["", "../fmu", "fmu profile"] {
        let output = Command::new(env!("CARGO_BIN_EXE_robofmu"))
            .args(["build", "--profile", profile, "--out"])
            .arg(&out)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(!output.status.success(), "--profile {profile:?} accepted");
        assert!(
            stderr.contains("--profile") && stderr.contains("not a cargo profile name"),
            "--profile {profile:?}: {stderr}"
        );
        assert!(!out.exists());
    }
}

#[test]
fn version_and_per_subcommand_help() {
    let run = |args: &[&str]| {
        let output = Command::new(env!("CARGO_BIN_EXE_robofmu")).args(args).output().unwrap();
        assert!(
            output.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&output.stderr)
        );
        String::from_utf8(output.stdout).unwrap()
    };
    assert_eq!(
        run(&["--version"]).trim(),
        format!("robofmu {}", env!("CARGO_PKG_VERSION"))
    );
    let help = run(&["build", "--help"]);
    for flag in [
        "--arm",
        "--name",
        "--tip",
        "--out",
        "--platforms",
        "--library",
        "--noop",
        "--profile",
    ] {
        assert!(help.contains(flag), "build --help lacks {flag}:\n{help}");
    }
    assert!(run(&["info", "--help"]).contains("--xml"));
    assert!(run(&["check-ssp", "--help"]).contains("--ssd"));
    assert!(run(&["help"]).contains("check-ssp"));
    assert!(run(&["list"]).contains("ur10_smc_merl"));
    assert!(run(&["info", "rr_plant"]).contains("tau[1]"));
}

/// `robofmu ARGS...`: (success, stdout, stderr).
fn robofmu(args: &[&std::ffi::OsStr]) -> (bool, String, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_robofmu")).args(args).output().unwrap();
    (
        output.status.success(),
        String::from_utf8_lossy(&output.stdout).into_owned(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

#[test]
fn info_describes_a_loaded_arms_fmu_by_identifier_and_by_file() {
    use std::ffi::OsStr;
    let sandbox = Sandbox::new("info");
    let urdf = sandbox.root.join("two.urdf");
    fs::write(&urdf, two_link(&inertial("1.0", GOOD_INERTIA), "revolute", "0 1 0")).unwrap();
    let arm = [
        OsStr::new("--arm"),
        urdf.as_os_str(),
        OsStr::new("--name"),
        OsStr::new("myarm"),
    ];

    // By model identifier, with the arm file and name given to build --arm.
    let (ok, by_id, stderr) = robofmu(&[&[OsStr::new("info"), OsStr::new("myarm_fbl")][..], &arm].concat());
    assert!(ok, "{stderr}");
    assert!(by_id.starts_with("myarm_fbl: "), "{by_id}");
    for variable in ["tau[2]", "kp[2]", "delay_steps"] {
        assert!(by_id.contains(variable), "info lacks {variable}:\n{by_id}");
    }
    // An identifier that is not one of the arm's FMUs names the arm.
    let (ok, _, stderr) = robofmu(&[&[OsStr::new("info"), OsStr::new("rr_fbl")][..], &arm].concat());
    assert!(!ok);
    assert!(stderr.contains("\"myarm\""), "{stderr}");

    // By .fmu file: the FMU that build --arm wrote (with a stand-in library: only its ELF
    // header is read), found from its resources/.
    let library = sandbox.root.join("stand_in.so");
    let mut elf = vec![0u8; 64];
    elf[..5].copy_from_slice(b"\x7fELF\x02");
    elf[18..20].copy_from_slice(&0x3e_u16.to_le_bytes());
    fs::write(&library, elf).unwrap();
    let out = sandbox.root.join("out");
    let (ok, _, stderr) = robofmu(
        &[
            &[OsStr::new("build")][..],
            &arm,
            &[
                OsStr::new("--out"),
                out.as_os_str(),
                OsStr::new("--library"),
                library.as_os_str(),
            ],
        ]
        .concat(),
    );
    assert!(ok, "{stderr}");
    let fmu = out.join("myarm_fbl.fmu");
    let (ok, by_file, stderr) = robofmu(&[OsStr::new("info"), fmu.as_os_str()]);
    assert!(ok, "{stderr}");
    assert_eq!(by_file, by_id);
    let guid = by_id.lines().find_map(|line| line.strip_prefix("GUID ")).unwrap();
    let mut zip = zip::ZipArchive::new(fs::File::open(&fmu).unwrap()).unwrap();
    let mut xml = String::new();
    std::io::Read::read_to_string(&mut zip.by_name("modelDescription.xml").unwrap(), &mut xml).unwrap();
    assert!(xml.contains(&format!("guid=\"{guid}\"")), "{xml}");

    // Without --arm, a loaded arm's identifier is not the catalogue's.
    let (ok, _, stderr) = robofmu(&[OsStr::new("info"), OsStr::new("myarm_fbl")]);
    assert!(!ok);
    assert!(stderr.contains("--arm"), "{stderr}");
}

#[test]
fn list_json_is_the_catalogue() {
    let (ok, stdout, stderr) = robofmu(&[std::ffi::OsStr::new("list"), std::ffi::OsStr::new("--json")]);
    assert!(ok, "{stderr}");
    let catalogue: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let names = |key: &str| -> Vec<String> {
        catalogue[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|entry| entry["name"].as_str().unwrap().to_owned())
            .collect()
    };
    assert_eq!(names("arms"), ["rr", "scara", "ur10"]);
    let laws: Vec<&str> = robofmu::control::Law::ALL.iter().map(|law| law.name()).collect();
    assert_eq!(names("laws"), laws);
    assert_eq!(catalogue["arms"][1]["joints"], 4);
    assert_eq!(
        catalogue["arms"][1]["prismatic"],
        serde_json::json!([false, false, true, false])
    );
    // Every arm of the registry: its plant, its trajectory and one controller per law.
    let expected = robofmu::fmu::Robot::all().count() * (2 + robofmu::control::Law::COUNT);
    assert_eq!(catalogue["fmus"].as_array().unwrap().len(), expected);
    assert_eq!(catalogue["fmus"][2]["model_identifier"], "rr_inverse_dynamics");
}
