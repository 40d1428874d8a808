//! The exported C ABI, loaded with dlopen like an importer would, exercised through the
//! trajectory FMUs.

mod common;

use std::ffi::{CStr, CString, c_char, c_int};
use std::ptr;

use common::*;
use robofmu::trajectory;

const ROBOTS: [&str; 3] = ["rr_trajectory", "scara_trajectory", "ur10_trajectory"];

fn outputs(n: usize) -> Vec<String> {
    ["q_ref", "qd_ref", "qdd_ref"]
        .iter()
        .flat_map(|name| (1..=n).map(move |i| format!("{name}[{i}]")))
        .collect()
}

fn names(owned: &[String]) -> Vec<&str> {
    owned.iter().map(String::as_str).collect()
}

fn closed_form(model: &str, t: f64) -> Vec<f64> {
    let flat = |q: &[f64], qd: &[f64], qdd: &[f64]| [q, qd, qdd].concat();
    match model {
        "rr_trajectory" => {
            let r = trajectory::thesis_rr().sample(t);
            flat(r.q.as_slice(), r.qd.as_slice(), r.qdd.as_slice())
        }
        "scara_trajectory" => {
            let r = trajectory::thesis_scara().sample(t);
            flat(r.q.as_slice(), r.qd.as_slice(), r.qdd.as_slice())
        }
        _ => {
            let r = trajectory::thesis_ur10().sample(t);
            flat(r.q.as_slice(), r.qd.as_slice(), r.qdd.as_slice())
        }
    }
}

fn dof(model: &str) -> usize {
    match model {
        "rr_trajectory" => 2,
        "scara_trajectory" => 4,
        _ => 6,
    }
}

#[test]
fn version_and_platform() {
    unsafe {
        assert_eq!(CStr::from_ptr((api().fmi2GetVersion)()), c"2.0");
        assert_eq!(CStr::from_ptr((api().fmi2GetTypesPlatform)()), c"default");
    }
}

#[test]
fn outputs_equal_the_closed_form_in_initialization_and_over_a_run() {
    for model in ROBOTS {
        let fmu = Instance::new(model);
        let names_owned = outputs(dof(model));
        let names = names(&names_owned);
        unsafe {
            assert_eq!((api().fmi2SetupExperiment)(fmu.c, 0, 0.0, 0.5, 0, 0.0), OK);
            assert_eq!((api().fmi2EnterInitializationMode)(fmu.c), OK);
        }
        assert_eq!(fmu.get(&names), closed_form(model, 0.5), "{model} at start");
        unsafe { assert_eq!((api().fmi2ExitInitializationMode)(fmu.c), OK) };
        let h = 1e-3;
        for k in 0..2000 {
            let t = 0.5 + k as f64 * h;
            assert_eq!(fmu.step(t, h), OK);
            if k % 97 == 0 {
                assert_eq!(fmu.get(&names), closed_form(model, t + h), "{model} at {}", t + h);
            }
        }
    }
}

#[test]
fn parameters_set_before_initialization_shape_the_outputs() {
    let fmu = Instance::new("rr_trajectory");
    for (name, value) in [
        ("amplitude[2]", 0.3),
        ("omega[2]", 5.0),
        ("phase[2]", 0.1),
        ("offset[2]", -0.2),
    ] {
        assert_eq!(fmu.set(name, value), OK);
    }
    fmu.initialize(0.0, None);
    assert_eq!(fmu.step(0.0, 0.25), OK);
    let [q, qd, qdd] = fmu.get(&["q_ref[2]", "qd_ref[2]", "qdd_ref[2]"])[..] else {
        unreachable!()
    };
    let angle = 5.0 * 0.25 + 0.1;
    assert_eq!(q, -0.2 + 0.3 * f64::cos(angle));
    assert_eq!(qd, -0.3 * 5.0 * f64::sin(angle));
    assert_eq!(qdd, -0.3 * 25.0 * f64::cos(angle));
    assert_eq!(fmu.get(&["omega[2]"]), vec![5.0]);
}

