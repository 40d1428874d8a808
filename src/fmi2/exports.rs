//! The exported FMI 2.0 co-simulation functions.
//!
//! Each export's safety contract is the FMI 2.0 standard's (valid arrays of the stated
//! length, components from `fmi2Instantiate` not yet freed, …); within that contract every
//! input is checked and no call can crash the process.
#![allow(non_snake_case, clippy::missing_safety_doc)]

use std::ffi::{CStr, CString, c_char, c_int};
use std::fmt;
use std::ptr;

use super::component::{
    ANY_BUT_FATAL, COMPONENT_MAGIC, Component, GET_VALUES, Mode, Modes, ONLY_INITIALIZATION, ONLY_INSTANTIATED,
    ONLY_STEP_COMPLETE, OUTPUT_DERIVATIVES, SET_VALUES, STATE_MAGIC, STATUS, SavedState, TERMINATE, why_not_settable,
};
use super::logger::{Category, Logger};
use super::panic;
use super::resource::resource_path;
use super::types::*;
use crate::fmu::{BaseType, Instance, Model, ModelVariant, StepFailure, StepRejection, VariableError};

// ---------------------------------------------------------------------------------------
// Pointer helpers: the only places raw pointers from the importer are turned into
// references.

/// The component behind `c`, or `None` for NULL or a pointer that is not a live component.
fn component<'a>(c: Fmi2Component) -> Option<&'a mut Component> {
    let pointer = c.cast::<Component>();
    if pointer.is_null() || !pointer.is_aligned() {
        return None;
    }
    // SAFETY: by the FMI contract a non-NULL component is a pointer returned by
    // fmi2Instantiate (a live `Box<Component>`) and not yet passed to fmi2FreeInstance.
    // Every pointer this library hands out starts with a u64 magic (`repr(C)`), so reading
    // it first is in bounds even for a mixed-up FMU-state pointer, which is then refused.
    if unsafe { pointer.cast::<u64>().read() } != COMPONENT_MAGIC {
        return None;
    }
    // SAFETY: it is a live component (above), and the importer never uses one instance from
    // two threads at once, so this is the only reference to it during the call.
    Some(unsafe { &mut *pointer })
}

fn fits<T>(n: usize) -> bool {
    n <= isize::MAX as usize / size_of::<T>().max(1)
}

/// The importer's array of `n` elements, or `None` if it is NULL (or misaligned) with n > 0.
fn array_in<'a, T>(pointer: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        return Some(&[]);
    }
    if pointer.is_null() || !pointer.is_aligned() || !fits::<T>(n) {
        return None;
    }
    // SAFETY: the FMI contract says `pointer` addresses `n` initialized elements that stay
    // valid and unmodified during the call; NULL, misalignment and overflow are excluded.
    Some(unsafe { std::slice::from_raw_parts(pointer, n) })
}

/// The importer's output array of `n` elements, or `None` if it is NULL with n > 0.
fn array_out<'a, T>(pointer: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        return Some(&mut []);
    }
    if pointer.is_null() || !pointer.is_aligned() || !fits::<T>(n) {
        return None;
    }
    // SAFETY: the FMI contract says `pointer` addresses `n` writable elements owned by the
    // importer for the duration of the call and not aliased by our inputs.
    Some(unsafe { std::slice::from_raw_parts_mut(pointer, n) })
}

/// One output value, e.g. `size_t* size`.
fn out_value<'a, T>(pointer: *mut T) -> Option<&'a mut T> {
    if pointer.is_null() || !pointer.is_aligned() {
        return None;
    }
    // SAFETY: non-NULL, aligned, and by the FMI contract a writable `T` for this call.
    Some(unsafe { &mut *pointer })
}

/// A NUL-terminated string from the importer, or `None` for NULL.
fn c_str<'a>(pointer: *const c_char) -> Option<&'a CStr> {
    if pointer.is_null() {
        return None;
    }
    // SAFETY: the FMI contract says a non-NULL fmi2String is NUL-terminated and valid for
    // the duration of the call.
    Some(unsafe { CStr::from_ptr(pointer) })
}

