//! Reference trajectories: per joint `offset + A cos(ω t + φ)` with exact derivatives,
//! and the thesis' sinusoids of §5.1.2 (RR), §5.2.2 (SCARA) and §5.3.2 (UR10).

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, FRAC_PI_6};

use crate::dynamics::JointVector;

/// `offset + amplitude · cos(omega · t + phase)` for one joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sinusoid {
    /// rad (or m for a prismatic joint).
    pub offset: f64,
    /// rad (or m).
    pub amplitude: f64,
    /// Angular frequency, rad/s.
    pub omega: f64,
    /// Phase, rad.
    pub phase: f64,
}

impl Sinusoid {
    pub const fn new(offset: f64, amplitude: f64, omega: f64, phase: f64) -> Self {
        Self {
            offset,
            amplitude,
            omega,
            phase,
        }
    }

    /// Position, velocity and acceleration at time `t`.
    #[inline]
    pub fn sample(&self, t: f64) -> (f64, f64, f64) {
        let (sin, cos) = libm::sincos(self.omega * t + self.phase);
        (
            self.offset + self.amplitude * cos,
            -self.amplitude * self.omega * sin,
            -self.amplitude * self.omega * self.omega * cos,
        )
    }
}

/// Desired position, velocity and acceleration of every joint at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reference<const N: usize> {
    pub q: JointVector<N>,
    pub qd: JointVector<N>,
    pub qdd: JointVector<N>,
}

impl<const N: usize> Reference<N> {
    /// A constant set point at `q` (regulation).
    pub fn at_rest(q: JointVector<N>) -> Self {
        Self {
            q,
            qd: JointVector::zeros(),
            qdd: JointVector::zeros(),
        }
    }
}

/// One sinusoid per joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trajectory<const N: usize> {
    pub joints: [Sinusoid; N],
}

impl<const N: usize> Trajectory<N> {
    pub const fn new(joints: [Sinusoid; N]) -> Self {
        Self { joints }
    }

    /// The reference at time `t`.
    pub fn sample(&self, t: f64) -> Reference<N> {
        let mut reference = Reference::at_rest(JointVector::zeros());
        for (i, joint) in self.joints.iter().enumerate() {
            let (q, qd, qdd) = joint.sample(t);
            reference.q[i] = q;
            reference.qd[i] = qd;
            reference.qdd[i] = qdd;
        }
        reference
    }
}

/// §5.1.2: q_d1 = π/4 cos(t + π/2), q_d2 = π/6 cos(2t + π/4).
pub fn thesis_rr() -> Trajectory<2> {
    Trajectory::new([
        Sinusoid::new(0.0, FRAC_PI_4, 1.0, FRAC_PI_2),
        Sinusoid::new(0.0, FRAC_PI_6, 2.0, FRAC_PI_4),
    ])
}

/// §5.2.2: joints 1 and 3 as RR's joint 1, joints 2 and 4 as RR's joint 2. Joint 3 is
/// prismatic, so its amplitude π/4 is in metres, as printed.
pub fn thesis_scara() -> Trajectory<4> {
    let [first, second] = thesis_rr().joints;
    Trajectory::new([first, second, first, second])
}

/// §5.3.2.
pub fn thesis_ur10() -> Trajectory<6> {
    Trajectory::new([
        Sinusoid::new(0.0, FRAC_PI_4, 1.0, FRAC_PI_2),
        Sinusoid::new(0.0, FRAC_PI_6, 2.0, FRAC_PI_4),
        Sinusoid::new(0.0, FRAC_PI_4, 2.0, FRAC_PI_2),
        Sinusoid::new(0.0, FRAC_PI_6, 2.0, FRAC_PI_4),
        Sinusoid::new(0.0, FRAC_PI_4, 2.0, FRAC_PI_6),
        Sinusoid::new(0.0, FRAC_PI_6, 2.0, FRAC_PI_4),
    ])
}

