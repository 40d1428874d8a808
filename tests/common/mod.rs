//! A minimal FMI 2.0 importer for the tests: loads the cdylib with `libloading`, with its
//! own C declarations (written from the standard, not taken from the crate, so a layout
//! mistake in `src/fmi2/types.rs` would show), and a logger that records every message.
#![allow(dead_code, non_snake_case)]

use std::ffi::{CStr, CString, c_char, c_int, c_uint, c_void};
use std::path::PathBuf;
use std::sync::{Arc, Mutex, OnceLock};

use libloading::Library;

pub type Component = *mut c_void;
pub type FmuState = *mut c_void;
pub type Status = c_int;

pub const OK: Status = 0;
pub const WARNING: Status = 1;
pub const DISCARD: Status = 2;
pub const ERROR: Status = 3;
pub const CO_SIMULATION: c_int = 1;
pub const MODEL_EXCHANGE: c_int = 0;
pub const DO_STEP_STATUS: c_int = 0;
pub const LAST_SUCCESSFUL_TIME: c_int = 2;
pub const TERMINATED: c_int = 3;

type Logger = unsafe extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char, ...);

#[repr(C)]
pub struct CallbackFunctions {
    pub logger: Option<Logger>,
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, c_int)>,
    pub component_environment: *mut c_void,
}

/// One logged message.
#[derive(Clone, Debug)]
pub struct Message {
    pub instance: String,
    pub status: Status,
    pub category: String,
    pub text: String,
}

/// The messages of one instance, shared with the logger callback through
/// `componentEnvironment`.
pub type Log = Arc<Mutex<Vec<Message>>>;

