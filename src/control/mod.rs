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
