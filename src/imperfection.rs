//! The rest of the thesis' uncertainty (§4: actuator saturation, measurement errors,
//! sampling delays) as it acts in the sampled loop, beside the parameter error and
//! disturbance of [`crate::uncertainty`]:
//!
//! - **Torque limit** (plant side): the effort that reaches the joint is the commanded τ_i
//!   clamped to [−L_i, L_i]; L_i = 0 means no limit (the default). Negative or non-finite
//!   limits are refused. The controller's commanded τ (what the metrics record) is not
//!   changed: saturation is a property of the actuator.
//! - **Measurement noise** (plant side): at every communication point k the measured
//!   outputs are q_i + σ_q,i·z and q̇_i + σ_q̇,i·z with independent standard normal z, added
//!   to the outputs only, never to the state. All σ = 0 (the default) draws nothing.
//! - **Delay** (controller side): the law at point k sees the measurement (q, q̇) of
//!   point k − d (of point 0 while k < d); the reference q_d, q̇_d, q̈_d and the time are
//!   those of point k (the trajectory is known to the controller, only the measurement
//!   travels). d = 0 (the default) is the undelayed loop.
//!
//! Noise randomness: PCG32 (`rand_pcg::Pcg32`) seeded `Pcg32::new(seed, NOISE_STREAM)`;
//! each normal number takes two uniforms of [`crate::uncertainty::PerturbationRng`]'s
//! mapping, u₁ = (1 − x₁)/2 ∈ (0, 1] and u₂ = (x₂ + 1)/2 ∈ [0, 1), and is
//! z = √(−2 ln u₁) · cos(2π u₂) (Box–Muller, the sine half discarded). Per point the
//! draws are in the order q₁ … q_N, q̇₁ … q̇_N (2N normals, also for joints whose σ is 0).
//! `ln` and `cos` come from the platform's libm: the sequence is reproducible on one
//! platform; across platforms it may differ in the last bits.

use rand_pcg::Pcg32;
use rand_pcg::rand_core::Rng;

use crate::dynamics::JointVector;

/// The PCG32 stream of the measurement noise (distinct from the perturbation's).
pub const NOISE_STREAM: u64 = 0x5851_f42d_4c95_7f2d;

/// The largest delay d in communication steps (the controller allocates d + 1 samples).
pub const MAX_DELAY_STEPS: usize = 1000;

/// What is wrong with an [`Imperfections`] description.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ImperfectionError {
    /// A torque limit is negative or not finite (joint index, 0-based).
    TorqueLimit(usize),
    /// A noise standard deviation of q is negative or not finite (joint index).
    NoiseQ(usize),
    /// A noise standard deviation of q̇ is negative or not finite (joint index).
    NoiseQd(usize),
    /// The delay exceeds [`MAX_DELAY_STEPS`].
    Delay(usize),
}

impl std::fmt::Display for ImperfectionError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::TorqueLimit(i) => write!(f, "torque_limit[{}] must be finite and >= 0", i + 1),
            Self::NoiseQ(i) => write!(f, "noise_q_std[{}] must be finite and >= 0", i + 1),
            Self::NoiseQd(i) => write!(f, "noise_qd_std[{}] must be finite and >= 0", i + 1),
            Self::Delay(d) => write!(f, "delay_steps = {d} exceeds {MAX_DELAY_STEPS}"),
        }
    }
}

impl std::error::Error for ImperfectionError {}

/// Actuator saturation, measurement noise and delay of one closed loop. The default is
/// none of them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Imperfections<const N: usize> {
    /// Per-joint torque limit L_i (N·m or N), 0 = no limit.
    pub torque_limit: JointVector<N>,
    /// Standard deviation of the noise on q_i (rad or m).
    pub noise_q_std: JointVector<N>,
    /// Standard deviation of the noise on q̇_i (rad/s or m/s).
    pub noise_qd_std: JointVector<N>,
    /// Seed of the noise.
    pub noise_seed: u64,
    /// Delay d of the measurement seen by the controller, in communication steps.
    pub delay_steps: usize,
}

impl<const N: usize> Default for Imperfections<N> {
    fn default() -> Self {
        Self::none()
    }
}

impl<const N: usize> Imperfections<N> {
    /// No limit, no noise, no delay.
    pub fn none() -> Self {
        Self {
            torque_limit: JointVector::zeros(),
            noise_q_std: JointVector::zeros(),
            noise_qd_std: JointVector::zeros(),
            noise_seed: 0,
            delay_steps: 0,
        }
    }

    /// Refuses negative or non-finite limits and deviations and delays above the bound.
    pub fn check(&self) -> Result<(), ImperfectionError> {
        let bad = |v: &JointVector<N>| v.iter().position(|x| !(x.is_finite() && *x >= 0.0));
        if let Some(i) = bad(&self.torque_limit) {
            return Err(ImperfectionError::TorqueLimit(i));
        }
        if let Some(i) = bad(&self.noise_q_std) {
            return Err(ImperfectionError::NoiseQ(i));
        }
        if let Some(i) = bad(&self.noise_qd_std) {
            return Err(ImperfectionError::NoiseQd(i));
        }
        if self.delay_steps > MAX_DELAY_STEPS {
            return Err(ImperfectionError::Delay(self.delay_steps));
        }
        Ok(())
    }

