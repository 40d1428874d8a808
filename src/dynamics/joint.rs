//! General joint geometry: a fixed placement followed by a motion about, or along, a unit
//! axis (the form URDF uses), with standard DH rows (eq. 3.1) as the thesis arms' form.

use nalgebra::{Matrix3, Rotation3, Vector3};

use super::model::{DhRow, JointKind};

/// A rigid transform: where a child frame sits in its parent, `p_parent = R p_child + t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Rotation of the child frame in the parent frame (its columns are the child's axes).
    pub rotation: Matrix3<f64>,
    /// Origin of the child frame in the parent frame, m.
    pub translation: Vector3<f64>,
}

impl Placement {
    /// The identity placement.
    pub fn identity() -> Self {
        Self {
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
        }
    }

    /// URDF's `<origin xyz rpy>`: rotation `Rz(yaw) Ry(pitch) Rx(roll)` (fixed axes x, y, z).
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Self {
        Self {
            rotation: *Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).matrix(),
            translation: Vector3::from(xyz),
        }
    }

    /// `self · other`: `other` expressed in the parent frame of `self`.
    pub fn then(&self, other: &Placement) -> Placement {
        Placement {
            rotation: self.rotation * other.rotation,
            translation: self.translation + self.rotation * other.translation,
        }
    }

    /// True when the rotation is orthonormal with determinant +1 (to 1e-9) and every
    /// entry is finite.
    pub fn is_rigid(&self) -> bool {
        let finite = self
            .rotation
            .iter()
            .chain(self.translation.iter())
            .all(|v| v.is_finite());
        finite
            && (self.rotation.transpose() * self.rotation - Matrix3::identity())
                .abs()
                .max()
                < 1e-9
            && (self.rotation.determinant() - 1.0).abs() < 1e-9
    }
}

/// A joint in placement form: the child frame is `parent · placement · motion(q)`, where
/// the motion is a rotation by q about `axis` (revolute) or a translation by q along it
/// (prismatic), `axis` being a unit vector in the frame after the placement (URDF's
/// `<joint>` with `<origin>` and `<axis>`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlacedJoint {
    pub kind: JointKind,
    pub placement: Placement,
    /// Unit axis in the frame after the placement (equal to the child frame's, since the
    /// motion leaves its own axis fixed).
    pub axis: Vector3<f64>,
}

impl PlacedJoint {
    /// A joint moving about or along `axis`, normalised here. `None` when the axis has no
    /// direction (zero, tiny or non-finite length).
    pub fn new(kind: JointKind, placement: Placement, axis: Vector3<f64>) -> Option<Self> {
        let length = axis.norm();
        if !(length.is_finite() && length > 1e-12) {
            return None;
        }
        Some(Self {
            kind,
            placement,
            axis: axis / length,
        })
    }
}

/// The geometry of one joint and of the frame of the link it moves.
///
/// Both forms are the same thing, a fixed transform and a one-parameter motion; they differ
/// in the order. A DH row moves first, about z of the previous link frame, then applies
/// the fixed `Tz(d) Tx(a) Rx(α)` (eq. 3.1); a placed joint applies its fixed placement
/// first, then moves. The thesis arms keep their DH rows, so their kinematics run exactly
/// the operations they always did (the results stay bit-identical); a URDF or an arm file
/// with placement rows gives placed joints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Joint {
    Dh(DhRow),
    Placed(PlacedJoint),
}

impl Joint {
    /// Revolute or prismatic.
    pub fn kind(&self) -> JointKind {
        match self {
            Joint::Dh(row) => row.kind,
            Joint::Placed(joint) => joint.kind,
        }
    }

    /// True when every number of the geometry is finite (and a placement is rigid, an axis
    /// of unit length).
    pub fn is_valid(&self) -> bool {
        match self {
            Joint::Dh(row) => [row.theta, row.d, row.a, row.alpha].iter().all(|v| v.is_finite()),
            Joint::Placed(joint) => joint.placement.is_rigid() && (joint.axis.norm() - 1.0).abs() < 1e-9,
        }
    }

    /// The transform from the previous link frame to this joint's link frame at `q`.
    pub fn transform(&self, q: f64) -> Placement {
        match self {
            Joint::Dh(row) => {
                let (theta, d) = row.theta_and_d(q);
                let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), theta);
                let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), row.alpha);
                Placement {
                    rotation: *(rz * rx).matrix(),
                    translation: Vector3::new(row.a * theta.cos(), row.a * theta.sin(), d),
                }
            }
            Joint::Placed(joint) => {
                let motion = match joint.kind {
                    JointKind::Revolute => Placement {
                        rotation: *Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(joint.axis), q).matrix(),
                        translation: Vector3::zeros(),
                    },
                    JointKind::Prismatic => Placement {
                        rotation: Matrix3::identity(),
                        translation: joint.axis * q,
                    },
                };
                joint.placement.then(&motion)
            }
        }
    }
}

impl From<DhRow> for Joint {
    fn from(row: DhRow) -> Self {
        Joint::Dh(row)
    }
}

impl From<PlacedJoint> for Joint {
    fn from(joint: PlacedJoint) -> Self {
        Joint::Placed(joint)
    }
}

impl<const N: usize> super::model::Arm<N> {
    /// The same arm with every DH row rewritten as a placed joint, the form a URDF gives:
    /// row i becomes the placement `Tx(a(i-1)) Rx(α(i-1)) Tz(d_i) Rz(θ_i)` (the previous
    /// row's fixed part, then this row's constant part) and a motion about (along) z; link
    /// i's centre and inertia are re-expressed in the frame after that motion, which is
    /// DH frame i moved back by `Tx(a_i) Rx(α_i)`. The dynamics are the same up to rounding;
    /// frame N (the end effector) becomes that frame of the last joint. Placed joints are
    /// kept as they are.
    pub fn to_placed(&self) -> Self {
        let mut arm = self.clone();
        // The fixed part left over from the previous row, in the frame of its motion.
        let mut carried = Placement::identity();
        for i in 0..N {
            let Joint::Dh(row) = self.joints[i] else {
                carried = Placement::identity();
                continue;
            };
            let z_part = Placement {
                rotation: *Rotation3::from_axis_angle(&Vector3::z_axis(), row.theta).matrix(),
                translation: Vector3::new(0.0, 0.0, row.d),
            };
            arm.joints[i] = Joint::Placed(PlacedJoint {
                kind: row.kind,
                placement: carried.then(&z_part),
                axis: Vector3::z(),
            });
            // DH frame i in the frame after joint i's motion.
            let fixed = Placement {
                rotation: *Rotation3::from_axis_angle(&Vector3::x_axis(), row.alpha).matrix(),
                translation: Vector3::new(row.a, 0.0, 0.0),
            };
            let link = &mut arm.links[i];
            link.center_of_mass = fixed.translation + fixed.rotation * link.center_of_mass;
            link.inertia = fixed.rotation * link.inertia * fixed.rotation.transpose();
            carried = fixed;
        }
        arm
    }
}
