//! The closed loop allocates nothing per step: a metrics-only run allocates nothing at
//! all, and a recorded run allocates its history vectors once, however long it is. This
//! binary holds this one test only, so no other thread allocates meanwhile.

use robofmu::control::Law;
use robofmu::dynamics::{ArmState, ur10};
use robofmu::scenarios::ur10_uncertainty;
use robofmu::simulate::{SimulationConfig, simulate};
use robofmu::trajectory::thesis_ur10;
use robofmu::uncertainty::DisturbanceKind;

fn allocations_during(f: impl FnMut()) -> u64 {
    allocation_counter::measure(f).count_total
}

#[test]
fn the_step_loop_does_not_allocate() {
    let plant = ur10_uncertainty()
        .with_disturbance(DisturbanceKind::Sinusoidal)
        .apply(&ur10())
        .unwrap();
    let trajectory = thesis_ur10();
    let run = |law: Law, duration: f64, record_history: bool| {
        let mut controller = law.build(ur10(), &[]).unwrap();
        let config = SimulationConfig {
            duration,
            record_history,
            ..SimulationConfig::default()
        };
        allocations_during(|| {
            let result = simulate(&plant, controller.as_mut(), &trajectory, ArmState::zeros(), &config).unwrap();
            std::hint::black_box(result.metrics.rmse);
        })
    };
    for law in Law::ALL {
        assert_eq!(run(law, 0.2, false), 0, "{}: metrics-only run allocated", law.name());
        let short = run(law, 0.05, true);
        let long = run(law, 0.3, true);
        assert_eq!(short, long, "{}: allocations grow with the run length", law.name());
        assert!(short > 0, "the counter works: the history allocates");
    }
}
