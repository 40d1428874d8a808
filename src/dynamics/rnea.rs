//! Inverse dynamics by the recursive Newton–Euler algorithm (Featherstone's RNEA, in base
//! coordinates): τ = D(q) q̈ + C(q, q̇) q̇ + F q̇ + g(q), eq. 4.1.

use nalgebra::Vector3;

use super::model::{Arm, JointMatrix, JointVector};
use super::spatial::{Force, Motion, SymmetricInertia, symmetric_times};
use super::workspace::Workspace;

/// The force a link needs for its motion, about the base origin: Newton's and Euler's
/// equations at the centre of mass `center` (F = m a_c, n_c = I_c ω̇ + ω × I_c ω), moved to
/// the origin (n_O = n_c + c × F). Equal to `I_O a + v ×f I_O v` of the spatial form, with
/// 51 products instead of 66. `velocity` and `acceleration` are spatial, so the centre's
/// velocity is v_c = v_O + ω × c and its (classical) acceleration a_c = a_O + ω̇ × c + ω × v_c.
#[inline(always)]
fn newton_euler(
    mass: f64,
    center: &Vector3<f64>,
    central_inertia: &SymmetricInertia,
    velocity: &Motion,
    acceleration: &Motion,
) -> Force {
    let (omega, omega_dot) = (&velocity.angular, &acceleration.angular);
    let center_velocity = velocity.linear + omega.cross(center);
    let center_acceleration = acceleration.linear + omega_dot.cross(center) + omega.cross(&center_velocity);
    let force = center_acceleration * mass;
    let central_moment =
        symmetric_times(central_inertia, omega_dot) + omega.cross(&symmetric_times(central_inertia, omega));
    Force {
        angular: central_moment + center.cross(&force),
        linear: force,
    }
}

impl<const N: usize> Arm<N> {
    /// One RNEA sweep on kinematics already in `ws`. `with_gravity` adds g(q) by giving
    /// the base a fictitious upward acceleration −g; friction is not included. `qdd: None`
    /// stands for q̈ = 0 (the bias n(q, q̇) that forward dynamics needs) without its products.
    #[inline(always)]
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
            // S_i ×m S_i = 0 that is v_(i-1) ×m S_i q̇_i (zero for the first link).
            if i > 0 {
                acceleration = acceleration + velocity.cross_motion(&joint_velocity);
            }
            velocity = velocity + joint_velocity;
            if let Some(qdd) = qdd {
                acceleration = acceleration + joint_motion * qdd[i];
            }
            ws.forces[i] = newton_euler(
                self.links[i].mass,
                &ws.link_centers[i],
                &ws.central_inertias[i],
                &velocity,
                &acceleration,
            );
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
        inverse_dynamics_for_cpu(self, q, qd, qdd, ws)
    }

    /// n(q, q̇) on kinematics already in `ws`: the bias RNEA pass plus friction.
    #[inline(always)]
    pub(crate) fn nonlinear_effects_pass(&self, qd: &JointVector<N>, ws: &mut Workspace<N>) -> JointVector<N> {
        self.rnea_pass(qd, None, true, ws) + self.friction_effort(qd)
    }

    /// n(q, q̇) = C(q, q̇) q̇ + F q̇ + g(q) of eq. 4.1.
    pub fn nonlinear_effects(&self, q: &JointVector<N>, qd: &JointVector<N>, ws: &mut Workspace<N>) -> JointVector<N> {
        nonlinear_effects_for_cpu(self, q, qd, ws)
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
    ) -> (JointMatrix<N>, JointVector<N>) {
        mass_matrix_and_nonlinear_effects_for_cpu(self, q, qd, ws)
    }
}

compiled_for_each_cpu! {
    fn inverse_dynamics_for_cpu<const N: usize>(
        arm: &Arm<N>,
        q: &JointVector<N>,
        qd: &JointVector<N>,
        qdd: &JointVector<N>,
        ws: &mut Workspace<N>,
    ) -> JointVector<N> {
        arm.update_kinematics::<false>(q, ws);
        arm.rnea_pass(qd, Some(qdd), true, ws) + arm.friction_effort(qd)
    }
}

compiled_for_each_cpu! {
    fn nonlinear_effects_for_cpu<const N: usize>(
        arm: &Arm<N>,
        q: &JointVector<N>,
        qd: &JointVector<N>,
        ws: &mut Workspace<N>,
    ) -> JointVector<N> {
        arm.update_kinematics::<false>(q, ws);
        arm.nonlinear_effects_pass(qd, ws)
    }
}

compiled_for_each_cpu! {
    fn mass_matrix_and_nonlinear_effects_for_cpu<const N: usize>(
        arm: &Arm<N>,
        q: &JointVector<N>,
        qd: &JointVector<N>,
        ws: &mut Workspace<N>,
    ) -> (JointMatrix<N>, JointVector<N>) {
        arm.update_kinematics::<false>(q, ws);
        let bias = arm.nonlinear_effects_pass(qd, ws);
        (arm.crba_pass(ws), bias)
    }
}

#[cfg(test)]
mod tests {
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64;

    use super::*;
    use crate::dynamics::spatial::SpatialInertia;

    /// The centre-of-mass Newton–Euler form equals the spatial form `I_O a + v ×f I_O v`
    /// it replaced in the RNEA, on random bodies and motions.
    #[test]
    fn newton_euler_equals_the_spatial_form() {
        let mut rng = Pcg64::seed_from_u64(3);
        let mut vector = |scale: f64| Vector3::from_fn(|_, _| rng.random_range(-scale..scale));
        let mut worst: f64 = 0.0;
        for _ in 0..1000 {
            let mass = vector(1.0).x.abs() * 20.0 + 0.1;
            let center = vector(2.0);
            // A symmetric inertia about the centre: principal moments along random axes.
            let (diagonal, off_diagonal) = (vector(1.0).abs() + Vector3::repeat(0.01), vector(0.005));
            let central: SymmetricInertia = [
                diagonal.x,
                diagonal.y,
                diagonal.z,
                off_diagonal.x,
                off_diagonal.y,
                off_diagonal.z,
            ];
            let velocity = Motion::new(vector(5.0), vector(5.0));
            let acceleration = Motion::new(vector(50.0), vector(50.0));
            let ours = newton_euler(mass, &center, &central, &velocity, &acceleration);
            let inertia = SpatialInertia::from_central(mass, &center, &central);
            let spatial = inertia.apply(&acceleration) + velocity.cross_force(&inertia.apply(&velocity));
            let scale = spatial.angular.amax().max(spatial.linear.amax());
            let difference = (ours.angular - spatial.angular)
                .amax()
                .max((ours.linear - spatial.linear).amax());
            worst = worst.max(difference / scale);
        }
        println!("largest relative difference to the spatial form: {worst:.1e}");
        assert!(worst < 1e-12, "{worst:e}");
    }
}