#[test]
fn calls_in_the_wrong_state_are_refused_with_a_message() {
    let fmu = Instance::new("rr_trajectory");
    let q = fmu.vr("q_ref[1]");
    let mut value = 0.0;
    unsafe {
        assert_eq!(fmu.step(0.0, 1e-3), ERROR);
        fmu.assert_error_logged(&["fmi2DoStep is not allowed in the instantiated state"]);
        assert_eq!((api().fmi2Reset)(fmu.c), OK);

        assert_eq!((api().fmi2GetReal)(fmu.c, &q, 1, &mut value), ERROR);
        fmu.assert_error_logged(&["fmi2GetReal is not allowed in the instantiated state"]);
        assert_eq!((api().fmi2Reset)(fmu.c), OK);

        assert_eq!((api().fmi2ExitInitializationMode)(fmu.c), ERROR);
        fmu.assert_error_logged(&["fmi2ExitInitializationMode is not allowed"]);
        assert_eq!((api().fmi2Reset)(fmu.c), OK);

        assert_eq!((api().fmi2EnterInitializationMode)(fmu.c), OK);
        assert_eq!(fmu.step(0.0, 1e-3), ERROR);
        fmu.assert_error_logged(&["fmi2DoStep is not allowed in initialization mode"]);
        // After an error, what the standard allows still works: getters, then reset.
        assert_eq!((api().fmi2GetReal)(fmu.c, &q, 1, &mut value), OK);
        assert_eq!((api().fmi2EnterInitializationMode)(fmu.c), ERROR);
        fmu.assert_error_logged(&["not allowed in the error state"]);
        assert_eq!((api().fmi2Reset)(fmu.c), OK);

        fmu.initialize(0.0, None);
        assert_eq!((api().fmi2SetupExperiment)(fmu.c, 0, 0.0, 0.0, 0, 0.0), ERROR);
        fmu.assert_error_logged(&["fmi2SetupExperiment is not allowed in the stepComplete state"]);
        assert_eq!((api().fmi2Reset)(fmu.c), OK);

        fmu.initialize(0.0, None);
        assert_eq!((api().fmi2Terminate)(fmu.c), OK);
        assert_eq!(fmu.step(0.0, 1e-3), ERROR);
        fmu.assert_error_logged(&["fmi2DoStep is not allowed in the terminated state"]);
        assert_eq!((api().fmi2Terminate)(fmu.c), ERROR);
        assert_eq!((api().fmi2Reset)(fmu.c), OK);
        fmu.initialize(0.0, None);
        assert_eq!(fmu.step(0.0, 1e-3), OK);
    }
}

#[test]
fn unknown_value_references_and_wrong_types_are_named() {
    let fmu = Instance::new("scara_trajectory");
    fmu.initialize(0.0, None);
    let mut real = 0.0;
    let mut integer = 0;
    let mut boolean = 0;
    let mut string: *const c_char = ptr::null();
    unsafe {
        assert_eq!((api().fmi2GetReal)(fmu.c, &999, 1, &mut real), ERROR);
        fmu.assert_error_logged(&["fmi2GetReal", "valueReference 999", "not a Real variable"]);
        (api().fmi2Reset)(fmu.c);
        fmu.initialize(0.0, None);
        let q = fmu.vr("q_ref[1]");
        assert_eq!((api().fmi2GetInteger)(fmu.c, &q, 1, &mut integer), ERROR);
        fmu.assert_error_logged(&["fmi2GetInteger", &format!("valueReference {q}"), "Integer"]);
        (api().fmi2Reset)(fmu.c);
        fmu.initialize(0.0, None);
        assert_eq!((api().fmi2GetBoolean)(fmu.c, &q, 1, &mut boolean), ERROR);
        (api().fmi2Reset)(fmu.c);
        fmu.initialize(0.0, None);
        assert_eq!((api().fmi2GetString)(fmu.c, &q, 1, &mut string), ERROR);
        fmu.assert_error_logged(&["fmi2GetString", "String"]);
        (api().fmi2Reset)(fmu.c);
        assert_eq!((api().fmi2SetReal)(fmu.c, &4242, 1, &1.0), ERROR);
        fmu.assert_error_logged(&["fmi2SetReal", "valueReference 4242"]);
        (api().fmi2Reset)(fmu.c);
        assert_eq!((api().fmi2SetInteger)(fmu.c, &0, 1, &1), ERROR);
        (api().fmi2Reset)(fmu.c);
        assert_eq!((api().fmi2SetBoolean)(fmu.c, &0, 1, &1), ERROR);
        (api().fmi2Reset)(fmu.c);
        let text = c"x";
        assert_eq!((api().fmi2SetString)(fmu.c, &0, 1, &text.as_ptr()), ERROR);
    }
}

