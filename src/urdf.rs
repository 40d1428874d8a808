//! A serial arm from a URDF: the chain of joints from the root link to a tip link.
//!
//! The values come from the `urdf-rs` crate; `roxmltree` parses the same text once more to
//! report malformed XML with its line, to tell a missing `<inertial>` from an empty one
//! (urdf-rs fills in zeros) and to give every error the line of the element it names.
//!
//! - The chain runs from the root (the link that is no joint's child) to `tip`; without a
//!   tip, to the link reached through the most moving joints (ties: the most joints, then the
//!   first met breadth-first from the root, children in document order).
//! - Fixed joints are merged: a link fixed to a moving body becomes part of it, a fixed
//!   transform between two moving joints becomes part of the next one's placement.
//! - Everything hanging beyond the chain (the tip's descendants, side branches of chain
//!   links) is locked at q = 0 and lumped into the chain body it hangs from; what hangs from
//!   the fixed base does not move and is left out.
//! - An all-zero `<inertial>` (mass 0, inertia 0: a massless frame such as UR's `tool0`)
//!   counts as none; a mass > 0 with a positive semi-definite inertia (a point mass, a thin
//!   rod) is a body, as in Pinocchio; any other mass ≤ 0, or an inertia with a negative
//!   principal moment, is refused.
//! - Refused, naming the element: mimic, floating, planar and spherical joints on the chain,
//!   a link that is the child of two joints (a closed loop), more than one root, more
//!   moving joints than [`MAX_JOINTS`].
//! - Gravity is 9.81 m/s² along −z of the root link; `<dynamics damping>` is the joint's
//!   viscous friction, `<dynamics friction>` its Coulomb friction (smoothed,
//!   [`crate::dynamics::Arm::friction_effort`]); `<limit>` gives the joint limits (a continuous joint has no position
//!   limits; a limit of 0 for velocity or effort means "not given", as in urdfdom).

use std::collections::HashMap;

use nalgebra::{Matrix3, Vector3};

use crate::dynamics::description::{
    ArmDescription, ArmError, ArmErrorKind, JointDescription, JointLimits, MAX_JOINTS, check_inertia,
};
use crate::dynamics::{Joint, JointKind, LinkInertia, PlacedJoint, Placement, STANDARD_GRAVITY};

/// The joint types URDF defines.
const JOINT_TYPES: [&str; 7] = [
    "revolute",
    "continuous",
    "prismatic",
    "fixed",
    "floating",
    "planar",
    "spherical",
];

/// Where each named element starts, and which links have an `<inertial>`.
struct SourceMap {
    link_lines: HashMap<String, usize>,
    joint_lines: HashMap<String, usize>,
    links_with_inertial: Vec<String>,
}

fn link_element(name: &str) -> String {
    format!("link {name:?}")
}

fn joint_element(name: &str) -> String {
    format!("joint {name:?}")
}

/// Syntax, element names and joint types, from roxmltree.
fn scan(xml: &str) -> Result<SourceMap, ArmError> {
    let document = roxmltree::Document::parse(xml).map_err(|error| {
        ArmError::new(ArmErrorKind::Syntax, "XML", format!("malformed: {error}")).at(Some(error.pos().row as usize))
    })?;
    let line_of = |node: roxmltree::Node| document.text_pos_at(node.range().start).row as usize;
    let robot = document.root_element();
    if !robot.has_tag_name("robot") {
        return Err(ArmError::new(
            ArmErrorKind::Syntax,
            format!("<{}>", robot.tag_name().name()),
            "the root element of a URDF must be <robot>",
        )
        .at(Some(line_of(robot))));
    }
    let mut map = SourceMap {
        link_lines: HashMap::new(),
        joint_lines: HashMap::new(),
        links_with_inertial: Vec::new(),
    };
    for node in robot.children().filter(|n| n.is_element()) {
        let line = line_of(node);
        let name = || {
            node.attribute("name").map(str::to_owned).ok_or_else(|| {
                ArmError::new(
                    ArmErrorKind::Invalid,
                    format!("<{}>", node.tag_name().name()),
                    "has no name",
                )
                .at(Some(line))
            })
        };
        match node.tag_name().name() {
            "link" => {
                let name = name()?;
                if node.children().any(|c| c.has_tag_name("inertial")) {
                    map.links_with_inertial.push(name.clone());
                }
                if map.link_lines.insert(name.clone(), line).is_some() {
                    return Err(
                        ArmError::new(ArmErrorKind::Invalid, link_element(&name), "is defined twice").at(Some(line)),
                    );
                }
            }
            "joint" => {
                let name = name()?;
                let kind = node.attribute("type").unwrap_or("");
                if !JOINT_TYPES.contains(&kind) {
                    return Err(ArmError::new(
                        ArmErrorKind::UnknownJointType,
                        joint_element(&name),
                        format!("unknown type {kind:?} (URDF knows {})", JOINT_TYPES.join(", ")),
                    )
                    .at(Some(line)));
                }
                if map.joint_lines.insert(name.clone(), line).is_some() {
                    return Err(
                        ArmError::new(ArmErrorKind::Invalid, joint_element(&name), "is defined twice").at(Some(line)),
                    );
                }
            }
            _ => {}
        }
    }
    Ok(map)
}

