//! Torque limit, measurement noise and delay in the FMUs (plant `torque_limit[i]`,
//! `torque_limit_preset`, `noise_q_std[i]`, `noise_qd_std[i]`, `noise_seed`; controller
//! `delay_steps`), through the exported C functions: a trajectory → controller → plant
//! loop with the master of docs/interface.md (Gauss–Seidel: read plant and trajectory
//! outputs, set controller inputs, read τ, set the plant's τ, step every FMU) equals
//! `simulate_imperfect` bit for bit, feature by feature and all together; each feature
//! changes the loop; a saved state restored into fresh instances continues the same; bad
//! values are refused and named.
//!
//! Bit for bit: the FMUs and the native loop compute the same operations in the same
//! order (times t_k = k·h passed to `fmi2DoStep`, the models at t_{k−1} + h).

mod common;

use std::ffi::c_char;
use std::ptr;

use common::*;
use robofmu::control::Law;
use robofmu::dynamics::{Arm, ArmState, JointVector, rr, ur10};
use robofmu::imperfection::{Imperfections, NoiseRng};
use robofmu::scenarios::rated_effort;
use robofmu::simulate::{SimulationConfig, SimulationResult, simulate_imperfect};
use robofmu::trajectory::{Trajectory, thesis_rr, thesis_ur10};
use robofmu::uncertainty::{Perturbation, Uncertainty};

const H: f64 = 1e-3;
const STEPS: usize = 400;
const PERTURBATION: f64 = 0.3;
const PLANT_SEED: i32 = 7;

/// One loop's imperfections as FMU start values.
#[derive(Clone, Debug, Default)]
struct Setting {
    torque_limit: Vec<f64>,
    preset: bool,
    noise_q_std: Vec<f64>,
    noise_qd_std: Vec<f64>,
    noise_seed: i32,
    delay_steps: i32,
}

impl Setting {
    fn imperfections<const N: usize>(&self, rated: JointVector<N>) -> Imperfections<N> {
        let vector = |v: &Vec<f64>| {
            if v.is_empty() {
                JointVector::zeros()
            } else {
                JointVector::from_column_slice(v)
            }
        };
        let mut torque_limit = vector(&self.torque_limit);
        if self.preset {
            for i in 0..N {
                if torque_limit[i] == 0.0 {
                    torque_limit[i] = rated[i];
                }
            }
        }
        Imperfections {
            torque_limit,
            noise_q_std: vector(&self.noise_q_std),
            noise_qd_std: vector(&self.noise_qd_std),
            noise_seed: self.noise_seed as u64,
            delay_steps: self.delay_steps as usize,
        }
    }
}

/// Per communication point: the bits of τ and of the plant's outputs q, q̇ as read.
type Record = Vec<Vec<u64>>;

struct Loop {
    n: usize,
    trajectory: Instance,
    controller: Instance,
    plant: Instance,
}

fn joints(name: &str, n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("{name}[{i}]")).collect()
}

fn names(list: &[String]) -> Vec<&str> {
    list.iter().map(String::as_str).collect()
}

impl Loop {
    fn new(arm: &str, n: usize, law: &str) -> Loop {
        Loop {
            n,
            trajectory: Instance::new(&format!("{arm}_trajectory")),
            controller: Instance::new(&format!("{arm}_{law}")),
            plant: Instance::new(&format!("{arm}_plant")),
        }
    }

    /// Sets the perturbed plant and `setting`, then initializes every FMU at t = 0.
    fn start(arm: &str, n: usize, law: &str, setting: &Setting) -> Loop {
        let fmus = Loop::new(arm, n, law);
        let plant = &fmus.plant;
        assert_eq!(plant.set("uncertainty", PERTURBATION), OK);
        assert_eq!(plant.set_integer("seed", PLANT_SEED), OK);
        for (name, values) in [
            ("torque_limit", &setting.torque_limit),
            ("noise_q_std", &setting.noise_q_std),
            ("noise_qd_std", &setting.noise_qd_std),
        ] {
            for (i, value) in values.iter().enumerate() {
                assert_eq!(plant.set(&format!("{name}[{}]", i + 1), *value), OK, "{name}");
            }
        }
        assert_eq!(plant.set_integer("torque_limit_preset", i32::from(setting.preset)), OK);
        assert_eq!(plant.set_integer("noise_seed", setting.noise_seed), OK);
        assert_eq!(fmus.controller.set_integer("delay_steps", setting.delay_steps), OK);
        for fmu in fmus.all() {
            fmu.initialize(0.0, None);
        }
        fmus
    }