/// Non-variadic stand-in for the printf-like logger: the FMU passes no variadic
/// arguments (every `%` is escaped), and on x86-64 System V a variadic call to a
/// non-variadic function with only fixed arguments is compatible.
unsafe extern "C" fn record(
    environment: *mut c_void,
    instance: *const c_char,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    let text = |p: *const c_char| {
        if p.is_null() {
            "<NULL>".to_owned()
        } else {
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    let log = unsafe { &*(environment as *const Mutex<Vec<Message>>) };
    log.lock().unwrap().push(Message {
        instance: text(instance),
        status,
        category: text(category),
        text: text(message),
    });
}

pub fn logger() -> Logger {
    type Fixed = unsafe extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char);
    let fixed: Fixed = record;
    // SAFETY (test code): see `record`.
    unsafe { std::mem::transmute::<Fixed, Logger>(fixed) }
}

macro_rules! api {
    ($($name:ident: fn($($arg:ty),*) $(-> $ret:ty)?;)*) => {
        /// The FMI functions, resolved once.
        #[allow(non_snake_case)]
        pub struct Api { _library: Library, $(pub $name: unsafe extern "C" fn($($arg),*) $(-> $ret)?,)* }

        impl Api {
            fn load(path: &std::path::Path) -> Api {
                unsafe {
                    let library = Library::new(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                    $(let $name = *library
                        .get::<unsafe extern "C" fn($($arg),*) $(-> $ret)?>(concat!(stringify!($name), "\0").as_bytes())
                        .unwrap_or_else(|e| panic!("{}: {e}", stringify!($name)));)*
                    Api { _library: library, $($name,)* }
                }
            }
        }
    };
}

type Vr = c_uint;

api! {
    fmi2GetTypesPlatform: fn() -> *const c_char;
    fmi2GetVersion: fn() -> *const c_char;
    fmi2SetDebugLogging: fn(Component, c_int, usize, *const *const c_char) -> Status;
    fmi2Instantiate: fn(*const c_char, c_int, *const c_char, *const c_char, *const CallbackFunctions, c_int, c_int) -> Component;
    fmi2FreeInstance: fn(Component);
    fmi2SetupExperiment: fn(Component, c_int, f64, f64, c_int, f64) -> Status;
    fmi2EnterInitializationMode: fn(Component) -> Status;
    fmi2ExitInitializationMode: fn(Component) -> Status;
    fmi2Terminate: fn(Component) -> Status;
    fmi2Reset: fn(Component) -> Status;
    fmi2GetReal: fn(Component, *const Vr, usize, *mut f64) -> Status;
    fmi2GetInteger: fn(Component, *const Vr, usize, *mut c_int) -> Status;
    fmi2GetBoolean: fn(Component, *const Vr, usize, *mut c_int) -> Status;
    fmi2GetString: fn(Component, *const Vr, usize, *mut *const c_char) -> Status;
    fmi2SetReal: fn(Component, *const Vr, usize, *const f64) -> Status;
    fmi2SetInteger: fn(Component, *const Vr, usize, *const c_int) -> Status;
    fmi2SetBoolean: fn(Component, *const Vr, usize, *const c_int) -> Status;
    fmi2SetString: fn(Component, *const Vr, usize, *const *const c_char) -> Status;
    fmi2GetFMUstate: fn(Component, *mut FmuState) -> Status;
    fmi2SetFMUstate: fn(Component, FmuState) -> Status;
    fmi2FreeFMUstate: fn(Component, *mut FmuState) -> Status;
    fmi2SerializedFMUstateSize: fn(Component, FmuState, *mut usize) -> Status;
    fmi2SerializeFMUstate: fn(Component, FmuState, *mut c_char, usize) -> Status;
    fmi2DeSerializeFMUstate: fn(Component, *const c_char, usize, *mut FmuState) -> Status;
    fmi2GetDirectionalDerivative: fn(Component, *const Vr, usize, *const Vr, usize, *const f64, *mut f64) -> Status;
    fmi2SetRealInputDerivatives: fn(Component, *const Vr, usize, *const c_int, *const f64) -> Status;
    fmi2GetRealOutputDerivatives: fn(Component, *const Vr, usize, *const c_int, *mut f64) -> Status;
    fmi2DoStep: fn(Component, f64, f64, c_int) -> Status;
    fmi2CancelStep: fn(Component) -> Status;
    fmi2GetStatus: fn(Component, c_int, *mut c_int) -> Status;
    fmi2GetRealStatus: fn(Component, c_int, *mut f64) -> Status;
    fmi2GetIntegerStatus: fn(Component, c_int, *mut c_int) -> Status;
    fmi2GetBooleanStatus: fn(Component, c_int, *mut c_int) -> Status;
    fmi2GetStringStatus: fn(Component, c_int, *mut *const c_char) -> Status;
}

/// The cdylib under test: `$ROBOFMU_LIBRARY`, else the one cargo built next to this test
/// executable (`target/[<triple>/]<profile>/deps/`) for this very test run:
/// `librobofmu.so` on Linux, `robofmu.dll` when the tests run for the Windows target.
pub fn library_path() -> PathBuf {
    if let Some(path) = std::env::var_os("ROBOFMU_LIBRARY") {
        return PathBuf::from(path);
    }
    let exe = std::env::current_exe().unwrap();
    let name = format!(
        "{}robofmu{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    );
    exe.parent().unwrap().join(name)
}

/// The `file:` URI of a local directory, as an importer passes `fmuResourceLocation`
/// (`file:///C:/...` on Windows).
pub fn directory_uri(path: &std::path::Path) -> String {
    url::Url::from_directory_path(path)
        .unwrap_or_else(|()| panic!("{} is not an absolute path", path.display()))
        .to_string()
}

/// example-robot-data's UR10 URDF, for the benchmarks that compare it with the built-in
/// `ur10()`: `ROBOFMU_UR10_URDF`, else the file under .venv's site-packages
/// (`source scripts/venv.sh` installs the package).
pub fn ur10_urdf() -> PathBuf {
    const UR10_URDF: &str = "cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur10_robot.urdf";
    if let Some(path) = std::env::var_os("ROBOFMU_UR10_URDF") {
        return path.into();
    }
    let lib = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".venv/lib");
    let found = std::fs::read_dir(&lib).ok().and_then(|pythons| {
        pythons
            .filter_map(|entry| Some(entry.ok()?.path().join("site-packages").join(UR10_URDF)))
            .find(|path| path.is_file())
    });
    found.unwrap_or_else(|| {
        panic!(
            "example-robot-data's UR10 URDF is not under {}: run `source scripts/venv.sh`, or set ROBOFMU_UR10_URDF",
            lib.display()
        )
    })
}

pub fn api() -> &'static Api {
    static API: OnceLock<Api> = OnceLock::new();
    API.get_or_init(|| Api::load(&library_path()))
}

/// The model description of a catalogue FMU, as the library builds it (once per test binary).
pub fn description(model_identifier: &str) -> &'static modeldesc::FmiModelDescription {
    static DESCRIPTIONS: OnceLock<Vec<(String, modeldesc::FmiModelDescription)>> = OnceLock::new();
    let all = DESCRIPTIONS.get_or_init(|| {
        robofmu::fmu::FmuKind::all()
            .into_iter()
            .filter_map(|kind| {
                let definition = kind.definition()?;
                let description = robofmu::fmu::runtime_description(definition.as_ref()).unwrap();
                Some((kind.model_identifier(), description))
            })
            .collect()
    });
    &all.iter().find(|(id, _)| id == model_identifier).unwrap().1
}

