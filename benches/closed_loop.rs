//! One 10 s closed loop at 1 kHz (10 000 communication steps, RK4 with one sub-step each)
//! per arm and per law, natively, metrics only (no history). Goal: ≤ 50 ms for the UR10
//! with FBL. The plant is the scenarios' perturbed arm without disturbance.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use robofmu::control::Law;
use robofmu::dynamics::{Arm, ArmState, rr, scara, ur10};
use robofmu::scenarios::{PlantUncertainty, rr_uncertainty, scara_uncertainty, ur10_uncertainty};
use robofmu::simulate::{SimulationConfig, simulate};
use robofmu::trajectory::{Trajectory, thesis_rr, thesis_scara, thesis_ur10};
use robofmu::uncertainty::DisturbanceKind;

fn bench_arm<const N: usize>(
    c: &mut Criterion,
    nominal: fn() -> Arm<N>,
    uncertainty: PlantUncertainty<N>,
    trajectory: Trajectory<N>,
) {
    let plant = uncertainty
        .with_disturbance(DisturbanceKind::None)
        .apply(&nominal())
        .expect("scenario plant");
    let config = SimulationConfig {
        record_history: false,
        ..SimulationConfig::default()
    };
    let mut group = c.benchmark_group(format!("closed_loop_10s_1kHz/{}", nominal().name));
    group.sample_size(10);
    for law in Law::ALL {
        // A law the controller module does not provide yet is skipped, not faked.
        let Ok(mut controller) = law.build(nominal(), &[]) else {
            continue;
        };
        group.bench_function(law.name(), |b| {
            b.iter(|| {
                controller.reset();
                let result = simulate(&plant, controller.as_mut(), &trajectory, ArmState::zeros(), &config);
                black_box(result.map(|r| r.metrics.rmse).unwrap_or(f64::NAN))
            })
        });
    }
    group.finish();
}

fn closed_loop(c: &mut Criterion) {
    bench_arm(c, rr, rr_uncertainty(), thesis_rr());
    bench_arm(c, scara, scara_uncertainty(), thesis_scara());
    bench_arm(c, ur10, ur10_uncertainty(), thesis_ur10());
}

criterion_group!(benches, closed_loop);
criterion_main!(benches);
