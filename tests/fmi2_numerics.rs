//! The plant, controller and trajectory FMUs through the exported C functions when the
//! numbers get large or wrong: what a diverging plant, a long communication step, an
//! overflowing control law or trajectory, and a corrupted FMU state do. Each test's name
//! says what it pins down; none of these may ever hand a NaN or an infinity to the importer
//! behind fmi2OK.

mod common;

use std::ffi::c_int;
use std::ptr;

use common::*;

const PLANTS: [&str; 3] = ["rr_plant", "scara_plant", "ur10_plant"];

fn dof(plant: &str) -> usize {
    match plant {
        "rr_plant" => 2,
        "scara_plant" => 4,
        _ => 6,
    }
}

/// Every output of a plant: `q[i]`, `qd[i]`, `ee_pos[k]`.
fn output_names(plant: &str) -> Vec<String> {
    let n = dof(plant);
    let per_joint = |name: &'static str| (1..=n).map(move |i| format!("{name}[{i}]"));
    per_joint("q")
        .chain(per_joint("qd"))
        .chain((1..=3).map(|k| format!("ee_pos[{k}]")))
        .collect()
}

fn read_outputs(fmu: &Instance) -> Vec<f64> {
    let names = output_names(&fmu.model);
    fmu.get(&names.iter().map(String::as_str).collect::<Vec<_>>())
}

fn bits(values: &[f64]) -> Vec<u64> {
    values.iter().map(|v| v.to_bits()).collect()
}

fn set_integer(fmu: &Instance, name: &str, value: c_int) {
    let vr = fmu.vr(name);
    // SAFETY (test code): a live instance, one value reference and one value.
    let status = unsafe { (api().fmi2SetInteger)(fmu.c, &vr, 1, &value) };
    assert_eq!(status, OK, "{name}: {:?}", fmu.messages());
}

/// The effort of step `k` on joint `i`: moderate and varying.
fn effort(k: usize, i: usize) -> f64 {
    0.5 * (0.02 * k as f64 + i as f64).sin()
}

/// `steps` steps of 1 ms from `start`, setting `effort` before each; the outputs after each.
fn run(fmu: &Instance, start: f64, first_step: usize, steps: usize) -> Vec<Vec<u64>> {
    (first_step..first_step + steps)
        .map(|k| {
            for i in 0..dof(&fmu.model) {
                assert_eq!(fmu.set(&format!("tau[{}]", i + 1), effort(k, i)), OK);
            }
            let status = fmu.step(start + k as f64 * 1e-3, 1e-3);
            assert_eq!(status, OK, "{} step {k}: {:?}", fmu.model, fmu.messages());
            bits(&read_outputs(fmu))
        })
        .collect()
}

fn last_successful_time(fmu: &Instance) -> f64 {
    let mut time = f64::NAN;
    // SAFETY (test code): a live instance and a valid out pointer.
    let status = unsafe { (api().fmi2GetRealStatus)(fmu.c, LAST_SUCCESSFUL_TIME, &mut time) };
    assert_eq!(status, OK, "fmi2GetRealStatus: {:?}", fmu.messages());
    time
}

#[derive(Clone, Copy, Debug)]
enum Divergence {
    /// A finite but enormous input effort, set after a normal start.
    HugeEffort,
    /// An enormous constant disturbance, from the first step on.
    HugeDisturbance,
}