/// The GUID of a catalogue FMU, as the library computes it.
pub fn guid(model_identifier: &str) -> String {
    description(model_identifier).guid.clone()
}

/// The value reference of a variable of a catalogue FMU.
pub fn vr(model_identifier: &str, name: &str) -> Vr {
    description(model_identifier)
        .value_reference(name)
        .unwrap_or_else(|| panic!("{model_identifier} has no {name}"))
}

/// An instance with its log; freed on drop.
pub struct Instance {
    pub c: Component,
    pub log: Log,
    pub model: String,
    _callbacks: Box<CallbackFunctions>,
}

impl Instance {
    pub fn new(model_identifier: &str) -> Instance {
        Self::with(model_identifier, &guid(model_identifier), CO_SIMULATION, None, true).expect("instantiation failed")
    }

    /// `fmi2Instantiate` with the given arguments; `Err(log)` if it returned NULL.
    pub fn with(
        model_identifier: &str,
        guid: &str,
        fmu_type: c_int,
        resource_uri: Option<&str>,
        logging_on: bool,
    ) -> Result<Instance, Vec<Message>> {
        let log: Log = Arc::new(Mutex::new(Vec::new()));
        let callbacks = Box::new(CallbackFunctions {
            logger: Some(logger()),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: Arc::as_ptr(&log) as *mut c_void,
        });
        let name = CString::new(format!("test_{model_identifier}")).unwrap();
        let guid = CString::new(guid).unwrap();
        let resources = resource_uri.map(|uri| CString::new(uri).unwrap());
        let c = unsafe {
            (api().fmi2Instantiate)(
                name.as_ptr(),
                fmu_type,
                guid.as_ptr(),
                resources.as_ref().map_or(std::ptr::null(), |r| r.as_ptr()),
                &*callbacks,
                0,
                c_int::from(logging_on),
            )
        };
        if c.is_null() {
            return Err(log.lock().unwrap().clone());
        }
        Ok(Instance {
            c,
            log,
            model: model_identifier.to_owned(),
            _callbacks: callbacks,
        })
    }

    pub fn vr(&self, name: &str) -> Vr {
        vr(&self.model, name)
    }

    /// setupExperiment(start, stop) → enter → exit initialization.
    pub fn initialize(&self, start: f64, stop: Option<f64>) {
        unsafe {
            assert_eq!(
                (api().fmi2SetupExperiment)(self.c, 0, 0.0, start, c_int::from(stop.is_some()), stop.unwrap_or(0.0)),
                OK
            );
            assert_eq!((api().fmi2EnterInitializationMode)(self.c), OK);
            assert_eq!((api().fmi2ExitInitializationMode)(self.c), OK);
        }
    }

