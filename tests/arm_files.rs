//! Arm files and the general joint geometry: the thesis arms' files load to exactly the
//! built-in arms, placed joints give the DH arms' dynamics, and bad arm files are refused
//! naming what is wrong.

use std::path::Path;

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use robofmu::arm_file::{ArmFormat, arm_file_from_text, arm_from_text, load_arm};
use robofmu::dynamics::description::{ArmDescription, ArmErrorKind, MAX_JOINTS};
use robofmu::dynamics::{Arm, JointVector, Workspace, rr, scara, ur10};

fn load<const N: usize>(file: &str) -> Arm<N> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("arms").join(file);
    load_arm(&path, None)
        .unwrap_or_else(|e| panic!("{file}: {e}"))
        .to_arm::<N>()
        .unwrap_or_else(|e| panic!("{file}: {e}"))
}

/// Bit for bit: `{:?}` prints every f64 in its shortest round-trip form (and −0 as -0.0),
/// so equal texts mean equal bits.
fn assert_same_bits<const N: usize>(loaded: &Arm<N>, built_in: &Arm<N>) {
    assert_eq!(format!("{loaded:?}"), format!("{built_in:?}"));
    assert_eq!(loaded, built_in);
}

#[test]
fn thesis_arm_files_load_to_the_built_in_arms_bit_for_bit() {
    assert_same_bits(&load::<2>("rr.toml"), &rr());
    assert_same_bits(&load::<4>("scara.toml"), &scara());
    assert_same_bits(&load::<6>("ur10.toml"), &ur10());
}

#[test]
fn thesis_arm_files_give_the_built_in_dynamics_bit_for_bit() {
    let (file, built_in) = (load::<6>("ur10.toml"), ur10());
    let mut rng = Pcg64::seed_from_u64(5);
    let (mut ws_file, mut ws_built_in) = (Workspace::new(), Workspace::new());
    for _ in 0..100 {
        let q = JointVector::<6>::from_fn(|_, _| rng.random_range(-3.0..3.0));
        let qd = JointVector::<6>::from_fn(|_, _| rng.random_range(-2.0..2.0));
        let tau = JointVector::<6>::from_fn(|_, _| rng.random_range(-50.0..50.0));
        let a = file.forward_dynamics(&q, &qd, &tau, &mut ws_file).unwrap();
        let b = built_in.forward_dynamics(&q, &qd, &tau, &mut ws_built_in).unwrap();
        assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
    }
}

#[test]
fn json_and_toml_arm_files_are_one_schema() {
    let json = r#"{"name": "pendulum", "gravity": [0, 0, -9.81], "joints": [
        {"type": "revolute", "placement": {"xyz": [0, 0, 0.1], "rpy": [1.5707963267948966, 0, 0]},
         "axis": [0, 0, 1], "limits": {"lower": -1, "upper": 1, "velocity": 2, "effort": 3},
         "friction": 0.5,
         "link": {"mass": 1.0, "center_of_mass": [0.5, 0, 0], "inertia": {"ixx": 0.01, "iyy": 0.02, "izz": 0.03}}}]}"#;
    let toml = r#"name = "pendulum"
gravity = [0, 0, -9.81]
[[joints]]
type = "revolute"
placement = { xyz = [0, 0, 0.1], rpy = [1.5707963267948966, 0, 0] }
axis = [0, 0, 1]
limits = { lower = -1, upper = 1, velocity = 2, effort = 3 }
friction = 0.5
link = { mass = 1.0, center_of_mass = [0.5, 0, 0], inertia = { ixx = 0.01, iyy = 0.02, izz = 0.03 } }
"#;
    let from_json = arm_from_text(json, ArmFormat::Json).unwrap();
    let from_toml = arm_from_text(toml, ArmFormat::Toml).unwrap();
    assert_eq!(from_json, from_toml);
    let joint = &from_json.joints[0];
    assert_eq!(joint.name, "joint1");
    assert_eq!(
        (
            joint.limits.lower,
            joint.limits.upper,
            joint.limits.velocity,
            joint.limits.effort
        ),
        (-1.0, 1.0, 2.0, 3.0)
    );
    assert_eq!(joint.friction, 0.5);
}

