//! The mass matrix D(q) of eq. 3.14 by the composite-rigid-body algorithm.

use super::model::{Arm, JointMatrix, JointVector};
use super::spatial::{Force, SpatialInertia};
use super::workspace::Workspace;

impl<const N: usize> Arm<N> {
    /// CRBA on kinematics already in `ws`: `D_ij = S_iᵀ I^c_j S_j` for i ≤ j, where
    /// `I^c_j` is the inertia of links j..=N. In base coordinates composites are sums, so
    /// each link's inertia about the origin is added as it is formed and never stored.
    /// Returns the upper triangle column by column (`columns[j][i] = D_ij`, i ≤ j; the
    /// entries below the diagonal are zero), what the forward-dynamics solve reads.
    #[inline(always)]
    pub(crate) fn crba_upper_columns(&self, ws: &Workspace<N>) -> [[f64; N]; N] {
        // composite_forces[j] = I^c_j S_j.
        let mut composite_forces = [Force::default(); N];
        let mut composite = SpatialInertia::default();
        for j in (0..N).rev() {
            composite = composite + self.link_inertia(ws, j);
            composite_forces[j] = composite.apply(&ws.joint_motions[j]);
        }
        // Plain loops, not `array::from_fn`: that is a function of its own, which the
        // AVX2 build of forward dynamics would call in its baseline form.
        let mut columns = [[0.0; N]; N];
        for (j, (column, force)) in columns.iter_mut().zip(&composite_forces).enumerate() {
            for (entry, joint_motion) in column.iter_mut().zip(&ws.joint_motions).take(j + 1) {
                *entry = joint_motion.dot(force);
            }
        }
        columns
    }

    /// The symmetric D(q) from kinematics already in `ws`.
    #[inline(always)]
    pub(crate) fn crba_pass(&self, ws: &Workspace<N>) -> JointMatrix<N> {
        let columns = self.crba_upper_columns(ws);
        JointMatrix::<N>::from_fn(|i, j| if i <= j { columns[j][i] } else { columns[i][j] })
    }

    /// The joint-space inertia ("mass") matrix D(q), symmetric positive definite.
    pub fn mass_matrix(&self, q: &JointVector<N>, ws: &mut Workspace<N>) -> JointMatrix<N> {
        mass_matrix_for_cpu(self, q, ws)
    }
}

compiled_for_each_cpu! {
    fn mass_matrix_for_cpu<const N: usize>(arm: &Arm<N>, q: &JointVector<N>, ws: &mut Workspace<N>) -> JointMatrix<N> {
        arm.update_kinematics::<false>(q, ws);
        arm.crba_pass(ws)
    }
}
