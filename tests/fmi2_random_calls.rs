//! A seeded random driver of the exported functions over every kind of FMU — trajectories,
//! plants and controllers of all nine laws, on all three arms: random call sequences in
//! random states with random, often absurd, arguments (NaN, infinities, 1e300, 5e-324,
//! negative masses and steps, random communication points, corrupted FMU states, foreign
//! pointers) and fmi2Reset / fmi2Terminate / fmi2FreeInstance in any order.
//!
//! Invariants, checked after every call:
//! - the process survives and the status is fmi2OK, fmi2Warning, fmi2Discard or fmi2Error
//!   (fmi2Fatal only follows a caught panic, which is a bug here, as is any message that
//!   reports an internal error);
//! - every fmi2Error and every fmi2Discard comes with a logged message of that status, and
//!   after a discarded step fmi2LastSuccessfulTime is the time the step started from;
//! - every message is printf-safe (`%` only doubled);
//! - an fmi2GetReal that returns fmi2OK returns finite values only; after every successful
//!   fmi2DoStep all outputs are read, so no step may leave a NaN or an infinity behind an
//!   fmi2OK;
//! - before an instance is dropped (now and then) and at the end of every seed, fmi2Reset
//!   makes it reproduce a fresh instance's run bit for bit.
//!
//! Volume: the seeds in `tests/fuzz_seeds.txt` (one per line, `#` starts a comment; seeds
//! that once found a bug stay there), `CALLS_PER_SEED` calls each. `ROBOFMU_FUZZ_SEEDS=3,17`
//! runs only those seeds; `ROBOFMU_FUZZ_SECONDS=600` adds further seeds, counting up from
//! `ROBOFMU_FUZZ_FIRST_SEED` (default 1000), until that much time has passed.

mod common;

use std::ffi::{c_char, c_int};
use std::panic::{self, AssertUnwindSafe};
use std::ptr;
use std::time::{Duration, Instant};

use common::*;
use modeldesc::{Causality, VariableValue};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use robofmu::control::Law;

const CALLS_PER_SEED: usize = 5_000;
/// Steps of the reset-versus-fresh comparison run.
const REFERENCE_STEPS: usize = 100;

fn pick<T: Copy>(rng: &mut Pcg64, options: &[T]) -> T {
    options[rng.random_range(0..options.len())]
}

/// Values no sane master sets, and a few it does.
const ABSURD: [f64; 15] = [
    0.0,
    -0.0,
    1e-3,
    -1.0,
    7.0,
    1e9,
    1e300,
    -1e300,
    1e-300,
    5e-324,
    f64::MAX,
    f64::MIN,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
];

/// An absurd value one time in three, else an ordinary one (so that initialization succeeds
/// often enough for the driver to reach the stepping states).
fn real(rng: &mut Pcg64) -> f64 {
    if rng.random_range(0..3) == 0 {
        pick(rng, &ABSURD)
    } else {
        rng.random_range(-3.0..3.0)
    }
}

fn integer(rng: &mut Pcg64) -> c_int {
    pick(rng, &[0, 1, 2, 3, -1, 99, c_int::MAX, c_int::MIN])
}

/// Communication step sizes: mostly the usual one, and every kind of wrong one.
const STEP_SIZES: [f64; 16] = [
    1e-3,
    1e-3,
    1e-3,
    1e-3,
    1e-2,
    0.1,
    0.0,
    -0.0,
    -1e-3,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    1e7,
    1e300,
    5e-324,
    1e-12,
];

/// `%` only in doubled runs: a printf-like logger finds no conversion.
fn printf_safe(text: &str) -> bool {
    text.split(|c| c != '%').all(|run| run.len() % 2 == 0)
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Trajectory,
    Plant,
    Controller,
}

impl Kind {
    fn of(model: &str) -> Kind {
        if model.ends_with("_trajectory") {
            Kind::Trajectory
        } else if model.ends_with("_plant") {
            Kind::Plant
        } else {
            Kind::Controller
        }
    }
}

