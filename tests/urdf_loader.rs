//! The URDF loader: chains, merged fixed joints, lumped branches, and every kind of bad
//! input refused with an error naming the element and its line. The loaded dynamics
//! against Pinocchio are in `tests/python/test_urdf_pinocchio.py`.

use nalgebra::Vector3;
use robofmu::dynamics::description::{ArmError, ArmErrorKind, MAX_JOINTS};
use robofmu::dynamics::{JointVector, Workspace};
use robofmu::urdf::arm_from_urdf;

fn link(name: &str, mass: f64, com: &str) -> String {
    format!(
        "  <link name=\"{name}\">\n    <inertial>\n      <origin xyz=\"{com}\" rpy=\"0 0 0\"/>\n      <mass value=\"{mass}\"/>\n      <inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.02\" iyz=\"0\" izz=\"0.03\"/>\n    </inertial>\n  </link>\n"
    )
}

fn joint(name: &str, kind: &str, parent: &str, child: &str, xyz: &str, axis: &str) -> String {
    format!(
        "  <joint name=\"{name}\" type=\"{kind}\">\n    <origin xyz=\"{xyz}\" rpy=\"0 0 0\"/>\n    <parent link=\"{parent}\"/>\n    <child link=\"{child}\"/>\n    <axis xyz=\"{axis}\"/>\n    <limit lower=\"-2\" upper=\"2\" effort=\"10\" velocity=\"3\"/>\n  </joint>\n"
    )
}

fn robot(body: &str) -> String {
    format!("<?xml version=\"1.0\"?>\n<robot name=\"test\">\n  <link name=\"base\"/>\n{body}</robot>\n")
}

/// base → link1 (revolute about y) → link2 (revolute about y) → tool (fixed, with mass).
fn two_link() -> String {
    robot(
        &[
            link("link1", 2.0, "0.5 0 0"),
            link("link2", 1.0, "0.25 0 0"),
            link("tool", 0.5, "0 0 0"),
            joint("shoulder", "revolute", "base", "link1", "0 0 0.1", "0 1 0"),
            joint("elbow", "revolute", "link1", "link2", "1 0 0", "0 1 0"),
            joint("tool_mount", "fixed", "link2", "tool", "0.5 0 0", "1 0 0"),
        ]
        .concat(),
    )
}

fn refused(xml: &str, tip: Option<&str>) -> ArmError {
    let error = arm_from_urdf(xml, tip).expect_err("must be refused");
    println!("{error}");
    error
}

/// The line of the first line of `xml` that contains `needle`.
fn line_of(xml: &str, needle: &str) -> Option<usize> {
    xml.lines().position(|l| l.contains(needle)).map(|i| i + 1)
}

#[test]
fn a_chain_with_a_fixed_tool_has_the_closed_form_dynamics() {
    let description = arm_from_urdf(&two_link(), None).unwrap();
    assert_eq!(description.name, "test");
    let names: Vec<&str> = description.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["shoulder", "elbow"]);
    let limits = description.joints[1].limits;
    assert_eq!(
        (limits.lower, limits.upper, limits.effort, limits.velocity),
        (-2.0, 2.0, 10.0, 3.0)
    );
    // The tool is merged into link2: 1.5 kg, centre at (1·0.25 + 0.5·0.5) / 1.5.
    let body = &description.joints[1].link;
    assert_eq!(body.mass, 1.5);
    assert!((body.center_of_mass - Vector3::new(0.5 / 1.5, 0.0, 0.0)).norm() < 1e-15);
    let arm = description.to_arm::<2>().unwrap();
    let mut ws = Workspace::new();
    // At q = 0 both links lie along x, gravity −z, axes +y. The weight m g at x turns the
    // links about +y by +x m g, so the effort that holds them is g_i(0) = −g Σ m_k x_k
    // (x_k from joint i).
    let g = 9.81;
    let gravity = arm.gravity_torque(&JointVector::zeros(), &mut ws);
    let shoulder = -g * (2.0 * 0.5 + 1.0 * 1.25 + 0.5 * 1.5);
    let elbow = -g * (1.0 * 0.25 + 0.5 * 0.5);
    assert!(
        (gravity - JointVector::<2>::new(shoulder, elbow)).amax() < 1e-12,
        "{gravity}"
    );
    // D22 about y: link2's and the tool's iyy plus their m r² about the elbow.
    let mass = arm.mass_matrix(&JointVector::zeros(), &mut ws);
    let d22 = 0.02 + 1.0 * 0.25f64.powi(2) + 0.02 + 0.5 * 0.5f64.powi(2);
    assert!((mass[(1, 1)] - d22).abs() < 1e-12, "{mass}");
}

