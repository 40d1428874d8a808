//! Time per call of the dynamics algorithms, per arm:
//! `taskset -c 1 cargo bench --bench dynamics` (docs/benchmarks.md quotes the medians).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use robofmu::dynamics::{Arm, ArmState, JointVector, Workspace, rr, scara, ur10};

fn bench_arm<const N: usize>(c: &mut Criterion, arm: &Arm<N>) {
    let mut group = c.benchmark_group(arm.name.as_ref());
    let mut ws = Workspace::<N>::new();
    let q = JointVector::<N>::from_fn(|i, _| 0.3 + 0.2 * i as f64);
    let qd = JointVector::<N>::from_fn(|i, _| 0.5 - 0.1 * i as f64);
    let qdd = JointVector::<N>::from_fn(|i, _| 1.0 - 0.3 * i as f64);
    let tau = arm.inverse_dynamics(&q, &qd, &qdd, &mut ws);
    group.bench_function("inverse_dynamics", |b| {
        b.iter(|| arm.inverse_dynamics(black_box(&q), black_box(&qd), black_box(&qdd), &mut ws))
    });
    group.bench_function("mass_matrix", |b| b.iter(|| arm.mass_matrix(black_box(&q), &mut ws)));
    group.bench_function("forward_dynamics", |b| {
        b.iter(|| arm.forward_dynamics(black_box(&q), black_box(&qd), black_box(&tau), &mut ws))
    });
    let state = ArmState::new(q, qd);
    group.bench_function("rk4_step", |b| {
        b.iter(|| arm.rk4_step(0.0, black_box(&state), 1e-3, |_, _| tau, &mut ws))
    });
    group.finish();
}

/// No dynamics: 48 `libm::sin` calls, the same workload as the `control` route of
/// `examples/dynamics_ab.rs`. This VM's speed drifts by up to 2× between minutes (another
/// guest on the core's sibling thread, by all signs); this line says which speed a run had.
fn yardstick(c: &mut Criterion, when: &str) {
    let q = JointVector::<6>::from_fn(|i, _| 0.3 + 0.2 * i as f64);
    c.bench_function(&format!("machine/yardstick_48_sin_{when}"), |b| {
        b.iter(|| {
            let mut x = *black_box(&q);
            for _ in 0..8 {
                x = x.map(|v| libm::sin(v) * 1.1 + 0.1);
            }
            x
        })
    });
}

fn dynamics(c: &mut Criterion) {
    eprintln!("robofmu dynamics build in use: {}", robofmu::dynamics::cpu_path());
    yardstick(c, "before");
    bench_arm(c, &rr());
    bench_arm(c, &scara());
    bench_arm(c, &ur10());
    yardstick(c, "after");
}

criterion_group!(benches, dynamics);
criterion_main!(benches);
