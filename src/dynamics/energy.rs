//! Kinetic and potential energy (eq. 3.14, 3.15).

use super::model::{Arm, JointVector};
use super::workspace::Workspace;

impl<const N: usize> Arm<N> {
    /// K = ½ q̇ᵀ D(q) q̇, summed link by link as ½ vᵢᵀ Iᵢ vᵢ.
    pub fn kinetic_energy(&self, q: &JointVector<N>, qd: &JointVector<N>, ws: &mut Workspace<N>) -> f64 {
        self.update_kinematics::<false>(q, ws);
        let mut velocity = super::spatial::Motion::zero();
        let mut energy = 0.0;
        for i in 0..N {
            velocity = velocity + ws.joint_motions[i] * qd[i];
            energy += 0.5 * velocity.dot(&self.link_inertia(ws, i).apply(&velocity));
        }
        energy
    }

    /// P = −Σ mᵢ gᵀ c_i (eq. 3.15 with g the gravitational acceleration vector), zero
    /// with every centre of mass at the base origin.
    pub fn potential_energy(&self, q: &JointVector<N>, ws: &mut Workspace<N>) -> f64 {
        self.update_kinematics::<true>(q, ws);
        (0..N)
            .map(|i| -self.links[i].mass * self.gravity.dot(&ws.link_centers[i]))
            .sum()
    }

    /// K + P.
    pub fn total_energy(&self, q: &JointVector<N>, qd: &JointVector<N>, ws: &mut Workspace<N>) -> f64 {
        self.kinetic_energy(q, qd, ws) + self.potential_energy(q, ws)
    }
}
