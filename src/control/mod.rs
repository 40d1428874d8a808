//! The control laws of chapter 4, one file each, behind one small interface.
//!
//! A controller holds the *nominal* model (D̂, n̂): it never sees the perturbed plant.
//! [`Controller::torque`] evaluates the law at the current inputs without changing any
//! state (an FMU's `tau` is a direct feedthrough of its inputs); [`Controller::advance`]
//! moves adaptive states (ρ, …) over one communication step with the inputs held.
//!
//! | law ([`Law`]) | file | equations |
//! |---|---|---|
//! | `inverse_dynamics` | [`inverse_dynamics`] | 4.2 |
//! | `fbl` | [`fbl`] | 4.4–4.5, 4.9 (model at the measured q) |
//! | `rfbl` | [`rfbl`] | 4.11–4.33 (Q from 4.17 for any P, K_P, K_D) |
//! | `arfbl` | [`arfbl`] | 4.34 |
//! | `marfbl` | [`marfbl`] | 4.35 |
//! | `smc` | [`smc`] | 4.36, 4.39, 4.42 |
//! | `smc_erl` | [`smc_erl`] | 4.36, 4.38, 4.40 (K₃ = λ) |
//! | `smc_merl` | [`smc_merl`] | 4.37, 4.41 (bounded surface slope) |
//! | `asmc` | [`asmc`] | 4.36, 4.39, 4.42 + eq. 4.35 per joint, sampled-loop ceiling |
//!
//! Gains: every law's gain struct implements [`Gains`] (the thesis preset, the gain rule
//! of [`gain_rule`], flat named scalars); [`Law::parameters`] and [`Law::build`] are the factory for the FMU and
//! simulator layers. V̇ of every law is the backward difference of V over the last
//! communication step (see `common::BackwardDifference`).

use crate::dynamics::{Arm, JointVector};

/// What a controller measures and is asked to follow at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlInput<const N: usize> {
    pub time: f64,
    pub q: JointVector<N>,
    pub qd: JointVector<N>,
    pub q_ref: JointVector<N>,
    pub qd_ref: JointVector<N>,
    pub qdd_ref: JointVector<N>,
}

/// t = 0 with every signal zero: what an FMU holds before its inputs are first set.
impl<const N: usize> Default for ControlInput<N> {
    fn default() -> Self {
        Self {
            time: 0.0,
            q: JointVector::zeros(),
            qd: JointVector::zeros(),
            q_ref: JointVector::zeros(),
            qd_ref: JointVector::zeros(),
            qdd_ref: JointVector::zeros(),
        }
    }
}

impl<const N: usize> ControlInput<N> {
    /// e_q = q_d − q.
    pub fn position_error(&self) -> JointVector<N> {
        self.q_ref - self.q
    }

    /// ė_q = q̇_d − q̇.
    pub fn velocity_error(&self) -> JointVector<N> {
        self.qd_ref - self.qd
    }
}

/// Internal signals a law exposes for plots and FMU diagnostics outputs. Laws set what
/// they have and leave the rest zero.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Diagnostics<const N: usize> {
    /// The robust gain ρ of a scalar law; for per-joint laws the largest ρ_i.
    pub rho: f64,
    /// ρ per joint (every entry equal to `rho` for a scalar law).
    pub rho_joint: JointVector<N>,
    /// Lyapunov function V.
    pub lyapunov: f64,
    /// Its rate V̇ as the law estimates it.
    pub lyapunov_rate: f64,
    /// Sliding variable s (SMC) or z = Gᵀ Q ξ (robust FBL).
    pub sliding: JointVector<N>,
}

impl<const N: usize> Default for Diagnostics<N> {
    fn default() -> Self {
        Self {
            rho: 0.0,
            rho_joint: JointVector::zeros(),
            lyapunov: 0.0,
            lyapunov_rate: 0.0,
            sliding: JointVector::zeros(),
        }
    }
}

/// A feedback (or feedforward) law τ = law(t, q, q̇, q_d, q̇_d, q̈_d; internal state).
///
/// Neither method allocates: every workspace is created with the controller.
pub trait Controller<const N: usize>: Send {
    /// The law's identifier as in the FMU names: "fbl", "smc_erl", …
    fn name(&self) -> &'static str;
    /// τ at the current internal state; updates the diagnostics, changes no state.
    fn torque(&mut self, input: &ControlInput<N>) -> JointVector<N>;
    /// Advances internal states over `step` seconds with `input` held.
    fn advance(&mut self, input: &ControlInput<N>, step: f64);
    /// The signals of the last `torque` evaluation and the current internal state.
    fn diagnostics(&self) -> Diagnostics<N>;
    /// Returns every internal state to its initial value.
    fn reset(&mut self);
    /// Every state that `advance` changes, for FMU-state rollback and serialization.
    /// Laws without internal state keep the default (an empty snapshot).
    fn snapshot(&self) -> ControllerSnapshot<N> {
        ControllerSnapshot::default()
    }
    /// Puts back what [`Controller::snapshot`] took; a later `torque` then gives exactly the
    /// outputs it gave at the time of the snapshot.
    fn restore(&mut self, _snapshot: &ControllerSnapshot<N>) {}
    /// The gain that makes the sampled loop unstable at communication step `step` (with
    /// τ held over it, on the nominal model linearised at `input`), if any: what an FMU
    /// reports once through its logger (docs/control.md §3, "Warning at run time").
    fn sampled_loop(&mut self, _input: &ControlInput<N>, _step: f64) -> Option<SampledLoop> {
        None
    }
}