#[test]
fn a_diverging_plant_discards_the_step_and_stays_usable() {
    let api = api();
    let start = 2.0;
    let good_steps = 50;
    for plant in PLANTS {
        for cause in [Divergence::HugeEffort, Divergence::HugeDisturbance] {
            let context = format!("{plant}, {cause:?}");
            let fmu = Instance::new(plant);
            assert_eq!(fmu.set("q0[1]", 0.3), OK);
            if let Divergence::HugeDisturbance = cause {
                set_integer(&fmu, "disturbance_kind", 1);
                assert_eq!(fmu.set("disturbance_amplitude[1]", 1e300), OK);
            }
            fmu.initialize(start, None);
            let mut failing_step_start = start;
            if let Divergence::HugeEffort = cause {
                run(&fmu, start, 0, good_steps);
                failing_step_start = start + good_steps as f64 * 1e-3;
            }
            let before = read_outputs(&fmu);
            assert!(before.iter().all(|v| v.is_finite()), "{context}: {before:?}");
            let mut saved = ptr::null_mut();
            // SAFETY (test code): a live instance and a valid out pointer.
            unsafe { assert_eq!((api.fmi2GetFMUstate)(fmu.c, &mut saved), OK) };
            if let Divergence::HugeEffort = cause {
                assert_eq!(fmu.set("tau[1]", 1e300), OK);
            }

            fmu.clear_log();
            assert_eq!(
                fmu.step(failing_step_start, 1e-3),
                DISCARD,
                "{context}: {:?}",
                fmu.messages()
            );
            let messages = fmu.messages();
            let discard = messages
                .iter()
                .find(|m| m.status == DISCARD)
                .unwrap_or_else(|| panic!("{context}: no discard message in {messages:?}"));
            assert_eq!(discard.category, "logStatusDiscard", "{context}");
            assert_eq!(discard.instance, format!("test_{plant}"));
            assert!(
                discard.text.contains("fmi2DoStep") && discard.text.contains("diverged"),
                "{context}: {:?}",
                discard.text
            );
            // Honest: the time the failed step started from, not its end.
            assert_eq!(last_successful_time(&fmu), failing_step_start, "{context}");
            // The outputs stay the last finite ones.
            assert_eq!(bits(&read_outputs(&fmu)), bits(&before), "{context}: outputs changed");

            // Rollback and retry with a sane effort continues as if nothing had happened.
            // SAFETY (test code): `saved` is a live state of this instance.
            unsafe { assert_eq!((api.fmi2SetFMUstate)(fmu.c, saved), OK, "{context}") };
            if let Divergence::HugeEffort = cause {
                let retried = run(&fmu, start, good_steps, 20);
                let reference = Instance::new(plant);
                assert_eq!(reference.set("q0[1]", 0.3), OK);
                reference.initialize(start, None);
                let uninterrupted = run(&reference, start, 0, good_steps + 20);
                assert_eq!(retried, uninterrupted[good_steps..], "{context}: retry after rollback");
            } else {
                assert_eq!(fmu.step(failing_step_start, 1e-3), DISCARD, "{context}: diverges again");
                // SAFETY (test code): a live instance in the stepFailed state.
                unsafe { assert_eq!((api.fmi2Terminate)(fmu.c), OK, "{context}: terminate after discard") };
            }
            // SAFETY (test code): `saved` is live and freed once.
            unsafe { assert_eq!((api.fmi2FreeFMUstate)(fmu.c, &mut saved), OK) };

            // fmi2Reset returns to start values: a run then equals a fresh instance's.
            // SAFETY (test code): a live instance.
            unsafe { assert_eq!((api.fmi2Reset)(fmu.c), OK, "{context}") };
            fmu.initialize(0.0, None);
            let fresh = Instance::new(plant);
            fresh.initialize(0.0, None);
            assert_eq!(
                run(&fmu, 0.0, 0, 100),
                run(&fresh, 0.0, 0, 100),
                "{context}: reset ≠ fresh"
            );
        }
    }
}

#[test]
fn a_ten_second_step_equals_ten_thousand_steps_of_one_millisecond() {
    for plant in PLANTS {
        let configure = |fmu: &Instance| {
            assert_eq!(fmu.set("q0[1]", 0.4), OK);
            assert_eq!(fmu.set("qd0[2]", -0.2), OK);
            // A time-varying disturbance, so that the sub-steps' times matter too.
            set_integer(fmu, "disturbance_kind", 2);
            assert_eq!(fmu.set("disturbance_amplitude[1]", 0.5), OK);
            assert_eq!(fmu.set("disturbance_omega[1]", 3.0), OK);
            fmu.initialize(0.0, None);
        };
        let long = Instance::new(plant);
        configure(&long);
        assert_eq!(long.step(0.0, 10.0), OK, "{plant}: {:?}", long.messages());
        let short = Instance::new(plant);
        configure(&short);
        for k in 0..10_000 {
            assert_eq!(short.step(k as f64 * 1e-3, 1e-3), OK, "{plant} step {k}");
        }
        let (one, many) = (read_outputs(&long), read_outputs(&short));
        assert!(one.iter().all(|v| v.is_finite()), "{plant}: {one:?}");
        // The sub-steps are the short steps: 10 s / ceil(10 s / 1 ms) = 1 ms at the same
        // times k · 1 ms, so the two agree to the last bit.
        assert_eq!(bits(&one), bits(&many), "{plant}: {one:?} vs {many:?}");
        assert_eq!(last_successful_time(&long), 10.0);
    }
}

