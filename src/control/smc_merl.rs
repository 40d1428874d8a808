//! Sliding mode with the nonlinear surface and the exponential reaching law (SMC-MERL),
//! eq. 4.37 and 4.41:
//!
//! s = ė + μ₁ sig(e)^{m/p} + μ₂ sig(e)^{k/l},   sig(x)^r = sign(x)|x|^r          (4.37)
//! τ = D̂(q)(q̈_d + a ∘ ė + K₁ s + K₂ sat(s/ε)) + n̂(q, q̇)                       (4.41)
//! a_i = μ₁ (m/p) |e_i|^{m/p−1} + μ₂ (k/l) |e_i|^{k/l−1}
//!
//! * Fractional powers keep the sign: e^{m/p} with odd m, p is the real odd root, i.e.
//!   sign(e)|e|^{m/p}; computing it that way avoids the NaN of powf on negative bases and
//!   lets m, p, k, l be any positive reals.
//! * a ė is d/dt of the surface terms, so on the nominal plant ṡ = −K₁ s − K₂ sat(s/ε)
//!   (4.38). D(q) in 4.41 is D̂ (the controller has only the nominal model).
//! * The bound: with k/l < 1 the term's slope (k/l)|e|^{k/l−1} → ∞ at e = 0, and so does
//!   the stiffness of the loop on the surface: sampled at h, a stiffness above ~1/h²
//!   turns into a limit cycle of large torque steps (2.6 N·m per step measured on SCARA).
//!   Inside |e_i| < δ = `error_floor` each term with exponent r < 1 is therefore the line
//!   e δ^{r−1} (continuous at δ), and a_i is its slope δ^{r−1}: s and a stay consistent
//!   (a ė is exactly d/dt of the surface terms), so the reaching law 4.38 holds
//!   everywhere; only inside δ the surface is linear instead of finite-time. δ = 1e-3,
//!   k/l = 3/5: slope ≤ 15.8 μ₂ (the preset). The gain rule takes δ from the sampled loop:
//!   the slope at the floor is what the loop carries beside the reaching law
//!   ([`FLOOR_SLOPE_SHARE`] of the layer rate g: 233 1/s at 1 ms and m = 0.3, δ = 3.8e-4
//!   rad with ω = 20 rad/s; `robofmu info <arm>_smc_merl`), so that the surface is finite-time down to errors below the
//!   steady-state ones (`tests/smc_merl_floor.rs`).
//!
//! Diagnostics: s, V = ½ sᵀs, V̇ its backward difference.

use crate::dynamics::{Arm, JointVector};

use super::common::{
    LyapunovMonitor, NominalModel, check_non_negative, check_non_negative_vector, check_positive, sat_vector, sign,
};
use super::gain_rule::GainRule;
use super::params::{GainError, Gains, ParameterVisitor};
use super::smc::sliding_lyapunov;
use super::{ControlInput, Controller, ControllerSnapshot, Diagnostics, SampledLoop};

/// The gain rule's cap of the surface slope a at the error floor, as a share of the layer
/// rate g ([`GainRule::layer_rate`], g h = ½ (1 − m)): the part of the sampled-loop limit
/// the reaching law leaves (it runs at g_r = [`super::gain_rule::REACHING_LAYER_SHARE`] g).
/// Near e = 0 the loop feeds ė back at a + K₁ + K₂/ε, which stays below g with the layer
/// of [`SmcMerlGains::from_rule`].
pub const FLOOR_SLOPE_SHARE: f64 = 1.0 - super::gain_rule::REACHING_LAYER_SHARE;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmcMerlGains<const N: usize> {
    /// μ₁, μ₂ of eq. 4.37 (per joint).
    pub mu1: JointVector<N>,
    pub mu2: JointVector<N>,
    /// Exponents m/p (> 1 in the thesis) and k/l (< 1), from the odd integers m, p, k, l.
    pub m: f64,
    pub p: f64,
    pub k: f64,
    pub l: f64,
    /// K₁ (1/s), K₂ (rad/s²) of the reaching law, per joint.
    pub k1: JointVector<N>,
    pub k2: JointVector<N>,
    /// Boundary layer of sat (units of s); 0 is the sign law.
    pub epsilon: f64,
    /// δ: |e| below which the derivative terms with exponent < 1 are held, rad (m).
    pub error_floor: f64,
}

impl<const N: usize> Gains<N> for SmcMerlGains<N> {
    /// m/p = 5/3 and k/l = 3/5: the smallest odd pairs with m > p, l > k. μ₁ = μ₂ = 10:
    /// near the linear surface's λ (20–50) in effect, since for |e| ~ 0.1 rad the k/l term
    /// gives a slope μ₂ (k/l)|e|^{−0.4} ≈ 15 1/s, rising as e shrinks (the finite-time
    /// part). K₁, K₂, ε as SMC-ERL (10 1/s, 5 rad/s², 0.5); δ = 1e-3 (see the module
    /// note).
    fn for_arm(_arm_name: &str) -> Self {
        Self {
            mu1: JointVector::repeat(10.0),
            mu2: JointVector::repeat(10.0),
            m: 5.0,
            p: 3.0,
            k: 3.0,
            l: 5.0,
            k1: JointVector::repeat(10.0),
            k2: JointVector::repeat(5.0),
            epsilon: 0.5,
            error_floor: 1e-3,
        }
    }

