//! Arm files of our own (TOML or JSON, one schema), and [`load_arm`], which reads either an
//! arm file or a URDF.
//!
//! ```toml
//! name = "two_link"
//! title = "Two-link planar arm"  # optional: one line for catalogue and FMU descriptions
//! gravity = [0.0, 0.0, -9.81]
//!
//! [[joints]]
//! name = "shoulder"
//! type = "revolute"            # revolute | continuous | prismatic
//! dh = { theta = 0.0, d = 0.1, a = 0.5, alpha = 0.0 }     # a standard DH row (eq. 3.1), or:
//! # placement = { xyz = [0, 0, 0.1], rpy = [0, 0, 0] }    # then a motion about / along
//! # axis = [0, 0, 1]                                       # `axis` (default z)
//! limits = { lower = -3.14, upper = 3.14, velocity = 2.0, effort = 100.0 }  # each optional
//! friction = 0.0               # viscous, optional
//! coulomb_friction = 0.0       # Coulomb (smoothed, see Arm::friction_effort), optional
//! link = { mass = 2.0, center_of_mass = [-0.25, 0, 0], cylinder = { radius = 0.05, length = 0.5 } }
//! # or inertia = { ixx = .., iyy = .., izz = .., ixy = 0, ixz = 0, iyz = 0 } (about the
//! # centre of mass, axes of the link frame)
//! ```
//!
//! A DH row's link frame is DH frame i; a placed joint's is the frame after its motion (as
//! in URDF). Inertias must be positive semi-definite: the thesis' planar RR arm has only a
//! moment about z.

use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;

use crate::dynamics::description::{
    ArmDescription, ArmError, ArmErrorKind, JointDescription, JointLimits, MAX_JOINTS, check_inertia,
};
use crate::dynamics::{DhRow, Joint, JointKind, LinkInertia, PlacedJoint, Placement};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ArmFile {
    name: String,
    title: Option<String>,
    gravity: [f64; 3],
    joints: Vec<JointEntry>,
}