/// A gain with which the loop, sampled at a step h with τ held, is unstable.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampledLoop {
    /// Parameter name without the index: "kd", "epsilon", "lambda", …
    pub gain: &'static str,
    /// 0-based joint, or `None` for a scalar gain.
    pub joint: Option<usize>,
    /// The loop's effective K_P, K_D (1/s², 1/s) on the joint and the step.
    pub kp: f64,
    pub kd: f64,
    pub step: f64,
}

impl SampledLoop {
    /// Jury's test for ë = −k_d ė − k_p e sampled at h with a zero-order hold: with
    /// x = (e, ė), x_{k+1} = (A − B K) x_k, A = [[1, h], [0, 1]], B = [h²/2, h]; its
    /// characteristic z² − (2 − k_d h − k_p h²/2) z + (1 − k_d h + k_p h²/2) is Schur
    /// stable iff k_p > 0, k_d h < 2 and k_p h/2 < k_d (the bound k_d < 2/h + k_p h/2
    /// follows from k_d h < 2).
    ///
    /// Written as those three inequalities, not as `1 − trace + det > 0` with trace and
    /// det evaluated: that sum is exactly k_p h², which the subtraction loses to rounding
    /// once h is small (at h = 1e-13 s, k_p h² ~ 1e-22 against 2), and a stable loop was
    /// called unstable.
    pub fn is_stable(kp: f64, kd: f64, step: f64) -> bool {
        kp > 0.0 && kd * step < 2.0 && kp * step / 2.0 < kd
    }

    /// A PD loop with gains named `kp`/`kd` on joint `joint`: `None` when stable.
    pub fn check_pd(joint: usize, kp: f64, kd: f64, step: f64) -> Option<Self> {
        if Self::is_stable(kp, kd, step) {
            return None;
        }
        let gain = if kd * step >= 1.0 { "kd" } else { "kp" };
        Some(Self {
            gain,
            joint: Some(joint),
            kp,
            kd,
            step,
        })
    }

    /// A surface loop s = ė + λ e with ṡ = −g s inside the layer: ë = −(λ + g) ė − λ g e.
    /// The culprit is the layer (`epsilon`) when g h ≥ 1, else the surface gain `surface`.
    pub fn check_surface(surface: &'static str, joint: usize, lambda: f64, rate: f64, step: f64) -> Option<Self> {
        let (kp, kd) = (lambda * rate.max(0.0), lambda + rate.max(0.0));
        let stable = if rate > 0.0 {
            Self::is_stable(kp, kd, step)
        } else {
            lambda * step < 2.0
        };
        if stable {
            return None;
        }
        Some(Self {
            gain: if rate * step >= 1.0 { "epsilon" } else { surface },
            joint: Some(joint),
            kp,
            kd,
            step,
        })
    }
}

impl std::fmt::Display for SampledLoop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.joint {
            Some(j) => write!(f, "{}[{}]", self.gain, j + 1)?,
            None => write!(f, "{}", self.gain)?,
        }
        write!(
            f,
            " makes the sampled loop unstable at h = {} s: effective K_P = {:.4e} 1/s2, K_D = {:.4e} 1/s \
             (stable iff K_D h < 2 and K_P h/2 < K_D; docs/control.md)",
            self.step, self.kp, self.kd
        )
    }
}

/// The internal state of any law of this module: adaptive gains and the last point of the
/// V̇ estimate (a backward difference, see the laws' docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerSnapshot<const N: usize> {
    /// Adaptive ρ: per joint for ASMC, entry 0 for the scalar laws (ARFBL, MARFBL).
    pub adaptive_gain: JointVector<N>,
    /// (time, V, companion value) at the last communication point, once there is one.
    pub rate_point: Option<(f64, f64, f64)>,
    /// The last V̇ estimate.
    pub last_rate: f64,
    /// (time, s) at the last communication point: ASMC's per-joint V̇_i.
    pub previous_sliding: Option<(f64, JointVector<N>)>,
    /// ARFBL's and MARFBL's layer ceiling ρ̄ at the longest step so far (infinite before one).
    pub layer_ceiling: f64,
}