#[test]
fn the_default_tip_is_the_longest_chain_and_branches_beyond_the_chain_are_lumped() {
    let xml = robot(
        &[
            link("link1", 2.0, "0 0 0.2"),
            link("short", 1.0, "0 0 0.1"),
            link("long1", 1.0, "0 0 0.1"),
            link("long2", 1.0, "0 0 0.1"),
            joint("j1", "continuous", "base", "link1", "0 0 0", "0 0 1"),
            joint("j_short", "revolute", "link1", "short", "0 0 0.4", "1 0 0"),
            joint("j_long1", "revolute", "link1", "long1", "0 0 0.4", "0 1 0"),
            joint("j_long2", "prismatic", "long1", "long2", "0 0 0.2", "0 0 1"),
        ]
        .concat(),
    );
    let longest = arm_from_urdf(&xml, None).unwrap();
    let names: Vec<&str> = longest.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["j1", "j_long1", "j_long2"]);
    // A continuous joint has no position limits.
    assert!(longest.joints[0].limits.lower.is_infinite() && longest.joints[0].limits.upper.is_infinite());
    // The branch "short" hangs from link1: locked and lumped into it.
    assert_eq!(longest.joints[0].link.mass, 3.0);
    // With the tip "short", the long branch is lumped into link1 instead.
    let short = arm_from_urdf(&xml, Some("short")).unwrap();
    assert_eq!(short.dof(), 2);
    assert_eq!(short.joints[0].link.mass, 4.0);
    let total = |d: &robofmu::dynamics::description::ArmDescription| d.joints.iter().map(|j| j.link.mass).sum::<f64>();
    assert_eq!(total(&longest), total(&short));
}

#[test]
fn malformed_xml_is_refused_with_its_line() {
    let xml = two_link().replace("<child link=\"link2\"/>", "<child link=\"link2\">");
    let error = refused(&xml, None);
    assert_eq!(error.kind, ArmErrorKind::Syntax);
    assert!(error.line.is_some(), "{error}");
}

#[test]
fn a_moving_link_without_inertial_is_refused() {
    let xml = two_link().replace(&link("link2", 1.0, "0.25 0 0"), "  <link name=\"link2\"/>\n");
    // Still fine: the tool fixed to link2 carries mass.
    assert!(arm_from_urdf(&xml, None).is_ok());
    let xml = xml.replace(&link("tool", 0.5, "0 0 0"), "  <link name=\"tool\"/>\n");
    let error = refused(&xml, None);
    assert_eq!(error.kind, ArmErrorKind::MissingInertial);
    assert_eq!(error.element, "link \"link2\"");
    assert_eq!(error.line, line_of(&xml, "<link name=\"link2\""));
}

#[test]
fn a_non_positive_mass_is_refused() {
    for mass in ["0", "-1"] {
        let xml = two_link().replace("<mass value=\"1\"/>", &format!("<mass value=\"{mass}\"/>"));
        let error = refused(&xml, None);
        assert_eq!(error.kind, ArmErrorKind::NonPositiveMass);
        assert_eq!(error.element, "link \"link2\"");
        assert_eq!(error.line, line_of(&xml, "<link name=\"link2\""));
    }
}

#[test]
fn an_all_zero_inertial_is_a_massless_frame() {
    let massless = "  <link name=\"tool\">\n    <inertial>\n      <mass value=\"0\"/>\n      <inertia ixx=\"0\" ixy=\"0\" ixz=\"0\" iyy=\"0\" iyz=\"0\" izz=\"0\"/>\n    </inertial>\n  </link>\n";
    let xml = two_link().replace(&link("tool", 0.5, "0 0 0"), massless);
    assert_ne!(xml, two_link());
    assert_eq!(arm_from_urdf(&xml, None).unwrap().joints[1].link.mass, 1.0);
}