/// Placed joints (the URDF form) against DH rows: the same dynamics to rounding, on the
/// three thesis arms rewritten by `Arm::to_placed`.
fn placed_matches_dh<const N: usize>(arm: &Arm<N>) -> f64 {
    let placed = arm.to_placed();
    let mut rng = Pcg64::seed_from_u64(11);
    let (mut ws_dh, mut ws_placed) = (Workspace::new(), Workspace::new());
    let mut worst: f64 = 0.0;
    for _ in 0..200 {
        let q = JointVector::<N>::from_fn(|_, _| rng.random_range(-3.0..3.0));
        let qd = JointVector::<N>::from_fn(|_, _| rng.random_range(-2.0..2.0));
        let qdd = JointVector::<N>::from_fn(|_, _| rng.random_range(-5.0..5.0));
        let relative = |a: &[f64], b: &[f64]| {
            let scale = b.iter().fold(1.0_f64, |m, v| m.max(v.abs()));
            a.iter().zip(b).fold(0.0_f64, |m, (x, y)| m.max((x - y).abs())) / scale
        };
        let (d_dh, n_dh) = arm.mass_matrix_and_nonlinear_effects(&q, &qd, &mut ws_dh);
        let (d_placed, n_placed) = placed.mass_matrix_and_nonlinear_effects(&q, &qd, &mut ws_placed);
        let tau_dh = arm.inverse_dynamics(&q, &qd, &qdd, &mut ws_dh);
        let tau_placed = placed.inverse_dynamics(&q, &qd, &qdd, &mut ws_placed);
        let fd_dh = arm.forward_dynamics(&q, &qd, &tau_dh, &mut ws_dh).unwrap();
        let fd_placed = placed.forward_dynamics(&q, &qd, &tau_dh, &mut ws_placed).unwrap();
        let jacobian_dh = arm.jacobian(&q, &mut ws_dh);
        let jacobian_placed = placed.jacobian(&q, &mut ws_placed);
        // The placed arm's frame N is the last joint's frame, not DH frame N: compare the
        // angular rows of the Jacobian (the same for every point of the last link) only.
        worst = worst
            .max(relative(d_placed.as_slice(), d_dh.as_slice()))
            .max(relative(n_placed.as_slice(), n_dh.as_slice()))
            .max(relative(tau_placed.as_slice(), tau_dh.as_slice()))
            .max(relative(fd_placed.as_slice(), fd_dh.as_slice()))
            .max(relative(
                jacobian_placed.fixed_rows::<3>(3).into_owned().as_slice(),
                jacobian_dh.fixed_rows::<3>(3).into_owned().as_slice(),
            ));
    }
    worst
}

#[test]
fn placed_joints_give_the_dh_dynamics() {
    for (name, worst) in [
        ("rr", placed_matches_dh(&rr())),
        ("scara", placed_matches_dh(&scara())),
        ("ur10", placed_matches_dh(&ur10())),
    ] {
        println!("{name}: placed vs DH, largest relative difference {worst:.1e}");
        assert!(worst < 1e-12, "{name}: {worst:e}");
    }
}

#[test]
fn a_description_converts_only_to_its_own_joint_count() {
    let description = ArmDescription::from_arm(&ur10());
    assert_eq!(description.to_arm::<6>().unwrap(), ur10());
    let error = description.to_arm::<5>().unwrap_err();
    assert_eq!(error.kind, ArmErrorKind::JointCountMismatch);
    assert!(error.to_string().contains("has 6 joints, 5 were asked for"), "{error}");
}

const GOOD_LINK: &str =
    r#"link = { mass = 1.0, center_of_mass = [0, 0, 0], inertia = { ixx = 0.1, iyy = 0.1, izz = 0.1 } }"#;

fn toml_error(text: &str) -> robofmu::dynamics::description::ArmError {
    arm_from_text(text, ArmFormat::Toml).expect_err("must be refused")
}