#[derive(Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
enum KindEntry {
    Revolute,
    Continuous,
    Prismatic,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JointEntry {
    name: Option<String>,
    #[serde(rename = "type")]
    kind: KindEntry,
    dh: Option<DhEntry>,
    placement: Option<PlacementEntry>,
    axis: Option<[f64; 3]>,
    limits: Option<LimitsEntry>,
    friction: Option<f64>,
    coulomb_friction: Option<f64>,
    link: LinkEntry,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct DhEntry {
    theta: f64,
    d: f64,
    a: f64,
    alpha: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PlacementEntry {
    #[serde(default)]
    xyz: [f64; 3],
    /// Roll, pitch, yaw as URDF's `rpy`: `Rz(yaw) Ry(pitch) Rx(roll)`.
    rpy: Option<[f64; 3]>,
    /// Or the rotation matrix itself, rows.
    rotation: Option<[[f64; 3]; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LimitsEntry {
    lower: Option<f64>,
    upper: Option<f64>,
    velocity: Option<f64>,
    effort: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LinkEntry {
    mass: f64,
    center_of_mass: [f64; 3],
    inertia: Option<InertiaEntry>,
    cylinder: Option<CylinderEntry>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct InertiaEntry {
    ixx: f64,
    iyy: f64,
    izz: f64,
    #[serde(default)]
    ixy: f64,
    #[serde(default)]
    ixz: f64,
    #[serde(default)]
    iyz: f64,
}

/// A solid cylinder whose axis is z of the link frame (the thesis' tables 5.5 and 5.8).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CylinderEntry {
    radius: f64,
    length: f64,
}

/// Which format a file is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ArmFormat {
    Toml,
    Json,
}

/// 1-based line of byte `offset` in `text`.
fn line_at(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// An arm file as read: the arm and the file's `title`.
#[derive(Clone, Debug, PartialEq)]
pub struct ArmFileContents {
    /// One line for documentation and FMU descriptions, when the file gives one.
    pub title: Option<String>,
    pub arm: ArmDescription,
}

/// The arm of an arm file's text (its `title` left out: see [`arm_file_from_text`]).
pub fn arm_from_text(text: &str, format: ArmFormat) -> Result<ArmDescription, ArmError> {
    arm_file_from_text(text, format).map(|contents| contents.arm)
}

/// The arm and the title of an arm file's text.
pub fn arm_file_from_text(text: &str, format: ArmFormat) -> Result<ArmFileContents, ArmError> {
    let file: ArmFile = match format {
        ArmFormat::Toml => toml::from_str(text).map_err(|error| {
            ArmError::new(ArmErrorKind::Syntax, "arm file", error.message().to_owned())
                .at(error.span().map(|span| line_at(text, span.start)))
        })?,
        ArmFormat::Json => serde_json::from_str(text).map_err(|error| {
            ArmError::new(ArmErrorKind::Syntax, "arm file", error.to_string()).at(Some(error.line()))
        })?,
    };
    if file.joints.len() > MAX_JOINTS {
        return Err(ArmError::new(
            ArmErrorKind::TooManyJoints,
            format!("arm {:?}", file.name),
            format!("has {} joints, at most {MAX_JOINTS} are supported", file.joints.len()),
        ));
    }
    if file.joints.is_empty() {
        return Err(ArmError::new(
            ArmErrorKind::Invalid,
            format!("arm {:?}", file.name),
            "has no joints",
        ));
    }
    if let Some(title) = &file.title
        && (title.trim().is_empty() || title.chars().any(char::is_control))
    {
        return Err(ArmError::new(
            ArmErrorKind::Invalid,
            "title",
            format!("{title:?} is not one line of text"),
        ));
    }
    let gravity = Vector3::from(file.gravity);
    if !gravity.iter().all(|v| v.is_finite()) {
        return Err(ArmError::new(ArmErrorKind::Invalid, "gravity", "must be finite"));
    }
    let joints = file
        .joints
        .iter()
        .enumerate()
        .map(|(i, entry)| joint_from_entry(i, entry))
        .collect::<Result<_, _>>()?;
    Ok(ArmFileContents {
        title: file.title,
        arm: ArmDescription {
            name: file.name,
            gravity,
            joints,
        },
    })
}

fn joint_from_entry(index: usize, entry: &JointEntry) -> Result<JointDescription, ArmError> {
    let name = entry.name.clone().unwrap_or_else(|| format!("joint{}", index + 1));
    let element = format!("joint {name:?}");
    let invalid = |problem: &str| ArmError::new(ArmErrorKind::Invalid, element.clone(), problem);
    let kind = match entry.kind {
        KindEntry::Revolute | KindEntry::Continuous => JointKind::Revolute,
        KindEntry::Prismatic => JointKind::Prismatic,
    };
    let joint = match (&entry.dh, &entry.placement) {
        (Some(dh), None) => {
            if entry.axis.is_some() {
                return Err(invalid("a DH row moves about (along) z: it takes no `axis`"));
            }
            let row = match kind {
                JointKind::Revolute => DhRow::revolute(dh.theta, dh.d, dh.a, dh.alpha),
                JointKind::Prismatic => DhRow::prismatic(dh.theta, dh.d, dh.a, dh.alpha),
            };
            Joint::Dh(row)
        }
        (None, Some(placement)) => {
            let rotation = match (placement.rpy, placement.rotation) {
                (Some(_), Some(_)) => return Err(invalid("give `rpy` or `rotation`, not both")),
                (rpy, None) => Placement::from_xyz_rpy(placement.xyz, rpy.unwrap_or([0.0; 3])).rotation,
                (None, Some(rows)) => Matrix3::from_fn(|r, c| rows[r][c]),
            };
            let placement = Placement {
                rotation,
                translation: Vector3::from(placement.xyz),
            };
            if !placement.is_rigid() {
                return Err(invalid(
                    "the placement's rotation is not a rotation (orthonormal, determinant 1)",
                ));
            }
            let axis = Vector3::from(entry.axis.unwrap_or([0.0, 0.0, 1.0]));
            Joint::Placed(PlacedJoint::new(kind, placement, axis).ok_or_else(|| {
                ArmError::new(
                    ArmErrorKind::ZeroAxis,
                    element.clone(),
                    format!("axis {:?} has no direction", axis.as_slice()),
                )
            })?)
        }
        _ => return Err(invalid("needs exactly one of `dh` and `placement`")),
    };
    if !joint.is_valid() {
        return Err(invalid("geometry is not finite"));
    }
    let link = &entry.link;
    let center = Vector3::from(link.center_of_mass);
    let inertia = match (&link.inertia, &link.cylinder) {
        (Some(i), None) => LinkInertia::new(
            link.mass,
            center,
            Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz),
        ),
        (None, Some(c)) => LinkInertia::cylinder(link.mass, center, c.radius, c.length),
        _ => return Err(invalid("its link needs exactly one of `inertia` and `cylinder`")),
    };
    check_inertia(inertia.mass, &inertia.center_of_mass, &inertia.inertia, false)
        .map_err(|(kind, problem)| ArmError::new(kind, format!("link of joint {name:?}"), problem))?;
    let limits = entry.limits.as_ref().map_or(JointLimits::UNLIMITED, |l| JointLimits {
        lower: l.lower.unwrap_or(f64::NEG_INFINITY),
        upper: l.upper.unwrap_or(f64::INFINITY),
        velocity: l.velocity.unwrap_or(f64::INFINITY),
        effort: l.effort.unwrap_or(f64::INFINITY),
    });
    if entry.kind == KindEntry::Continuous && (limits.lower.is_finite() || limits.upper.is_finite()) {
        return Err(invalid("a continuous joint has no position limits"));
    }
    let positive = |v: f64| !v.is_nan() && v > 0.0;
    if limits.lower > limits.upper || !positive(limits.velocity) || !positive(limits.effort) {
        return Err(invalid("limits need lower <= upper and positive velocity and effort"));
    }
    let friction = entry.friction.unwrap_or(0.0);
    if !(friction.is_finite() && friction >= 0.0) {
        return Err(invalid("friction must be finite and >= 0"));
    }
    let coulomb_friction = entry.coulomb_friction.unwrap_or(0.0);
    if !(coulomb_friction.is_finite() && coulomb_friction >= 0.0) {
        return Err(invalid("coulomb_friction must be finite and >= 0"));
    }
    Ok(JointDescription {
        name,
        joint,
        link: inertia,
        limits,
        friction,
        coulomb_friction,
    })
}

/// Reads an arm from `path`: a URDF (`.urdf`, `.xml`; the chain to `tip`, by default the
/// longest), or an arm file (`.toml`, `.json`; `tip` must then be `None`).
pub fn load_arm(path: &Path, tip: Option<&str>) -> Result<ArmDescription, ArmError> {
    let text = std::fs::read_to_string(path)
        .map_err(|error| ArmError::new(ArmErrorKind::Io, path.display().to_string(), error.to_string()))?;
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let format = match extension.as_str() {
        "urdf" | "xml" => return crate::urdf::arm_from_urdf(&text, tip),
        "toml" => ArmFormat::Toml,
        "json" => ArmFormat::Json,
        _ => {
            return Err(ArmError::new(
                ArmErrorKind::Invalid,
                path.display().to_string(),
                "unknown kind of file: expected .urdf, .xml, .toml or .json",
            ));
        }
    };
    if let Some(tip) = tip {
        return Err(ArmError::new(
            ArmErrorKind::UnknownTip,
            format!("tip {tip:?}"),
            "an arm file is a chain already: a tip is for URDFs",
        ));
    }
    arm_from_text(&text, format)
}

/// The arm file (JSON) of `arm`: what `robofmu build --arm` ships in an FMU's resources.
/// Every number is written in the shortest form that reads back to the same `f64`
/// (serde_json's), placed joints as `placement.rotation` rows, inertias as all six
/// components, infinite limits left out; so [`arm_from_text`] reads back the same arm, and
/// writing that again gives the same text.
pub fn arm_to_json(arm: &ArmDescription) -> String {
    use serde_json::{Map, Value, json};
    let finite = |value: f64| value.is_finite().then_some(value);
    let joints: Vec<Value> = arm
        .joints
        .iter()
        .map(|joint| {
            let mut entry = Map::new();
            entry.insert("name".into(), json!(joint.name));
            let kind = match joint.joint.kind() {
                JointKind::Revolute => "revolute",
                JointKind::Prismatic => "prismatic",
            };
            entry.insert("type".into(), json!(kind));
            match &joint.joint {
                Joint::Dh(row) => {
                    entry.insert(
                        "dh".into(),
                        json!({ "theta": row.theta, "d": row.d, "a": row.a, "alpha": row.alpha }),
                    );
                }
                Joint::Placed(placed) => {
                    let r = &placed.placement.rotation;
                    let t = &placed.placement.translation;
                    let rows: Vec<[f64; 3]> = (0..3).map(|i| [r[(i, 0)], r[(i, 1)], r[(i, 2)]]).collect();
                    entry.insert("placement".into(), json!({ "xyz": [t.x, t.y, t.z], "rotation": rows }));
                    entry.insert("axis".into(), json!([placed.axis.x, placed.axis.y, placed.axis.z]));
                }
            }
            let l = &joint.limits;
            let mut limits = Map::new();
            for (name, value) in [
                ("lower", l.lower),
                ("upper", l.upper),
                ("velocity", l.velocity),
                ("effort", l.effort),
            ] {
                if let Some(value) = finite(value) {
                    limits.insert(name.into(), json!(value));
                }
            }
            if !limits.is_empty() {
                entry.insert("limits".into(), Value::Object(limits));
            }
            entry.insert("friction".into(), json!(joint.friction));
            // Written only where there is some, so that an arm without stays as it was.
            if joint.coulomb_friction != 0.0 {
                entry.insert("coulomb_friction".into(), json!(joint.coulomb_friction));
            }
            let link = &joint.link;
            let c = &link.center_of_mass;
            let i = &link.inertia;
            entry.insert(
                "link".into(),
                json!({
                    "mass": link.mass,
                    "center_of_mass": [c.x, c.y, c.z],
                    "inertia": {
                        "ixx": i[(0, 0)], "iyy": i[(1, 1)], "izz": i[(2, 2)],
                        "ixy": i[(0, 1)], "ixz": i[(0, 2)], "iyz": i[(1, 2)],
                    },
                }),
            );
            Value::Object(entry)
        })
        .collect();
    let g = &arm.gravity;
    let file = json!({ "name": arm.name, "gravity": [g.x, g.y, g.z], "joints": joints });
    let mut text = serde_json::to_string_pretty(&file).expect("a JSON value always serializes");
    text.push('\n');
    text
}