/// Mass, first moment and rotational inertia about the body frame's origin: the sum of
/// rigidly attached parts.
#[derive(Default)]
struct Lump {
    parts: Vec<LinkInertia>,
}

impl Lump {
    /// Adds a part given in a frame placed at `placement` in the body frame.
    fn add(&mut self, part: &LinkInertia, placement: &Placement) {
        let rotation = &placement.rotation;
        let inertia = rotation * part.inertia * rotation.transpose();
        self.parts.push(LinkInertia::new(
            part.mass,
            placement.translation + rotation * part.center_of_mass,
            (inertia + inertia.transpose()) * 0.5,
        ));
    }

    /// The combined body: one part as it is, several by the parallel-axis theorem.
    fn combined(&self) -> Option<LinkInertia> {
        match self.parts.as_slice() {
            [] => None,
            [single] => Some(*single),
            parts => {
                let shift = |m: f64, r: &Vector3<f64>| m * (Matrix3::identity() * r.dot(r) - r * r.transpose());
                let mass: f64 = parts.iter().map(|p| p.mass).sum();
                let first_moment: Vector3<f64> = parts.iter().map(|p| p.center_of_mass * p.mass).sum();
                let about_origin: Matrix3<f64> =
                    parts.iter().map(|p| p.inertia + shift(p.mass, &p.center_of_mass)).sum();
                let center = first_moment / mass;
                let central = about_origin - shift(mass, &center);
                Some(LinkInertia::new(mass, center, (central + central.transpose()) * 0.5))
            }
        }
    }
}

