//! The mass matrix D(q) of eq. 3.14 by the composite-rigid-body algorithm.

use super::model::{Arm, JointMatrix, JointVector};
use super::workspace::Workspace;

impl<const N: usize> Arm<N> {
    /// CRBA on kinematics already in `ws`: `D_ij = S_iᵀ I^c_j S_j` for i ≤ j, where
    /// `I^c_j` is the inertia of links j..=N. In base coordinates composites are sums.
    /// Returns the upper triangle column by column (`columns[j][i] = D_ij`, i ≤ j; the
    /// entries below the diagonal are zero), what the forward-dynamics solve reads.
    #[inline(never)]
    pub(crate) fn crba_upper_columns(&self, ws: &mut Workspace<N>) -> [[f64; N]; N] {
        let mut composite = super::spatial::SpatialInertia::default();
        for j in (0..N).rev() {
            composite = composite + ws.link_inertias[j];
            ws.composite_inertias[j] = composite;
        }
        core::array::from_fn(|j| {
            let force = ws.composite_inertias[j].apply(&ws.joint_motions[j]);
            core::array::from_fn(|i| if i <= j { ws.joint_motions[i].dot(&force) } else { 0.0 })
        })
    }

    /// The symmetric D(q) from kinematics already in `ws`.
    pub(crate) fn crba_pass(&self, ws: &mut Workspace<N>) -> JointMatrix<N> {
        let columns = self.crba_upper_columns(ws);
        JointMatrix::<N>::from_fn(|i, j| if i <= j { columns[j][i] } else { columns[i][j] })
    }

    /// The joint-space inertia ("mass") matrix D(q), symmetric positive definite.
    pub fn mass_matrix(&self, q: &JointVector<N>, ws: &mut Workspace<N>) -> JointMatrix<N> {
        self.update_kinematics::<false>(q, ws);
        self.crba_pass(ws)
    }
}