    fn all(&self) -> [&Instance; 3] {
        [&self.trajectory, &self.controller, &self.plant]
    }

    /// Communication points `from..=to`: each recorded, then (before `to`) a step.
    fn run(&self, from: usize, to: usize) -> Record {
        let n = self.n;
        let (q, qd, tau) = (joints("q", n), joints("qd", n), joints("tau", n));
        let references: Vec<String> = ["q_ref", "qd_ref", "qdd_ref"]
            .iter()
            .flat_map(|r| joints(r, n))
            .collect();
        let outputs: Vec<String> = q.iter().chain(&qd).cloned().collect();
        let mut record = Vec::new();
        for k in from..=to {
            let measured = self.plant.get(&names(&outputs));
            let reference = self.trajectory.get(&names(&references));
            for (name, value) in outputs.iter().chain(&references).zip(measured.iter().chain(&reference)) {
                assert_eq!(self.controller.set(name, *value), OK, "{name}");
            }
            let effort = self.controller.get(&names(&tau));
            for (name, value) in tau.iter().zip(&effort) {
                assert_eq!(self.plant.set(name, *value), OK, "{name}");
            }
            record.push(effort.iter().chain(&measured).map(|v| v.to_bits()).collect());
            if k < to {
                let t = k as f64 * H;
                for fmu in self.all() {
                    assert_eq!(fmu.step(t, H), OK, "{} at {t}: {:?}", fmu.model, fmu.messages().last());
                }
            }
        }
        record
    }
}

/// The native loop of the same plant, law and imperfections, as the FMU record: τ and
/// the measured outputs (the true state plus the noise of each point, drawn in the same
/// order by a replica of the plant's generator).
fn native<const N: usize>(
    arm: fn() -> Arm<N>,
    law: Law,
    trajectory: Trajectory<N>,
    imperfections: &Imperfections<N>,
) -> (Record, SimulationResult<N>) {
    let plant = Uncertainty::<N> {
        perturbation: Perturbation::new(PERTURBATION, PLANT_SEED as u64),
        ..Uncertainty::nominal()
    }
    .apply(&arm())
    .unwrap();
    let mut controller = law.build(arm(), &[]).unwrap();
    let config = SimulationConfig {
        duration: STEPS as f64 * H,
        step: H,
        ..SimulationConfig::default()
    };
    let result = simulate_imperfect(
        &plant,
        imperfections,
        controller.as_mut(),
        &trajectory,
        ArmState::zeros(),
        &config,
    )
    .unwrap();
    let mut noise = NoiseRng::new(imperfections.noise_seed);
    let history = &result.history;
    let record = (0..history.len())
        .map(|k| {
            let (mut q, mut qd) = (history.q[k], history.qd[k]);
            if imperfections.has_noise() {
                let (nq, nqd) = noise.sample(&imperfections.noise_q_std, &imperfections.noise_qd_std);
                q += nq;
                qd += nqd;
            }
            history.tau[k]
                .iter()
                .chain(q.iter())
                .chain(qd.iter())
                .map(|v| v.to_bits())
                .collect()
        })
        .collect();
    (record, result)
}

/// The settings of the checks, on an arm whose plain loop peaks at `peak` per joint.
fn settings<const N: usize>(peak: JointVector<N>) -> Vec<(&'static str, Setting)> {
    let limit: Vec<f64> = peak.iter().map(|p| 0.6 * p).collect();
    let noise_q = vec![2e-3; N];
    let noise_qd: Vec<f64> = (0..N).map(|i| if i == 0 { 0.0 } else { 2e-2 }).collect();
    vec![
        (
            "torque limit",
            Setting {
                torque_limit: limit.clone(),
                ..Setting::default()
            },
        ),
        (
            "noise",
            Setting {
                noise_q_std: noise_q.clone(),
                noise_qd_std: noise_qd.clone(),
                noise_seed: 17,
                ..Setting::default()
            },
        ),
        (
            "delay",
            Setting {
                delay_steps: 5,
                ..Setting::default()
            },
        ),
        (
            "all together",
            Setting {
                torque_limit: limit,
                noise_q_std: noise_q,
                noise_qd_std: noise_qd,
                noise_seed: 3,
                delay_steps: 3,
                ..Setting::default()
            },
        ),
    ]
}