/// The arm from the URDF text `xml`, its chain ending at the link `tip` (default: the
/// longest chain).
pub fn arm_from_urdf(xml: &str, tip: Option<&str>) -> Result<ArmDescription, ArmError> {
    let source = scan(xml)?;
    let robot = urdf_rs::read_from_string(xml)
        .map_err(|error| ArmError::new(ArmErrorKind::Syntax, "URDF", format!("urdf-rs: {error}")))?;
    let link_line = |name: &str| source.link_lines.get(name).copied();
    let joint_line = |name: &str| source.joint_lines.get(name).copied();
    let link_error =
        |kind, name: &str, problem: String| ArmError::new(kind, link_element(name), problem).at(link_line(name));
    let joint_error =
        |kind, name: &str, problem: String| ArmError::new(kind, joint_element(name), problem).at(joint_line(name));

    let links: HashMap<&str, &urdf_rs::Link> = robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
    // The joint whose child each link is, and the joints leaving each link (document order).
    let mut parent_joint: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
    let mut child_joints: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
    for joint in &robot.joints {
        for link in [&joint.parent.link, &joint.child.link] {
            if !links.contains_key(link.as_str()) {
                return Err(joint_error(
                    ArmErrorKind::Invalid,
                    &joint.name,
                    format!("names the unknown link {link:?}"),
                ));
            }
        }
        if let Some(first) = parent_joint.insert(joint.child.link.as_str(), joint) {
            return Err(joint_error(
                ArmErrorKind::Unsupported,
                &joint.name,
                format!(
                    "closes a loop: its child link {:?} is already the child of joint {:?}",
                    joint.child.link, first.name
                ),
            ));
        }
        child_joints.entry(joint.parent.link.as_str()).or_default().push(joint);
    }
    let roots: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|l| !parent_joint.contains_key(l))
        .collect();
    let root = match roots.as_slice() {
        [root] => *root,
        [] => {
            return Err(ArmError::new(
                ArmErrorKind::Unsupported,
                "<robot>",
                "has no root link (a closed loop)",
            ));
        }
        [first, second, ..] => {
            return Err(link_error(
                ArmErrorKind::Unsupported,
                second,
                format!("is a second root besides {first:?}: the links do not form one tree"),
            ));
        }
    };
    let moves = |joint: &urdf_rs::Joint| !matches!(joint.joint_type, urdf_rs::JointType::Fixed);

    // Every link reached from the root with (moving joints, joints) on its path.
    let mut depth: HashMap<&str, (usize, usize)> = HashMap::from([(root, (0, 0))]);
    let mut order = vec![root];
    let mut k = 0;
    while k < order.len() {
        let link = order[k];
        let (moving, all) = depth[link];
        for joint in child_joints.get(link).into_iter().flatten() {
            depth.insert(joint.child.link.as_str(), (moving + usize::from(moves(joint)), all + 1));
            order.push(joint.child.link.as_str());
        }
        k += 1;
    }
    if let Some(unreached) = robot.links.iter().find(|l| !depth.contains_key(l.name.as_str())) {
        return Err(link_error(
            ArmErrorKind::Unsupported,
            &unreached.name,
            "cannot be reached from the root link (a closed loop)".into(),
        ));
    }
    let tip = match tip {
        Some(tip) => {
            if !links.contains_key(tip) {
                return Err(ArmError::new(
                    ArmErrorKind::UnknownTip,
                    format!("tip {tip:?}"),
                    "is not a link of the URDF",
                ));
            }
            tip
        }
        // `max_by_key` keeps the last maximum: search the reversed order for the first.
        None => order.iter().rev().copied().max_by_key(|l| depth[l]).unwrap_or(root),
    };

    // The chain, root to tip.
    let mut chain = Vec::new();
    let mut link = tip;
    while let Some(joint) = parent_joint.get(link) {
        chain.push(*joint);
        link = joint.parent.link.as_str();
    }
    chain.reverse();
    let moving_count = chain.iter().filter(|j| moves(j)).count();
    if moving_count > MAX_JOINTS {
        let thirteenth = chain
            .iter()
            .filter(|j| moves(j))
            .nth(MAX_JOINTS)
            .map(|j| j.name.as_str())
            .unwrap_or("");
        return Err(joint_error(
            ArmErrorKind::TooManyJoints,
            thirteenth,
            format!("the chain to {tip:?} has {moving_count} moving joints, at most {MAX_JOINTS} are supported"),
        ));
    }
    if moving_count == 0 {
        return Err(link_error(
            ArmErrorKind::Invalid,
            tip,
            "no moving joint lies between the root and this tip".into(),
        ));
    }
    let on_chain: Vec<&str> = chain.iter().map(|j| j.name.as_str()).collect();

    // A link's own inertial part, checked.
    let part_of = |name: &str| -> Result<Option<LinkInertia>, ArmError> {
        if !source.links_with_inertial.iter().any(|l| l == name) {
            return Ok(None);
        }
        let inertial = &links[name].inertial;
        let i = &inertial.inertia;
        let inertia = Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
        let center = Vector3::from(inertial.origin.xyz.0);
        // An all-zero <inertial> marks a massless frame (UR's tool0, for one), which urdfdom
        // and Pinocchio load as nothing: so do we. Any other mass <= 0 is refused below.
        if inertial.mass.value == 0.0 && inertia == Matrix3::zeros() {
            return Ok(None);
        }
        // Positive semi-definite suffices, as for Pinocchio: a point mass (a force-torque
        // sensor's 0.1 kg with zero inertia) or a thin rod is a body; whether the arm's
        // mass matrix is invertible is checked on the whole arm.
        check_inertia(inertial.mass.value, &center, &inertia, false)
            .map_err(|(kind, problem)| link_error(kind, name, format!("<inertial>: {problem}")))?;
        // The inertia is given in the frame of <inertial><origin>: turn it into the link's axes.
        let rotation = Placement::from_xyz_rpy([0.0; 3], inertial.origin.rpy.0).rotation;
        let rotated = rotation * inertia * rotation.transpose();
        Ok(Some(LinkInertia::new(
            inertial.mass.value,
            center,
            (rotated + rotated.transpose()) * 0.5,
        )))
    };
    // `link` and everything below it that is not on the chain, locked at 0, into `lump`
    // (whose frame `link` sits at `placement` in).
    fn lump_subtree<'a>(
        link: &'a str,
        placement: &Placement,
        lump: &mut Lump,
        child_joints: &HashMap<&'a str, Vec<&'a urdf_rs::Joint>>,
        on_chain: &[&str],
        part_of: &dyn Fn(&str) -> Result<Option<LinkInertia>, ArmError>,
    ) -> Result<(), ArmError> {
        if let Some(part) = part_of(link)? {
            lump.add(&part, placement);
        }
        for joint in child_joints.get(link).into_iter().flatten() {
            if on_chain.contains(&joint.name.as_str()) {
                continue;
            }
            let child_placement = placement.then(&Placement::from_xyz_rpy(joint.origin.xyz.0, joint.origin.rpy.0));
            lump_subtree(
                joint.child.link.as_str(),
                &child_placement,
                lump,
                child_joints,
                on_chain,
                part_of,
            )?;
        }
        Ok(())
    }

    let mut joints: Vec<JointDescription> = Vec::new();
    let mut bodies: Vec<(Lump, &str)> = Vec::new();
    // Where the current link sits in the frame of the current moving body (or the base).
    let mut offset = Placement::identity();
    for joint in &chain {
        let origin = Placement::from_xyz_rpy(joint.origin.xyz.0, joint.origin.rpy.0);
        let child = joint.child.link.as_str();
        let kind = match joint.joint_type {
            urdf_rs::JointType::Fixed => None,
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => Some(JointKind::Revolute),
            urdf_rs::JointType::Prismatic => Some(JointKind::Prismatic),
            ref other => {
                return Err(joint_error(
                    ArmErrorKind::Unsupported,
                    &joint.name,
                    format!(
                        "is {other:?} on the chain to {tip:?}: only revolute, continuous, prismatic and fixed joints can be"
                    ),
                ));
            }
        };
        let Some(kind) = kind else {
            // A fixed joint: its child is part of the current body (or of the base).
            offset = offset.then(&origin);
            if let Some((lump, _)) = bodies.last_mut() {
                lump_subtree(child, &offset, lump, &child_joints, &on_chain, &part_of)?;
            }
            continue;
        };
        if joint.mimic.is_some() {
            return Err(joint_error(
                ArmErrorKind::Unsupported,
                &joint.name,
                format!("is a mimic joint on the chain to {tip:?}: its motion is not free"),
            ));
        }
        let placed =
            PlacedJoint::new(kind, offset.then(&origin), Vector3::from(joint.axis.xyz.0)).ok_or_else(|| {
                joint_error(
                    ArmErrorKind::ZeroAxis,
                    &joint.name,
                    format!("<axis xyz=\"{:?}\"> has no direction", joint.axis.xyz.0),
                )
            })?;
        let limit = &joint.limit;
        let given = |v: f64| if v > 0.0 { v } else { f64::INFINITY };
        let limits = match joint.joint_type {
            urdf_rs::JointType::Continuous => JointLimits {
                velocity: given(limit.velocity),
                effort: given(limit.effort),
                ..JointLimits::UNLIMITED
            },
            _ => JointLimits {
                lower: limit.lower,
                upper: limit.upper,
                velocity: given(limit.velocity),
                effort: given(limit.effort),
            },
        };
        let friction = joint.dynamics.as_ref().map_or(0.0, |d| d.damping);
        let coulomb_friction = joint.dynamics.as_ref().map_or(0.0, |d| d.friction);
        for (attribute, value) in [("damping", friction), ("friction", coulomb_friction)] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(joint_error(
                    ArmErrorKind::Invalid,
                    &joint.name,
                    format!("<dynamics {attribute}> {value} must be >= 0"),
                ));
            }
        }
        joints.push(JointDescription {
            name: joint.name.clone(),
            joint: Joint::Placed(placed),
            link: LinkInertia::new(0.0, Vector3::zeros(), Matrix3::zeros()),
            limits,
            friction,
            coulomb_friction,
        });
        offset = Placement::identity();
        let mut lump = Lump::default();
        lump_subtree(child, &offset, &mut lump, &child_joints, &on_chain, &part_of)?;
        bodies.push((lump, child));
    }
    for (description, (lump, link)) in joints.iter_mut().zip(&bodies) {
        description.link = lump.combined().ok_or_else(|| {
            link_error(
                ArmErrorKind::MissingInertial,
                link,
                format!(
                    "has no <inertial>, nor has any link fixed to it: the body that joint {:?} moves has no mass",
                    description.name
                ),
            )
        })?;
    }
    Ok(ArmDescription {
        name: robot.name.clone(),
        gravity: Vector3::new(0.0, 0.0, -STANDARD_GRAVITY),
        joints,
    })
}