fn random_model(rng: &mut Pcg64) -> String {
    let robot = pick(rng, &["rr", "scara", "ur10"]);
    match rng.random_range(0..8) {
        0 | 1 => format!("{robot}_trajectory"),
        2..=4 => format!("{robot}_plant"),
        _ => format!("{robot}_{}", pick(rng, &Law::ALL).name()),
    }
}

/// The value references the driver picks from, by base type and causality.
struct Variables {
    reals: Vec<u32>,
    integers: Vec<u32>,
    inputs: Vec<u32>,
    outputs: Vec<u32>,
}

fn variables(model: &str) -> Variables {
    let declared = &description(model).model_variables.variables;
    let reals = |causality: Option<Causality>| -> Vec<u32> {
        declared
            .iter()
            .filter(|v| matches!(v.value, VariableValue::Real(_)))
            .filter(|v| causality.is_none_or(|c| v.causality == c))
            .map(|v| v.value_reference)
            .collect()
    };
    Variables {
        reals: reals(None),
        integers: declared
            .iter()
            .filter(|v| matches!(v.value, VariableValue::Integer(_)))
            .map(|v| v.value_reference)
            .collect(),
        inputs: reals(Some(Causality::Input)),
        outputs: reals(Some(Causality::Output)),
    }
}

/// Declared value references mostly, of the wrong type or undeclared now and then.
fn value_references(rng: &mut Pcg64, declared: &[u32], others: &[u32]) -> Vec<u32> {
    let n = pick(rng, &[0usize, 1, 1, 2, 3, 8]);
    (0..n)
        .map(|_| match rng.random_range(0..10) {
            0 => rng.random_range(0..300),
            1 if !others.is_empty() => pick(rng, others),
            _ if !declared.is_empty() => pick(rng, declared),
            _ => rng.random_range(0..300),
        })
        .collect()
}

/// What the driver saw, for the report and for "it reached every path" checks.
#[derive(Default, Debug)]
struct Tally {
    calls: usize,
    ok: usize,
    errors: usize,
    discards: usize,
    plant_steps: usize,
    controller_steps: usize,
    plant_discards: usize,
}

/// An FMU state the driver holds, with what it knows of the instance it came from.
struct Held {
    model: String,
    state: FmuState,
    time: f64,
    start: f64,
}

/// The outputs of `REFERENCE_STEPS` steps with every input a smooth function of the step,
/// as bit patterns; `Err` names the first call that did not return fmi2OK.
fn reference_run(fmu: &Instance, vars: &Variables) -> Result<Vec<u64>, String> {
    let api = api();
    let expect = |what: &str, status: Status| {
        if status == OK {
            Ok(())
        } else {
            Err(format!("{what} returned {status}: {:?}", fmu.messages().last()))
        }
    };
    let mut bits = Vec::new();
    let mut outputs = vec![0.0; vars.outputs.len()];
    // SAFETY (test code): `fmu.c` is a live instance; every array has the stated length.
    unsafe {
        expect(
            "fmi2SetupExperiment",
            (api.fmi2SetupExperiment)(fmu.c, 0, 0.0, 0.0, 0, 0.0),
        )?;
        expect("fmi2EnterInitializationMode", (api.fmi2EnterInitializationMode)(fmu.c))?;
        expect("fmi2ExitInitializationMode", (api.fmi2ExitInitializationMode)(fmu.c))?;
        for k in 0..REFERENCE_STEPS {
            let inputs: Vec<f64> = (0..vars.inputs.len())
                .map(|i| 0.3 * (0.05 * k as f64 + i as f64).sin())
                .collect();
            expect(
                "fmi2SetReal",
                (api.fmi2SetReal)(fmu.c, vars.inputs.as_ptr(), inputs.len(), inputs.as_ptr()),
            )?;
            expect("fmi2DoStep", (api.fmi2DoStep)(fmu.c, k as f64 * 1e-3, 1e-3, 1))?;
            expect(
                "fmi2GetReal",
                (api.fmi2GetReal)(fmu.c, vars.outputs.as_ptr(), outputs.len(), outputs.as_mut_ptr()),
            )?;
            bits.extend(outputs.iter().map(|v| v.to_bits()));
        }
    }
    Ok(bits)
}