#[test]
fn outputs_and_fixed_parameters_cannot_be_set_and_refusals_change_nothing() {
    let fmu = Instance::new("rr_trajectory");
    assert_eq!(fmu.set("q_ref[1]", 1.0), ERROR);
    fmu.assert_error_logged(&["q_ref[1]", "is an output and can never be set"]);
    unsafe { (api().fmi2Reset)(fmu.c) };

    fmu.initialize(0.0, None);
    assert_eq!(fmu.set("amplitude[1]", 2.0), ERROR);
    fmu.assert_error_logged(&["amplitude[1]", "fixed parameter", "before fmi2ExitInitializationMode"]);
    assert_eq!(fmu.get(&["amplitude[1]"]), vec![std::f64::consts::FRAC_PI_4]);

    // A batch with one bad value is refused whole.
    unsafe { (api().fmi2Reset)(fmu.c) };
    let vrs = [fmu.vr("omega[1]"), fmu.vr("omega[2]")];
    let values = [3.0, f64::NAN];
    assert_eq!(
        unsafe { (api().fmi2SetReal)(fmu.c, vrs.as_ptr(), 2, values.as_ptr()) },
        ERROR
    );
    fmu.assert_error_logged(&["omega[2]", "NaN", "not finite"]);
    unsafe { (api().fmi2Reset)(fmu.c) };
    fmu.initialize(0.0, None);
    assert_eq!(fmu.get(&["omega[1]", "omega[2]"]), vec![1.0, 2.0]);
}

#[test]
fn nan_and_infinite_inputs_are_refused() {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let fmu = Instance::new("ur10_trajectory");
        assert_eq!(fmu.set("phase[3]", bad), ERROR);
        fmu.assert_error_logged(&["fmi2SetReal", "phase[3]", "is not finite"]);
    }
}

#[test]
fn null_pointers_are_refused_without_crashing() {
    let api = api();
    let null = ptr::null_mut();
    let mut value = 0.0;
    let vr = 0;
    unsafe {
        // A NULL component: nothing to log to, but an error and no crash.
        assert_eq!((api.fmi2GetReal)(null, &vr, 1, &mut value), ERROR);
        assert_eq!((api.fmi2SetReal)(null, &vr, 1, &value), ERROR);
        assert_eq!((api.fmi2DoStep)(null, 0.0, 1e-3, 0), ERROR);
        assert_eq!((api.fmi2Reset)(null), ERROR);
        assert_eq!((api.fmi2Terminate)(null), ERROR);
        assert_eq!((api.fmi2EnterInitializationMode)(null), ERROR);
        assert_eq!((api.fmi2SetDebugLogging)(null, 1, 0, ptr::null()), ERROR);
        assert_eq!((api.fmi2GetFMUstate)(null, ptr::null_mut()), ERROR);
        (api.fmi2FreeInstance)(null);

        let fmu = Instance::new("rr_trajectory");
        fmu.initialize(0.0, None);
        assert_eq!((api.fmi2GetReal)(fmu.c, ptr::null(), 0, ptr::null_mut()), OK, "n = 0");
        assert_eq!((api.fmi2GetReal)(fmu.c, ptr::null(), 2, &mut value), ERROR);
        fmu.assert_error_logged(&["fmi2GetReal", "NULL", "nvr = 2"]);
        (api.fmi2Reset)(fmu.c);
        fmu.initialize(0.0, None);
        assert_eq!((api.fmi2GetReal)(fmu.c, &vr, 1, ptr::null_mut()), ERROR);
        (api.fmi2Reset)(fmu.c);
        assert_eq!((api.fmi2SetReal)(fmu.c, &vr, 1, ptr::null()), ERROR);
        (api.fmi2Reset)(fmu.c);
        assert_eq!((api.fmi2GetFMUstate)(fmu.c, ptr::null_mut()), ERROR);
        fmu.assert_error_logged(&["fmi2GetFMUstate", "NULL"]);
        (api.fmi2Reset)(fmu.c);
        assert_eq!((api.fmi2SetFMUstate)(fmu.c, ptr::null_mut()), ERROR);
        (api.fmi2Reset)(fmu.c);
        assert_eq!((api.fmi2SetDebugLogging)(fmu.c, 1, 1, ptr::null()), ERROR);
        fmu.assert_error_logged(&["categories is NULL"]);
        (api.fmi2Reset)(fmu.c);
        let strings = [ptr::null::<c_char>()];
        assert_eq!((api.fmi2SetString)(fmu.c, &vr, 1, strings.as_ptr()), ERROR);
        (api.fmi2Reset)(fmu.c);
        let mut size = 0usize;
        assert_eq!(
            (api.fmi2SerializedFMUstateSize)(fmu.c, ptr::null_mut(), &mut size),
            ERROR
        );
        (api.fmi2Reset)(fmu.c);
        let mut state = ptr::null_mut();
        assert_eq!((api.fmi2DeSerializeFMUstate)(fmu.c, ptr::null(), 10, &mut state), ERROR);
        // A component pointer that is not one (an FMU state) is refused too.
        (api.fmi2Reset)(fmu.c);
        assert_eq!((api.fmi2GetFMUstate)(fmu.c, &mut state), OK);
        assert_eq!((api.fmi2DoStep)(state, 0.0, 1e-3, 0), ERROR);
        assert_eq!((api.fmi2FreeFMUstate)(fmu.c, &mut state), OK);
        assert!(state.is_null());
    }
}

