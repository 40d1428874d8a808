//! Forward kinematics (eq. 3.1) and the geometric Jacobian (eq. 3.10, 3.11).

use nalgebra::{Isometry3, Matrix3, Rotation3, SMatrix, Translation3, UnitQuaternion, Vector3};

use super::joint::Joint;
use super::model::{Arm, JointKind, JointVector};
use super::spatial::{Motion, SpatialInertia, SymmetricInertia};
use super::workspace::Workspace;

/// `R I Rᵀ` of a symmetric inertia `I` for the rotation with columns `axes`, as its six
/// distinct entries (xx, yy, zz, xy, xz, yz). A principal-axes (diagonal) inertia, the
/// common case, is `Σ_k I_kk r_k r_kᵀ`: 18 products instead of 54.
// Always inlined: as a call it passes the axes and returns the entries through memory,
// which cost a tenth of a forward dynamics evaluation (perf, examples/dynamics_ab.rs).
#[inline(always)]
fn rotate_inertia(axes: &[Vector3<f64>; 3], inertia: &Matrix3<f64>) -> SymmetricInertia {
    let is_diagonal = inertia[(0, 1)] == 0.0 && inertia[(0, 2)] == 0.0 && inertia[(1, 2)] == 0.0;
    // Columns of R I: for a diagonal inertia just the scaled axes.
    let scaled = if is_diagonal {
        [
            axes[0] * inertia[(0, 0)],
            axes[1] * inertia[(1, 1)],
            axes[2] * inertia[(2, 2)],
        ]
    } else {
        let column = |k: usize| axes[0] * inertia[(0, k)] + axes[1] * inertia[(1, k)] + axes[2] * inertia[(2, k)];
        [column(0), column(1), column(2)]
    };
    // (R I Rᵀ)_ab = Σ_k (R I)_ak R_bk.
    let entry = |a: usize, b: usize| scaled[0][a] * axes[0][b] + scaled[1][a] * axes[1][b] + scaled[2][a] * axes[2][b];
    [
        entry(0, 0),
        entry(1, 1),
        entry(2, 2),
        entry(0, 1),
        entry(0, 2),
        entry(1, 2),
    ]
}

impl<const N: usize> Arm<N> {
    /// Computes every joint axis, centre of mass and central inertia in the base frame for
    /// `q`, and with `FRAMES` also stores every frame (what forward kinematics and the
    /// Jacobian read; the dynamics algorithms do not need them).
    #[inline(always)]
    pub(crate) fn update_kinematics<const FRAMES: bool>(&self, q: &JointVector<N>, ws: &mut Workspace<N>) {
        // Columns x, y, z of the rotation of frame i-1 and its origin.
        let (mut x_axis, mut y_axis, mut z_axis) = (Vector3::x(), Vector3::y(), Vector3::z());
        let mut origin = Vector3::zeros();
        for i in 0..N {
            if FRAMES {
                ws.joint_origins[i] = origin;
            }
            match &self.joints[i] {
                Joint::Dh(row) => {
                    ws.joint_motions[i] = match row.kind {
                        // Rotation about z(i-1) through o(i-1): the body point at the base
                        // origin moves with o(i-1) × z(i-1).
                        JointKind::Revolute => Motion::new(z_axis, origin.cross(&z_axis)),
                        JointKind::Prismatic => Motion::new(Vector3::zeros(), z_axis),
                    };
                    let trig = &mut ws.twist_trig[i];
                    if trig.0.to_bits() != row.alpha.to_bits() {
                        let (s, c) = libm::sincos(row.alpha);
                        *trig = (row.alpha, s, c);
                    }
                    let (sin_alpha, cos_alpha) = (trig.1, trig.2);
                    let (theta, d) = row.theta_and_d(q[i]);
                    let (sin_theta, cos_theta) = libm::sincos(theta);
                    // R(0,i) = R(0,i-1) Rz(θ) Rx(α) (eq. 3.1) column by column: Rz(θ) turns x
                    // and y about z, then Rx(α) turns y and z about the new x. 24 products
                    // instead of 27, and the translation R(0,i-1) (a cos θ, a sin θ, d) is
                    // simply a x(i) + d z(i-1).
                    let turned_x = x_axis * cos_theta + y_axis * sin_theta;
                    let turned_y = y_axis * cos_theta - x_axis * sin_theta;
                    origin += turned_x * row.a + z_axis * d;
                    x_axis = turned_x;
                    y_axis = turned_y * cos_alpha + z_axis * sin_alpha;
                    z_axis = z_axis * cos_alpha - turned_y * sin_alpha;
                }
                Joint::Placed(joint) => {
                    // The frame after the placement, in the base frame.
                    let placement = &joint.placement;
                    let in_base = |v: &Vector3<f64>| x_axis * v.x + y_axis * v.y + z_axis * v.z;
                    let joint_origin = origin + in_base(&placement.translation);
                    let placed = [
                        in_base(&placement.rotation.column(0).into_owned()),
                        in_base(&placement.rotation.column(1).into_owned()),
                        in_base(&placement.rotation.column(2).into_owned()),
                    ];
                    let axis = placed[0] * joint.axis.x + placed[1] * joint.axis.y + placed[2] * joint.axis.z;
                    match joint.kind {
                        JointKind::Revolute => {
                            ws.joint_motions[i] = Motion::new(axis, joint_origin.cross(&axis));
                            // Rodrigues: v' = v cos q + (u × v) sin q + u (u · v)(1 − cos q).
                            let (sin_q, cos_q) = libm::sincos(q[i]);
                            let turn = |v: &Vector3<f64>| {
                                v * cos_q + axis.cross(v) * sin_q + axis * (axis.dot(v) * (1.0 - cos_q))
                            };
                            x_axis = turn(&placed[0]);
                            y_axis = turn(&placed[1]);
                            z_axis = turn(&placed[2]);
                            origin = joint_origin;
                        }
                        JointKind::Prismatic => {
                            ws.joint_motions[i] = Motion::new(Vector3::zeros(), axis);
                            [x_axis, y_axis, z_axis] = placed;
                            origin = joint_origin + axis * q[i];
                        }
                    }
                }
            }
            if FRAMES {
                ws.frame_rotations[i] = Matrix3::from_columns(&[x_axis, y_axis, z_axis]);
                ws.frame_origins[i] = origin;
            }

            let link = &self.links[i];
            let com = &link.center_of_mass;
            let center = origin + x_axis * com.x + y_axis * com.y + z_axis * com.z;
            ws.link_centers[i] = center;
            ws.central_inertias[i] = rotate_inertia(&[x_axis, y_axis, z_axis], &link.inertia);
        }
    }