/// What one random call did, beyond its status, for the invariants checked after it.
#[derive(Default)]
struct Effects {
    /// fmi2GetReal returned these values.
    read: Option<Vec<f64>>,
    /// A step from this communication point was discarded.
    discarded_from: Option<f64>,
    /// A step succeeded, and its outputs are still to be checked.
    stepped: bool,
}

/// One seed's random master: the current instance and what it knows about it.
struct Driver<'a> {
    seed: u64,
    call: usize,
    rng: Pcg64,
    fmu: Instance,
    vars: Variables,
    held: Vec<Held>,
    serialized: Vec<Vec<c_char>>,
    /// The start time of the experiment and the FMU's time, as far as the driver knows.
    start: f64,
    time: f64,
    tally: &'a mut Tally,
}

impl Driver<'_> {
    fn kind(&self) -> Kind {
        Kind::of(&self.fmu.model)
    }

    /// One call of a random function with random arguments: its status and effects.
    fn random_call(&mut self) -> (Status, Effects) {
        let api = api();
        let choice = self.rng.random_range(0..42);
        let mut effects = Effects::default();
        let c = self.fmu.c;
        let rng = &mut self.rng;
        let vrs = if matches!(choice, 16 | 17) {
            value_references(rng, &self.vars.integers, &self.vars.reals)
        } else {
            value_references(rng, &self.vars.reals, &self.vars.integers)
        };
        let nvr = vrs.len();
        let vr_ptr = if nvr > 0 && rng.random_range(0..12) == 0 {
            ptr::null()
        } else {
            vrs.as_ptr()
        };
        let mut ints = vec![0 as c_int; nvr];
        // SAFETY (test code): every pointer passed is NULL, a live instance or state of this
        // library, or an array of the stated length; the library must cope with the rest
        // (wrong states, foreign pointers of its own, absurd values).
        let status = unsafe {
            match choice {
                0 => {
                    let start = if rng.random_range(0..2) == 0 { 0.0 } else { real(rng) };
                    let stop = real(rng) + if rng.random_range(0..2) == 0 { 1e6 } else { 0.0 };
                    let status = (api.fmi2SetupExperiment)(c, 0, 0.0, start, rng.random_range(0..2), stop);
                    if status == OK {
                        (self.start, self.time) = (start, start);
                    }
                    status
                }
                1 | 2 => {
                    let status = (api.fmi2EnterInitializationMode)(c);
                    if status == OK {
                        self.time = self.start;
                    }
                    status
                }
                3 | 4 => (api.fmi2ExitInitializationMode)(c),
                5 => (api.fmi2Terminate)(c),
                6 => self.reset(),
                7..=9 => {
                    let mut values = vec![0.0; nvr];
                    let status = (api.fmi2GetReal)(c, vr_ptr, nvr, values.as_mut_ptr());
                    effects.read = Some(values);
                    status
                }
                10..=15 => {
                    let values: Vec<f64> = (0..nvr).map(|_| real(rng)).collect();
                    (api.fmi2SetReal)(c, vr_ptr, nvr, values.as_ptr())
                }
                16 => (api.fmi2GetInteger)(c, vr_ptr, nvr, ints.as_mut_ptr()),
                17 => {
                    let values: Vec<c_int> = (0..nvr).map(|_| integer(rng)).collect();
                    (api.fmi2SetInteger)(c, vr_ptr, nvr, values.as_ptr())
                }
                18 => match rng.random_range(0..4) {
                    0 => (api.fmi2GetBoolean)(c, vr_ptr, nvr, ints.as_mut_ptr()),
                    1 => (api.fmi2SetBoolean)(c, vr_ptr, nvr, ints.as_ptr()),
                    2 => {
                        let mut strings = vec![ptr::null::<c_char>(); nvr];
                        (api.fmi2GetString)(c, vr_ptr, nvr, strings.as_mut_ptr())
                    }
                    _ => {
                        let texts = vec![c"50%s #r1#".as_ptr(); nvr];
                        (api.fmi2SetString)(c, vr_ptr, nvr, texts.as_ptr())
                    }
                },
                19..=24 => {
                    let from = match rng.random_range(0..6) {
                        0 => real(rng),
                        1 => self.time + pick(rng, &[1e-3, -1e-3, 1e-15]),
                        _ => self.time,
                    };
                    let h = pick(rng, &STEP_SIZES);
                    let no_set_state_prior = rng.random_range(0..2);
                    self.step(from, h, no_set_state_prior, &mut effects)
                }
                25 => self.get_state(),
                26 if !self.held.is_empty() => {
                    let entry = &self.held[rng.random_range(0..self.held.len())];
                    let status = (api.fmi2SetFMUstate)(c, entry.state);
                    if status == OK {
                        (self.start, self.time) = (entry.start, entry.time);
                    }
                    status
                }
                27 if !self.held.is_empty() => {
                    let index = rng.random_range(0..self.held.len());
                    let mut state = self.held[index].state;
                    let status = (api.fmi2FreeFMUstate)(c, &mut state);
                    if status == OK {
                        assert!(state.is_null(), "seed {}: a freed state is not NULLed", self.seed);
                        self.held.swap_remove(index);
                    }
                    status
                }
                28 if !self.held.is_empty() => self.serialize_state(),
                29 if !self.serialized.is_empty() => self.deserialize_state(),
                30 => {
                    let kind = pick(rng, &[0, 1, 2, 3, -1, 99]);
                    let (mut real_value, mut integer_value, mut text) = (0.0, 0, ptr::null());
                    match rng.random_range(0..5) {
                        0 => (api.fmi2GetRealStatus)(c, kind, &mut real_value),
                        1 => (api.fmi2GetBooleanStatus)(c, kind, &mut integer_value),
                        2 => (api.fmi2GetIntegerStatus)(c, kind, &mut integer_value),
                        3 => (api.fmi2GetStringStatus)(c, kind, &mut text),
                        _ => (api.fmi2GetStatus)(c, kind, &mut integer_value),
                    }
                }
                31 => {
                    // Never switches the status categories off: errors must stay visible.
                    let names = [
                        c"logCalls".as_ptr(),
                        c"logAll".as_ptr(),
                        c"logStatusDiscard".as_ptr(),
                        c"bogus%s#".as_ptr(),
                    ];
                    if rng.random_range(0..3) == 0 {
                        (api.fmi2SetDebugLogging)(c, 0, 1, names.as_ptr())
                    } else {
                        let first = rng.random_range(0..names.len());
                        let n = rng.random_range(0..=names.len() - first);
                        (api.fmi2SetDebugLogging)(c, 1, n, names[first..].as_ptr())
                    }
                }
                32 => {
                    let (mut value, order) = (0.0, 1);
                    match rng.random_range(0..4) {
                        0 => (api.fmi2GetDirectionalDerivative)(c, vr_ptr, nvr, vr_ptr, nvr, &1.0, &mut value),
                        1 => (api.fmi2SetRealInputDerivatives)(c, vr_ptr, nvr, &order, &1.0),
                        2 => (api.fmi2GetRealOutputDerivatives)(c, vr_ptr, nvr, &order, &mut value),
                        _ => (api.fmi2CancelStep)(c),
                    }
                }
                33..=35 => self.initialize(),
                36..=40 => self.step_burst(&mut effects),
                _ => self.replace_instance(),
            }
        };
        (status, effects)
    }

    fn reset(&mut self) -> Status {
        // SAFETY (test code): a live instance.
        let status = unsafe { (api().fmi2Reset)(self.fmu.c) };
        if status == OK {
            (self.start, self.time) = (0.0, 0.0);
        }
        status
    }

    /// One fmi2DoStep, tallied.
    fn step(&mut self, from: f64, h: f64, no_set_state_prior: c_int, effects: &mut Effects) -> Status {
        // SAFETY (test code): a live instance.
        let status = unsafe { (api().fmi2DoStep)(self.fmu.c, from, h, no_set_state_prior) };
        let kind = self.kind();
        match status {
            OK => {
                self.time = from + h;
                effects.stepped = true;
                match kind {
                    Kind::Plant => self.tally.plant_steps += 1,
                    Kind::Controller => self.tally.controller_steps += 1,
                    Kind::Trajectory => {}
                }
            }
            DISCARD => {
                effects.discarded_from = Some(from);
                if kind == Kind::Plant {
                    self.tally.plant_discards += 1;
                }
            }
            _ => {}
        }
        status
    }

    /// What a master does first: setup, enter, exit (stopping at a failure).
    fn initialize(&mut self) -> Status {
        let api = api();
        let start = pick(&mut self.rng, &[0.0, 0.0, 2.0, -1.5, 1e6]);
        // SAFETY (test code): a live instance.
        unsafe {
            let mut status = (api.fmi2SetupExperiment)(self.fmu.c, 0, 0.0, start, 0, 0.0);
            if status == OK {
                (self.start, self.time) = (start, start);
                status = (api.fmi2EnterInitializationMode)(self.fmu.c);
            }
            if status == OK {
                status = (api.fmi2ExitInitializationMode)(self.fmu.c);
            }
            status
        }
    }

    /// What a master does then: a burst of steps, setting every input before each (an
    /// absurd value now and then) and reading every output after; stops at a failure.
    fn step_burst(&mut self, effects: &mut Effects) -> Status {
        for _ in 0..self.rng.random_range(1..60) {
            let rng = &mut self.rng;
            let inputs: Vec<f64> = (0..self.vars.inputs.len())
                .map(|_| {
                    if rng.random_range(0..50) == 0 {
                        real(rng)
                    } else {
                        rng.random_range(-1.0..1.0)
                    }
                })
                .collect();
            let h = if rng.random_range(0..20) == 0 {
                pick(rng, &STEP_SIZES)
            } else {
                1e-3
            };
            let inputs_ptr = self.vars.inputs.as_ptr();
            // SAFETY (test code): a live instance and arrays of the stated length.
            let mut status = unsafe { (api().fmi2SetReal)(self.fmu.c, inputs_ptr, inputs.len(), inputs.as_ptr()) };
            if status == OK {
                status = self.step(self.time, h, 1, effects);
            }
            if status == OK {
                effects.stepped = false;
                status = self.check_outputs_after_step();
            }
            if status != OK {
                return status;
            }
        }
        OK
    }

    /// After an fmi2OK step, every output must be finite, or reading it must fail with a
    /// message; returns the status of that read.
    fn check_outputs_after_step(&self) -> Status {
        let (seed, call, fmu) = (self.seed, self.call, &self.fmu);
        fmu.clear_log();
        let outputs = &self.vars.outputs;
        let mut values = vec![f64::NAN; outputs.len()];
        // SAFETY (test code): a live instance and arrays of the stated length.
        let read = unsafe { (api().fmi2GetReal)(fmu.c, outputs.as_ptr(), outputs.len(), values.as_mut_ptr()) };
        match read {
            OK => assert!(
                values.iter().all(|v| v.is_finite()),
                "seed {seed}, call {call} ({}): outputs {values:?} after an fmi2OK step",
                fmu.model
            ),
            ERROR => assert!(
                fmu.messages().iter().any(|m| m.status == ERROR),
                "seed {seed}, call {call} ({}): fmi2GetReal failed silently",
                fmu.model
            ),
            other => panic!(
                "seed {seed}, call {call} ({}): fmi2GetReal after a step returned {other}",
                fmu.model
            ),
        }
        read
    }

    /// A new state, or the standard's update of one held before.
    fn get_state(&mut self) -> Status {
        let reuse = !self.held.is_empty() && self.rng.random_range(0..3) == 0;
        let index = if reuse {
            self.rng.random_range(0..self.held.len())
        } else {
            0
        };
        let mut state = if reuse { self.held[index].state } else { ptr::null_mut() };
        // SAFETY (test code): a live instance; `state` is NULL or a live state.
        let status = unsafe { (api().fmi2GetFMUstate)(self.fmu.c, &mut state) };
        if status == OK {
            let entry = Held {
                model: self.fmu.model.clone(),
                state,
                time: self.time,
                start: self.start,
            };
            if reuse {
                self.held[index] = entry;
            } else {
                self.held.push(entry);
            }
        }
        status
    }

    fn serialize_state(&mut self) -> Status {
        let api = api();
        let state = self.held[self.rng.random_range(0..self.held.len())].state;
        let mut size = 0;
        // SAFETY (test code): a live instance and state; `bytes` has `size` bytes.
        unsafe {
            let status = (api.fmi2SerializedFMUstateSize)(self.fmu.c, state, &mut size);
            if status == OK {
                let mut bytes = vec![0 as c_char; size];
                let status = (api.fmi2SerializeFMUstate)(self.fmu.c, state, bytes.as_mut_ptr(), size);
                assert_eq!(status, OK, "seed {}: fmi2SerializeFMUstate", self.seed);
                self.serialized.push(bytes);
            }
            status
        }
    }

    /// A serialized state, often with a byte changed or cut short.
    fn deserialize_state(&mut self) -> Status {
        let rng = &mut self.rng;
        let mut bytes = self.serialized[rng.random_range(0..self.serialized.len())].clone();
        if !bytes.is_empty() && rng.random_range(0..2) == 0 {
            let i = rng.random_range(0..bytes.len());
            bytes[i] = bytes[i].wrapping_add(rng.random_range(1..=255u8) as c_char);
        }
        if !bytes.is_empty() && rng.random_range(0..4) == 0 {
            bytes.truncate(rng.random_range(0..bytes.len()));
        }
        let mut state = ptr::null_mut();
        // SAFETY (test code): a live instance; `bytes` has the stated length.
        let status = unsafe { (api().fmi2DeSerializeFMUstate)(self.fmu.c, bytes.as_ptr(), bytes.len(), &mut state) };
        if status == OK {
            // Its time is not known here: a later step from `time` may be refused.
            self.held.push(Held {
                model: self.fmu.model.clone(),
                state,
                time: self.time,
                start: self.start,
            });
        }
        status
    }

    /// Free the instance in whatever state it is (checking now and then that fmi2Reset
    /// still recovers it fully), sometimes after a refused instantiation, and go on with
    /// another FMU; states of the old one stay held and must be refused by the new one if
    /// foreign.
    fn replace_instance(&mut self) -> Status {
        let (seed, call) = (self.seed, self.call);
        if self.rng.random_range(0..2) == 0 {
            assert_reset_equals_fresh(seed, &self.fmu, &self.vars);
        }
        let model = random_model(&mut self.rng);
        let refused = match self.rng.random_range(0..4) {
            0 => Some(Instance::with(&model, "{not-a-guid%d}", CO_SIMULATION, None, true)),
            1 => Some(Instance::with(&model, &guid(&model), MODEL_EXCHANGE, None, true)),
            _ => None,
        };
        if let Some(outcome) = refused {
            let log = outcome
                .err()
                .unwrap_or_else(|| panic!("seed {seed}, call {call}: a bad fmi2Instantiate was accepted"));
            assert!(
                log.iter().any(|m| m.status == ERROR && printf_safe(&m.text)),
                "seed {seed}, call {call}: fmi2Instantiate refused without a printf-safe message: {log:?}"
            );
        }
        let logging_on = self.rng.random_range(0..2) == 0;
        self.fmu = Instance::with(&model, &guid(&model), CO_SIMULATION, None, logging_on)
            .unwrap_or_else(|log| panic!("seed {seed}, call {call}: {model}: {log:?}"));
        self.vars = variables(&model);
        (self.start, self.time) = (0.0, 0.0);
        OK
    }

    /// The invariants of the module's documentation, after one call.
    fn check(&mut self, status: Status, effects: &Effects) {
        let (seed, call, model) = (self.seed, self.call, self.fmu.model.clone());
        self.tally.calls += 1;
        let messages = self.fmu.messages();
        assert!(
            [OK, WARNING, DISCARD, ERROR].contains(&status),
            "seed {seed}, call {call} ({model}): status {status}: {messages:?}"
        );
        for message in &messages {
            assert!(
                printf_safe(&message.text),
                "seed {seed}: unescaped %: {:?}",
                message.text
            );
            assert!(
                !message.text.contains("internal error"),
                "seed {seed}, call {call} ({model}): a panic was caught: {message:?}"
            );
        }
        match status {
            OK => self.tally.ok += 1,
            ERROR => {
                self.tally.errors += 1;
                assert!(
                    messages.iter().any(|m| m.status == ERROR),
                    "seed {seed}, call {call} ({model}): fmi2Error without a message"
                );
            }
            DISCARD => {
                self.tally.discards += 1;
                assert!(
                    messages
                        .iter()
                        .any(|m| m.status == DISCARD && m.category == "logStatusDiscard"),
                    "seed {seed}, call {call} ({model}): fmi2Discard without a message"
                );
            }
            _ => {}
        }
        if let (OK, Some(values)) = (status, &effects.read) {
            assert!(
                values.iter().all(|v| v.is_finite()),
                "seed {seed}, call {call} ({model}): fmi2GetReal = {values:?} with fmi2OK"
            );
        }
        if let Some(from) = effects.discarded_from {
            let mut last_successful = f64::NAN;
            // SAFETY (test code): a live instance, a valid out pointer.
            let status = unsafe { (api().fmi2GetRealStatus)(self.fmu.c, LAST_SUCCESSFUL_TIME, &mut last_successful) };
            assert_eq!(
                status, OK,
                "seed {seed}, call {call}: fmi2GetRealStatus after a discard"
            );
            assert_eq!(
                last_successful, from,
                "seed {seed}, call {call} ({model}): fmi2LastSuccessfulTime after a discarded step"
            );
        }
        if effects.stepped {
            // No step may leave a non-finite output behind fmi2OK.
            self.check_outputs_after_step();
        }
    }

    fn run(mut self) {
        let api = api();
        for call in 0..CALLS_PER_SEED {
            self.call = call;
            self.fmu.clear_log();
            let (status, effects) = self.random_call();
            self.check(status, &effects);
            // Like a master, usually recover from the error state at once, so that the
            // driver spends its calls in every state, not mostly in the error state.
            if status == ERROR && self.rng.random_range(0..4) != 0 {
                assert_eq!(self.reset(), OK, "seed {}, call {call}: fmi2Reset", self.seed);
            }
        }
        assert_reset_equals_fresh(self.seed, &self.fmu, &self.vars);
        let holder = Instance::new("rr_trajectory");
        for mut entry in self.held {
            // SAFETY (test code): each state is live and freed once.
            let status = unsafe { (api.fmi2FreeFMUstate)(holder.c, &mut entry.state) };
            assert_eq!(
                status, OK,
                "seed {}: fmi2FreeFMUstate of a {} state",
                self.seed, entry.model
            );
        }
    }
}

