//! A fixed workload for instruction counting:
//!
//! ```text
//! cargo build --profile fmu --example dynamics_profile
//! valgrind --tool=callgrind target/fmu/examples/dynamics_profile fd 10000
//! ```
//!
//! `fd` runs UR10 forward dynamics, `rk4` UR10 RK4 steps, `loop` the benchmark's UR10 FBL
//! closed loop (`count` communication steps); the per-call count is the difference of two
//! runs with different counts divided by the difference of counts.

use std::hint::black_box;

use robofmu::control::Law;
use robofmu::dynamics::{ArmState, JointVector, Workspace, ur10};
use robofmu::scenarios::ur10_uncertainty;
use robofmu::simulate::{SimulationConfig, simulate};
use robofmu::trajectory::thesis_ur10;
use robofmu::uncertainty::DisturbanceKind;

fn main() {
    let mut args = std::env::args().skip(1);
    let what = args.next().unwrap_or_else(|| "fd".into());
    let count: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(10_000);
    let arm = ur10();
    if what == "loop" {
        let plant = ur10_uncertainty()
            .with_disturbance(DisturbanceKind::None)
            .apply(&arm)
            .expect("scenario plant");
        let config = SimulationConfig {
            record_history: false,
            duration: count as f64 * 1e-3,
            ..SimulationConfig::default()
        };
        let mut controller = Law::Fbl.build(ur10(), &[]).expect("FBL");
        let result = simulate(&plant, controller.as_mut(), &thesis_ur10(), ArmState::zeros(), &config);
        println!("{}", result.map(|r| r.metrics.rmse).unwrap_or(f64::NAN));
        return;
    }
    let mut ws = Workspace::<6>::new();
    let q = JointVector::<6>::from_fn(|i, _| 0.3 + 0.2 * i as f64);
    let qd = JointVector::<6>::from_fn(|i, _| 0.5 - 0.1 * i as f64);
    let qdd = JointVector::<6>::from_fn(|i, _| 1.0 - 0.3 * i as f64);
    let tau = arm.inverse_dynamics(&q, &qd, &qdd, &mut ws);
    let mut sum = 0.0;
    for _ in 0..count {
        sum += match what.as_str() {
            "rk4" => {
                let state = ArmState::new(q, qd);
                let next = arm.rk4_step(0.0, black_box(&state), 1e-3, |_, _| tau, &mut ws).unwrap();
                next.qd[0]
            }
            _ => arm
                .forward_dynamics(black_box(&q), black_box(&qd), black_box(&tau), &mut ws)
                .unwrap()[0],
        };
    }
    println!("{sum}");
}
