//! The FMI 2.0 co-simulation C ABI, and nothing else: hand-written `#[repr(C)]` types, the
//! exported unprefixed `fmi2…` functions, pointer checks, panic containment, status codes,
//! the logger, resource-URI decoding and the state machine. This is the only module with
//! `unsafe` code; every block says why it is sound.
//!
//! Conventions of every export:
//! - A NULL or foreign `fmi2Component` returns `fmi2Error` (there is no logger to tell).
//! - The body runs under `catch_unwind`: a panic becomes `fmi2Error` plus a log message.
//! - A function called in a state where the standard does not allow it returns `fmi2Error`
//!   with e.g. "fmi2DoStep is not allowed in initialization mode".
//! - Any `fmi2Error` moves the instance to the error state, as FMI 2.0 prescribes; from there
//!   `fmi2Reset`, `fmi2SetFMUstate`, the getters and `fmi2FreeInstance` still work.
//! - Messages go to the importer's logger only, `%` and `#` escaped; status categories are
//!   on by default so errors are never silent, `logCalls` traces calls when logging is on.

mod component;
mod exports;
mod logger;
mod panic;
mod resource;
pub mod types;

pub use exports::*;