#[test]
fn an_inertia_with_a_negative_principal_moment_is_refused() {
    let bad = link("link2", 1.0, "0.25 0 0").replace("ixy=\"0\"", "ixy=\"0.5\"");
    let xml = two_link().replace(&link("link2", 1.0, "0.25 0 0"), &bad);
    let error = refused(&xml, None);
    assert_eq!(error.kind, ArmErrorKind::InertiaNotPositiveDefinite);
    assert_eq!(error.element, "link \"link2\"");
}

#[test]
fn a_point_mass_or_a_thin_rod_is_a_body() {
    // As Pinocchio: mass > 0 with a positive semi-definite inertia. A thin rod (a zero
    // principal moment) ...
    let rod = link("link1", 2.0, "0.5 0 0").replace("ixx=\"0.01\"", "ixx=\"0\"");
    let xml = two_link().replace(&link("link1", 2.0, "0.5 0 0"), &rod);
    assert_eq!(arm_from_urdf(&xml, None).unwrap().joints[0].link.mass, 2.0);
    // ... and a point mass (talos_left_arm.urdf's force-torque sensor: 0.1 kg, inertia 0).
    let point = link("link2", 1.0, "0.25 0 0")
        .replace("ixx=\"0.01\"", "ixx=\"0\"")
        .replace("iyy=\"0.02\"", "iyy=\"0\"")
        .replace("izz=\"0.03\"", "izz=\"0\"");
    assert_ne!(point, link("link2", 1.0, "0.25 0 0"), "{point}");
    let xml = two_link().replace(&link("link2", 1.0, "0.25 0 0"), &point);
    let arm = arm_from_urdf(&xml, None).unwrap();
    assert_eq!(arm.joints[1].link.mass, 1.5, "with the 0.5 kg tool fixed to it");
    // Its dynamics are defined: the point sits 0.25 m off the elbow's axis.
    let arm = arm.to_arm::<2>().unwrap();
    let mut ws = robofmu::dynamics::Workspace::<2>::new();
    let zero = robofmu::dynamics::JointVector::<2>::zeros();
    assert!(arm.forward_dynamics(&zero, &zero, &zero, &mut ws).is_ok());
}

#[test]
fn damping_is_viscous_and_friction_coulomb_friction() {
    let dynamics = "    <dynamics damping=\"0.7\" friction=\"1.5\"/>\n  </joint>\n";
    let elbow = joint("elbow", "revolute", "link1", "link2", "1 0 0", "0 1 0");
    let xml = two_link().replace(&elbow, &elbow.replace("  </joint>\n", dynamics));
    assert_ne!(xml, two_link());
    let arm = arm_from_urdf(&xml, None).unwrap();
    assert_eq!((arm.joints[1].friction, arm.joints[1].coulomb_friction), (0.7, 1.5));
    assert_eq!((arm.joints[0].friction, arm.joints[0].coulomb_friction), (0.0, 0.0));
    // Applied as F q' + F_c tanh(q' / v_s): odd in q', F_c in the limit, F_c / v_s + F at rest.
    let arm = arm.to_arm::<2>().unwrap();
    let speed = robofmu::dynamics::COULOMB_SMOOTHING_SPEED;
    for qd in [-2.0, -0.05, 0.0, 1e-3, 0.3, 4.0] {
        let effort = arm.friction_effort(&robofmu::dynamics::JointVector::<2>::new(0.0, qd))[1];
        let expected = 0.7 * qd + 1.5 * (qd / speed).tanh();
        assert!(
            (effort - expected).abs() <= 1e-15 * (1.0 + expected.abs()),
            "q' = {qd}: {effort} vs {expected}"
        );
    }
    assert_eq!(arm.friction_stiffness()[1], 0.7 + 1.5 / speed);
    // A negative value is refused, naming the attribute.
    let error = refused(&xml.replace("friction=\"1.5\"", "friction=\"-1\""), None);
    assert!(error.problem.contains("<dynamics friction>"), "{error}");
}

#[test]
fn a_zero_axis_is_refused() {
    let xml = two_link().replace(
        &joint("elbow", "revolute", "link1", "link2", "1 0 0", "0 1 0"),
        &joint("elbow", "revolute", "link1", "link2", "1 0 0", "0 0 0"),
    );
    let error = refused(&xml, None);
    assert_eq!(error.kind, ArmErrorKind::ZeroAxis);
    assert_eq!(error.element, "joint \"elbow\"");
    assert_eq!(error.line, line_of(&xml, "<joint name=\"elbow\""));
}

