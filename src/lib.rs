//! robofmu: robot-manipulator plants and robust controllers of the thesis
//! "Robotic Manipulator Control in the Presence of Uncertainty", packaged as FMI 2.0
//! co-simulation FMUs. "eq. x.y", "table 5.x" and "fig. 5.x" in the comments refer to that
//! thesis (docs/conventions.md, "The thesis").
//!
//! Dependencies point one way, from the C boundary inward to the physics:
//! `fmi2` (C ABI) → `fmu` (FMU declarations and adapters) → `control`, `trajectory`,
//! `uncertainty`, `simulate` → `dynamics`; `urdf` and `arm_file` load arm descriptions
//! (`dynamics::description`) from files.
//!
//! Every transcendental function on the simulation path (sin, cos, exp, pow) comes from the
//! `libm` crate, a pure-Rust port of musl's: glibc picks its implementation by CPU feature at
//! load time (an FMA variant where the CPU has FMA), so with it the last bits of a run, and
//! the chattering laws' trajectories that amplify them, would depend on the machine. With
//! `libm` a run gives the same bits on every x86-64, and its `sincos` also takes fewer
//! instructions than glibc's (≈ 90 against ≈ 115 per call, callgrind).

pub mod arm_file;
pub mod arms;
pub mod control;
pub mod dynamics;
pub mod findings;
pub mod fmi2;
pub mod fmu;
pub mod imperfection;
pub mod scenarios;
pub mod simulate;
pub mod ssp;
pub mod trajectory;
pub mod uncertainty;
pub mod urdf;

/// The README's code blocks run as doctests, so its examples cannot rot.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

/// The same for the Rust examples of docs/dynamics.md.
#[cfg(doctest)]
#[doc = include_str!("../docs/dynamics.md")]
pub struct DynamicsDocDoctests;
