//! The dynamics under one plant `fmi2DoStep` (h = 1 ms, one RK4 sub-step of the default
//! internal step), for the built-in `ur10()` and for example-robot-data's UR10 URDF as
//! `robofmu::arm_file::load_arm` reads it: `taskset -c 1 cargo bench --bench plant_step`.
//!
//! Both run `PlantModel::advance`, the call the plant FMU's `fmi2DoStep` makes
//! (src/fmu/plant.rs), from the state of benches/dynamics.rs with each arm's gravity torque
//! held; the FMI call around it is `cargo bench --bench fmu_step`. The URDF comes from the
//! `example-robot-data` package in .venv (`source scripts/venv.sh`), or from the path in
//! `ROBOFMU_UR10_URDF`.

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use robofmu::arm_file::load_arm;
use robofmu::dynamics::{Arm, ArmState, JointVector, Workspace, ur10};
use robofmu::uncertainty::PlantModel;

fn bench_plant_step(c: &mut Criterion, name: &str, arm: Arm<6>) {
    let mut ws = Workspace::<6>::new();
    let q = JointVector::<6>::from_fn(|i, _| 0.3 + 0.2 * i as f64);
    let qd = JointVector::<6>::from_fn(|i, _| 0.5 - 0.1 * i as f64);
    let tau = arm.gravity_torque(&q, &mut ws);
    let state = ArmState::new(q, qd);
    let plant = PlantModel::nominal(arm);
    c.bench_function(&format!("plant_step/{name}"), |b| {
        b.iter(|| plant.advance(0.0, black_box(&state), 1e-3, 1e-3, black_box(&tau), &mut ws))
    });
}

fn plant_step(c: &mut Criterion) {
    eprintln!("robofmu dynamics build in use: {}", robofmu::dynamics::cpu_path());
    let path = common::ur10_urdf();
    let urdf_arm = load_arm(&path, None)
        .and_then(|description| description.to_arm::<6>())
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    // Interleaved: the VM's speed drifts between minutes (docs/benchmarks.md).
    for pass in 1..=2 {
        bench_plant_step(c, &format!("ur10_builtin_{pass}"), ur10());
        bench_plant_step(c, &format!("ur10_urdf_{pass}"), urdf_arm.clone());
    }
}

criterion_group!(benches, plant_step);
criterion_main!(benches);