    /// μ₁ = μ₂ = ω/2 (near e ~ 0.1 rad the surface's slope is then ≈ λ = ω), K₁ = ω,
    /// K₂ = η; m/p, k/l as the preset; the error floor where the k/l term's slope
    /// μ₂ δ^{k/l−1} is a_max = [`FLOOR_SLOPE_SHARE`] g, or g − K₁ − g_r/2 where that is less
    /// (never below μ₂) (δ = (a_max/μ₂)^{1/(k/l−1)}).
    ///
    /// ε counts that slope: in 4.41 the a ė term goes through the same D̂ as K₁ s and
    /// K₂ sat(s/ε), so inside the layer ė is fed back at a + K₁ + K₂/ε, not K₁ + K₂/ε
    /// (SMC-ERL's layer, whose surface 4.36 adds only λ). The layer is sized as SMC-ERL's
    /// with K₁ + a_max in place of K₁ ([`GainRule::reaching_layer`]), which leaves it the
    /// least room, g_r/2 at the reaching laws' rate g_r: ε = max_i K₂_i/(g_r/2), and near
    /// e = 0 a_max + K₁ + g_r/2 < g (233 + 20 + 58 < 350 1/s at 1 ms and m = 0.3).
    fn from_rule(rule: &GainRule<N>) -> Self {
        let k2 = rule.acceleration_bound;
        let preset = Self::for_arm("");
        let mu2 = 0.5 * rule.lambda;
        let exponent = preset.k / preset.l;
        // At most the share, and never more than leaves a + K₁ + K₂/ε below g (with the
        // layer's least room g_r/2: a long step or a high ω); at least μ₂ (δ ≤ 1 rad).
        let g = rule.layer_rate();
        let reaching_rate = super::gain_rule::REACHING_LAYER_SHARE * g;
        let slope_cap = (FLOOR_SLOPE_SHARE * g).min(g - rule.lambda - 0.5 * reaching_rate).max(mu2);
        Self {
            mu1: JointVector::repeat(0.5 * rule.lambda),
            mu2: JointVector::repeat(mu2),
            k1: JointVector::repeat(rule.lambda),
            k2,
            epsilon: rule.reaching_layer(rule.lambda + slope_cap, &k2),
            error_floor: libm::pow(slope_cap / mu2, 1.0 / (exponent - 1.0)),
            ..preset
        }
    }

    fn visit(&mut self, visitor: &mut ParameterVisitor<'_>) {
        visitor.vector("mu1", "", "surface gain mu1 of sig(e)^(m/p), eq. 4.37", &mut self.mu1);
        visitor.vector("mu2", "", "surface gain mu2 of sig(e)^(k/l), eq. 4.37", &mut self.mu2);
        visitor.scalar("m", "", "exponent numerator m (m/p), eq. 4.37", &mut self.m);
        visitor.scalar("p", "", "exponent denominator p (m/p), eq. 4.37", &mut self.p);
        visitor.scalar("k", "", "exponent numerator k (k/l), eq. 4.37", &mut self.k);
        visitor.scalar("l", "", "exponent denominator l (k/l), eq. 4.37", &mut self.l);
        visitor.vector("k1", "1/s", "exponential reaching gain K1, eq. 4.41", &mut self.k1);
        visitor.vector(
            "k2",
            "rad/s2",
            "constant reaching gain K2 (m/s2 on prismatic joints), eq. 4.41",
            &mut self.k2,
        );
        visitor.scalar(
            "epsilon",
            "",
            "boundary layer of sat, eq. 4.42 (units of s); 0 = sign law",
            &mut self.epsilon,
        );
        visitor.scalar(
            "error_floor",
            "rad",
            "|e| below which |e|^(r-1) terms with r < 1 are held (keeps a finite at e = 0)",
            &mut self.error_floor,
        );
    }
}

/// The law's entry in the registry of `src/control/mod.rs` (`laws!`): its FMU name,
/// its one-line description with the thesis' equations, its gains and its constructor.
pub struct Spec;

impl super::LawSpec for Spec {
    const NAME: &'static str = "smc_merl";
    const DESCRIPTION: &'static str = "sliding mode, nonlinear surface, exponential reaching law, eq. 4.37, 4.41";
    type Gains<const N: usize> = SmcMerlGains<N>;
    type Controller<const N: usize> = SmcMerl<N>;

    fn new<const N: usize>(nominal: Arm<N>, gains: SmcMerlGains<N>) -> Result<SmcMerl<N>, GainError> {
        SmcMerl::new(nominal, gains)
    }
}

pub struct SmcMerl<const N: usize> {
    model: NominalModel<N>,
    gains: SmcMerlGains<N>,
    /// m/p and k/l.
    first_exponent: f64,
    second_exponent: f64,
    monitor: LyapunovMonitor<N>,
}

