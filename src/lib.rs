//! robofmu: robot-manipulator plants and robust controllers of the thesis
//! "Robotic Manipulator Control in the Presence of Uncertainty", packaged as FMI 2.0
//! co-simulation FMUs.
//!
//! Dependencies point one way, from the C boundary inward to the physics:
//! `fmi2` (C ABI) → `fmu` (FMU declarations and adapters) → `control`, `trajectory`,
//! `uncertainty`, `simulate` → `dynamics`.

pub mod control;
pub mod dynamics;
pub mod fmi2;
pub mod fmu;
pub mod scenarios;
pub mod simulate;
pub mod trajectory;
pub mod uncertainty;

/// The README's code blocks run as doctests, so its examples cannot rot.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
