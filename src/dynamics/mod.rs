//! Serial-chain rigid-body dynamics of revolute and prismatic joints.
//!
//! An [`Arm`] (immutable description: joint geometry, link inertias, gravity, friction) is kept
//! apart from a [`Workspace`] (preallocated scratch), as Pinocchio splits Model and Data.
//! Sizes are compile-time constants (`Arm<2>`, `Arm<4>`, `Arm<6>`), so every vector and
//! matrix lives on the stack and no evaluation allocates.
//!
//! | quantity | function | thesis |
//! |---|---|---|
//! | frames, end-effector pose | [`Arm::forward_kinematics`] | eq. 3.1 |
//! | geometric Jacobian | [`Arm::jacobian`] | eq. 3.10, 3.11 |
//! | mass matrix D(q) | [`Arm::mass_matrix`] (CRBA) | eq. 3.14 |
//! | Coriolis matrix C(q, q̇) | [`Arm::coriolis_matrix`] | eq. 3.18 |
//! | gravity g(q) | [`Arm::gravity_torque`] | eq. 3.15 |
//! | inverse dynamics | [`Arm::inverse_dynamics`] (RNEA) | eq. 4.1 |
//! | forward dynamics | [`Arm::forward_dynamics`] (CRBA + RNEA + Cholesky) | eq. 4.1 |
//! | energy | [`Arm::total_energy`] | eq. 3.14, 3.15 |
//! | RK4 | [`Arm::rk4_step`], [`Arm::integrate`] | |
//!
//! The hot calls (forward dynamics, hence RK4; inverse dynamics and n(q, q̇), what the
//! controllers call; D(q) and the pair D, n) are compiled twice, for baseline x86-64 and
//! for CPUs with AVX2, and the `multiversion` crate picks one at run time. The FMUs must
//! run on any x86-64, while on a current CPU the VEX-encoded code does the same work in
//! about a fifth fewer instructions. Both run the same IEEE operations in the same order
//! (Rust forms no fused multiply-add unless asked), so their results are bit-identical;
//! `tests/python/test_cpu_dispatch.py` checks that on emulated CPUs with and without AVX2.
//! [`cpu_path`] tells which one this process runs.

/// Compiles the function it wraps for baseline x86-64 and for AVX2, and picks one at run
/// time (the module docs say why). Attributes written before `fn` apply to the dispatching
/// function, not to the two builds. The target list lives only here, beside [`cpu_path`],
/// which reports the same condition. Built with the `baseline-only` feature, the AVX2 copies
/// are left out (one baseline build): `scripts/memcheck.sh` needs that, because Debian 12's
/// valgrind cannot decode every VEX instruction of the AVX2 build.
macro_rules! compiled_for_each_cpu {
    ($(#[$outer:meta])* fn $($function:tt)*) => {
        $(#[$outer])*
        #[cfg_attr(not(feature = "baseline-only"), multiversion::multiversion(targets("x86_64+avx+avx2")))]
        fn $($function)*
    };
}

pub mod arms;
mod coriolis;
mod crba;
pub mod description;
mod energy;
mod forward;
mod integrator;
pub mod joint;
mod kinematics;
mod ldlt;
pub mod model;
mod rnea;
pub mod spatial;
mod workspace;

pub use arms::{rr, scara, ur10};
pub use forward::DynamicsError;
pub use integrator::{ArmState, RK4_REAL_STABILITY_LIMIT, damping_stable_step, substep_count};
pub use joint::{Joint, PlacedJoint, Placement};
pub use model::{
    Arm, COULOMB_SMOOTHING_SPEED, DhRow, JointKind, JointMatrix, JointVector, LinkInertia, STANDARD_GRAVITY,
};
pub use workspace::Workspace;

/// Which build of the hot calls this process runs: `"avx2"` on a CPU with AVX and AVX2
/// (the condition the `multiversion` dispatch checks), otherwise `"baseline"`.
pub fn cpu_path() -> &'static str {
    #[cfg(all(target_arch = "x86_64", not(feature = "baseline-only")))]
    if std::arch::is_x86_feature_detected!("avx") && std::arch::is_x86_feature_detected!("avx2") {
        return "avx2";
    }
    "baseline"
}