    pub fn get(&self, names: &[&str]) -> Vec<f64> {
        let vrs: Vec<Vr> = names.iter().map(|name| self.vr(name)).collect();
        let mut values = vec![f64::NAN; vrs.len()];
        let status = unsafe { (api().fmi2GetReal)(self.c, vrs.as_ptr(), vrs.len(), values.as_mut_ptr()) };
        assert_eq!(status, OK, "fmi2GetReal: {:?}", self.messages());
        values
    }

    pub fn set(&self, name: &str, value: f64) -> Status {
        let vr = self.vr(name);
        unsafe { (api().fmi2SetReal)(self.c, &vr, 1, &value) }
    }

    pub fn set_integer(&self, name: &str, value: c_int) -> Status {
        let vr = self.vr(name);
        unsafe { (api().fmi2SetInteger)(self.c, &vr, 1, &value) }
    }

    pub fn step(&self, t: f64, h: f64) -> Status {
        unsafe { (api().fmi2DoStep)(self.c, t, h, 1) }
    }

    pub fn messages(&self) -> Vec<Message> {
        self.log.lock().unwrap().clone()
    }

    pub fn clear_log(&self) {
        self.log.lock().unwrap().clear();
    }

    /// The last message, which must be an error containing every fragment.
    #[track_caller]
    pub fn assert_error_logged(&self, fragments: &[&str]) {
        let messages = self.messages();
        let last = messages
            .last()
            .unwrap_or_else(|| panic!("nothing logged, expected {fragments:?}"));
        assert_eq!(last.status, ERROR, "{last:?}");
        assert_eq!(last.category, "logStatusError", "{last:?}");
        assert_eq!(last.instance, format!("test_{}", self.model));
        for fragment in fragments {
            assert!(last.text.contains(fragment), "{:?} lacks {fragment:?}", last.text);
        }
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        unsafe { (api().fmi2FreeInstance)(self.c) };
    }
}

/// One closed loop of three FMUs: `<arm>_trajectory` → `<arm>_<law>` → `<arm>_plant`, the
/// plant perturbed (±30 %, seeded), loaded, with friction and a sinusoidal disturbance, so
/// that every part of the models (the PRNG, `sin`, the adaptive laws' state) is exercised.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LoopSpec {
    pub arm: &'static str,
    pub dof: usize,
    pub law: &'static str,
}

/// The loops of the cross-platform and concurrency checks: every arm, three law families.
pub const LOOPS: [LoopSpec; 6] = [
    LoopSpec {
        arm: "rr",
        dof: 2,
        law: "fbl",
    },
    LoopSpec {
        arm: "rr",
        dof: 2,
        law: "arfbl",
    },
    LoopSpec {
        arm: "scara",
        dof: 4,
        law: "smc_erl",
    },
    LoopSpec {
        arm: "scara",
        dof: 4,
        law: "asmc",
    },
    LoopSpec {
        arm: "ur10",
        dof: 6,
        law: "marfbl",
    },
    LoopSpec {
        arm: "ur10",
        dof: 6,
        law: "smc_merl",
    },
];

impl LoopSpec {
    pub fn name(&self) -> String {
        format!("{}_{}", self.arm, self.law)
    }

    /// Run `steps` communication steps of h = 1 ms with the master of docs/interface.md (read
    /// plant and trajectory outputs → set controller inputs → read `tau` → set plant `tau`
    /// → `fmi2DoStep` on every FMU) and return, per step, the bits of `tau` and then `q`.
    pub fn history(&self, steps: usize) -> Vec<u64> {
        let n = self.dof;
        let fmus = LoopFmus::new(self.arm, self.law, n);
        let plant = &fmus.plant;
        for (name, value) in [("uncertainty", 0.3), ("payload_mass", 0.5)] {
            assert_eq!(plant.set(name, value), OK, "{name}");
        }
        for (name, value) in [("seed", 7), ("disturbance_kind", 2)] {
            assert_eq!(plant.set_integer(name, value), OK, "{name}");
        }
        for i in 1..=n {
            for (name, value) in [
                ("friction", 0.05),
                ("disturbance_amplitude", 0.5),
                ("disturbance_omega", 2.0 + i as f64),
                ("disturbance_phase", 0.1 * i as f64),
            ] {
                assert_eq!(plant.set(&format!("{name}[{i}]"), value), OK, "{name}[{i}]");
            }
        }
        fmus.initialize();
        let h = 1e-3;
        let mut history = Vec::with_capacity(steps * 2 * n);
        for k in 0..steps {
            let point = fmus.exchange();
            history.extend(point.effort.iter().map(|value| value.to_bits()));
            history.extend(point.measured[..n].iter().map(|value| value.to_bits()));
            fmus.step(k as f64 * h, h, "");
        }
        history
    }
}

