//! Reference trajectories: per joint `offset + amplitude·cos(ω t + φ)`, with exact first
//! and second derivatives (SPEC.md §3, thesis §5.1.2, §5.2.2, §5.3.2).

use nalgebra::SVector;
use std::f64::consts::PI;

/// Desired joint position, velocity and acceleration at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reference<const N: usize> {
    pub q: SVector<f64, N>,
    pub qd: SVector<f64, N>,
    pub qdd: SVector<f64, N>,
}

/// Anything that yields a twice-differentiable reference `q_ref(t)`.
pub trait Trajectory<const N: usize> {
    fn sample(&self, t: f64) -> Reference<N>;
}

/// One sinusoid per joint: `q_i(t) = offset_i + amplitude_i · cos(omega_i · t + phase_i)`.
///
/// Units: amplitude and offset in the joint's unit (rad, or m for a prismatic joint),
/// omega in rad/s, phase in rad.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointSinusoids<const N: usize> {
    pub amplitude: SVector<f64, N>,
    pub omega: SVector<f64, N>,
    pub phase: SVector<f64, N>,
    pub offset: SVector<f64, N>,
}

impl<const N: usize> JointSinusoids<N> {
    /// Zero-offset sinusoids from `(amplitude, omega, phase)` per joint.
    pub fn from_terms(terms: [(f64, f64, f64); N]) -> Self {
        Self {
            amplitude: SVector::from_fn(|i, _| terms[i].0),
            omega: SVector::from_fn(|i, _| terms[i].1),
            phase: SVector::from_fn(|i, _| terms[i].2),
            offset: SVector::zeros(),
        }
    }
}

impl<const N: usize> Trajectory<N> for JointSinusoids<N> {
    fn sample(&self, t: f64) -> Reference<N> {
        let mut reference = Reference {
            q: SVector::zeros(),
            qd: SVector::zeros(),
            qdd: SVector::zeros(),
        };
        for i in 0..N {
            let (a, w) = (self.amplitude[i], self.omega[i]);
            let (sin, cos) = (w * t + self.phase[i]).sin_cos();
            reference.q[i] = self.offset[i] + a * cos;
            reference.qd[i] = -a * w * sin;
            reference.qdd[i] = -a * w * w * cos;
        }
        reference
    }
}

/// RR planar arm, thesis §5.1.2: `π/4 cos(t + π/2)`, `π/6 cos(2t + π/4)`.
pub fn rr() -> JointSinusoids<2> {
    JointSinusoids::from_terms([(PI / 4.0, 1.0, PI / 2.0), (PI / 6.0, 2.0, PI / 4.0)])
}

/// SCARA, thesis §5.2.2. Joint 3 is prismatic: its amplitude π/4 is in metres, as printed.
pub fn scara() -> JointSinusoids<4> {
    JointSinusoids::from_terms([
        (PI / 4.0, 1.0, PI / 2.0),
        (PI / 6.0, 2.0, PI / 4.0),
        (PI / 4.0, 1.0, PI / 2.0),
        (PI / 6.0, 2.0, PI / 4.0),
    ])
}

/// UR10, thesis §5.3.2.
pub fn ur10() -> JointSinusoids<6> {
    JointSinusoids::from_terms([
        (PI / 4.0, 1.0, PI / 2.0),
        (PI / 6.0, 2.0, PI / 4.0),
        (PI / 4.0, 2.0, PI / 2.0),
        (PI / 6.0, 2.0, PI / 4.0),
        (PI / 4.0, 2.0, PI / 6.0),
        (PI / 6.0, 2.0, PI / 4.0),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rr_matches_the_thesis_formula() {
        let trajectory = rr();
        for &t in &[0.0, 0.3, 1.7, 9.999] {
            let r = trajectory.sample(t);
            assert_eq!(r.q[0], PI / 4.0 * (t + PI / 2.0).cos());
            assert_eq!(r.q[1], PI / 6.0 * (2.0 * t + PI / 4.0).cos());
        }
    }

    #[test]
    fn derivatives_agree_with_central_differences() {
        let mut trajectory = ur10();
        trajectory.offset[2] = 0.25;
        let h = 1e-5;
        for &t in &[0.0, 0.4, 2.5, 7.0] {
            let (minus, mid, plus) = (
                trajectory.sample(t - h),
                trajectory.sample(t),
                trajectory.sample(t + h),
            );
            let qd_fd = (plus.q - minus.q) / (2.0 * h);
            let qdd_fd = (plus.qd - minus.qd) / (2.0 * h);
            assert!((qd_fd - mid.qd).amax() < 1e-8, "qd at t = {t}");
            assert!((qdd_fd - mid.qdd).amax() < 1e-7, "qdd at t = {t}");
        }
    }

    #[test]
    fn offset_shifts_position_only() {
        let base = scara();
        let mut shifted = base;
        shifted.offset = SVector::from_element(0.5);
        let (a, b) = (base.sample(1.3), shifted.sample(1.3));
        assert_eq!(b.q - a.q, SVector::<f64, 4>::from_element(0.5));
        assert_eq!((a.qd, a.qdd), (b.qd, b.qdd));
    }
}