/// fmi2Reset, then the reference run, must equal the reference run of a fresh instance.
fn assert_reset_equals_fresh(seed: u64, fmu: &Instance, vars: &Variables) {
    // SAFETY (test code): a live instance.
    let status = unsafe { (api().fmi2Reset)(fmu.c) };
    assert_eq!(
        status,
        OK,
        "seed {seed}: fmi2Reset of {}: {:?}",
        fmu.model,
        fmu.messages()
    );
    let fresh = Instance::new(&fmu.model);
    let expected = reference_run(&fresh, vars).unwrap_or_else(|e| panic!("seed {seed}: fresh {}: {e}", fmu.model));
    let after_reset = reference_run(fmu, vars).unwrap_or_else(|e| panic!("seed {seed}: reset {}: {e}", fmu.model));
    assert!(
        expected == after_reset,
        "seed {seed}: a reset {} does not reproduce a fresh run",
        fmu.model
    );
}

fn drive(seed: u64, tally: &mut Tally) {
    let mut rng = Pcg64::seed_from_u64(seed);
    let fmu = Instance::new(&random_model(&mut rng));
    let vars = variables(&fmu.model);
    Driver {
        seed,
        call: 0,
        rng,
        fmu,
        vars,
        held: Vec::new(),
        serialized: Vec::new(),
        start: 0.0,
        time: 0.0,
        tally,
    }
    .run();
}

