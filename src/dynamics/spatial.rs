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

/// A rigid body's spatial inertia about the base origin: mass m, first moment h = m c and
/// rotational inertia about the origin `I_O = I_c + m (cᵀc·1 − c cᵀ)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpatialInertia {
    pub mass: f64,
    pub first_moment: Vector3<f64>,
    pub rotational: Matrix3<f64>,
}

impl Default for SpatialInertia {
    fn default() -> Self {
        Self {
            mass: 0.0,
            first_moment: Vector3::zeros(),
            rotational: Matrix3::zeros(),
        }
    }
}

impl SpatialInertia {
    /// A body of `mass` whose centre of mass is at `center` and whose inertia about the
    /// centre of mass is `inertia_at_center`, all in base coordinates.
    #[inline]
    pub fn from_body(mass: f64, center: &Vector3<f64>, inertia_at_center: &Matrix3<f64>) -> Self {
        let parallel_axis = Matrix3::from_diagonal_element(center.dot(center)) - center * center.transpose();
        Self {
            mass,
            first_moment: center * mass,
            rotational: inertia_at_center + parallel_axis * mass,
        }
    }

    /// Momentum `I · motion`.
    #[inline]
    pub fn apply(&self, motion: &Motion) -> Force {
        Force {
            angular: self.rotational * motion.angular + self.first_moment.cross(&motion.linear),
            linear: motion.linear * self.mass - self.first_moment.cross(&motion.angular),
        }
    }
}

impl Add for SpatialInertia {
    type Output = SpatialInertia;
    #[inline]
    fn add(self, rhs: SpatialInertia) -> SpatialInertia {
        SpatialInertia {
            mass: self.mass + rhs.mass,
            first_moment: self.first_moment + rhs.first_moment,
            rotational: self.rotational + rhs.rotational,
        }
    }
}
