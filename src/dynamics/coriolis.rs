//! The Coriolis and centrifugal matrix C(q, q̇) of eq. 3.18, chosen so that Ḋ − 2C is
//! skew-symmetric (the property the Lyapunov proofs of chapter 4 rely on).
//!
//! With Jᵢ the spatial Jacobian of link i (columns S_k, k ≤ i), Mᵢ its spatial inertia
//! and Vᵢ = Jᵢ q̇, all in base coordinates, link i contributes
//! `Jᵢᵀ (Mᵢ J̇ᵢ + Bᵢ Jᵢ)` with `Bᵢ = ½(−XᵢᵀMᵢ − MᵢXᵢ + K(MᵢVᵢ))`, `Xᵢ = Vᵢ×m` and
//! `K(n, f) = −[[n×, f×], [f×, 0]]`. Then `Bᵢ Vᵢ = Vᵢ ×f Mᵢ Vᵢ` (so C q̇ is the RNEA's
//! velocity term) and `Ḋ − 2C = Σ (J̇ᵀMJ − JᵀMJ̇) + Jᵀ K J`, a sum of skew matrices.
//! This is an analysis tool; the controllers' hot path uses the RNEA instead.

use nalgebra::{Matrix3, Matrix6, SMatrix, Vector3};

use super::model::{Arm, JointMatrix, JointVector};
use super::spatial::{Motion, SpatialInertia};
use super::workspace::Workspace;

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    v.cross_matrix()
}

fn motion_cross_matrix(motion: &Motion) -> Matrix6<f64> {
    let mut m = Matrix6::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&skew(&motion.angular));
    m.fixed_view_mut::<3, 3>(3, 0).copy_from(&skew(&motion.linear));
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(&skew(&motion.angular));
    m
}

fn inertia_matrix(inertia: &SpatialInertia) -> Matrix6<f64> {
    let h = skew(&inertia.first_moment);
    let mut m = Matrix6::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&inertia.rotational_matrix());
    m.fixed_view_mut::<3, 3>(0, 3).copy_from(&h);
    m.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-h));
    m.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&Matrix3::from_diagonal_element(inertia.mass));
    m
}

fn column(motion: &Motion) -> nalgebra::Vector6<f64> {
    nalgebra::Vector6::new(
        motion.angular.x,
        motion.angular.y,
        motion.angular.z,
        motion.linear.x,
        motion.linear.y,
        motion.linear.z,
    )
}

impl<const N: usize> Arm<N> {
    /// C(q, q̇), with `C q̇ + F q̇ + g = n(q, q̇)` and `Ḋ − 2C` skew-symmetric.
    pub fn coriolis_matrix(&self, q: &JointVector<N>, qd: &JointVector<N>, ws: &mut Workspace<N>) -> JointMatrix<N> {
        self.update_kinematics::<false>(q, ws);
        let mut coriolis = JointMatrix::<N>::zeros();
        let mut jacobian = SMatrix::<f64, 6, N>::zeros();
        let mut jacobian_rate = SMatrix::<f64, 6, N>::zeros();
        let mut velocity = Motion::zero();
        for i in 0..N {
            let joint_motion = ws.joint_motions[i];
            velocity = velocity + joint_motion * qd[i];
            jacobian.set_column(i, &column(&joint_motion));
            jacobian_rate.set_column(i, &column(&velocity.cross_motion(&joint_motion)));
            let link_inertia = self.link_inertia(ws, i);
            let inertia = inertia_matrix(&link_inertia);
            let cross = motion_cross_matrix(&velocity);
            let momentum = link_inertia.apply(&velocity);
            let mut k = Matrix6::zeros();
            k.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-skew(&momentum.angular)));
            k.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-skew(&momentum.linear)));
            k.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-skew(&momentum.linear)));
            let b = (-(cross.transpose() * inertia) - inertia * cross + k) * 0.5;
            coriolis += jacobian.transpose() * (inertia * jacobian_rate + b * jacobian);
        }
        coriolis
    }
}