/// sign(x)|x|^r: the real odd root, sign preserved; for r < 1 linear inside |x| < floor
/// (x floor^{r−1}, continuous at the floor and with the slope [`power_slope`] holds there).
/// Why: the finite-time term's stiffness r|x|^{r−1} grows without bound as x → 0, and a
/// loop sampled at h turns any stiffness above ~1/h² into a limit cycle (measured: 2.6 N·m
/// of torque change per step on SCARA before this floor).
fn signed_power(x: f64, r: f64, floor: f64) -> f64 {
    if r < 1.0 && x.abs() < floor {
        x * libm::pow(floor, r - 1.0)
    } else {
        sign(x) * libm::pow(x.abs(), r)
    }
}

/// d/dx of [`signed_power`]: r |x|^{r−1}, and floor^{r−1} inside the floor when r < 1.
fn power_slope(x: f64, r: f64, floor: f64) -> f64 {
    if r == 1.0 {
        1.0
    } else if r < 1.0 && x.abs() < floor {
        libm::pow(floor, r - 1.0)
    } else {
        r * libm::pow(x.abs(), r - 1.0)
    }
}

impl<const N: usize> SmcMerl<N> {
    pub fn new(nominal: Arm<N>, gains: SmcMerlGains<N>) -> Result<Self, GainError> {
        check_non_negative_vector("mu1", &gains.mu1)?;
        check_non_negative_vector("mu2", &gains.mu2)?;
        for (name, value) in [("m", gains.m), ("p", gains.p), ("k", gains.k), ("l", gains.l)] {
            check_positive(name, value)?;
        }
        check_non_negative_vector("k1", &gains.k1)?;
        check_non_negative_vector("k2", &gains.k2)?;
        check_non_negative("epsilon", gains.epsilon)?;
        let first_exponent = gains.m / gains.p;
        let second_exponent = gains.k / gains.l;
        if first_exponent.min(second_exponent) < 1.0 {
            check_positive("error_floor", gains.error_floor)?;
        }
        Ok(Self {
            model: NominalModel::new(nominal)?,
            gains,
            first_exponent,
            second_exponent,
            monitor: LyapunovMonitor::default(),
        })
    }

    /// s of eq. 4.37.
    fn surface(&self, input: &ControlInput<N>) -> JointVector<N> {
        let e = input.position_error();
        let g = &self.gains;
        JointVector::from_fn(|i, _| {
            g.mu1[i] * signed_power(e[i], self.first_exponent, g.error_floor)
                + g.mu2[i] * signed_power(e[i], self.second_exponent, g.error_floor)
        }) + input.velocity_error()
    }

    /// a of eq. 4.41, bounded at e = 0.
    pub fn surface_slope(&self, e: &JointVector<N>) -> JointVector<N> {
        let g = &self.gains;
        JointVector::from_fn(|i, _| {
            g.mu1[i] * power_slope(e[i], self.first_exponent, g.error_floor)
                + g.mu2[i] * power_slope(e[i], self.second_exponent, g.error_floor)
        })
    }
}

impl<const N: usize> Controller<N> for SmcMerl<N> {
    fn name(&self) -> &'static str {
        "smc_merl"
    }

    fn torque(&mut self, input: &ControlInput<N>) -> JointVector<N> {
        let s = self.surface(input);
        self.monitor
            .show(input.time, sliding_lyapunov(&s), s, JointVector::zeros());
        let g = &self.gains;
        let slope = self.surface_slope(&input.position_error());
        // Eq. 4.41.
        let a = input.qdd_ref
            + slope.component_mul(&input.velocity_error())
            + g.k1.component_mul(&s)
            + g.k2.component_mul(&sat_vector(&s, g.epsilon));
        self.model.computed_torque(&input.q, &input.qd, &a)
    }

    fn advance(&mut self, input: &ControlInput<N>, _step: f64) {
        let s = self.surface(input);
        self.monitor.record(input.time, sliding_lyapunov(&s), 0.0);
    }

    fn diagnostics(&self) -> Diagnostics<N> {
        self.monitor.diagnostics()
    }

    fn reset(&mut self) {
        self.monitor.reset();
    }

    fn snapshot(&self) -> ControllerSnapshot<N> {
        self.monitor.snapshot()
    }

    fn restore(&mut self, snapshot: &ControllerSnapshot<N>) {
        self.monitor.restore(snapshot);
    }

    /// Inside the layer ṡ = −(K₁ + K₂/ε) s; on the surface the slope a (bounded at the
    /// error floor) plays λ's part.
    fn sampled_loop(&mut self, input: &ControlInput<N>, step: f64) -> Option<SampledLoop> {
        let g = self.gains;
        let slope = self.surface_slope(&input.position_error());
        (0..N).find_map(|i| {
            let rate = g.k1[i] + if g.epsilon > 0.0 { g.k2[i] / g.epsilon } else { 0.0 };
            SampledLoop::check_surface("mu2", i, slope[i], rate, step)
        })
    }
}