#[test]
fn instantiate_refuses_bad_arguments_with_a_message() {
    let log = Instance::with("rr_trajectory", "{00000000-bad-guid}", CO_SIMULATION, None, true)
        .err()
        .expect("a bad GUID must be refused");
    let last = log.last().expect("logged");
    assert_eq!(last.status, ERROR);
    assert!(
        last.text.contains("{00000000-bad-guid}") && last.text.contains("belongs to no FMU"),
        "{last:?}"
    );
    assert!(last.text.contains("rr_trajectory"), "lists the known FMUs: {last:?}");

    let log = Instance::with("rr_trajectory", &guid("rr_trajectory"), MODEL_EXCHANGE, None, true)
        .err()
        .expect("model exchange must be refused");
    assert!(log.last().unwrap().text.contains("co-simulation only"));

    // `%` and `#` reach the printf-like logger escaped.
    let log = Instance::with("rr_trajectory", "50%s#r1#", CO_SIMULATION, None, true)
        .err()
        .unwrap();
    assert!(log.last().unwrap().text.contains("50%%s##r1##"), "{:?}", log.last());

    unsafe {
        let guid = CString::new(guid("rr_trajectory")).unwrap();
        let name = c"x";
        assert!(
            (api().fmi2Instantiate)(
                name.as_ptr(),
                CO_SIMULATION,
                guid.as_ptr(),
                ptr::null(),
                ptr::null(),
                0,
                0
            )
            .is_null()
        );
        let log: Log = Default::default();
        let callbacks = CallbackFunctions {
            logger: Some(logger()),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: std::sync::Arc::as_ptr(&log) as *mut _,
        };
        assert!(
            (api().fmi2Instantiate)(ptr::null(), CO_SIMULATION, guid.as_ptr(), ptr::null(), &callbacks, 0, 0).is_null()
        );
        assert!(log.lock().unwrap().last().unwrap().text.contains("instanceName"));
        assert!(
            (api().fmi2Instantiate)(name.as_ptr(), CO_SIMULATION, ptr::null(), ptr::null(), &callbacks, 0, 0).is_null()
        );
        assert!(log.lock().unwrap().last().unwrap().text.contains("fmuGUID is NULL"));
        // Without a logger at all, instantiation still works.
        let silent = CallbackFunctions {
            logger: None,
            ..callbacks
        };
        let c = (api().fmi2Instantiate)(name.as_ptr(), CO_SIMULATION, guid.as_ptr(), ptr::null(), &silent, 0, 1);
        assert!(!c.is_null());
        assert_eq!((api().fmi2DoStep)(c, 0.0, 1.0, 0), ERROR);
        (api().fmi2FreeInstance)(c);
    }
}

#[test]
fn step_size_time_and_stop_time_are_checked() {
    let fmu = Instance::new("rr_trajectory");
    let reset_and_init = |stop| unsafe {
        (api().fmi2Reset)(fmu.c);
        fmu.initialize(0.0, stop);
    };
    reset_and_init(None);
    for h in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        assert_eq!(fmu.step(0.0, h), ERROR, "h = {h}");
        fmu.assert_error_logged(&["fmi2DoStep", "communicationStepSize", "must be finite and > 0"]);
        reset_and_init(None);
    }
    assert_eq!(fmu.step(0.0, 1e-3), OK);
    assert_eq!(fmu.step(0.5, 1e-3), ERROR);
    fmu.assert_error_logged(&["currentCommunicationPoint = 0.5", "does not match the FMU's time 0.001"]);
    reset_and_init(None);
    assert_eq!(fmu.step(f64::NAN, 1e-3), ERROR);

    reset_and_init(Some(1.0));
    assert_eq!(fmu.step(0.0, 0.5), OK);
    assert_eq!(fmu.step(0.5, 0.5), OK, "ending exactly at stopTime is fine");
    assert_eq!(fmu.step(1.0, 0.1), ERROR);
    fmu.assert_error_logged(&["would pass the stopTime 1"]);
    let mut t = 0.0;
    unsafe {
        assert_eq!(
            (api().fmi2GetRealStatus)(fmu.c, LAST_SUCCESSFUL_TIME, &mut t),
            ERROR,
            "error state"
        );
    }
    reset_and_init(Some(1.0));
    assert_eq!(fmu.step(0.0, 1.0 + 1e-6), ERROR);
}