#[test]
fn an_unknown_joint_type_is_refused() {
    let xml = two_link().replace("name=\"elbow\" type=\"revolute\"", "name=\"elbow\" type=\"hinge\"");
    let error = refused(&xml, None);
    assert_eq!(error.kind, ArmErrorKind::UnknownJointType);
    assert_eq!(error.element, "joint \"elbow\"");
    assert_eq!(error.line, line_of(&xml, "<joint name=\"elbow\""));
    assert!(error.problem.contains("hinge"), "{error}");
}

#[test]
fn a_tip_that_is_not_a_link_is_refused() {
    let error = refused(&two_link(), Some("elbow"));
    assert_eq!(error.kind, ArmErrorKind::UnknownTip);
    assert!(error.to_string().contains("\"elbow\""), "{error}");
}

#[test]
fn more_joints_than_the_maximum_are_refused() {
    let count = MAX_JOINTS + 1;
    let mut body = String::new();
    let mut parent = "base".to_owned();
    for i in 1..=count {
        body += &link(&format!("l{i}"), 1.0, "0 0 0.1");
        body += &joint(
            &format!("j{i}"),
            "revolute",
            &parent,
            &format!("l{i}"),
            "0 0 0.2",
            "0 1 0",
        );
        parent = format!("l{i}");
    }
    let xml = robot(&body);
    let error = refused(&xml, None);
    assert_eq!(error.kind, ArmErrorKind::TooManyJoints);
    assert_eq!(error.element, format!("joint \"j{count}\""));
    assert!(
        error
            .problem
            .contains(&format!("{count} moving joints, at most {MAX_JOINTS}")),
        "{error}"
    );
    // Twelve load.
    assert_eq!(
        arm_from_urdf(&xml, Some(&format!("l{MAX_JOINTS}"))).unwrap().dof(),
        MAX_JOINTS
    );
}

#[test]
fn mimic_floating_planar_joints_on_the_chain_and_closed_loops_are_refused() {
    let mimic = two_link().replace(
        "<axis xyz=\"0 1 0\"/>\n    <limit lower=\"-2\" upper=\"2\" effort=\"10\" velocity=\"3\"/>\n  </joint>\n  <joint name=\"tool_mount\"",
        "<axis xyz=\"0 1 0\"/>\n    <limit lower=\"-2\" upper=\"2\" effort=\"10\" velocity=\"3\"/>\n    <mimic joint=\"shoulder\"/>\n  </joint>\n  <joint name=\"tool_mount\"",
    );
    assert_ne!(mimic, two_link());
    let error = refused(&mimic, None);
    assert_eq!(
        (error.kind, error.element.as_str()),
        (ArmErrorKind::Unsupported, "joint \"elbow\"")
    );
    assert!(error.problem.contains("mimic"), "{error}");
    // Beyond the chain a mimic joint is merely locked.
    assert_eq!(arm_from_urdf(&mimic, Some("link1")).unwrap().dof(), 1);

    for kind in ["floating", "planar"] {
        let xml = two_link().replace(
            "name=\"shoulder\" type=\"revolute\"",
            &format!("name=\"shoulder\" type=\"{kind}\""),
        );
        let error = refused(&xml, None);
        assert_eq!(
            (error.kind, error.element.as_str()),
            (ArmErrorKind::Unsupported, "joint \"shoulder\"")
        );
        assert_eq!(error.line, line_of(&xml, "<joint name=\"shoulder\""));
    }

    let looped = robot(
        &[
            two_link()
                .split("<link name=\"base\"/>\n")
                .nth(1)
                .unwrap()
                .replace("</robot>\n", ""),
            joint("closing", "revolute", "base", "link2", "0 0 0", "0 1 0"),
        ]
        .concat(),
    );
    let error = refused(&looped, None);
    assert_eq!(
        (error.kind, error.element.as_str()),
        (ArmErrorKind::Unsupported, "joint \"closing\"")
    );
    assert!(error.problem.contains("loop"), "{error}");
}
