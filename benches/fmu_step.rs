//! The cost of one plant `fmi2DoStep` (h = 1 ms, default internal step: one RK4 step) per
//! arm, called through the exported C functions of the built library, as an importer does:
//! `taskset -c 1 cargo bench --bench fmu_step`. Beside the three built-in plants: the plant
//! FMU of example-robot-data's UR10 URDF as `robofmu build --arm` makes it (its arm in
//! `resources/`, read at fmi2Instantiate), interleaved with the built-in `ur10_plant`
//! because this VM's speed drifts between minutes.
//!
//! The instances are created with `loggingOn = fmi2False`, as fmpy and most masters do by
//! default. With `loggingOn = fmi2True` every category is on, logCalls included, and each
//! call formats a message and hands it to the importer's logger, whose cost is the
//! importer's (this harness' logger stores every message, so it is not measured here).

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;

use common::{Instance, OK};
use criterion::{BenchmarkGroup, Criterion, criterion_group, criterion_main, measurement::WallTime};
use robofmu::arm_file::load_arm;
use robofmu::fmu::loaded::LoadedArm;
use robofmu::fmu::{FmuKind, Robot, runtime_description};

/// Times `fmi2DoStep` of an initialized plant instance under the benchmark name `name`;
/// `tau_1` is the value reference of its `tau[1]`.
fn bench_step(group: &mut BenchmarkGroup<'_, WallTime>, name: &str, plant: &Instance, tau_1: std::ffi::c_uint) {
    // Hold a small effort so the arm moves as it would in a loop.
    // SAFETY (bench code): a live instance, one value reference and one value.
    assert_eq!(unsafe { (common::api().fmi2SetReal)(plant.c, &tau_1, 1, &1.0) }, OK);
    let mut time = 0.0;
    group.bench_function(name, |b| {
        b.iter(|| {
            let status = plant.step(black_box(time), 1e-3);
            time += 1e-3;
            status
        })
    });
    assert_eq!(
        plant.step(time, 1e-3),
        OK,
        "{name}: the plant stayed healthy over the benchmark"
    );
}

fn builtin_plant(arm: &str) -> Instance {
    let model = format!("{arm}_plant");
    let plant = Instance::with(&model, &common::guid(&model), common::CO_SIMULATION, None, false)
        .expect("instantiation failed");
    plant.initialize(0.0, None);
    plant
}

/// The URDF UR10's plant FMU as an importer sees it: its resources/ written to a folder,
/// instantiated with that folder's URI and the GUID of its modelDescription; with the
/// value reference of its `tau[1]`.
fn urdf_ur10_plant(resources: &std::path::Path) -> (Instance, std::ffi::c_uint) {
    let path = common::ur10_urdf();
    let description = load_arm(&path, None).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let arm = LoadedArm::new("ur10_urdf", &description).expect("the URDF UR10 loads");
    let kind = FmuKind::Plant(Robot::Loaded(arm));
    let definition = kind.definition().expect("a plant FMU");
    let description = runtime_description(&*definition).expect("its model description");
    let (guid, tau_1) = (
        description.guid.clone(),
        description.value_reference("tau[1]").expect("tau[1]"),
    );
    std::fs::create_dir_all(resources).unwrap();
    for (name, bytes) in arm.resources(kind) {
        std::fs::write(resources.join(name), bytes).unwrap();
    }
    let model = kind.model_identifier();
    let uri = common::directory_uri(resources);
    let plant = Instance::with(&model, &guid, common::CO_SIMULATION, Some(&uri), false)
        .unwrap_or_else(|log| panic!("{model}: instantiation failed: {log:?}"));
    plant.initialize(0.0, None);
    (plant, tau_1)
}

fn plant_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("fmi2DoStep");
    for arm in ["rr", "scara", "ur10"] {
        let model = format!("{arm}_plant");
        bench_step(&mut group, &model, &builtin_plant(arm), common::vr(&model, "tau[1]"));
    }
    let resources = std::env::temp_dir().join(format!("robofmu-fmu-step-{}", std::process::id()));
    let builtin_tau_1 = common::vr("ur10_plant", "tau[1]");
    // A fresh pair of instances per pass: a plant held at one torque for the millions of
    // steps of a benchmark drifts into a state whose steps are discarded.
    for pass in 1..=2 {
        let builtin = builtin_plant("ur10");
        let (urdf_plant, urdf_tau_1) = urdf_ur10_plant(&resources);
        bench_step(
            &mut group,
            &format!("ur10_plant_builtin_{pass}"),
            &builtin,
            builtin_tau_1,
        );
        bench_step(&mut group, &format!("ur10_plant_urdf_{pass}"), &urdf_plant, urdf_tau_1);
    }
    group.finish();
    std::fs::remove_dir_all(&resources).ok();
}

criterion_group!(benches, plant_step);
criterion_main!(benches);