    /// Whether any noise is switched on (otherwise no draws are made at all).
    pub fn has_noise(&self) -> bool {
        self.noise_q_std
            .iter()
            .chain(self.noise_qd_std.iter())
            .any(|s| *s > 0.0)
    }
}

/// τ clamped per joint to [−L_i, L_i]; joints with L_i = 0 pass unchanged.
#[inline]
pub fn saturate<const N: usize>(tau: &JointVector<N>, limit: &JointVector<N>) -> JointVector<N> {
    let mut out = *tau;
    for i in 0..N {
        let l = limit[i];
        if l > 0.0 {
            out[i] = out[i].clamp(-l, l);
        }
    }
    out
}

/// The seeded standard-normal source of the measurement noise (module documentation).
#[derive(Clone, Debug)]
pub struct NoiseRng {
    pcg: Pcg32,
    /// 32-bit outputs drawn since seeding: with the seed, the whole state (an FMU saves
    /// these two numbers and resumes with [`NoiseRng::resume`]).
    draws: u64,
}

impl NoiseRng {
    /// `Pcg32::new(seed, NOISE_STREAM)`.
    pub fn new(seed: u64) -> Self {
        Self {
            pcg: Pcg32::new(seed, NOISE_STREAM),
            draws: 0,
        }
    }

    /// The generator of `seed` after `draws` 32-bit outputs (PCG32's jump-ahead).
    pub fn resume(seed: u64, draws: u64) -> Self {
        let mut pcg = Pcg32::new(seed, NOISE_STREAM);
        pcg.advance(draws);
        Self { pcg, draws }
    }

    /// 32-bit outputs drawn since seeding.
    pub fn draws(&self) -> u64 {
        self.draws
    }

    fn next_symmetric(&mut self) -> f64 {
        self.draws += 2;
        let low = u64::from(self.pcg.next_u32());
        let high = u64::from(self.pcg.next_u32());
        let bits = ((high << 32) | low) >> 11;
        2.0 * (bits as f64 * (1.0 / 9_007_199_254_740_992.0)) - 1.0
    }

    /// The next standard normal number (Box–Muller, cosine half).
    pub fn next_normal(&mut self) -> f64 {
        let u1 = 0.5 * (1.0 - self.next_symmetric());
        let u2 = 0.5 * (self.next_symmetric() + 1.0);
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// The noise of one communication point: (n_q, n_q̇) with σ applied, drawn in the
    /// documented order.
    pub fn sample<const N: usize>(
        &mut self,
        q_std: &JointVector<N>,
        qd_std: &JointVector<N>,
    ) -> (JointVector<N>, JointVector<N>) {
        let mut nq = JointVector::zeros();
        let mut nqd = JointVector::zeros();
        for i in 0..N {
            nq[i] = q_std[i] * self.next_normal();
        }
        for i in 0..N {
            nqd[i] = qd_std[i] * self.next_normal();
        }
        (nq, nqd)
    }
}

/// A fixed-capacity ring of the last d + 1 measurements (allocated once).
#[derive(Clone, Debug)]
pub struct DelayLine<T: Copy> {
    buffer: Vec<T>,
    /// Index of the slot the next push writes.
    head: usize,
    /// Samples pushed so far, saturating at the capacity.
    filled: usize,
}

impl<T: Copy> DelayLine<T> {
    /// A line of delay `delay` (capacity delay + 1), every slot holding `initial`.
    pub fn new(delay: usize, initial: T) -> Self {
        Self {
            buffer: vec![initial; delay + 1],
            head: 0,
            filled: 0,
        }
    }

    /// The delay d.
    pub fn delay(&self) -> usize {
        self.buffer.len() - 1
    }

    /// Empties the line (keeps the allocation).
    pub fn clear(&mut self) {
        self.head = 0;
        self.filled = 0;
    }

    /// What [`DelayLine::push`] of `sample` would return, without pushing: the sample the
    /// law sees at point k before the point is over.
    pub fn peek(&self, sample: T) -> T {
        let capacity = self.buffer.len();
        if self.filled == 0 || capacity == 1 {
            sample
        } else if self.filled + 1 < capacity {
            self.buffer[0]
        } else {
            self.buffer[(self.head + 1) % capacity]
        }
    }

    /// The slots, the next write index and the fill count, to save the line.
    pub fn parts(&self) -> (&[T], usize, usize) {
        (&self.buffer, self.head, self.filled)
    }

    /// A line from saved [`DelayLine::parts`]; `None` if they are inconsistent.
    pub fn from_parts(buffer: Vec<T>, head: usize, filled: usize) -> Option<Self> {
        let capacity = buffer.len();
        let consistent =
            capacity >= 1 && head < capacity && filled <= capacity && (filled == capacity || head == filled);
        consistent.then_some(Self { buffer, head, filled })
    }

