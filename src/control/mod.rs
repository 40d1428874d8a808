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
//! | `asmc` | [`asmc`] | 4.36, 4.39, 4.42 + per-joint gradient adaptation |
//!
//! Gains: every law's gain struct implements [`Gains`] (per-arm defaults, flat named
//! scalars); [`Law::parameters`] and [`Law::build`] are the factory for the FMU and
//! simulator layers. V̇ of every law is the backward difference of V over the last
//! communication step (see `common::BackwardDifference`).

use crate::dynamics::JointVector;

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
}

impl<const N: usize> Default for ControllerSnapshot<N> {
    fn default() -> Self {
        Self {
            adaptive_gain: JointVector::zeros(),
            rate_point: None,
            last_rate: 0.0,
        }
    }
}

mod common;
pub mod lyapunov;
pub mod params;

pub mod arfbl;
pub mod asmc;
pub mod fbl;
pub mod inverse_dynamics;
pub mod marfbl;
pub mod rfbl;
pub mod smc;
pub mod smc_erl;
pub mod smc_merl;

pub use arfbl::{Arfbl, ArfblGains};
pub use asmc::{Asmc, AsmcGains};
pub use fbl::{Fbl, FblGains};
pub use inverse_dynamics::{InverseDynamics, InverseDynamicsGains};
pub use marfbl::{Marfbl, MarfblGains};
pub use params::{GainError, Gains, Law, ParameterInfo, ParameterVisitor};
pub use rfbl::{Rfbl, RfblGains};
pub use smc::{Smc, SmcGains};
pub use smc_erl::{SmcErl, SmcErlGains};
pub use smc_merl::{SmcMerl, SmcMerlGains};