/// Largest amplitude of [`default_sinusoid`]: π/4 rad for a revolute joint, 0.1 m for a
/// prismatic one.
pub const DEFAULT_AMPLITUDE_CAP: [f64; 2] = [FRAC_PI_4, 0.1];
/// Fraction of a joint's half-range that [`default_sinusoid`] sweeps (at most).
pub const DEFAULT_AMPLITUDE_FRACTION: f64 = 0.5;
/// Angular frequency of [`default_sinusoid`] before the velocity limit lowers it, rad/s.
pub const DEFAULT_OMEGA: f64 = 1.0;

/// The reference of a joint of an arm never seen (docs/interface.md, "Trajectories of a
/// loaded arm"): around the stated pose, the middle of `[lower, upper]` (0 when a limit is
/// infinite, a continuous joint or none given, or when `lower == upper`, URDF's default for
/// a `<limit>` without positions), amplitude `DEFAULT_AMPLITUDE_FRACTION` of
/// the half-range capped at `DEFAULT_AMPLITUDE_CAP`, `omega` = 1 rad/s lowered so that the
/// peak speed is at most half the velocity limit, phase π/2 (the reference starts at the
/// pose). `prismatic` picks the cap.
pub fn default_sinusoid(lower: f64, upper: f64, velocity: f64, prismatic: bool) -> Sinusoid {
    let cap = DEFAULT_AMPLITUDE_CAP[usize::from(prismatic)];
    let (offset, amplitude) = if lower.is_finite() && upper.is_finite() && upper > lower {
        let half_range = 0.5 * (upper - lower);
        (
            0.5 * (lower + upper),
            (DEFAULT_AMPLITUDE_FRACTION * half_range).min(cap),
        )
    } else {
        (0.0, cap)
    };
    let omega = if velocity.is_finite() && amplitude > 0.0 {
        DEFAULT_OMEGA.min(0.5 * velocity / amplitude)
    } else {
        DEFAULT_OMEGA
    };
    Sinusoid::new(offset, amplitude, omega, FRAC_PI_2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_finite_differences() {
        let trajectory = thesis_ur10();
        let h = 1e-6;
        for k in 0..50 {
            let t = 0.173 * k as f64;
            let (before, now, after) = (trajectory.sample(t - h), trajectory.sample(t), trajectory.sample(t + h));
            let qd = (after.q - before.q) / (2.0 * h);
            let qdd = (after.qd - before.qd) / (2.0 * h);
            assert!((qd - now.qd).abs().max() < 1e-8, "velocity at t = {t}");
            assert!((qdd - now.qdd).abs().max() < 1e-7, "acceleration at t = {t}");
        }
    }

    #[test]
    fn defaults_stay_inside_the_limits() {
        let sinusoid = default_sinusoid(-3.07, -0.07, 2.175, false);
        assert!((sinusoid.offset + 1.57).abs() < 1e-12);
        assert!((sinusoid.amplitude - 0.75).abs() < 1e-12);
        let (lowest, highest) = (
            sinusoid.offset - sinusoid.amplitude,
            sinusoid.offset + sinusoid.amplitude,
        );
        assert!(lowest > -3.07 && highest < -0.07);
        let slow = default_sinusoid(-1.0, 1.0, 0.2, false);
        assert!(
            (slow.amplitude * slow.omega - 0.1).abs() < 1e-12,
            "peak speed is half the limit"
        );
        let continuous = default_sinusoid(f64::NEG_INFINITY, f64::INFINITY, f64::INFINITY, false);
        assert_eq!(
            (continuous.offset, continuous.amplitude, continuous.omega),
            (0.0, FRAC_PI_4, 1.0)
        );
        assert_eq!(default_sinusoid(0.0, 1.0, f64::INFINITY, true).amplitude, 0.1);
        let unstated = default_sinusoid(0.0, 0.0, 10.0, false);
        assert_eq!((unstated.offset, unstated.amplitude), (0.0, FRAC_PI_4));
    }

    #[test]
    fn thesis_rr_starts_where_printed() {
        let start = thesis_rr().sample(0.0);
        assert!((start.q[0] - FRAC_PI_4 * FRAC_PI_2.cos()).abs() < 1e-15);
        assert!((start.q[1] - FRAC_PI_6 * FRAC_PI_4.cos()).abs() < 1e-15);
        assert!((start.qd[0] + FRAC_PI_4).abs() < 1e-15);
    }
}