/// The saved state behind `state`, or `None` if it is not one of ours.
fn saved_state<'a>(state: Fmi2FmuState) -> Option<&'a mut SavedState> {
    let pointer = state.cast::<SavedState>();
    if pointer.is_null() || !pointer.is_aligned() {
        return None;
    }
    // SAFETY: by the FMI contract a non-NULL fmi2FMUstate was returned by fmi2GetFMUstate or
    // fmi2DeSerializeFMUstate (a live `Box<SavedState>`) and not yet freed; like every
    // pointer of ours it starts with a u64 magic, read first so anything else is refused.
    if unsafe { pointer.cast::<u64>().read() } != STATE_MAGIC {
        return None;
    }
    // SAFETY: a live saved state (above), used by one call at a time.
    Some(unsafe { &mut *pointer })
}

// ---------------------------------------------------------------------------------------
// The common frame.

impl Component {
    fn log(&mut self, status: Fmi2Status, category: Category, message: fmt::Arguments) {
        self.logger.log(status, category, message);
    }

    /// Log an error and return `fmi2Error`.
    fn fail(&mut self, message: fmt::Arguments) -> Fmi2Status {
        self.logger.log(Fmi2Status::Error, Category::Error, message);
        Fmi2Status::Error
    }

    fn trace(&mut self, message: fmt::Arguments) {
        if self.logger.is_enabled(Category::Calls) {
            self.logger.log(Fmi2Status::Ok, Category::Calls, message);
        }
    }
}

/// `name (valueReference vr)` of a variable, or `valueReference vr` if unknown.
struct Label<'a>(&'a Instance, BaseType, u32);

impl fmt::Display for Label<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0.variable(self.1, self.2) {
            Some(variable) => write!(f, "{} (valueReference {})", variable.name, self.2),
            None => write!(f, "valueReference {}", self.2),
        }
    }
}

/// Run `body` for the component `c` if `c` is one and it is in one of `allowed`; contain
/// panics; an `fmi2Error` result moves the component to the error state.
fn call(
    c: Fmi2Component,
    function: &'static str,
    allowed: Modes,
    body: impl FnOnce(&mut Component) -> Fmi2Status,
) -> Fmi2Status {
    let outcome = panic::guard(|| {
        let Some(component) = component(c) else {
            return Fmi2Status::Error;
        };
        if !allowed.contains(component.mode) {
            let mode = component.mode;
            let status = component.fail(format_args!("{function} is not allowed in {}", mode.phrase()));
            if mode != Mode::Fatal {
                component.mode = Mode::Error;
            }
            return status;
        }
        component.trace(format_args!("{function}"));
        let status = body(component);
        if status == Fmi2Status::Error && component.mode != Mode::Fatal {
            component.mode = Mode::Error;
        }
        status
    });
    outcome.unwrap_or_else(|message| {
        // The component may be inconsistent after a panic: report it and mark it erroneous.
        // If a recovery function itself panicked, nothing can repair the instance: fatal.
        let fatal = matches!(function, "fmi2Reset" | "fmi2SetFMUstate");
        let _ = panic::guard(|| {
            if let Some(component) = component(c) {
                if fatal {
                    component.mode = Mode::Fatal;
                    component.log(
                        Fmi2Status::Fatal,
                        Category::Fatal,
                        format_args!("{function}: internal error: {message}"),
                    );
                } else {
                    component.fail(format_args!("{function}: internal error: {message}"));
                    if component.mode != Mode::Fatal {
                        component.mode = Mode::Error;
                    }
                }
            }
        });
        // fmi2Error even then: the brief of this ABI is that a panic surfaces as fmi2Error.
        Fmi2Status::Error
    })
}

// ---------------------------------------------------------------------------------------
// Inquire version numbers and set debug logging.

