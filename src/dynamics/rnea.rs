//! Inverse dynamics by the recursive Newton–Euler algorithm (Featherstone's RNEA, in base
//! coordinates): τ = D(q) q̈ + C(q, q̇) q̇ + F q̇ + g(q), eq. 4.1.

use super::model::{Arm, JointVector};
use super::spatial::{Force, Motion};
use super::workspace::Workspace;

impl<const N: usize> Arm<N> {
    /// One RNEA sweep on kinematics already in `ws`. `with_gravity` adds g(q) by giving
    /// the base a fictitious upward acceleration −g; friction is not included. `qdd: None`
    /// stands for q̈ = 0 (the bias n(q, q̇) that forward dynamics needs) without its products.
    #[inline(never)]
    pub(crate) fn rnea_pass(
        &self,
        qd: &JointVector<N>,
        qdd: Option<&JointVector<N>>,
        with_gravity: bool,
        ws: &mut Workspace<N>,
    ) -> JointVector<N> {
        let mut velocity = Motion::zero();
        let mut acceleration = if with_gravity {
            Motion::new(Default::default(), -self.gravity)
        } else {
            Motion::zero()
        };
        for i in 0..N {
            let joint_motion = ws.joint_motions[i];
            let joint_velocity = joint_motion * qd[i];
            // S_i is fixed in link i-1, so d/dt (S_i q̇_i) = v_i ×m S_i q̇_i, and since
            // S_i ×m S_i = 0 that is v_(i-1) ×m S_i q̇_i.
            acceleration = acceleration + velocity.cross_motion(&joint_velocity);
            velocity = velocity + joint_velocity;
            if let Some(qdd) = qdd {
                acceleration = acceleration + joint_motion * qdd[i];
            }
            let inertia = &ws.link_inertias[i];
            let momentum = inertia.apply(&velocity);
            ws.forces[i] = inertia.apply(&acceleration) + velocity.cross_force(&momentum);
        }
        let mut tau = JointVector::<N>::zeros();
        let mut transmitted = Force::default();
        for i in (0..N).rev() {
            transmitted += ws.forces[i];
            tau[i] = ws.joint_motions[i].dot(&transmitted);
        }
        tau
    }

    /// Inverse dynamics: the joint efforts τ that produce `qdd` at (`q`, `qd`), friction
    /// included (eq. 4.1).
    pub fn inverse_dynamics(
        &self,
        q: &JointVector<N>,
        qd: &JointVector<N>,
        qdd: &JointVector<N>,
        ws: &mut Workspace<N>,
    ) -> JointVector<N> {
        self.update_kinematics::<false>(q, ws);
        self.rnea_pass(qd, Some(qdd), true, ws) + self.friction.component_mul(qd)
    }

    /// n(q, q̇) = C(q, q̇) q̇ + F q̇ + g(q) of eq. 4.1.
    pub fn nonlinear_effects(&self, q: &JointVector<N>, qd: &JointVector<N>, ws: &mut Workspace<N>) -> JointVector<N> {
        self.update_kinematics::<false>(q, ws);
        self.rnea_pass(qd, None, true, ws) + self.friction.component_mul(qd)
    }

    /// The gravity torque g(q).
    pub fn gravity_torque(&self, q: &JointVector<N>, ws: &mut Workspace<N>) -> JointVector<N> {
        self.update_kinematics::<false>(q, ws);
        self.rnea_pass(&JointVector::zeros(), None, true, ws)
    }

    /// Both D(q) and n(q, q̇) from one kinematics pass: what computed-torque controllers
    /// need every step.
    pub fn mass_matrix_and_nonlinear_effects(
        &self,
        q: &JointVector<N>,
        qd: &JointVector<N>,
        ws: &mut Workspace<N>,
    ) -> (super::JointMatrix<N>, JointVector<N>) {
        self.update_kinematics::<false>(q, ws);
        let bias = self.rnea_pass(qd, None, true, ws) + self.friction.component_mul(qd);
        (self.crba_pass(ws), bias)
    }
}
