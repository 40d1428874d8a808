//! A seeded random driver of the exported functions: random call sequences with random,
//! often invalid, arguments. The process must survive, every status must be OK, Warning,
//! Discard or Error, every Error must come with a message, messages must be printf-safe,
//! and afterwards a reset instance must still compute the closed form exactly.

mod common;

use std::ffi::{c_char, c_int};
use std::ptr;

use common::*;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

const CALLS_PER_SEED: usize = 20_000;

fn pick<T: Copy>(rng: &mut Pcg64, options: &[T]) -> T {
    options[rng.random_range(0..options.len())]
}

fn real(rng: &mut Pcg64) -> f64 {
    pick(
        rng,
        &[
            0.0,
            1e-3,
            0.5,
            -1.0,
            1e9,
            1e-300,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            -0.0,
        ],
    )
}

/// `%` only in doubled runs: a printf-like logger finds no conversion.
fn printf_safe(text: &str) -> bool {
    text.split(|c| c != '%').all(|run| run.len() % 2 == 0)
}

fn drive(seed: u64) -> (usize, usize) {
    let api = api();
    let mut rng = Pcg64::seed_from_u64(seed);
    let models = ["rr_trajectory", "scara_trajectory", "ur10_trajectory"];
    let mut fmu = Instance::new(pick(&mut rng, &models));
    let mut states: Vec<(String, FmuState)> = Vec::new();
    let mut serialized: Vec<Vec<c_char>> = Vec::new();
    let mut time_guess = 0.0;
    let mut errors = 0;
    let mut oks = 0;

    for call in 0..CALLS_PER_SEED {
        fmu.clear_log();
        let nvr = pick(&mut rng, &[0usize, 1, 2, 5]);
        let vrs: Vec<u32> = (0..nvr).map(|_| rng.random_range(0..40)).collect();
        let mut values = vec![0.0f64; nvr];
        let mut ints = vec![0 as c_int; nvr];
        let mut strings = vec![ptr::null::<c_char>(); nvr];
        let null_arrays = rng.random_range(0..10) == 0;
        let vr_ptr = if null_arrays { ptr::null() } else { vrs.as_ptr() };
        let status = unsafe {
            match rng.random_range(0..24) {
                0 => (api.fmi2SetupExperiment)(fmu.c, 0, 0.0, real(&mut rng), rng.random_range(0..2), real(&mut rng)),
                1 | 2 => (api.fmi2EnterInitializationMode)(fmu.c),
                3 | 4 => (api.fmi2ExitInitializationMode)(fmu.c),
                5 => (api.fmi2Terminate)(fmu.c),
                6 => (api.fmi2Reset)(fmu.c),
                7 | 8 => (api.fmi2GetReal)(fmu.c, vr_ptr, nvr, values.as_mut_ptr()),
                9 => {
                    let v: Vec<f64> = (0..nvr).map(|_| real(&mut rng)).collect();
                    (api.fmi2SetReal)(fmu.c, vr_ptr, nvr, v.as_ptr())
                }
                10 => (api.fmi2GetInteger)(fmu.c, vr_ptr, nvr, ints.as_mut_ptr()),
                11 => (api.fmi2GetBoolean)(fmu.c, vr_ptr, nvr, ints.as_mut_ptr()),
                12 => (api.fmi2GetString)(fmu.c, vr_ptr, nvr, strings.as_mut_ptr()),
                13 => (api.fmi2SetInteger)(fmu.c, vr_ptr, nvr, ints.as_ptr()),
                14..=16 => {
                    let cp = if rng.random_range(0..4) == 0 {
                        real(&mut rng)
                    } else {
                        time_guess
                    };
                    let h = pick(&mut rng, &[1e-3, 1e-3, 0.25, 0.0, -1e-3, f64::NAN, 1e6]);
                    let status = (api.fmi2DoStep)(fmu.c, cp, h, 0);
                    if status == OK {
                        time_guess = cp + h;
                    }
                    status
                }
                17 => {
                    let mut state = ptr::null_mut();
                    let status = (api.fmi2GetFMUstate)(fmu.c, &mut state);
                    if status == OK {
                        states.push((fmu.model.clone(), state));
                    }
                    status
                }
                18 if !states.is_empty() => {
                    let (_, state) = states[rng.random_range(0..states.len())];
                    (api.fmi2SetFMUstate)(fmu.c, state)
                }
                19 if !states.is_empty() => {
                    let (owner, state) = states[rng.random_range(0..states.len())].clone();
                    let mut size = 0;
                    let status = (api.fmi2SerializedFMUstateSize)(fmu.c, state, &mut size);
                    if status == OK && owner == fmu.model {
                        let mut bytes = vec![0 as c_char; size];
                        assert_eq!((api.fmi2SerializeFMUstate)(fmu.c, state, bytes.as_mut_ptr(), size), OK);
                        serialized.push(bytes);
                    }
                    status
                }
                20 if !serialized.is_empty() => {
                    let mut bytes = serialized[rng.random_range(0..serialized.len())].clone();
                    if rng.random_range(0..2) == 0 {
                        let i = rng.random_range(0..bytes.len());
                        bytes[i] = bytes[i].wrapping_add(1);
                    }
                    if rng.random_range(0..4) == 0 {
                        bytes.truncate(rng.random_range(0..bytes.len()));
                    }
                    let mut state = ptr::null_mut();
                    let status = (api.fmi2DeSerializeFMUstate)(fmu.c, bytes.as_ptr(), bytes.len(), &mut state);
                    if status == OK {
                        states.push((fmu.model.clone(), state));
                    }
                    status
                }
                21 => {
                    let kind = pick(&mut rng, &[0, 1, 2, 3, -1, 99]);
                    let mut r = 0.0;
                    let mut b = 0;
                    match rng.random_range(0..3) {
                        0 => (api.fmi2GetRealStatus)(fmu.c, kind, &mut r),
                        1 => (api.fmi2GetBooleanStatus)(fmu.c, kind, &mut b),
                        _ => (api.fmi2GetStatus)(fmu.c, kind, &mut b),
                    }
                }
                22 => {
                    let names = [c"logCalls".as_ptr(), c"logAll".as_ptr(), c"bogus%s#".as_ptr()];
                    let n = rng.random_range(0..3);
                    (api.fmi2SetDebugLogging)(fmu.c, 1, n, names[rng.random_range(0..2)..].as_ptr())
                }
                _ => {
                    // Start over with another FMU now and then (states of the old one stay
                    // around and must be refused by the new one if foreign).
                    fmu = Instance::new(pick(&mut rng, &models));
                    time_guess = 0.0;
                    OK
                }
            }
        };
        assert!(
            [OK, WARNING, DISCARD, ERROR].contains(&status),
            "seed {seed}, call {call}: status {status}"
        );
        let messages = fmu.messages();
        if status == OK {
            oks += 1;
        }
        if status == ERROR {
            errors += 1;
            assert!(
                messages.iter().any(|m| m.status == ERROR),
                "seed {seed}, call {call}: fmi2Error without a message"
            );
        }
        for message in &messages {
            assert!(printf_safe(&message.text), "unescaped %: {:?}", message.text);
        }
        // Like a master, often recover from the error state at once, so that the driver
        // spends its calls in every state, not mostly in the error state.
        if status == ERROR && rng.random_range(0..2) == 0 {
            unsafe { assert_eq!((api.fmi2Reset)(fmu.c), OK) };
            time_guess = 0.0;
        }
    }

    // Still sound: a reset instance computes the closed form.
    let fresh = Instance::new(&fmu.model);
    unsafe { assert_eq!((api.fmi2Reset)(fmu.c), OK) };
    fmu.initialize(0.0, None);
    fresh.initialize(0.0, None);
    assert_eq!(fmu.step(0.0, 0.3), OK);
    assert_eq!(fresh.step(0.0, 0.3), OK);
    assert_eq!(
        fmu.get(&["q_ref[1]", "qdd_ref[2]"]),
        fresh.get(&["q_ref[1]", "qdd_ref[2]"])
    );

    let holder = Instance::new("rr_trajectory");
    for (_, mut state) in states {
        unsafe { assert_eq!((api.fmi2FreeFMUstate)(holder.c, &mut state), OK) };
    }
    (oks, errors)
}

#[test]
fn random_call_sequences_never_crash_and_always_explain_errors() {
    let (mut oks, mut errors) = (0, 0);
    for seed in 0..4 {
        let (ok, error) = drive(seed);
        oks += ok;
        errors += error;
    }
    // The driver must reach both the working and the error paths, or it proves nothing.
    eprintln!("{oks} calls OK, {errors} fmi2Error of {} calls", 4 * CALLS_PER_SEED);
    assert!(errors > 8_000, "only {errors} errors provoked");
    assert!(oks > 8_000, "only {oks} successful calls");
}
