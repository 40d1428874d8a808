//! The cost of one plant `fmi2DoStep` (h = 1 ms, default internal step: one RK4 step) per
//! arm, called through the exported C functions of the built library, as an importer does:
//! `taskset -c 1 cargo bench --bench fmu_step`.
//!
//! The instances are created with `loggingOn = fmi2False`, as fmpy and most masters do by
//! default. With `loggingOn = fmi2True` every category is on, logCalls included, and each
//! call formats a message and hands it to the importer's logger, whose cost is the
//! importer's (this harness' logger stores every message, so it is not measured here).

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;

use common::{Instance, OK};
use criterion::{Criterion, criterion_group, criterion_main};

fn plant_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("fmi2DoStep");
    for arm in ["rr", "scara", "ur10"] {
        let model = format!("{arm}_plant");
        let plant = Instance::with(&model, &common::guid(&model), common::CO_SIMULATION, None, false)
            .expect("instantiation failed");
        plant.initialize(0.0, None);
        // Hold a small effort so the arm moves as it would in a loop.
        assert_eq!(plant.set("tau[1]", 1.0), OK);
        let mut time = 0.0;
        group.bench_function(model, |b| {
            b.iter(|| {
                let status = plant.step(black_box(time), 1e-3);
                time += 1e-3;
                status
            })
        });
        assert_eq!(
            plant.step(time, 1e-3),
            OK,
            "{arm}: the plant stayed healthy over the benchmark"
        );
    }
    group.finish();
}

criterion_group!(benches, plant_step);
criterion_main!(benches);