impl<const N: usize> Default for ControllerSnapshot<N> {
    fn default() -> Self {
        Self {
            adaptive_gain: JointVector::zeros(),
            rate_point: None,
            last_rate: 0.0,
            previous_sliding: None,
            layer_ceiling: f64::INFINITY,
        }
    }
}

mod common;
pub mod gain_rule;
pub mod lyapunov;
pub mod params;

/// A law as the registry knows it: implemented by the `Spec` of each law's file, which
/// holds the law's FMU name, its description (with the thesis' equations), its gain set
/// and its constructor.
pub trait LawSpec {
    /// The FMU name: `<robot>_<NAME>`.
    const NAME: &'static str;
    /// One line for documentation and FMU descriptions.
    const DESCRIPTION: &'static str;
    /// Whether the law feeds back the measured state (every law but inverse dynamics).
    const FEEDBACK: bool = true;
    type Gains<const N: usize>: Gains<N>;
    type Controller<const N: usize>: Controller<N> + 'static;
    fn new<const N: usize>(nominal: Arm<N>, gains: Self::Gains<N>) -> Result<Self::Controller<N>, GainError>;
}

/// The law registry: `Variant => module` per law, in catalogue order. From it follow the
/// law modules, the [`Law`] enum, [`Law::ALL`], [`Law::COUNT`], the name, description
/// and feedback flag (read from the module's `Spec`), and `with_law!`, the one dispatch
/// from a [`Law`] value to its `Spec` type.
macro_rules! laws {
    ($($variant:ident => $module:ident),+ $(,)?) => {
        laws!(@emit ($) $($variant => $module),+);
    };
    (@emit ($d:tt) $($variant:ident => $module:ident),+) => {
        $(pub mod $module;)+

        /// The laws of chapter 4, by their FMU names (docs/interface.md).
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum Law {
            $(
                #[doc = concat!("`", stringify!($module), "`: see [`", stringify!($module), "`].")]
                $variant,
            )+
        }

        impl Law {
            /// How many laws the registry holds.
            pub const COUNT: usize = [$(stringify!($variant)),+].len();

            /// Every law, in registry order.
            pub const ALL: [Law; Law::COUNT] = [$(Law::$variant),+];

            /// The FMU name: `<robot>_<name>`.
            pub const fn name(self) -> &'static str {
                match self {
                    $(Law::$variant => <$module::Spec as LawSpec>::NAME,)+
                }
            }

            /// One line for documentation and FMU descriptions.
            pub const fn description(self) -> &'static str {
                match self {
                    $(Law::$variant => <$module::Spec as LawSpec>::DESCRIPTION,)+
                }
            }

            /// True for every law that feeds back the measured state (all but inverse dynamics).
            pub const fn is_feedback(self) -> bool {
                match self {
                    $(Law::$variant => <$module::Spec as LawSpec>::FEEDBACK,)+
                }
            }

            pub fn from_name(name: &str) -> Option<Law> {
                Law::ALL.into_iter().find(|law| law.name() == name)
            }
        }

        /// `with_law!(law, S => expression)`: evaluates the expression with `S` the
        /// [`LawSpec`] type of `law`, the registry's one `match` over the laws.
        macro_rules! with_law {
            ($d law:expr, $d spec:ident => $d body:expr) => {
                match $d law {
                    $(
                        $crate::control::Law::$variant => {
                            type $d spec = $crate::control::$module::Spec;
                            $d body
                        }
                    )+
                }
            };
        }
        pub(crate) use with_law;
    };
}

// The registry. Adding a law: its file `src/control/<module>.rs` with a `Spec` that
// implements [`LawSpec`], and one line here.
laws! {
    InverseDynamics => inverse_dynamics,
    Fbl => fbl,
    Rfbl => rfbl,
    Arfbl => arfbl,
    Marfbl => marfbl,
    Smc => smc,
    SmcErl => smc_erl,
    SmcMerl => smc_merl,
    Asmc => asmc,
}

pub use arfbl::{Arfbl, ArfblGains};
pub use asmc::{Asmc, AsmcGains};
pub use fbl::{Fbl, FblGains};
pub use gain_rule::{DesignSpec, GainRule};
pub use inverse_dynamics::{InverseDynamics, InverseDynamicsGains};
pub use marfbl::{Marfbl, MarfblGains};
pub use params::{GainError, Gains, ParameterInfo, ParameterVisitor};
pub use rfbl::{Rfbl, RfblGains};
pub use smc::{Smc, SmcGains};
pub use smc_erl::{SmcErl, SmcErlGains};
pub use smc_merl::{SmcMerl, SmcMerlGains};
