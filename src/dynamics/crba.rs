//! The mass matrix D(q) of eq. 3.14 by the composite-rigid-body algorithm.

use super::model::{Arm, JointMatrix, JointVector};
use super::workspace::Workspace;

impl<const N: usize> Arm<N> {
    /// CRBA on kinematics already in `ws`: `D_ij = S_iᵀ I^c_j S_j` for i ≤ j, where
    /// `I^c_j` is the inertia of links j..=N. In base coordinates composites are sums.
    pub(crate) fn crba_pass(&self, ws: &mut Workspace<N>) -> JointMatrix<N> {
        let mut composite = super::spatial::SpatialInertia::default();
        for j in (0..N).rev() {
            composite = composite + ws.link_inertias[j];
            ws.composite_inertias[j] = composite;
        }
        let mut mass_matrix = JointMatrix::<N>::zeros();
        for j in 0..N {
            let force = ws.composite_inertias[j].apply(&ws.joint_motions[j]);
            for i in 0..=j {
                let entry = ws.joint_motions[i].dot(&force);
                mass_matrix[(i, j)] = entry;
                mass_matrix[(j, i)] = entry;
            }
        }
        mass_matrix
    }

    /// The joint-space inertia ("mass") matrix D(q), symmetric positive definite.
    pub fn mass_matrix(&self, q: &JointVector<N>, ws: &mut Workspace<N>) -> JointMatrix<N> {
        self.update_kinematics::<false>(q, ws);
        self.crba_pass(ws)
    }
}