#[test]
fn a_step_needing_more_than_a_million_sub_steps_is_discarded_at_once() {
    for plant in PLANTS {
        let fmu = Instance::new(plant);
        fmu.initialize(0.0, None);
        assert_eq!(fmu.step(0.0, 1e-3), OK);
        let before = bits(&read_outputs(&fmu));
        fmu.clear_log();
        // 1e300 s / 1 ms sub-steps: without the limit this call would never return.
        assert_eq!(fmu.step(1e-3, 1e300), DISCARD, "{plant}");
        let text = fmu.messages().pop().expect("a discard message").text;
        assert!(text.contains("more than 1e6 RK4 sub-steps"), "{plant}: {text}");
        assert_eq!(last_successful_time(&fmu), 1e-3);
        assert_eq!(bits(&read_outputs(&fmu)), before, "{plant}");
    }
    // The limit: 1000 s at the default 1 ms sub-steps. Just above it is discarded, a
    // step of 100 s is fine.
    let fmu = Instance::new("rr_plant");
    fmu.initialize(0.0, None);
    assert_eq!(fmu.step(0.0, 1000.002), DISCARD, "{:?}", fmu.messages());
    let fmu = Instance::new("rr_plant");
    fmu.initialize(0.0, None);
    assert_eq!(fmu.step(0.0, 100.0), OK, "{:?}", fmu.messages());
}