#[test]
fn a_million_steps_do_not_drift() {
    let fmu = Instance::new("rr_trajectory");
    fmu.initialize(0.0, None);
    let h = 1e-3;
    // The importer's clock in the two usual styles, alternately: k·h and running sums.
    let mut summed = 0.0;
    for k in 0..1_000_000u64 {
        let t = if k % 2 == 0 { k as f64 * h } else { summed };
        assert_eq!(fmu.step(t, h), OK, "step {k} at t = {t}");
        summed += h;
    }
    let mut t = 0.0;
    unsafe { assert_eq!((api().fmi2GetRealStatus)(fmu.c, LAST_SUCCESSFUL_TIME, &mut t), OK) };
    assert!((t - 1000.0).abs() < 1e-6, "t = {t}");
}

fn run(fmu: &Instance, from: f64, steps: usize, h: f64, names: &[&str]) -> Vec<Vec<u64>> {
    (0..steps)
        .map(|k| {
            assert_eq!(fmu.step(from + k as f64 * h, h), OK);
            fmu.get(names).iter().map(|v| v.to_bits()).collect()
        })
        .collect()
}

#[test]
fn fmu_state_rollback_is_bit_identical() {
    let api = api();
    let fmu = Instance::new("ur10_trajectory");
    let names_owned = outputs(6);
    let names = names(&names_owned);
    fmu.initialize(0.0, None);
    run(&fmu, 0.0, 100, 1e-3, &names);
    let mut state = ptr::null_mut();
    unsafe { assert_eq!((api.fmi2GetFMUstate)(fmu.c, &mut state), OK) };
    let first = run(&fmu, 0.1, 500, 1e-3, &names);
    unsafe { assert_eq!((api.fmi2SetFMUstate)(fmu.c, state), OK) };
    let again = run(&fmu, 0.1, 500, 1e-3, &names);
    assert_eq!(first, again);

    // Updating a state in place (the standard's *FMUstate != NULL case) works too.
    unsafe { assert_eq!((api.fmi2GetFMUstate)(fmu.c, &mut state), OK) };
    let later = run(&fmu, 0.6, 10, 1e-3, &names);
    unsafe { assert_eq!((api.fmi2SetFMUstate)(fmu.c, state), OK) };
    assert_eq!(run(&fmu, 0.6, 10, 1e-3, &names), later);

    // Serialized, it restores into another instance of the same FMU.
    let mut size = 0;
    unsafe { assert_eq!((api.fmi2SerializedFMUstateSize)(fmu.c, state, &mut size), OK) };
    let mut bytes = vec![0 as c_char; size];
    unsafe { assert_eq!((api.fmi2SerializeFMUstate)(fmu.c, state, bytes.as_mut_ptr(), size), OK) };
    let other = Instance::new("ur10_trajectory");
    let mut restored = ptr::null_mut();
    unsafe {
        assert_eq!(
            (api.fmi2DeSerializeFMUstate)(other.c, bytes.as_ptr(), size, &mut restored),
            OK
        );
        assert_eq!((api.fmi2SetFMUstate)(other.c, restored), OK);
    }
    assert_eq!(run(&other, 0.6, 10, 1e-3, &names), later);

    // Too small a buffer is refused.
    unsafe {
        assert_eq!(
            (api.fmi2SerializeFMUstate)(fmu.c, state, bytes.as_mut_ptr(), size - 1),
            ERROR
        );
        fmu.assert_error_logged(&["smaller than fmi2SerializedFMUstateSize"]);
        assert_eq!((api.fmi2FreeFMUstate)(fmu.c, &mut state), OK);
        assert_eq!((api.fmi2FreeFMUstate)(other.c, &mut restored), OK);
        assert!(state.is_null() && restored.is_null());
    }
}