#[test]
fn bad_arm_files_are_refused_naming_what_is_wrong() {
    let header = "name = \"bad\"\ngravity = [0, 0, -9.81]\n";
    // Malformed TOML: the line is known.
    let error = toml_error(&format!(
        "{header}[[joints]]\ntype = \"revolute\"\ndh = {{ theta = 0.0,, }}\n"
    ));
    assert_eq!((error.kind, error.line), (ArmErrorKind::Syntax, Some(5)), "{error}");
    // Malformed JSON.
    let error = arm_from_text("{\"name\": \"bad\",\n \"gravity\": [0, 0,", ArmFormat::Json).unwrap_err();
    assert_eq!((error.kind, error.line), (ArmErrorKind::Syntax, Some(2)), "{error}");
    // Unknown joint type.
    let error = toml_error(&format!(
        "{header}[[joints]]\ntype = \"helical\"\ndh = {{ theta = 0.0, d = 0.0, a = 1.0, alpha = 0.0 }}\n{GOOD_LINK}\n"
    ));
    assert_eq!((error.kind, error.line), (ArmErrorKind::Syntax, Some(4)), "{error}");
    assert!(error.problem.contains("helical"), "{error}");
    // Non-positive mass.
    let error = toml_error(&format!(
        "{header}[[joints]]\nname = \"elbow\"\ntype = \"revolute\"\ndh = {{ theta = 0.0, d = 0.0, a = 1.0, alpha = 0.0 }}\nlink = {{ mass = -1.0, center_of_mass = [0, 0, 0], inertia = {{ ixx = 0.1, iyy = 0.1, izz = 0.1 }} }}\n"
    ));
    assert_eq!(error.kind, ArmErrorKind::NonPositiveMass, "{error}");
    assert!(error.element.contains("elbow"), "{error}");
    // An inertia with a negative principal moment.
    let error = toml_error(&format!(
        "{header}[[joints]]\ntype = \"revolute\"\ndh = {{ theta = 0.0, d = 0.0, a = 1.0, alpha = 0.0 }}\nlink = {{ mass = 1.0, center_of_mass = [0, 0, 0], inertia = {{ ixx = 0.1, iyy = 0.1, izz = 0.1, ixy = 0.5 }} }}\n"
    ));
    assert_eq!(error.kind, ArmErrorKind::InertiaNotPositiveDefinite, "{error}");
    // A zero axis.
    let error = toml_error(&format!(
        "{header}[[joints]]\nname = \"wrist\"\ntype = \"prismatic\"\nplacement = {{ xyz = [0, 0, 0] }}\naxis = [0, 0, 0]\n{GOOD_LINK}\n"
    ));
    assert_eq!(error.kind, ArmErrorKind::ZeroAxis, "{error}");
    assert!(error.element.contains("wrist"), "{error}");
    // More joints than the maximum.
    let joint = format!(
        "[[joints]]\ntype = \"revolute\"\ndh = {{ theta = 0.0, d = 0.0, a = 1.0, alpha = 0.0 }}\n{GOOD_LINK}\n"
    );
    let error = toml_error(&format!("{header}{}", joint.repeat(MAX_JOINTS + 1)));
    assert_eq!(error.kind, ArmErrorKind::TooManyJoints, "{error}");
    assert!(error.to_string().contains("13 joints, at most 12"), "{error}");
    // A tip for an arm file.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("arms/rr.toml");
    assert_eq!(
        load_arm(&path, Some("link2")).unwrap_err().kind,
        ArmErrorKind::UnknownTip
    );
}

