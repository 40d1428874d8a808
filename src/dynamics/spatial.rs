//! Spatial (6-D) vectors in Plücker coordinates about the base origin, after Featherstone,
//! "Rigid Body Dynamics Algorithms" (2008), chapter 2.
//!
//! Every quantity is expressed in the base frame and referred to its origin, so bodies'
//! inertias add without transforms: that keeps the composite-rigid-body algorithm and the
//! recursive Newton–Euler algorithm short, branch-free and allocation-free.

use std::ops::{Add, AddAssign, Mul, Sub};

use nalgebra::{Matrix3, Vector3};

/// A motion vector: angular velocity ω and the velocity of the body point that coincides
/// with the base origin.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Motion {
    pub angular: Vector3<f64>,
    pub linear: Vector3<f64>,
}

/// A force vector: moment about the base origin and force.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Force {
    pub angular: Vector3<f64>,
    pub linear: Vector3<f64>,
}

impl Motion {
    pub const fn new(angular: Vector3<f64>, linear: Vector3<f64>) -> Self {
        Self { angular, linear }
    }

    pub fn zero() -> Self {
        Self::default()
    }

    /// `self ×m other`: the rate of change of `other` carried along by a body moving
    /// with `self`.
    #[inline]
    pub fn cross_motion(&self, other: &Motion) -> Motion {
        Motion {
            angular: self.angular.cross(&other.angular),
            linear: self.angular.cross(&other.linear) + self.linear.cross(&other.angular),
        }
    }

    /// `self ×f force`.
    #[inline]
    pub fn cross_force(&self, force: &Force) -> Force {
        Force {
            angular: self.angular.cross(&force.angular) + self.linear.cross(&force.linear),
            linear: self.angular.cross(&force.linear),
        }
    }

    /// The power pairing `selfᵀ force`.
    #[inline]
    pub fn dot(&self, force: &Force) -> f64 {
        self.angular.dot(&force.angular) + self.linear.dot(&force.linear)
    }

    /// Velocity of the body point at `point`.
    #[inline]
    pub fn velocity_at(&self, point: &Vector3<f64>) -> Vector3<f64> {
        self.linear + self.angular.cross(point)
    }
}

impl Add for Motion {
    type Output = Motion;
    #[inline]
    fn add(self, rhs: Motion) -> Motion {
        Motion {
            angular: self.angular + rhs.angular,
            linear: self.linear + rhs.linear,
        }
    }
}

impl Sub for Motion {
    type Output = Motion;
    #[inline]
    fn sub(self, rhs: Motion) -> Motion {
        Motion {
            angular: self.angular - rhs.angular,
            linear: self.linear - rhs.linear,
        }
    }
}

impl Mul<f64> for Motion {
    type Output = Motion;
    #[inline]
    fn mul(self, rhs: f64) -> Motion {
        Motion {
            angular: self.angular * rhs,
            linear: self.linear * rhs,
        }
    }
}

impl Add for Force {
    type Output = Force;
    #[inline]
    fn add(self, rhs: Force) -> Force {
        Force {
            angular: self.angular + rhs.angular,
            linear: self.linear + rhs.linear,
        }
    }
}

impl AddAssign for Force {
    #[inline]
    fn add_assign(&mut self, rhs: Force) {
        self.angular += rhs.angular;
        self.linear += rhs.linear;
    }
}

/// The six distinct entries (xx, yy, zz, xy, xz, yz) of a symmetric 3×3 inertia.
pub type SymmetricInertia = [f64; 6];

/// `I w` for a symmetric inertia given by its six entries.
#[inline(always)]
pub fn symmetric_times(inertia: &SymmetricInertia, w: &Vector3<f64>) -> Vector3<f64> {
    let [xx, yy, zz, xy, xz, yz] = *inertia;
    Vector3::new(
        xx * w.x + xy * w.y + xz * w.z,
        xy * w.x + yy * w.y + yz * w.z,
        xz * w.x + yz * w.y + zz * w.z,
    )
}

/// A rigid body's spatial inertia about the base origin: mass m, first moment h = m c and
/// rotational inertia about the origin `I_O = I_c + m (cᵀc·1 − c cᵀ)`, kept as its six
/// distinct entries (a symmetric matrix: composites add 10 numbers, not 13).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SpatialInertia {
    pub mass: f64,
    pub first_moment: Vector3<f64>,
    pub rotational: SymmetricInertia,
}

impl SpatialInertia {
    /// A body of `mass` whose centre of mass is at `center` and whose inertia about the
    /// centre of mass is `inertia_at_center`, all in base coordinates.
    pub fn from_body(mass: f64, center: &Vector3<f64>, inertia_at_center: &Matrix3<f64>) -> Self {
        let i = inertia_at_center;
        Self::from_central(
            mass,
            center,
            &[i[(0, 0)], i[(1, 1)], i[(2, 2)], i[(0, 1)], i[(0, 2)], i[(1, 2)]],
        )
    }

    /// As [`SpatialInertia::from_body`] with the inertia about the centre given by its six
    /// entries: the parallel-axis theorem `I_O = I_c + m (cᵀc·1 − c cᵀ)` with h = m c, so
    /// that e.g. `m (c_y² + c_z²) = h_y c_y + h_z c_z` (three products serve the diagonal).
    #[inline(always)]
    pub fn from_central(mass: f64, center: &Vector3<f64>, at_center: &SymmetricInertia) -> Self {
        let h = center * mass;
        let [xx, yy, zz, xy, xz, yz] = *at_center;
        let (cx, cy, cz) = (center.x, center.y, center.z);
        let (hx_cx, hy_cy, hz_cz) = (h.x * cx, h.y * cy, h.z * cz);
        Self {
            mass,
            first_moment: h,
            rotational: [
                xx + hy_cy + hz_cz,
                yy + hx_cx + hz_cz,
                zz + hx_cx + hy_cy,
                xy - h.x * cy,
                xz - h.x * cz,
                yz - h.y * cz,
            ],
        }
    }

    /// The rotational inertia about the origin as a matrix.
    pub fn rotational_matrix(&self) -> Matrix3<f64> {
        let [xx, yy, zz, xy, xz, yz] = self.rotational;
        Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
    }

    /// Momentum `I · motion`.
    #[inline]
    pub fn apply(&self, motion: &Motion) -> Force {
        Force {
            angular: symmetric_times(&self.rotational, &motion.angular) + self.first_moment.cross(&motion.linear),
            linear: motion.linear * self.mass - self.first_moment.cross(&motion.angular),
        }
    }
}

impl Add for SpatialInertia {
    type Output = SpatialInertia;
    #[inline]
    fn add(self, rhs: SpatialInertia) -> SpatialInertia {
        let (a, b) = (self.rotational, rhs.rotational);
        SpatialInertia {
            mass: self.mass + rhs.mass,
            first_moment: self.first_moment + rhs.first_moment,
            rotational: [
                a[0] + b[0],
                a[1] + b[1],
                a[2] + b[2],
                a[3] + b[3],
                a[4] + b[4],
                a[5] + b[5],
            ],
        }
    }
}