#[test]
fn foreign_or_corrupt_states_are_refused() {
    let api = api();
    let rr = Instance::new("rr_trajectory");
    let scara = Instance::new("scara_trajectory");
    rr.initialize(0.0, None);
    scara.initialize(0.0, None);
    let mut state = ptr::null_mut();
    let mut size = 0;
    unsafe {
        assert_eq!((api.fmi2GetFMUstate)(rr.c, &mut state), OK);
        assert_eq!((api.fmi2SetFMUstate)(scara.c, state), ERROR);
        scara.assert_error_logged(&["fmi2SetFMUstate", "belongs to another FMU"]);
        assert_eq!((api.fmi2SerializedFMUstateSize)(rr.c, state, &mut size), OK);
        let mut bytes = vec![0 as c_char; size];
        assert_eq!((api.fmi2SerializeFMUstate)(rr.c, state, bytes.as_mut_ptr(), size), OK);
        let mut restored = ptr::null_mut();
        assert_eq!(
            (api.fmi2DeSerializeFMUstate)(scara.c, bytes.as_ptr(), size, &mut restored),
            ERROR
        );
        scara.assert_error_logged(&["fmi2DeSerializeFMUstate", "another FMU"]);
        assert!(restored.is_null());

        for (what, corrupt) in [
            ("truncated", bytes[..size - 3].to_vec()),
            ("not an FMU state", {
                let mut b = bytes.clone();
                b[0] = b'X' as c_char;
                b
            }),
            ("another version", {
                let mut b = bytes.clone();
                b[8] = 99;
                b
            }),
            ("trailing bytes", [bytes.clone(), vec![0; 4]].concat()),
        ] {
            let mut restored = ptr::null_mut();
            assert_eq!(
                (api.fmi2DeSerializeFMUstate)(rr.c, corrupt.as_ptr(), corrupt.len(), &mut restored),
                ERROR,
                "{what}"
            );
            rr.assert_error_logged(&["fmi2DeSerializeFMUstate"]);
            let text = rr.messages().last().unwrap().text.clone();
            assert!(text.contains(what.split(' ').next_back().unwrap()), "{what}: {text}");
            (api.fmi2Reset)(rr.c);
        }
        assert_eq!((api.fmi2FreeFMUstate)(rr.c, &mut state), OK);
    }
}

#[test]
fn two_instances_do_not_interfere() {
    let names_owned = outputs(2);
    let names = names(&names_owned);
    let a = Instance::new("rr_trajectory");
    let b = Instance::new("rr_trajectory");
    assert_eq!(a.set("amplitude[1]", 0.1), OK);
    a.initialize(0.0, None);
    b.initialize(2.0, None);
    for k in 0..300 {
        assert_eq!(a.step(k as f64 * 1e-3, 1e-3), OK);
        assert_eq!(b.step(2.0 + k as f64 * 2e-3, 2e-3), OK);
    }
    // The FMU's time is the importer's last communication point plus the step.
    let end = (2.0 + 299.0 * 2e-3) + 2e-3;
    assert_eq!(b.get(&names), closed_form("rr_trajectory", end));
    let mut expected = trajectory::thesis_rr();
    expected.joints[0].amplitude = 0.1;
    assert_eq!(a.get(&["q_ref[1]"])[0], expected.sample(299.0 * 1e-3 + 1e-3).q[0]);
    // Each instance logs under its own environment.
    unsafe { (api().fmi2DoStep)(a.c, 12345.678, 1e-3, 0) };
    assert!(a.messages().iter().any(|m| m.text.contains("12345.678")));
    assert!(!b.messages().iter().any(|m| m.text.contains("12345.678")));
}

#[test]
fn reset_equals_fresh() {
    let names_owned = outputs(4);
    let names = names(&names_owned);
    let fmu = Instance::new("scara_trajectory");
    assert_eq!(fmu.set("omega[3]", 7.0), OK);
    fmu.initialize(0.0, Some(10.0));
    run(&fmu, 0.0, 50, 1e-2, &names);
    unsafe { assert_eq!((api().fmi2Reset)(fmu.c), OK) };
    fmu.initialize(0.0, None);
    let after_reset = run(&fmu, 0.0, 200, 1e-2, &names);
    let fresh = Instance::new("scara_trajectory");
    fresh.initialize(0.0, None);
    assert_eq!(run(&fresh, 0.0, 200, 1e-2, &names), after_reset);
}