#[test]
fn an_internal_step_below_the_declared_minimum_is_refused() {
    for value in [1e-10, 1e-300, 5e-324] {
        let fmu = Instance::new("scara_plant");
        assert_eq!(fmu.set("internal_step", value), OK);
        // SAFETY (test code): a live instance.
        unsafe {
            assert_eq!((api().fmi2SetupExperiment)(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
            assert_eq!((api().fmi2EnterInitializationMode)(fmu.c), OK);
            assert_eq!(
                (api().fmi2ExitInitializationMode)(fmu.c),
                ERROR,
                "internal_step = {value}"
            );
        }
        fmu.assert_error_logged(&["invalid parameter internal_step", "must be finite and >= 1e-9"]);
    }
    let fmu = Instance::new("scara_plant");
    assert_eq!(fmu.set("internal_step", 1e-9), OK);
    fmu.initialize(0.0, None);
    assert_eq!(fmu.step(0.0, 1e-4), OK, "1e5 sub-steps: {:?}", fmu.messages());
}

/// Sets a controller's input vector `name` to `values` (1-based names).
fn set_inputs(fmu: &Instance, name: &str, values: &[f64]) {
    for (i, value) in values.iter().enumerate() {
        assert_eq!(fmu.set(&format!("{name}[{}]", i + 1), *value), OK);
    }
}

#[test]
fn a_control_law_that_overflows_reports_an_error_not_a_nan() {
    let api = api();
    for law in ["fbl", "smc_merl", "asmc"] {
        let model = format!("ur10_{law}");
        let fmu = Instance::new(&model);
        fmu.initialize(0.0, None);
        set_inputs(&fmu, "q_ref", &[0.1; 6]);
        assert!(fmu.get(&["tau[1]"])[0].is_finite(), "{model}");
        // A finite but absurd state: K_P e, C(q, q̇) q̇ and the Lyapunov function overflow.
        set_inputs(&fmu, "q", &[1e307; 6]);
        set_inputs(&fmu, "qd", &[1e300; 6]);
        fmu.clear_log();
        let mut tau = 0.0;
        let vr = fmu.vr("tau[1]");
        // SAFETY (test code): a live instance, one value reference, one output slot.
        let status = unsafe { (api.fmi2GetReal)(fmu.c, &vr, 1, &mut tau) };
        assert_eq!(status, ERROR, "{model}: tau[1] = {tau}");
        fmu.assert_error_logged(&["fmi2GetReal", "tau[1]", "is not finite"]);
    }
}

#[test]
fn an_adaptive_law_whose_state_overflows_discards_the_step() {
    let api = api();
    let fmu = Instance::new("ur10_asmc");
    fmu.initialize(0.0, None);
    set_inputs(&fmu, "q_ref", &[0.1; 6]);
    for k in 0..10 {
        assert_eq!(fmu.step(k as f64 * 1e-3, 1e-3), OK);
    }
    let rho = fmu.get(&["rho"]);
    let mut saved = ptr::null_mut();
    // SAFETY (test code): a live instance and a valid out pointer.
    unsafe { assert_eq!((api.fmi2GetFMUstate)(fmu.c, &mut saved), OK) };
    set_inputs(&fmu, "q", &[1e300; 6]);
    fmu.clear_log();
    assert_eq!(fmu.step(0.01, 1e-3), DISCARD, "{:?}", fmu.messages());
    let discard = fmu
        .messages()
        .into_iter()
        .find(|m| m.status == DISCARD)
        .expect("a discard message");
    assert!(discard.text.contains("adaptive state"), "{}", discard.text);
    assert_eq!(last_successful_time(&fmu), 0.01);
    // Rolled back to before the step, the law goes on with sane inputs.
    // SAFETY (test code): `saved` is a live state of this instance, freed once.
    unsafe {
        assert_eq!((api.fmi2SetFMUstate)(fmu.c, saved), OK);
        assert_eq!((api.fmi2FreeFMUstate)(fmu.c, &mut saved), OK);
    }
    assert_eq!(fmu.get(&["rho"]), rho);
    assert_eq!(fmu.step(0.01, 1e-3), OK);
    assert!(fmu.get(&["tau[1]", "rho", "V", "Vdot"]).iter().all(|v| v.is_finite()));
}

#[test]
fn trajectory_parameters_and_times_that_overflow_are_refused() {
    let api = api();
    let fmu = Instance::new("rr_trajectory");
    assert_eq!(fmu.set("amplitude[2]", 1e200), OK);
    assert_eq!(fmu.set("omega[2]", 1e100), OK);
    // SAFETY (test code): a live instance.
    unsafe {
        assert_eq!((api.fmi2SetupExperiment)(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!((api.fmi2EnterInitializationMode)(fmu.c), OK);
        assert_eq!((api.fmi2ExitInitializationMode)(fmu.c), ERROR);
    }
    fmu.assert_error_logged(&["invalid parameter amplitude[2]", "overflow"]);

    // Sane parameters, an absurd time: omega * t = 1e10 * 1e300 overflows.
    let fmu = Instance::new("rr_trajectory");
    assert_eq!(fmu.set("omega[1]", 1e10), OK);
    fmu.initialize(1e300, None);
    let mut value = 0.0;
    let vr = fmu.vr("q_ref[1]");
    // SAFETY (test code): a live instance, one value reference, one output slot.
    unsafe {
        assert_eq!(
            (api.fmi2GetReal)(fmu.c, &vr, 1, &mut value),
            ERROR,
            "q_ref[1] = {value}"
        )
    };
    fmu.assert_error_logged(&["q_ref[1]", "is not finite at this time"]);

    // A step whose end overflows is refused before anything moves.
    let fmu = Instance::new("rr_trajectory");
    fmu.initialize(1e308, None);
    assert_eq!(fmu.step(1e308, 1e308), ERROR);
    fmu.assert_error_logged(&["fmi2DoStep", "overflows"]);
}

#[test]
fn a_serialized_state_holding_a_non_finite_number_is_refused() {
    let api = api();
    let fmu = Instance::new("ur10_plant");
    assert_eq!(fmu.set("q0[2]", -1.25), OK);
    fmu.initialize(0.0, None);
    let mut state = ptr::null_mut();
    let mut size = 0;
    // SAFETY (test code): a live instance and state; `bytes` has `size` bytes.
    unsafe {
        assert_eq!((api.fmi2GetFMUstate)(fmu.c, &mut state), OK);
        assert_eq!((api.fmi2SerializedFMUstateSize)(fmu.c, state, &mut size), OK);
        let mut bytes = vec![0 as std::ffi::c_char; size];
        assert_eq!((api.fmi2SerializeFMUstate)(fmu.c, state, bytes.as_mut_ptr(), size), OK);
        assert_eq!((api.fmi2FreeFMUstate)(fmu.c, &mut state), OK);
        // q0[2] and the state's q[2] hold -1.25: make them -inf, as one corrupted byte can.
        let pattern = (-1.25f64).to_le_bytes().map(|b| b as std::ffi::c_char);
        let positions: Vec<usize> = (0..size - 8).filter(|&i| bytes[i..i + 8] == pattern).collect();
        assert_eq!(positions.len(), 2, "q0[2] and q[2]");
        let last = positions[1];
        bytes[last..last + 8].copy_from_slice(&f64::NEG_INFINITY.to_le_bytes().map(|b| b as std::ffi::c_char));
        // The envelope is intact, so deserializing works; setting the state is refused and
        // changes nothing.
        let mut restored = ptr::null_mut();
        assert_eq!(
            (api.fmi2DeSerializeFMUstate)(fmu.c, bytes.as_ptr(), size, &mut restored),
            OK
        );
        let before = bits(&read_outputs(&fmu));
        assert_eq!(
            (api.fmi2SetFMUstate)(fmu.c, restored),
            ERROR,
            "a plant state with q[2] = -inf"
        );
        fmu.assert_error_logged(&["fmi2SetFMUstate", "non-finite number"]);
        assert_eq!(bits(&read_outputs(&fmu)), before);
        assert_eq!((api.fmi2FreeFMUstate)(fmu.c, &mut restored), OK);
    }
}

#[test]
fn a_gain_that_makes_the_sampled_loop_unstable_is_logged_once_and_the_step_is_ok() {
    // K_D h = 3 at h = 1 ms: Jury's test fails (docs/control.md §3).
    let warnings = |fmu: &Instance| {
        fmu.messages()
            .into_iter()
            .filter(|m| m.status == WARNING)
            .collect::<Vec<_>>()
    };
    let fmu = Instance::new("rr_fbl");
    assert_eq!(fmu.set("kd[2]", 3000.0), OK);
    fmu.initialize(0.0, None);
    fmu.clear_log();
    // The step is carried out as asked: fmi2OK, the warning through the logger.
    assert_eq!(fmu.step(0.0, 1e-3), OK, "{:?}", fmu.messages());
    let logged = warnings(&fmu);
    assert_eq!(logged.len(), 1, "{logged:?}");
    assert!(
        logged[0].text.contains("kd[2]") && logged[0].text.contains("unstable"),
        "{}",
        logged[0].text
    );
    // Once per instance: neither the same step nor a longer one logs it again.
    for (t, h) in [(1e-3, 1e-3), (2e-3, 5e-3), (7e-3, 1e-13)] {
        assert_eq!(fmu.step(t, h), OK);
    }
    assert_eq!(warnings(&fmu).len(), 1, "{:?}", fmu.messages());
    // The defaults are stable at 1 ms on every arm and law, and at a 1e-13 s remainder
    // (where 1 - trace + det = K_P h^2 was lost to rounding and called unstable).
    for model in ["rr_fbl", "rr_rfbl", "scara_smc_merl", "ur10_asmc", "ur10_marfbl"] {
        let fmu = Instance::new(model);
        fmu.initialize(0.0, None);
        fmu.clear_log();
        assert_eq!(fmu.step(0.0, 1e-13), OK, "{model}: {:?}", fmu.messages());
        assert_eq!(fmu.step(1e-13, 1e-3), OK, "{model}: {:?}", fmu.messages());
        assert!(warnings(&fmu).is_empty(), "{model}: {:?}", fmu.messages());
    }
    // ... and the FBL defaults are not at h = 0.1 s (K_D h = 4): logged, still OK.
    let fmu = Instance::new("ur10_fbl");
    fmu.initialize(0.0, None);
    fmu.clear_log();
    assert_eq!(fmu.step(0.0, 0.1), OK);
    assert_eq!(warnings(&fmu).len(), 1, "{:?}", fmu.messages());
}

#[test]
fn robust_fbl_reports_the_rho_it_chose_from_the_declared_uncertainty() {
    let rho_for = |model_error: f64| {
        let fmu = Instance::new("ur10_rfbl");
        assert_eq!(fmu.set("design.model_error", model_error), OK);
        fmu.initialize(0.0, None);
        fmu.get(&["rho"])[0]
    };
    let (small, large) = (rho_for(0.1), rho_for(0.4));
    assert!(small > 0.0 && large > 2.0 * small, "rho {small} vs {large}");
    // A bad declaration is refused by name.
    let fmu = Instance::new("ur10_rfbl");
    assert_eq!(fmu.set("design.model_error", 0.7), OK);
    fmu.clear_log();
    // SAFETY (test code): a live instance.
    unsafe {
        assert_eq!((api().fmi2SetupExperiment)(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!((api().fmi2EnterInitializationMode)(fmu.c), OK);
        assert_eq!((api().fmi2ExitInitializationMode)(fmu.c), ERROR);
    }
    fmu.assert_error_logged(&["design.model_error"]);
}
