//! Preallocated scratch space of the dynamics algorithms.

use nalgebra::{Matrix3, Vector3};

use super::spatial::{Force, Motion, SymmetricInertia};

/// Every intermediate value of one evaluation, sized at compile time so that no
/// evaluation allocates. One workspace serves any arm with `N` joints; it holds no
/// result that outlives a call (each public function recomputes the kinematics it needs).
#[derive(Clone, Debug)]
pub struct Workspace<const N: usize> {
    /// Orientation of frames 1..=N in the base frame.
    pub(crate) frame_rotations: [Matrix3<f64>; N],
    /// Origins of frames 1..=N in the base frame.
    pub(crate) frame_origins: [Vector3<f64>; N],
    /// A point on joint i's axis in the base frame (o(i-1) for a DH row), stored with
    /// the frames (the Jacobian reads it).
    pub(crate) joint_origins: [Vector3<f64>; N],
    /// Joint i's motion subspace S_i (for a DH row: axis z(i-1) through o(i-1)), in base coordinates.
    pub(crate) joint_motions: [Motion; N],
    /// Link i's centre of mass in the base frame.
    pub(crate) link_centers: [Vector3<f64>; N],
    /// Link i's inertia about its centre of mass in base axes, as the six distinct entries
    /// (xx, yy, zz, xy, xz, yz): what the Newton–Euler equations of the RNEA use.
    pub(crate) central_inertias: [SymmetricInertia; N],
    /// Net spatial force on link i (RNEA).
    pub(crate) forces: [Force; N],
    /// (α, sin α, cos α) per joint: α is constant for an arm, so its sine and cosine are
    /// recomputed only when the value changes.
    pub(crate) twist_trig: [(f64, f64, f64); N],
}

impl<const N: usize> Workspace<N> {
    pub fn new() -> Self {
        Self {
            frame_rotations: [Matrix3::identity(); N],
            frame_origins: [Vector3::zeros(); N],
            joint_origins: [Vector3::zeros(); N],
            joint_motions: [Motion::zero(); N],
            link_centers: [Vector3::zeros(); N],
            central_inertias: [[0.0; 6]; N],
            forces: [Force::default(); N],
            // NaN never equals a real α, so the first evaluation fills the cache.
            twist_trig: [(f64::NAN, 0.0, 1.0); N],
        }
    }

    /// Orientation of frame `i` (0 = base) after the last [`Arm::forward_kinematics`](super::Arm::forward_kinematics) or
    /// [`Arm::jacobian`](super::Arm::jacobian) (the dynamics algorithms do not update it).
    pub fn frame_rotation(&self, i: usize) -> Matrix3<f64> {
        if i == 0 {
            Matrix3::identity()
        } else {
            self.frame_rotations[i - 1]
        }
    }

    /// Origin of frame `i` (0 = base) after the last [`Arm::forward_kinematics`](super::Arm::forward_kinematics) or
    /// [`Arm::jacobian`](super::Arm::jacobian).
    pub fn frame_origin(&self, i: usize) -> Vector3<f64> {
        if i == 0 {
            Vector3::zeros()
        } else {
            self.frame_origins[i - 1]
        }
    }
}

impl<const N: usize> Default for Workspace<N> {
    fn default() -> Self {
        Self::new()
    }
}