/// The seeds of `tests/fuzz_seeds.txt`, or of `ROBOFMU_FUZZ_SEEDS`.
fn listed_seeds() -> Vec<u64> {
    let parse = |text: &str| -> u64 { text.trim().parse().unwrap_or_else(|e| panic!("seed {text:?}: {e}")) };
    if let Ok(list) = std::env::var("ROBOFMU_FUZZ_SEEDS") {
        return list.split(',').filter(|s| !s.trim().is_empty()).map(parse).collect();
    }
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fuzz_seeds.txt");
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    text.lines()
        .map(|line| line.split('#').next().unwrap_or(""))
        .filter(|line| !line.trim().is_empty())
        .map(parse)
        .collect()
}

fn env_number(name: &str) -> Option<u64> {
    std::env::var(name)
        .ok()
        .map(|v| v.parse().unwrap_or_else(|e| panic!("{name}={v:?}: {e}")))
}

fn run_seed(seed: u64, tally: &mut Tally) {
    if let Err(cause) = panic::catch_unwind(AssertUnwindSafe(|| drive(seed, tally))) {
        eprintln!("seed {seed} failed; rerun it alone with ROBOFMU_FUZZ_SEEDS={seed}");
        panic::resume_unwind(cause);
    }
}

#[test]
fn random_call_sequences_never_crash_and_always_explain_errors() {
    let started = Instant::now();
    let seeds = listed_seeds();
    assert!(!seeds.is_empty(), "no seeds to run");
    let mut tally = Tally::default();
    for &seed in &seeds {
        run_seed(seed, &mut tally);
    }
    let mut extra = 0;
    if let Some(seconds) = env_number("ROBOFMU_FUZZ_SECONDS") {
        let mut seed = env_number("ROBOFMU_FUZZ_FIRST_SEED").unwrap_or(1000);
        while started.elapsed() < Duration::from_secs(seconds) {
            run_seed(seed, &mut tally);
            seed += 1;
            extra += 1;
        }
    }
    eprintln!(
        "{} seeds ({} listed, {extra} extra), {tally:?}, {:.1} s",
        seeds.len() + extra,
        seeds.len(),
        started.elapsed().as_secs_f64()
    );
    // The driver must reach the working, the failing and the discarding paths of every
    // kind, or it proves little.
    if std::env::var_os("ROBOFMU_FUZZ_SEEDS").is_none() {
        assert!(tally.errors * 5 > tally.calls, "too few errors provoked: {tally:?}");
        assert!(tally.ok * 5 > tally.calls, "too few successful calls: {tally:?}");
        assert!(tally.plant_steps > 100 && tally.controller_steps > 100, "{tally:?}");
        assert!(tally.plant_discards > 0, "no plant step was discarded: {tally:?}");
    }
}
