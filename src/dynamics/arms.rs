//! The thesis' three arms, exactly as docs/conventions.md fixes them.

use std::borrow::Cow;
use std::f64::consts::FRAC_PI_2;

use nalgebra::{Matrix3, Vector3};

use super::joint::Joint;
use super::model::{Arm, DhRow, JointVector, LinkInertia, STANDARD_GRAVITY};

/// The RR planar arm of tables 5.1 and 5.2.
///
/// The arm moves in a vertical plane: joint axes along z, gravity along −y of the base
/// frame, angles measured from the horizontal x axis (this is what makes g(q) of eq. 3.25
/// hold). The centre of mass of link i lies on the link, `lc_i` from joint i, that is at
/// x = −(a_i − lc_i) in frame i; I_i is the inertia about the z axis through it. lc2 is
/// printed equal to I2 (0.0411) in the thesis; we keep the printed values.
pub fn rr() -> Arm<2> {
    let (l1, l2) = (0.3, 0.15);
    let (m1, m2) = (7.848, 4.49);
    let (lc1, lc2) = (0.1554, 0.0411);
    let (i1, i2) = (0.176, 0.0411);
    let planar_link = |mass: f64, length: f64, lc: f64, inertia_z: f64| {
        // Only the z moment enters the planar motion; the others are zero.
        LinkInertia::new(
            mass,
            Vector3::new(-(length - lc), 0.0, 0.0),
            Matrix3::from_diagonal(&Vector3::new(0.0, 0.0, inertia_z)),
        )
    };
    Arm {
        name: Cow::Borrowed("rr"),
        joints: [DhRow::revolute(0.0, 0.0, l1, 0.0), DhRow::revolute(0.0, 0.0, l2, 0.0)].map(Joint::Dh),
        links: [planar_link(m1, l1, lc1, i1), planar_link(m2, l2, lc2, i2)],
        gravity: Vector3::new(0.0, -STANDARD_GRAVITY, 0.0),
        friction: JointVector::zeros(),
        coulomb_friction: JointVector::zeros(),
    }
}

/// The SCARA arm of tables 5.4 and 5.5 (table 5.4 literally, not table 3.2).
///
/// Joint 3 is prismatic along z; `q[3]` is the joint variable d3* itself, the DH offset
/// is d3* − 0.15. With every α = 0, +q\[3\] points up, so the static load on joint 3 is
/// (m3 + m4)·g. Link 0 of table 5.5 is the fixed base and does not enter the dynamics.
pub fn scara() -> Arm<4> {
    let cylinder = |m, px, py, pz, r, l| LinkInertia::cylinder(m, Vector3::new(px, py, pz), r, l);
    Arm {
        name: Cow::Borrowed("scara"),
        joints: [
            DhRow::revolute(0.0, 0.5, 0.5, 0.0),
            DhRow::revolute(0.0, -0.005, 0.4, 0.0),
            DhRow::prismatic(0.0, -0.15, 0.0, 0.0),
            DhRow::revolute(0.0, -0.005, 0.2, 0.0),
        ]
        .map(Joint::Dh),
        links: [
            cylinder(20.0, -0.25, 0.0, 0.0, 0.1, 0.5),
            cylinder(15.0, -0.2, 0.0, 0.0, 0.1, 0.4),
            cylinder(10.0, 0.0, 0.0, 0.15, 0.1, 0.3),
            cylinder(5.0, -0.1, 0.0, 0.0, 0.1, 0.2),
        ],
        gravity: Vector3::new(0.0, 0.0, -STANDARD_GRAVITY),
        friction: JointVector::zeros(),
        coulomb_friction: JointVector::zeros(),
    }
}

/// The UR10 of tables 5.7 and 5.8.
///
/// d5 is 0.1157 (the real UR10's value and table 5.8's l5), not the 0.163941 that table
/// 5.7 prints as a repeat of d4. Masses and centres of mass are exactly table 5.8's
/// (0.382, not UR's published 0.38; 0.01, not 0): the thesis' arm, not the catalogue's.
pub fn ur10() -> Arm<6> {
    let cylinder = |m, px, py, pz, r, l| LinkInertia::cylinder(m, Vector3::new(px, py, pz), r, l);
    Arm {
        name: Cow::Borrowed("ur10"),
        joints: [
            DhRow::revolute(0.0, 0.1273, 0.0, FRAC_PI_2),
            DhRow::revolute(0.0, 0.0, -0.612, 0.0),
            DhRow::revolute(0.0, 0.0, -0.5723, 0.0),
            DhRow::revolute(0.0, 0.163941, 0.0, FRAC_PI_2),
            DhRow::revolute(0.0, 0.1157, 0.0, -FRAC_PI_2),
            DhRow::revolute(0.0, 0.0922, 0.0, 0.0),
        ]
        .map(Joint::Dh),
        links: [
            cylinder(7.1, 0.021, 0.0, 0.027, 0.2, 0.1273),
            cylinder(12.7, 0.382, 0.0, 0.158, 0.15, 0.612),
            cylinder(4.27, 0.24, 0.0, 0.068, 0.15, 0.5723),
            cylinder(2.0, 0.01, 0.007, 0.018, 0.1, 0.163941),
            cylinder(2.0, -0.0, 0.007, 0.018, 0.1, 0.1157),
            cylinder(0.365, 0.0, 0.0, -0.026, 0.1, 0.0922),
        ],
        gravity: Vector3::new(0.0, 0.0, -STANDARD_GRAVITY),
        friction: JointVector::zeros(),
        coulomb_friction: JointVector::zeros(),
    }
}