    /// Pushes the sample of point k and returns the one of point max(k − d, 0).
    /// No allocation.
    pub fn push(&mut self, sample: T) -> T {
        let capacity = self.buffer.len();
        self.buffer[self.head] = sample;
        self.head = (self.head + 1) % capacity;
        self.filled = (self.filled + 1).min(capacity);
        if self.filled < capacity {
            // Fewer than d + 1 samples: the oldest is the one of point 0.
            self.buffer[0]
        } else {
            // The slot after the newest is the oldest, k − d.
            self.buffer[self.head]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saturation_clamps_only_limited_joints() {
        let tau = JointVector::<3>::new(500.0, -500.0, 7.0);
        let limit = JointVector::<3>::new(330.0, 100.0, 0.0);
        assert_eq!(saturate(&tau, &limit), JointVector::<3>::new(330.0, -100.0, 7.0));
        let inside = JointVector::<3>::new(1.0, -2.0, 3.0);
        assert_eq!(saturate(&inside, &limit), inside);
    }

    #[test]
    fn invalid_imperfections_are_refused() {
        let mut x = Imperfections::<2>::none();
        assert!(x.check().is_ok());
        x.torque_limit[1] = -1.0;
        assert_eq!(x.check(), Err(ImperfectionError::TorqueLimit(1)));
        x.torque_limit[1] = 0.0;
        x.noise_qd_std[0] = f64::NAN;
        assert_eq!(x.check(), Err(ImperfectionError::NoiseQd(0)));
        x.noise_qd_std[0] = 0.0;
        x.delay_steps = MAX_DELAY_STEPS + 1;
        assert_eq!(x.check(), Err(ImperfectionError::Delay(MAX_DELAY_STEPS + 1)));
    }

    #[test]
    fn noise_is_reproducible_by_seed_and_standard_normal() {
        let draw = |seed| {
            let mut rng = NoiseRng::new(seed);
            (0..20_000).map(|_| rng.next_normal()).collect::<Vec<_>>()
        };
        let a = draw(3);
        assert_eq!(a, draw(3));
        assert_ne!(a, draw(4));
        let n = a.len() as f64;
        let mean = a.iter().sum::<f64>() / n;
        let var = a.iter().map(|z| (z - mean) * (z - mean)).sum::<f64>() / n;
        // 4.5 standard errors: 4.5/sqrt(20000) = 0.032 for the mean.
        assert!(mean.abs() < 0.032, "mean {mean}");
        assert!((var - 1.0).abs() < 0.05, "variance {var}");
        assert!(a.iter().all(|z| z.is_finite()));
    }

    #[test]
    fn zero_deviation_joints_get_no_noise() {
        let mut rng = NoiseRng::new(1);
        let (nq, nqd) = rng.sample(&JointVector::<2>::new(0.0, 0.01), &JointVector::<2>::zeros());
        assert_eq!(nq[0], 0.0);
        assert!(nq[1] != 0.0);
        assert_eq!(nqd, JointVector::<2>::zeros());
    }

    #[test]
    fn delay_line_shifts_by_d_and_holds_the_first_sample() {
        let mut line = DelayLine::new(3, -1);
        let out: Vec<i32> = (0..8).map(|k| line.push(k)).collect();
        assert_eq!(out, vec![0, 0, 0, 0, 1, 2, 3, 4]);
        let mut none = DelayLine::new(0, -1);
        let out: Vec<i32> = (0..4).map(|k| none.push(k)).collect();
        assert_eq!(out, vec![0, 1, 2, 3]);
        line.clear();
        assert_eq!(line.push(10), 10);
        assert_eq!(line.delay(), 3);
    }

    #[test]
    fn peek_is_push_without_the_push() {
        for delay in [0, 1, 3] {
            let mut line = DelayLine::new(delay, -1);
            for k in 0..9 {
                let seen = line.peek(k);
                assert_eq!(seen, line.clone().push(k), "d = {delay}, k = {k}");
                line.push(k);
                let (buffer, head, filled) = line.parts();
                let copy = DelayLine::from_parts(buffer.to_vec(), head, filled).unwrap();
                assert_eq!(copy.peek(100), line.peek(100));
            }
        }
        assert!(DelayLine::from_parts(vec![0; 3], 3, 0).is_none());
        assert!(DelayLine::from_parts(vec![0; 3], 1, 2).is_none());
        assert!(DelayLine::<i32>::from_parts(Vec::new(), 0, 0).is_none());
    }

    #[test]
    fn a_resumed_generator_continues_the_sequence() {
        let mut rng = NoiseRng::new(9);
        for _ in 0..7 {
            rng.next_normal();
        }
        let mut resumed = NoiseRng::resume(9, rng.draws());
        assert_eq!(rng.draws(), 28);
        for _ in 0..5 {
            assert_eq!(rng.next_normal().to_bits(), resumed.next_normal().to_bits());
        }
    }
}