#[test]
fn debug_logging_categories() {
    let fmu = Instance::new("rr_trajectory");
    let set = |on: c_int, categories: &[&CStr]| {
        let pointers: Vec<*const c_char> = categories.iter().map(|c| c.as_ptr()).collect();
        unsafe { (api().fmi2SetDebugLogging)(fmu.c, on, pointers.len(), pointers.as_ptr()) }
    };
    assert_eq!(set(1, &[c"logCalls"]), OK);
    fmu.clear_log();
    fmu.initialize(0.0, None);
    assert_eq!(fmu.step(0.0, 1e-3), OK);
    let calls: Vec<String> = fmu
        .messages()
        .into_iter()
        .filter(|m| m.category == "logCalls")
        .map(|m| m.text)
        .collect();
    assert!(calls.iter().any(|t| t == "fmi2EnterInitializationMode"), "{calls:?}");
    assert!(
        calls.iter().any(|t| t.contains("communicationStepSize = 0.001")),
        "{calls:?}"
    );

    assert_eq!(set(0, &[c"logCalls"]), OK);
    fmu.clear_log();
    assert_eq!(fmu.step(1e-3, 1e-3), OK);
    assert!(fmu.messages().is_empty());

    assert_eq!(set(1, &[c"logEverything"]), ERROR);
    fmu.assert_error_logged(&["unknown log category \"logEverything\"", "logStatusError"]);

    // Switching the error category off silences errors (the importer asked for it).
    unsafe { (api().fmi2Reset)(fmu.c) };
    assert_eq!(set(0, &[]), OK);
    fmu.clear_log();
    assert_eq!(fmu.step(0.0, 1e-3), ERROR);
    assert!(fmu.messages().is_empty());
}

#[test]
fn unsupported_functions_say_so() {
    let fmu = Instance::new("rr_trajectory");
    fmu.initialize(0.0, None);
    let api = api();
    let mut value = 0.0;
    let order = 1;
    unsafe {
        assert_eq!(
            (api.fmi2GetDirectionalDerivative)(fmu.c, &0, 1, &6, 1, &1.0, &mut value),
            ERROR
        );
        fmu.assert_error_logged(&["fmi2GetDirectionalDerivative is not supported"]);
        (api.fmi2Reset)(fmu.c);
        assert_eq!((api.fmi2SetRealInputDerivatives)(fmu.c, &0, 1, &order, &1.0), ERROR);
        fmu.assert_error_logged(&["canInterpolateInputs = false"]);
        (api.fmi2Reset)(fmu.c);
        fmu.initialize(0.0, None);
        assert_eq!(
            (api.fmi2GetRealOutputDerivatives)(fmu.c, &0, 1, &order, &mut value),
            ERROR
        );
        fmu.assert_error_logged(&["maxOutputDerivativeOrder = 0"]);
        (api.fmi2Reset)(fmu.c);
        fmu.initialize(0.0, None);
        assert_eq!((api.fmi2CancelStep)(fmu.c), ERROR);
        fmu.assert_error_logged(&["fmi2CancelStep", "no step is in progress"]);
    }
}

#[test]
fn status_functions() {
    let fmu = Instance::new("rr_trajectory");
    fmu.initialize(1.0, None);
    assert_eq!(fmu.step(1.0, 0.25), OK);
    let api = api();
    let mut real = 0.0;
    let mut boolean = 7;
    let mut status = 0;
    let mut integer = 0;
    let mut string = ptr::null();
    unsafe {
        assert_eq!((api.fmi2GetRealStatus)(fmu.c, LAST_SUCCESSFUL_TIME, &mut real), OK);
        assert_eq!(real, 1.25);
        assert_eq!((api.fmi2GetBooleanStatus)(fmu.c, TERMINATED, &mut boolean), OK);
        assert_eq!(boolean, 0);
        assert_eq!((api.fmi2GetStatus)(fmu.c, DO_STEP_STATUS, &mut status), DISCARD);
        assert_eq!((api.fmi2GetIntegerStatus)(fmu.c, DO_STEP_STATUS, &mut integer), DISCARD);
        assert_eq!((api.fmi2GetStringStatus)(fmu.c, 1, &mut string), DISCARD);
        assert_eq!((api.fmi2GetRealStatus)(fmu.c, 77, &mut real), ERROR);
        fmu.assert_error_logged(&["77 is not an fmi2StatusKind"]);
    }
}

/// The resource directory `fmi2Instantiate` decoded from `uri`, as its trace shows it
/// (Debug-formatted, with `%` and `#` doubled by the logger's escaping).
fn decoded_resources(uri: &str) -> String {
    let fmu = Instance::with("rr_trajectory", &guid("rr_trajectory"), CO_SIMULATION, Some(uri), true).unwrap();
    let trace = fmu
        .messages()
        .into_iter()
        .find(|m| m.text.starts_with("fmi2Instantiate"))
        .unwrap();
    let resources = trace.text.split("resources ").nth(1).unwrap();
    resources.split(", model ").next().unwrap().to_owned()
}