fn check_arm<const N: usize>(arm_name: &str, arm: fn() -> Arm<N>, trajectory: fn() -> Trajectory<N>, laws: [Law; 2]) {
    let rated = rated_effort(&arm(), &trajectory());
    for law in laws {
        let (plain_record, plain) = native(arm, law, trajectory(), &Imperfections::none());
        assert_eq!(
            Loop::start(arm_name, N, law.name(), &Setting::default()).run(0, STEPS),
            plain_record,
            "{arm_name} {}: plain loop",
            law.name()
        );
        let peak = plain.metrics.max_abs_tau_joint;
        let mut cases = settings(peak);
        cases.push((
            "rated preset",
            Setting {
                preset: true,
                ..Setting::default()
            },
        ));
        for (what, setting) in cases {
            let imperfections = setting.imperfections(rated);
            let (expected, result) = native(arm, law, trajectory(), &imperfections);
            let fmu = Loop::start(arm_name, N, law.name(), &setting).run(0, STEPS);
            assert_eq!(fmu.len(), STEPS + 1);
            let first_difference = fmu.iter().zip(&expected).position(|(a, b)| a != b);
            assert_eq!(
                first_difference,
                None,
                "{arm_name} {} {what}: FMU and native differ from point {first_difference:?}",
                law.name()
            );
            // The feature acts (the preset only where the rated effort binds: the UR10).
            if what != "rated preset" || arm_name == "ur10" {
                assert_ne!(fmu, plain_record, "{arm_name} {} {what}: no effect", law.name());
                assert_ne!(
                    result.final_state,
                    plain.final_state,
                    "{arm_name} {} {what}",
                    law.name()
                );
            }
        }
    }
}

#[test]
fn rr_loops_with_imperfections_equal_the_native_loop_bit_for_bit() {
    check_arm("rr", rr, thesis_rr, [Law::Fbl, Law::Smc]);
}

#[test]
fn ur10_loops_with_imperfections_equal_the_native_loop_bit_for_bit() {
    check_arm("ur10", ur10, thesis_ur10, [Law::Rfbl, Law::Asmc]);
}

/// Serialized FMU states of a loop, one per FMU.
fn serialize(fmus: &Loop) -> Vec<Vec<c_char>> {
    fmus.all()
        .iter()
        .map(|fmu| {
            let mut state = ptr::null_mut();
            let mut size = 0;
            // SAFETY (test code): live instances; the state is freed before returning.
            unsafe {
                assert_eq!((api().fmi2GetFMUstate)(fmu.c, &mut state), OK);
                assert_eq!((api().fmi2SerializedFMUstateSize)(fmu.c, state, &mut size), OK);
                let mut bytes = vec![0 as c_char; size];
                assert_eq!(
                    (api().fmi2SerializeFMUstate)(fmu.c, state, bytes.as_mut_ptr(), size),
                    OK
                );
                assert_eq!((api().fmi2FreeFMUstate)(fmu.c, &mut state), OK);
                bytes
            }
        })
        .collect()
}

fn restore(fmus: &Loop, states: &[Vec<c_char>]) {
    for (fmu, bytes) in fmus.all().iter().zip(states) {
        let mut state = ptr::null_mut();
        // SAFETY (test code): live instances, a buffer of the serialized size.
        unsafe {
            assert_eq!(
                (api().fmi2DeSerializeFMUstate)(fmu.c, bytes.as_ptr(), bytes.len(), &mut state),
                OK
            );
            assert_eq!((api().fmi2SetFMUstate)(fmu.c, state), OK, "{:?}", fmu.messages());
            assert_eq!((api().fmi2FreeFMUstate)(fmu.c, &mut state), OK);
        }
    }
}