#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: Fmi2Component,
    logging_on: Fmi2Boolean,
    n_categories: usize,
    categories: *const Fmi2String,
) -> Fmi2Status {
    const F: &str = "fmi2SetDebugLogging";
    call(c, F, ANY_BUT_FATAL, |component| {
        let Some(pointers) = array_in(categories, n_categories) else {
            return component.fail(format_args!("{F}: categories is NULL but nCategories = {n_categories}"));
        };
        let mut names: Vec<&[u8]> = Vec::with_capacity(pointers.len());
        for (i, &pointer) in pointers.iter().enumerate() {
            match c_str(pointer) {
                Some(name) => names.push(name.to_bytes()),
                None => return component.fail(format_args!("{F}: categories[{i}] is NULL")),
            }
        }
        match component.logger.set_debug_logging(logging_on != FMI2_FALSE, &names) {
            Ok(()) => Fmi2Status::Ok,
            Err(unknown) => {
                let unknown = String::from_utf8_lossy(unknown).into_owned();
                let known: Vec<&str> = crate::fmu::LOG_CATEGORIES.iter().map(|c| c.0).collect();
                component.fail(format_args!(
                    "{F}: unknown log category {unknown:?} (known: {})",
                    known.join(", ")
                ))
            }
        }
    })
}