    /// Link i's spatial inertia about the base origin, from kinematics already in `ws`.
    #[inline(always)]
    pub(crate) fn link_inertia(&self, ws: &Workspace<N>, i: usize) -> SpatialInertia {
        SpatialInertia::from_central(self.links[i].mass, &ws.link_centers[i], &ws.central_inertias[i])
    }

    /// Forward kinematics: fills the workspace with every frame (read them with
    /// [`Workspace::frame_rotation`] and [`Workspace::frame_origin`]) and returns the
    /// end-effector pose `T(0, N) = T(0,1) · … · T(N-1, N)`.
    pub fn forward_kinematics(&self, q: &JointVector<N>, ws: &mut Workspace<N>) -> Isometry3<f64> {
        self.update_kinematics::<true>(q, ws);
        Self::end_effector_from(ws)
    }

    /// The end-effector pose (frame N in the base frame).
    pub fn end_effector_pose(&self, q: &JointVector<N>, ws: &mut Workspace<N>) -> Isometry3<f64> {
        self.forward_kinematics(q, ws)
    }

    fn end_effector_from(ws: &Workspace<N>) -> Isometry3<f64> {
        let rotation = Rotation3::from_matrix_unchecked(ws.frame_rotation(N));
        Isometry3::from_parts(
            Translation3::from(ws.frame_origin(N)),
            UnitQuaternion::from_rotation_matrix(&rotation),
        )
    }

    /// The geometric Jacobian of the end-effector origin in the base frame, rows
    /// `[v; ω]`: column i is `[z(i-1) × (o(N) − o(i-1)); z(i-1)]` for a revolute joint
    /// (eq. 3.10) and `[z(i-1); 0]` for a prismatic one (eq. 3.11), with z(i-1) and
    /// o(i-1) the joint's axis and a point on it (for a placed joint: its axis and the
    /// origin of the frame after its placement).
    pub fn jacobian(&self, q: &JointVector<N>, ws: &mut Workspace<N>) -> SMatrix<f64, 6, N> {
        self.update_kinematics::<true>(q, ws);
        let end = ws.frame_origin(N);
        let mut jacobian = SMatrix::<f64, 6, N>::zeros();
        for i in 0..N {
            // The joint's axis through its origin, both in the base frame: z(i-1) and
            // o(i-1) for a DH row.
            let motion = &ws.joint_motions[i];
            let (linear, angular) = match self.joints[i].kind() {
                JointKind::Revolute => (motion.angular.cross(&(end - ws.joint_origins[i])), motion.angular),
                JointKind::Prismatic => (motion.linear, Vector3::zeros()),
            };
            jacobian.fixed_view_mut::<3, 1>(0, i).copy_from(&linear);
            jacobian.fixed_view_mut::<3, 1>(3, i).copy_from(&angular);
        }
        jacobian
    }
}