#[test]
fn a_state_saved_mid_run_with_noise_and_delay_continues_the_same() {
    let setting = Setting {
        torque_limit: vec![100.0, 50.0],
        noise_q_std: vec![1e-3, 2e-3],
        noise_qd_std: vec![1e-2, 1e-2],
        noise_seed: 5,
        delay_steps: 4,
        ..Setting::default()
    };
    let fmus = Loop::start("rr", 2, "arfbl", &setting);
    let head = fmus.run(0, 150);
    let saved = serialize(&fmus);
    let tail = fmus.run(150, 300);
    // The same instances, rolled back.
    restore(&fmus, &saved);
    assert_eq!(fmus.run(150, 300), tail);
    // Fresh instances (no parameter set) take everything from the state, generator and
    // delay line included.
    let fresh = Loop::new("rr", 2, "arfbl");
    restore(&fresh, &saved);
    assert_eq!(fresh.run(150, 300), tail);
    // The continuation is the uninterrupted run's.
    let mut whole = head;
    whole.extend(tail.into_iter().skip(1));
    assert_eq!(Loop::start("rr", 2, "arfbl", &setting).run(0, 300), whole);
    // Reset restarts the generator and empties the line: the first points again.
    for fmu in fresh.all() {
        // SAFETY (test code): a live instance.
        assert_eq!(unsafe { (api().fmi2Reset)(fmu.c) }, OK);
    }
    let again = {
        let plant = &fresh.plant;
        assert_eq!(plant.set("uncertainty", PERTURBATION), OK);
        assert_eq!(plant.set_integer("seed", PLANT_SEED), OK);
        for i in 1..=2 {
            assert_eq!(
                plant.set(&format!("torque_limit[{i}]"), setting.torque_limit[i - 1]),
                OK
            );
            assert_eq!(plant.set(&format!("noise_q_std[{i}]"), setting.noise_q_std[i - 1]), OK);
            assert_eq!(
                plant.set(&format!("noise_qd_std[{i}]"), setting.noise_qd_std[i - 1]),
                OK
            );
        }
        assert_eq!(plant.set_integer("noise_seed", setting.noise_seed), OK);
        assert_eq!(fresh.controller.set_integer("delay_steps", setting.delay_steps), OK);
        for fmu in fresh.all() {
            fmu.initialize(0.0, None);
        }
        fresh.run(0, 20)
    };
    assert_eq!(again, whole[..=20].to_vec());
}

#[test]
fn bad_imperfection_values_are_refused_and_named() {
    let exit = |fmu: &Instance| {
        // SAFETY (test code): a live instance.
        unsafe {
            assert_eq!((api().fmi2SetupExperiment)(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
            assert_eq!((api().fmi2EnterInitializationMode)(fmu.c), OK);
            (api().fmi2ExitInitializationMode)(fmu.c)
        }
    };
    for (name, value) in [
        ("torque_limit[2]", -1.0),
        ("noise_q_std[1]", -1e-3),
        ("noise_qd_std[6]", -0.5),
    ] {
        let plant = Instance::new("ur10_plant");
        assert_eq!(plant.set(name, value), OK);
        assert_eq!(exit(&plant), ERROR, "{name}");
        plant.assert_error_logged(&[name, "must be finite and >= 0"]);
    }
    // A NaN never reaches the model: the ABI refuses it when set.
    let plant = Instance::new("rr_plant");
    assert_eq!(plant.set("torque_limit[1]", f64::NAN), ERROR);
    plant.assert_error_logged(&["torque_limit[1]"]);
    for (name, value, reason) in [
        ("noise_seed", -1, "must be >= 0"),
        ("torque_limit_preset", 2, "must be 0 or 1"),
    ] {
        let plant = Instance::new("rr_plant");
        assert_eq!(plant.set_integer(name, value), OK);
        assert_eq!(exit(&plant), ERROR, "{name}");
        plant.assert_error_logged(&[name, reason]);
    }
    for value in [-1, 1001] {
        let controller = Instance::new("rr_fbl");
        assert_eq!(controller.set_integer("delay_steps", value), OK);
        assert_eq!(exit(&controller), ERROR, "delay_steps = {value}");
        controller.assert_error_logged(&["delay_steps", "must be in 0..=1000"]);
    }
}