#[test]
fn resource_locations_are_decoded() {
    #[cfg(unix)]
    for (uri, path) in [
        (
            "file:///tmp/with%20space/umlaut_%C3%BC/hash%23pct%2541/resources",
            r#"Some("/tmp/with space/umlaut_ü/hash##pct%%41/resources")"#,
        ),
        ("file:///tmp/raw space/resources", r#"Some("/tmp/raw space/resources")"#),
        ("file://localhost/tmp/r", r#"Some("/tmp/r")"#),
        ("file:/tmp/r", r#"Some("/tmp/r")"#),
    ] {
        assert_eq!(decoded_resources(uri), path, "{uri}");
    }
    // As Windows importers pass them: drive letters, spaces raw and as %20, UNC shares.
    #[cfg(windows)]
    for (uri, path) in [
        (
            "file:///C:/with%20space/umlaut_%C3%BC/hash%23pct%2541/resources",
            r#"Some("C:\\with space\\umlaut_ü\\hash##pct%%41\\resources")"#,
        ),
        (
            "file:///D:/Program Files/Models/rr/resources/",
            r#"Some("D:\\Program Files\\Models\\rr\\resources\\")"#,
        ),
        ("file:/C:/x/resources", r#"Some("C:\\x\\resources")"#),
        (
            "file://fileserver/share/fmu%20unpacked/resources",
            r#"Some("\\\\fileserver\\share\\fmu unpacked\\resources")"#,
        ),
    ] {
        assert_eq!(decoded_resources(uri), path, "{uri}");
    }
    // A URI that is no file URI is a warning, not a failure.
    let fmu = Instance::with(
        "rr_trajectory",
        &guid("rr_trajectory"),
        CO_SIMULATION,
        Some("http://x/y"),
        false,
    )
    .unwrap();
    let warning = fmu.messages().pop().unwrap();
    assert_eq!(warning.status, WARNING);
    assert!(warning.text.contains("only file: URIs"));
}

#[test]
fn threads_each_with_their_own_instance() {
    let names_owned = outputs(6);
    let serial: Vec<Vec<u64>> = {
        let fmu = Instance::new("ur10_trajectory");
        fmu.initialize(0.0, None);
        run(&fmu, 0.0, 1000, 1e-3, &names(&names_owned))
    };
    let handles: Vec<_> = (0..4)
        .map(|_| {
            let names_owned = names_owned.clone();
            std::thread::spawn(move || {
                let fmu = Instance::new("ur10_trajectory");
                fmu.initialize(0.0, None);
                run(&fmu, 0.0, 1000, 1e-3, &names(&names_owned))
            })
        })
        .collect();
    for handle in handles {
        assert_eq!(handle.join().unwrap(), serial);
    }
}

#[test]
fn a_noop_marker_in_the_resources_gives_the_noop_model_behind_the_same_checks() {
    let dir = std::env::temp_dir().join(format!("robofmu-noop-abi-{}", std::process::id()));
    let resources = dir.join("resources");
    std::fs::create_dir_all(&resources).unwrap();
    let uri = directory_uri(&resources);
    let start = |uri: &str| {
        let fmu = Instance::with("ur10_plant", &guid("ur10_plant"), CO_SIMULATION, Some(uri), true).unwrap();
        assert_eq!(fmu.set("q0[2]", 0.5), OK);
        assert_eq!(fmu.set("tau[1]", 100.0), OK);
        fmu.initialize(0.0, None);
        for k in 0..100 {
            assert_eq!(fmu.step(k as f64 * 1e-3, 1e-3), OK);
        }
        fmu
    };
    // Without the marker: the real plant moves.
    let real = start(&uri);
    assert_ne!(real.get(&["q[1]", "q[2]"]), vec![0.0, 0.5]);

    std::fs::write(resources.join(robofmu::fmu::noop::NOOP_MARKER), "noop").unwrap();
    let noop = start(&uri);
    assert_eq!(
        noop.get(&["q[1]", "q[2]"]),
        vec![0.0, 0.0],
        "outputs keep their start (none: 0)"
    );
    assert_eq!(noop.get(&["tau[1]", "q0[2]", "internal_step"]), vec![100.0, 0.5, 1e-3]);
    let trace = noop
        .messages()
        .into_iter()
        .find(|m| m.text.starts_with("fmi2Instantiate"))
        .unwrap();
    assert!(trace.text.contains("model Noop"), "{}", trace.text);
    // The ABI's checks are the same: a wrong communication point is refused, with a message.
    assert_eq!(noop.step(5.0, 1e-3), ERROR);
    assert!(
        noop.messages()
            .last()
            .unwrap()
            .text
            .contains("does not match the FMU's time")
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