/// `name[1]` … `name[n]`.
pub fn joint_names(name: &str, n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("{name}[{i}]")).collect()
}

fn as_strs(list: &[String]) -> Vec<&str> {
    list.iter().map(String::as_str).collect()
}

/// The three FMUs of one closed loop, `<arm>_trajectory` → `<arm>_<law>` → `<arm>_plant`,
/// and the exchange of the docs/interface.md master between them.
pub struct LoopFmus {
    pub trajectory: Instance,
    pub controller: Instance,
    pub plant: Instance,
    /// The names read or set by `exchange`: `q[i]`, `qd[i]`; the references; `tau[i]`.
    pub plant_outputs: Vec<String>,
    pub references: Vec<String>,
    pub tau: Vec<String>,
}

/// What one exchange read: the plant's (q, q̇), the trajectory's (q_ref, q̇_ref, q̈_ref)
/// and the controller's τ.
pub struct Exchange {
    pub measured: Vec<f64>,
    pub reference: Vec<f64>,
    pub effort: Vec<f64>,
}

impl LoopFmus {
    /// Instantiated, not yet initialized (start values may be set first).
    pub fn new(arm: &str, law: &str, n: usize) -> Self {
        let plant_outputs = [joint_names("q", n), joint_names("qd", n)].concat();
        let references = ["q_ref", "qd_ref", "qdd_ref"]
            .iter()
            .flat_map(|r| joint_names(r, n))
            .collect();
        Self {
            trajectory: Instance::new(&format!("{arm}_trajectory")),
            controller: Instance::new(&format!("{arm}_{law}")),
            plant: Instance::new(&format!("{arm}_plant")),
            plant_outputs,
            references,
            tau: joint_names("tau", n),
        }
    }

    pub fn all(&self) -> [&Instance; 3] {
        [&self.trajectory, &self.controller, &self.plant]
    }

    /// Every FMU initialized at t = 0, without a stop time.
    pub fn initialize(&self) {
        for fmu in self.all() {
            fmu.initialize(0.0, None);
        }
    }

    /// Read plant and trajectory outputs → set the controller's inputs → read `tau` → set
    /// the plant's `tau`.
    pub fn exchange(&self) -> Exchange {
        let measured = self.plant.get(&as_strs(&self.plant_outputs));
        let reference = self.trajectory.get(&as_strs(&self.references));
        for (name, value) in self
            .plant_outputs
            .iter()
            .chain(&self.references)
            .zip(measured.iter().chain(&reference))
        {
            assert_eq!(self.controller.set(name, *value), OK, "{name}");
        }
        let effort = self.controller.get(&as_strs(&self.tau));
        for (name, value) in self.tau.iter().zip(&effort) {
            assert_eq!(self.plant.set(name, *value), OK, "{name}");
        }
        Exchange {
            measured,
            reference,
            effort,
        }
    }

    /// `fmi2DoStep(t, h)` on every FMU, each required to return fmi2OK (`context` goes into
    /// the failure message).
    pub fn step(&self, t: f64, h: f64, context: &str) {
        for fmu in self.all() {
            assert_eq!(
                fmu.step(t, h),
                OK,
                "{context}{} at t = {t} (h = {h:e}): {:?}",
                fmu.model,
                fmu.messages().last()
            );
        }
    }
}