#[test]
fn the_written_arm_file_reads_back_to_the_same_arm() {
    use robofmu::arm_file::arm_to_json;
    for (file, built_in) in [
        ("rr.toml", ArmDescription::from_arm(&rr())),
        ("scara.toml", ArmDescription::from_arm(&scara())),
        ("ur10.toml", ArmDescription::from_arm(&ur10())),
    ] {
        let loaded = load_arm(&Path::new(env!("CARGO_MANIFEST_DIR")).join("arms").join(file), None).unwrap();
        let text = arm_to_json(&loaded);
        let back = arm_from_text(&text, ArmFormat::Json).unwrap();
        assert_eq!(back, loaded, "{file}");
        assert_eq!(
            arm_to_json(&back),
            text,
            "{file}: writing what was read changes the text"
        );
        assert_eq!(
            arm_from_text(&arm_to_json(&built_in), ArmFormat::Json).unwrap(),
            built_in
        );
    }
    // Placed joints, limits and friction (a URDF-like arm): the second writing is final.
    let placed = r#"{"name": "p", "gravity": [0, 0, -9.81], "joints": [
        {"type": "revolute", "placement": {"xyz": [0.1, 0.2, 0.3], "rpy": [0.3, -0.2, 1.1]}, "axis": [0.3, 0.4, 1.2],
         "limits": {"lower": -1.5, "upper": 2.5, "velocity": 3}, "friction": 0.25, "coulomb_friction": 0.75,
         "link": {"mass": 1.5, "center_of_mass": [0.1, 0, 0.05], "inertia": {"ixx": 0.02, "iyy": 0.03, "izz": 0.04, "ixy": 0.001}}},
        {"type": "prismatic", "placement": {"xyz": [0, 0, 0.5]}, "axis": [1, 0, 0],
         "link": {"mass": 0.5, "center_of_mass": [0, 0, 0], "inertia": {"ixx": 0.01, "iyy": 0.01, "izz": 0.01}}}]}"#;
    let arm = arm_from_text(placed, ArmFormat::Json).unwrap();
    let once = arm_from_text(&arm_to_json(&arm), ArmFormat::Json).unwrap();
    let text = arm_to_json(&once);
    assert_eq!(arm_to_json(&arm_from_text(&text, ArmFormat::Json).unwrap()), text);
    assert_eq!(once.joints[0].limits.lower, -1.5);
    assert!(once.joints[0].limits.effort.is_infinite());
    assert_eq!(once.joints[0].friction, 0.25);
    assert_eq!(
        (once.joints[0].coulomb_friction, once.joints[1].coulomb_friction),
        (0.75, 0.0)
    );
    // Written only where there is some: arms without it keep their text (and GUIDs).
    assert_eq!(text.matches("coulomb_friction").count(), 1, "{text}");
    let bad = placed.replace("\"coulomb_friction\": 0.75", "\"coulomb_friction\": -1");
    assert!(arm_from_text(&bad, ArmFormat::Json).is_err());
}

#[test]
fn an_arm_file_title_is_optional_one_line_text() {
    let joint = format!(
        "[[joints]]\ntype = \"revolute\"\ndh = {{ theta = 0.0, d = 0.0, a = 1.0, alpha = 0.0 }}\n{GOOD_LINK}\n"
    );
    let file = |title: &str| format!("name = \"titled\"\n{title}gravity = [0, 0, -9.81]\n{joint}");
    let read = arm_file_from_text(&file("title = \"A titled arm\"\n"), ArmFormat::Toml).unwrap();
    assert_eq!(read.title.as_deref(), Some("A titled arm"));
    assert_eq!(read.arm, arm_from_text(&file(""), ArmFormat::Toml).unwrap());
    assert_eq!(arm_file_from_text(&file(""), ArmFormat::Toml).unwrap().title, None);
    // The thesis arms' files carry their catalogue titles; the arm is the same without.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("arms/ur10.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let read = arm_file_from_text(&text, ArmFormat::Toml).unwrap();
    assert_eq!(read.title.as_deref(), Some("UR10 arm (6 revolute joints)"));
    assert_eq!(read.arm, load_arm(&path, None).unwrap());
    // JSON takes it too (one schema).
    let json = r#"{"name": "j", "title": "JSON arm", "gravity": [0, 0, -9.81], "joints": [
        {"type": "revolute", "dh": {"theta": 0, "d": 0, "a": 1, "alpha": 0},
         "link": {"mass": 1, "center_of_mass": [0, 0, 0], "inertia": {"ixx": 0.1, "iyy": 0.1, "izz": 0.1}}}]}"#;
    assert_eq!(
        arm_file_from_text(json, ArmFormat::Json).unwrap().title.as_deref(),
        Some("JSON arm")
    );
    // Not text: a syntax error at its line.
    let error = toml_error(&file("title = 3\n"));
    assert_eq!((error.kind, error.line), (ArmErrorKind::Syntax, Some(2)), "{error}");
    // Empty or more than one line.
    for title in ["title = \"  \"\n", "title = \"two\\nlines\"\n"] {
        let error = toml_error(&file(title));
        assert_eq!(
            (error.kind, error.element.as_str()),
            (ArmErrorKind::Invalid, "title"),
            "{error}"
        );
    }
    // A misspelt key is still refused, naming it.
    let error = toml_error(&file("titel = \"typo\"\n"));
    assert_eq!(error.kind, ArmErrorKind::Syntax, "{error}");
    assert!(error.problem.contains("titel"), "{error}");
}