// ---------------------------------------------------------------------------------------
// Creation and destruction of instances.

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: Fmi2String,
    fmu_type: c_int,
    fmu_guid: Fmi2String,
    fmu_resource_location: Fmi2String,
    functions: *const Fmi2CallbackFunctions,
    _visible: Fmi2Boolean,
    logging_on: Fmi2Boolean,
) -> Fmi2Component {
    panic::install_hook();
    panic::guard(|| {
        let callbacks = if functions.is_null() || !functions.is_aligned() {
            return ptr::null_mut();
        } else {
            // SAFETY: non-NULL, aligned, and by the FMI contract an fmi2CallbackFunctions
            // that lives for the call; copied, so we keep no pointer to it.
            unsafe { *functions }
        };
        let name = c_str(instance_name).filter(|name| !name.is_empty()).map(CString::from);
        let has_name = name.is_some();
        let mut logger = Logger::new(
            callbacks.logger,
            callbacks.component_environment,
            name.unwrap_or_else(|| c"(unnamed)".into()),
            logging_on != FMI2_FALSE,
        );
        let mut refuse = |message: fmt::Arguments| {
            logger.log(Fmi2Status::Error, Category::Error, message);
            ptr::null_mut()
        };
        if !has_name {
            return refuse(format_args!("fmi2Instantiate: instanceName must be a non-empty string"));
        }
        if fmu_type != FMI2_CO_SIMULATION {
            return refuse(format_args!(
                "fmi2Instantiate: fmuType = {fmu_type}, but this FMU supports co-simulation \
                 only (fmi2CoSimulation = {FMI2_CO_SIMULATION})"
            ));
        }
        let Some(guid) = c_str(fmu_guid) else {
            return refuse(format_args!("fmi2Instantiate: fmuGUID is NULL"));
        };
        let guid = guid.to_string_lossy();
        let resource_location = c_str(fmu_resource_location);
        let decoded = resource_location.map(|uri| resource_path(uri.to_bytes()));
        let resource_dir = decoded.as_ref().and_then(|decoded| decoded.as_ref().ok()).cloned();
        // `robofmu build --noop` FMUs carry resources/noop (see crate::fmu::noop).
        let variant = ModelVariant::from_resources(resource_dir.as_deref());
        let instance = match Instance::from_guid_in(&guid, variant, resource_dir.as_deref()) {
            Ok(instance) => instance,
            Err(error) => return refuse(format_args!("fmi2Instantiate: {error}")),
        };
        if let (Some(uri), Some(Err(reason))) = (resource_location, decoded) {
            logger.log(
                Fmi2Status::Warning,
                Category::Warning,
                format_args!(
                    "fmi2Instantiate: ignoring fmuResourceLocation {:?}: {reason}",
                    uri.to_string_lossy()
                ),
            );
        }
        let mut component = Box::new(Component {
            magic: COMPONENT_MAGIC,
            instance,
            mode: Mode::Instantiated,
            logger,
            resource_dir,
            returned_strings: Vec::new(),
        });
        let resources = component.resource_dir.clone();
        let id = component.instance.model_identifier().to_owned();
        component.trace(format_args!(
            "fmi2Instantiate: {id}, GUID {guid}, resources {resources:?}, model {variant:?}"
        ));
        Box::into_raw(component).cast()
    })
    .unwrap_or(ptr::null_mut())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeInstance(c: Fmi2Component) {
    let _ = panic::guard(|| {
        // Freeing is allowed in every state (even fatal), so that no importer leaks us.
        let Some(component) = component(c) else {
            return;
        };
        component.trace(format_args!("fmi2FreeInstance"));
        component.magic = 0;
        // SAFETY: `c` is a live `Box<Component>` from fmi2Instantiate (checked above); the
        // importer does not use it after this call, and the magic is cleared first so a
        // second free is refused rather than performed.
        drop(unsafe { Box::from_raw(c.cast::<Component>()) });
    });
}

// ---------------------------------------------------------------------------------------
// Experiment, initialization, termination, reset.

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: Fmi2Component,
    _tolerance_defined: Fmi2Boolean,
    _tolerance: Fmi2Real,
    start_time: Fmi2Real,
    stop_time_defined: Fmi2Boolean,
    stop_time: Fmi2Real,
) -> Fmi2Status {
    const F: &str = "fmi2SetupExperiment";
    call(c, F, ONLY_INSTANTIATED, |component| {
        let stop = (stop_time_defined != FMI2_FALSE).then_some(stop_time);
        match component.instance.setup_experiment(start_time, stop) {
            Ok(()) => Fmi2Status::Ok,
            Err(reason) => component.fail(format_args!(
                "{F}: {reason} (startTime = {start_time}, stopTime = {stop:?})"
            )),
        }
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> Fmi2Status {
    call(c, "fmi2EnterInitializationMode", ONLY_INSTANTIATED, |component| {
        component.instance.enter_initialization();
        component.mode = Mode::Initialization;
        Fmi2Status::Ok
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> Fmi2Status {
    const F: &str = "fmi2ExitInitializationMode";
    call(c, F, ONLY_INITIALIZATION, |component| {
        match component.instance.exit_initialization() {
            Ok(()) => {
                component.mode = Mode::StepComplete;
                Fmi2Status::Ok
            }
            Err(VariableError {
                value_reference,
                reason,
            }) => {
                // A parameter check names a Real or an Integer parameter (value references
                // are unique across types in these FMUs): label it with the one declared.
                let base_type = [BaseType::Real, BaseType::Integer, BaseType::Boolean]
                    .into_iter()
                    .find(|t| component.instance.variable(*t, value_reference).is_some())
                    .unwrap_or(BaseType::Real);
                let label = Label(&component.instance, base_type, value_reference);
                let label = label.to_string();
                component.fail(format_args!("{F}: invalid parameter {label}: {reason}"))
            }
        }
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Terminate(c: Fmi2Component) -> Fmi2Status {
    call(c, "fmi2Terminate", TERMINATE, |component| {
        component.mode = Mode::Terminated;
        Fmi2Status::Ok
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Reset(c: Fmi2Component) -> Fmi2Status {
    call(c, "fmi2Reset", ANY_BUT_FATAL, |component| {
        component.instance.reset();
        component.mode = Mode::Instantiated;
        Fmi2Status::Ok
    })
}

// ---------------------------------------------------------------------------------------
// Getting and setting variable values.

/// Which `fmi2Get…`/`fmi2Set…` function this is.
#[derive(Clone, Copy)]
struct Accessor {
    function: &'static str,
    base: BaseType,
}

fn get_values<T>(
    c: Fmi2Component,
    Accessor { function, base }: Accessor,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut T,
    read: impl Fn(&mut dyn Model, u32) -> Result<T, VariableError>,
) -> Fmi2Status {
    call(c, function, GET_VALUES, |component| {
        let (Some(vrs), Some(values)) = (array_in(vr, nvr), array_out(value, nvr)) else {
            return component.fail(format_args!("{function}: vr or value is NULL with nvr = {nvr}"));
        };
        for (&vr, slot) in vrs.iter().zip(values.iter_mut()) {
            if component.instance.variable(base, vr).is_none() {
                let model = component.instance.model_identifier().to_owned();
                return component.fail(format_args!(
                    "{function}: valueReference {vr} is not a {} variable of {model}",
                    base.name()
                ));
            }
            match read(component.instance.model(), vr) {
                Ok(v) => *slot = v,
                Err(error) => {
                    let label = Label(&component.instance, base, vr).to_string();
                    return component.fail(format_args!("{function}: {label} {}", error.reason));
                }
            }
        }
        Fmi2Status::Ok
    })
}

/// Check every value first, then set them all: a refused call changes nothing.
fn set_values<T: Copy + fmt::Debug>(
    c: Fmi2Component,
    Accessor { function, base }: Accessor,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const T,
    refuse: impl Fn(T) -> Option<&'static str>,
    write: impl Fn(&mut dyn Model, u32, T) -> Result<(), VariableError>,
) -> Fmi2Status {
    call(c, function, SET_VALUES, |component| {
        let (Some(vrs), Some(values)) = (array_in(vr, nvr), array_in(value, nvr)) else {
            return component.fail(format_args!("{function}: vr or value is NULL with nvr = {nvr}"));
        };
        for (&vr, &v) in vrs.iter().zip(values) {
            let mode = component.instance_mode();
            let problem = match component.instance.variable(base, vr) {
                None => Some("is not a variable of this type in this FMU"),
                Some(variable) => why_not_settable(mode, variable),
            };
            if let Some(reason) = problem {
                let label = Label(&component.instance, base, vr).to_string();
                let model = component.instance.model_identifier().to_owned();
                return component.fail(format_args!(
                    "{function}: {label} {reason} ({model}, {})",
                    mode.phrase()
                ));
            }
            if let Some(problem) = refuse(v) {
                let label = Label(&component.instance, base, vr).to_string();
                return component.fail(format_args!("{function}: value {v:?} for {label} {problem}"));
            }
        }
        for (&vr, &v) in vrs.iter().zip(values) {
            if let Err(error) = write(component.instance.model(), vr, v) {
                let label = Label(&component.instance, base, vr).to_string();
                return component.fail(format_args!("{function}: {label} {}", error.reason));
            }
        }
        Fmi2Status::Ok
    })
}

impl Component {
    fn instance_mode(&self) -> Mode {
        self.mode
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Real,
) -> Fmi2Status {
    get_values(
        c,
        Accessor {
            function: "fmi2GetReal",
            base: BaseType::Real,
        },
        vr,
        nvr,
        value,
        |m, vr| m.get_real(vr),
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Integer,
) -> Fmi2Status {
    get_values(
        c,
        Accessor {
            function: "fmi2GetInteger",
            base: BaseType::Integer,
        },
        vr,
        nvr,
        value,
        |m, vr| m.get_integer(vr),
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    get_values(
        c,
        Accessor {
            function: "fmi2GetBoolean",
            base: BaseType::Boolean,
        },
        vr,
        nvr,
        value,
        |m, vr| m.get_boolean(vr).map(|b| if b { FMI2_TRUE } else { FMI2_FALSE }),
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2String,
) -> Fmi2Status {
    const F: &str = "fmi2GetString";
    call(c, F, GET_VALUES, |component| {
        let (Some(vrs), Some(values)) = (array_in(vr, nvr), array_out(value, nvr)) else {
            return component.fail(format_args!("{F}: vr or value is NULL with nvr = {nvr}"));
        };
        // The returned pointers must stay valid until the next call: keep the strings.
        component.returned_strings.clear();
        for &vr in vrs {
            if component.instance.variable(BaseType::String, vr).is_none() {
                return component.fail(format_args!(
                    "{F}: valueReference {vr} is not a String variable of {}",
                    component.instance.model_identifier().to_owned()
                ));
            }
            let text = match component.instance.model().get_string(vr) {
                Ok(text) => CString::new(text.replace('\0', "")).unwrap_or_default(),
                Err(error) => {
                    let label = Label(&component.instance, BaseType::String, vr).to_string();
                    return component.fail(format_args!("{F}: {label} {}", error.reason));
                }
            };
            component.returned_strings.push(text);
        }
        for (slot, text) in values.iter_mut().zip(&component.returned_strings) {
            *slot = text.as_ptr();
        }
        Fmi2Status::Ok
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Real,
) -> Fmi2Status {
    set_values(
        c,
        Accessor {
            function: "fmi2SetReal",
            base: BaseType::Real,
        },
        vr,
        nvr,
        value,
        |v| (!v.is_finite()).then_some("is not finite"),
        |m, vr, v| m.set_real(vr, v),
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Integer,
) -> Fmi2Status {
    set_values(
        c,
        Accessor {
            function: "fmi2SetInteger",
            base: BaseType::Integer,
        },
        vr,
        nvr,
        value,
        |_| None,
        |m, vr, v| m.set_integer(vr, v),
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Boolean,
) -> Fmi2Status {
    set_values(
        c,
        Accessor {
            function: "fmi2SetBoolean",
            base: BaseType::Boolean,
        },
        vr,
        nvr,
        value,
        |_| None,
        |m, vr, v| m.set_boolean(vr, v != FMI2_FALSE),
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2String,
) -> Fmi2Status {
    const F: &str = "fmi2SetString";
    // NULL strings are refused up front (`refuse`), so `write` sees only valid ones.
    set_values(
        c,
        Accessor {
            function: F,
            base: BaseType::String,
        },
        vr,
        nvr,
        value,
        |pointer| pointer.is_null().then_some("is NULL"),
        |m, vr, pointer| {
            let text = c_str(pointer).map(CStr::to_string_lossy).unwrap_or_default();
            m.set_string(vr, &text)
        },
    )
}

// ---------------------------------------------------------------------------------------
// FMU state: get, set, free, serialize.

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetFMUstate(c: Fmi2Component, fmu_state: *mut Fmi2FmuState) -> Fmi2Status {
    const F: &str = "fmi2GetFMUstate";
    call(c, F, ANY_BUT_FATAL, |component| {
        let Some(slot) = out_value(fmu_state) else {
            return component.fail(format_args!("{F}: FMUstate is NULL"));
        };
        let tag = component.mode.tag();
        if slot.is_null() {
            let bytes = component.instance.save_state(tag, Vec::new());
            let saved = Box::new(SavedState {
                magic: STATE_MAGIC,
                bytes,
            });
            *slot = Box::into_raw(saved).cast();
            return Fmi2Status::Ok;
        }
        // The standard's update case: *FMUstate is a state returned before; reuse it.
        let Some(saved) = saved_state(*slot) else {
            return component.fail(format_args!(
                "{F}: *FMUstate is neither NULL nor an FMU state of this library"
            ));
        };
        let buffer = std::mem::take(&mut saved.bytes);
        saved.bytes = component.instance.save_state(tag, buffer);
        Fmi2Status::Ok
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetFMUstate(c: Fmi2Component, fmu_state: Fmi2FmuState) -> Fmi2Status {
    const F: &str = "fmi2SetFMUstate";
    call(c, F, ANY_BUT_FATAL, |component| {
        let Some(saved) = saved_state(fmu_state) else {
            return component.fail(format_args!("{F}: FMUstate is NULL or not an FMU state"));
        };
        restore(component, F, &saved.bytes)
    })
}

fn restore(component: &mut Component, function: &str, bytes: &[u8]) -> Fmi2Status {
    if let Err(error) = component.instance.check_state(bytes) {
        return component.fail(format_args!("{function}: {error}"));
    }
    match component.instance.restore_state(bytes) {
        Ok(tag) => match Mode::from_tag(tag) {
            Some(mode) => {
                component.mode = mode;
                Fmi2Status::Ok
            }
            None => component.fail(format_args!("{function}: the state has an invalid mode")),
        },
        Err(error) => component.fail(format_args!("{function}: {error}")),
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: Fmi2Component, fmu_state: *mut Fmi2FmuState) -> Fmi2Status {
    const F: &str = "fmi2FreeFMUstate";
    call(c, F, ANY_BUT_FATAL, |component| {
        let Some(slot) = out_value(fmu_state) else {
            return component.fail(format_args!("{F}: FMUstate is NULL"));
        };
        if slot.is_null() {
            return Fmi2Status::Ok;
        }
        let Some(saved) = saved_state(*slot) else {
            return component.fail(format_args!("{F}: *FMUstate is not an FMU state"));
        };
        saved.magic = 0;
        // SAFETY: `*slot` is a live `Box<SavedState>` of ours (checked above); the magic is
        // cleared and the importer's pointer set to NULL, so it cannot be freed twice.
        drop(unsafe { Box::from_raw((*slot).cast::<SavedState>()) });
        *slot = ptr::null_mut();
        Fmi2Status::Ok
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: Fmi2Component,
    fmu_state: Fmi2FmuState,
    size: *mut usize,
) -> Fmi2Status {
    const F: &str = "fmi2SerializedFMUstateSize";
    call(c, F, ANY_BUT_FATAL, |component| {
        let (Some(saved), Some(size)) = (saved_state(fmu_state), out_value(size)) else {
            return component.fail(format_args!("{F}: FMUstate or size is NULL"));
        };
        *size = saved.bytes.len();
        Fmi2Status::Ok
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: Fmi2Component,
    fmu_state: Fmi2FmuState,
    serialized_state: *mut Fmi2Byte,
    size: usize,
) -> Fmi2Status {
    const F: &str = "fmi2SerializeFMUstate";
    call(c, F, ANY_BUT_FATAL, |component| {
        let Some(saved) = saved_state(fmu_state) else {
            return component.fail(format_args!("{F}: FMUstate is NULL or not an FMU state"));
        };
        let needed = saved.bytes.len();
        if size < needed {
            return component.fail(format_args!(
                "{F}: size = {size} is smaller than fmi2SerializedFMUstateSize = {needed}"
            ));
        }
        let Some(out) = array_out(serialized_state.cast::<u8>(), needed) else {
            return component.fail(format_args!("{F}: serializedState is NULL"));
        };
        out.copy_from_slice(&saved.bytes);
        Fmi2Status::Ok
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: Fmi2Component,
    serialized_state: *const Fmi2Byte,
    size: usize,
    fmu_state: *mut Fmi2FmuState,
) -> Fmi2Status {
    const F: &str = "fmi2DeSerializeFMUstate";
    call(c, F, ANY_BUT_FATAL, |component| {
        let (Some(bytes), Some(slot)) = (array_in(serialized_state.cast::<u8>(), size), out_value(fmu_state)) else {
            return component.fail(format_args!(
                "{F}: serializedState (with size = {size}) or FMUstate is NULL"
            ));
        };
        if let Err(error) = component.instance.check_state(bytes) {
            return component.fail(format_args!("{F}: {error}"));
        }
        // Always a new state: *FMUstate may be uninitialized on entry.
        let saved = Box::new(SavedState {
            magic: STATE_MAGIC,
            bytes: bytes.to_vec(),
        });
        *slot = Box::into_raw(saved).cast();
        Fmi2Status::Ok
    })
}

// ---------------------------------------------------------------------------------------
// Unsupported capabilities: declared false in the modelDescription, refused here.

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: Fmi2Component,
    _v_unknown_ref: *const Fmi2ValueReference,
    _n_unknown: usize,
    _v_known_ref: *const Fmi2ValueReference,
    _n_known: usize,
    _dv_known: *const Fmi2Real,
    _dv_unknown: *mut Fmi2Real,
) -> Fmi2Status {
    const F: &str = "fmi2GetDirectionalDerivative";
    call(c, F, ANY_BUT_FATAL, |component| {
        component.fail(format_args!(
            "{F} is not supported (providesDirectionalDerivative = false)"
        ))
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: Fmi2Component,
    _vr: *const Fmi2ValueReference,
    _nvr: usize,
    _order: *const Fmi2Integer,
    _value: *const Fmi2Real,
) -> Fmi2Status {
    const F: &str = "fmi2SetRealInputDerivatives";
    call(c, F, ANY_BUT_FATAL, |component| {
        component.fail(format_args!(
            "{F} is not supported (canInterpolateInputs = false: inputs are held constant)"
        ))
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: Fmi2Component,
    _vr: *const Fmi2ValueReference,
    _nvr: usize,
    _order: *const Fmi2Integer,
    _value: *mut Fmi2Real,
) -> Fmi2Status {
    const F: &str = "fmi2GetRealOutputDerivatives";
    call(c, F, OUTPUT_DERIVATIVES, |component| {
        component.fail(format_args!("{F} is not supported (maxOutputDerivativeOrder = 0)"))
    })
}

// ---------------------------------------------------------------------------------------
// Stepping and status.

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DoStep(
    c: Fmi2Component,
    current_communication_point: Fmi2Real,
    communication_step_size: Fmi2Real,
    _no_set_fmu_state_prior_to_current_point: Fmi2Boolean,
) -> Fmi2Status {
    const F: &str = "fmi2DoStep";
    call(c, F, ONLY_STEP_COMPLETE, |component| {
        component.trace(format_args!(
            "{F}(currentCommunicationPoint = {current_communication_point}, \
             communicationStepSize = {communication_step_size})"
        ));
        match component
            .instance
            .do_step(current_communication_point, communication_step_size)
        {
            // A legal step that was carried out is fmi2OK, whatever it warns about: the
            // warning goes to the logger (once, see Model::step_warning), since masters
            // such as OMSimulator stop on fmi2Warning.
            Ok(()) => {
                if let Some(warning) = component.instance.step_warning() {
                    component
                        .logger
                        .log(Fmi2Status::Warning, Category::Warning, format_args!("{F}: {warning}"));
                    component.instance.clear_step_warning();
                }
                Fmi2Status::Ok
            }
            Err(rejection @ StepRejection::Model(StepFailure::Discard { .. })) => {
                component.mode = Mode::StepFailed;
                component.log(Fmi2Status::Discard, Category::Discard, format_args!("{F}: {rejection}"));
                Fmi2Status::Discard
            }
            Err(rejection) => component.fail(format_args!("{F}: {rejection}")),
        }
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2CancelStep(c: Fmi2Component) -> Fmi2Status {
    const F: &str = "fmi2CancelStep";
    call(c, F, ANY_BUT_FATAL, |component| {
        component.fail(format_args!(
            "{F}: no step is in progress (fmi2DoStep is synchronous, \
             canRunAsynchronuously = false)"
        ))
    })
}

/// Status kinds this FMU cannot report give `fmi2Discard`, as the standard asks.
fn status_not_available(component: &mut Component, function: &str, kind: c_int) -> Fmi2Status {
    let known = matches!(
        kind,
        FMI2_DO_STEP_STATUS | FMI2_PENDING_STATUS | FMI2_LAST_SUCCESSFUL_TIME | FMI2_TERMINATED
    );
    if !known {
        return component.fail(format_args!("{function}: {kind} is not an fmi2StatusKind"));
    }
    component.log(
        Fmi2Status::Discard,
        Category::Discard,
        format_args!(
            "{function}: status kind {kind} is not available from this function \
             (fmi2DoStep never returns fmi2Pending)"
        ),
    );
    Fmi2Status::Discard
}

/// The five status getters: the NULL check, then the one kind this getter can answer
/// (`answer` gives its value), else `status_not_available`.
fn get_status<T>(
    c: Fmi2Component,
    function: &'static str,
    kind: c_int,
    value: *mut T,
    answer: impl FnOnce(&mut Component, c_int) -> Option<T>,
) -> Fmi2Status {
    call(c, function, STATUS, |component| {
        let Some(value) = out_value(value) else {
            return component.fail(format_args!("{function}: value is NULL"));
        };
        if let Some(answered) = answer(component, kind) {
            *value = answered;
            return Fmi2Status::Ok;
        }
        status_not_available(component, function, kind)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStatus(c: Fmi2Component, kind: c_int, value: *mut Fmi2Status) -> Fmi2Status {
    get_status(c, "fmi2GetStatus", kind, value, |_, _| None)
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealStatus(c: Fmi2Component, kind: c_int, value: *mut Fmi2Real) -> Fmi2Status {
    get_status(c, "fmi2GetRealStatus", kind, value, |component, kind| {
        (kind == FMI2_LAST_SUCCESSFUL_TIME).then(|| component.instance.last_successful_time())
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetIntegerStatus(c: Fmi2Component, kind: c_int, value: *mut Fmi2Integer) -> Fmi2Status {
    get_status(c, "fmi2GetIntegerStatus", kind, value, |_, _| None)
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBooleanStatus(c: Fmi2Component, kind: c_int, value: *mut Fmi2Boolean) -> Fmi2Status {
    // The FMU never asks to end the simulation; after a discard the master may roll back
    // and retry with a smaller step.
    get_status(c, "fmi2GetBooleanStatus", kind, value, |_, kind| {
        (kind == FMI2_TERMINATED).then_some(FMI2_FALSE)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStringStatus(c: Fmi2Component, kind: c_int, value: *mut Fmi2String) -> Fmi2Status {
    get_status(c, "fmi2GetStringStatus", kind, value, |_, _| None)
}
