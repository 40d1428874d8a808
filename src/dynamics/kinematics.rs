//! Forward kinematics (eq. 3.1) and the geometric Jacobian (eq. 3.10, 3.11).

use nalgebra::{Isometry3, Matrix3, Rotation3, SMatrix, Translation3, UnitQuaternion, Vector3};

use super::model::{Arm, JointKind, JointVector};
use super::spatial::{Motion, SpatialInertia};
use super::workspace::Workspace;

/// The homogeneous transform of one DH row, eq. 3.1, as (rotation, translation).
#[inline]
pub(crate) fn dh_transform(theta: f64, d: f64, a: f64, sin_alpha: f64, cos_alpha: f64) -> (Matrix3<f64>, Vector3<f64>) {
    let (sin_theta, cos_theta) = theta.sin_cos();
    let rotation = Matrix3::new(
        cos_theta,
        -sin_theta * cos_alpha,
        sin_theta * sin_alpha,
        sin_theta,
        cos_theta * cos_alpha,
        -cos_theta * sin_alpha,
        0.0,
        sin_alpha,
        cos_alpha,
    );
    (rotation, Vector3::new(a * cos_theta, a * sin_theta, d))
}

impl<const N: usize> Arm<N> {
    /// Computes every frame, joint axis and link inertia in the base frame for `q`.
    pub(crate) fn update_kinematics(&self, q: &JointVector<N>, ws: &mut Workspace<N>) {
        let mut rotation = Matrix3::identity();
        let mut origin = Vector3::zeros();
        for i in 0..N {
            let row = &self.joints[i];
            let axis = rotation.column(2).into_owned();
            ws.joint_motions[i] = match row.kind {
                // Rotation about z(i-1) through o(i-1): the body point at the base origin
                // moves with o(i-1) × z(i-1).
                JointKind::Revolute => Motion::new(axis, origin.cross(&axis)),
                JointKind::Prismatic => Motion::new(Vector3::zeros(), axis),
            };
            let trig = &mut ws.twist_trig[i];
            if trig.0.to_bits() != row.alpha.to_bits() {
                let (s, c) = row.alpha.sin_cos();
                *trig = (row.alpha, s, c);
            }
            let (theta, d) = row.theta_and_d(q[i]);
            let (local_rotation, local_translation) = dh_transform(theta, d, row.a, trig.1, trig.2);
            origin += rotation * local_translation;
            rotation *= local_rotation;
            ws.frame_rotations[i] = rotation;
            ws.frame_origins[i] = origin;

            let link = &self.links[i];
            let center = origin + rotation * link.center_of_mass;
            let inertia_at_center = rotation * link.inertia * rotation.transpose();
            ws.link_centers[i] = center;
            ws.link_inertias[i] = SpatialInertia::from_body(link.mass, &center, &inertia_at_center);
        }
    }

    /// Forward kinematics: fills the workspace with every frame (read them with
    /// [`Workspace::frame_rotation`] and [`Workspace::frame_origin`]) and returns the
    /// end-effector pose `T(0, N) = T(0,1) · … · T(N-1, N)`.
    pub fn forward_kinematics(&self, q: &JointVector<N>, ws: &mut Workspace<N>) -> Isometry3<f64> {
        self.update_kinematics(q, ws);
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
    /// (eq. 3.10) and `[z(i-1); 0]` for a prismatic one (eq. 3.11).
    pub fn jacobian(&self, q: &JointVector<N>, ws: &mut Workspace<N>) -> SMatrix<f64, 6, N> {
        self.update_kinematics(q, ws);
        let end = ws.frame_origin(N);
        let mut jacobian = SMatrix::<f64, 6, N>::zeros();
        for i in 0..N {
            let axis = ws.frame_rotation(i).column(2).into_owned();
            let (linear, angular) = match self.joints[i].kind {
                JointKind::Revolute => (axis.cross(&(end - ws.frame_origin(i))), axis),
                JointKind::Prismatic => (axis, Vector3::zeros()),
            };
            jacobian.fixed_view_mut::<3, 1>(0, i).copy_from(&linear);
            jacobian.fixed_view_mut::<3, 1>(3, i).copy_from(&angular);
        }
        jacobian
    }
}
