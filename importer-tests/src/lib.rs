//! A co-simulation master over the [`fmi`] crate's FMI 2.0 importer, for the tests in
//! `tests/`: robofmu's `.fmu` files in `fmus/` are imported (unzipped, their
//! modelDescription.xml parsed, their library loaded) and instantiated by a third-party
//! importer, and a closed loop trajectory → controller → plant runs with the semantics of
//! docs/interface.md, call for call as the `"spec"` schedule of `python/robofmu/master.py`:
//!
//! - each FMU: `fmi2Instantiate`, its start values (`fmi2SetReal`, or `fmi2SetInteger` for
//!   Integer variables), `fmi2SetupExperiment(start 0, no stop time)`; then
//!   `fmi2EnterInitializationMode` on all, then `fmi2ExitInitializationMode` on all;
//! - at every communication point t_k = k·h (computed, never accumulated), k = 0 … n:
//!   read the plant's `q`, `qd` and the trajectory's `q_ref`, `qd_ref`, `qdd_ref` → set the
//!   controller's inputs → read its `tau` (direct feedthrough) and `rho` → record → if k < n:
//!   set the plant's `tau`, then `fmi2DoStep(t_k, h)` on the plant, the trajectory and the
//!   controller.
//!
//! Variables are found by name in the model description as the `fmi` crate parses it; value
//! references are never assumed. The native side, [`robofmu::scenarios::Scenario::run`], is
//! what the FMUs must reproduce.
//!
//! This lives outside the `robofmu` crate so that its users never build the `fmi` crate.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common, InstanceCS};
use fmi::fmi2::schema::ScalarVariableElement;
use fmi::fmi2::{Fmi2Error, Fmi2Res};
use fmi::traits::FmiImport;
use robofmu::fmu::{FmuKind, runtime_description};
use robofmu::scenarios::Scenario;
use robofmu::uncertainty::Disturbance;

/// What to do when an FMU is missing or stale.
pub const BUILD_HINT: &str = "build the FMUs first: `cargo run --release --bin robofmu -- build`";

/// Where `robofmu build` writes the FMUs: `fmus/` in the repository root.
pub fn fmu_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("importer-tests lives in the repository root")
        .join("fmus")
}

/// `fmus/<model_identifier>.fmu` imported by the `fmi` crate. A missing file, or one whose
/// GUID is not the one this code's FMU has (built from older code), is an error that says
/// how to rebuild.
pub fn import(model_identifier: &str) -> Result<Fmi2Import, String> {
    let path = fmu_dir().join(format!("{model_identifier}.fmu"));
    if !path.is_file() {
        return Err(format!("{} does not exist: {BUILD_HINT}", path.display()));
    }
    let import: Fmi2Import = fmi::import::from_path(&path)
        .map_err(|e| format!("{}: the fmi crate cannot import it: {e}", path.display()))?;
    let definition = FmuKind::all()
        .into_iter()
        .find(|kind| kind.model_identifier() == model_identifier)
        .and_then(FmuKind::definition)
        .ok_or(format!("{model_identifier} is not an FMU of robofmu's catalogue"))?;
    let expected = runtime_description(definition.as_ref())
        .map_err(|e| format!("{model_identifier}: {e}"))?
        .guid;
    let found = &import.model_description().guid;
    if *found != expected {
        return Err(format!(
            "{} is stale (GUID {found}, this code's {model_identifier} has {expected}): {BUILD_HINT}",
            path.display()
        ));
    }
    Ok(import)
}

/// The three FMUs of one arm × law closed loop, imported once; any number of loops can be
/// instantiated from them.
pub struct LoopFmus {
    pub dof: usize,
    pub trajectory: Fmi2Import,
    pub controller: Fmi2Import,
    pub plant: Fmi2Import,
}

impl LoopFmus {
    /// `<arm>_trajectory`, `<arm>_<law>` and `<arm>_plant`.
    pub fn import(arm: &str, law: &str, dof: usize) -> Result<Self, String> {
        Ok(Self {
            dof,
            trajectory: import(&format!("{arm}_trajectory"))?,
            controller: import(&format!("{arm}_{law}"))?,
            plant: import(&format!("{arm}_plant"))?,
        })
    }
}

/// Start values by FMU variable name (Integer variables take integral values).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StartValues {
    pub trajectory: Vec<(String, f64)>,
    pub controller: Vec<(String, f64)>,
    pub plant: Vec<(String, f64)>,
}

fn joint(base: &str, index: usize) -> String {
    format!("{base}[{}]", index + 1)
}

impl StartValues {
    /// The FMU parameters that make the loop the native `scenario`: its trajectory, gain
    /// overrides (named as the controller FMU's parameters), initial state, internal step and
    /// uncertainty.
    pub fn of_scenario<const N: usize>(scenario: &Scenario<N>) -> Self {
        let mut start = StartValues::default();
        for (i, sinusoid) in scenario.trajectory.joints.iter().enumerate() {
            start.trajectory.extend([
                (joint("amplitude", i), sinusoid.amplitude),
                (joint("omega", i), sinusoid.omega),
                (joint("phase", i), sinusoid.phase),
                (joint("offset", i), sinusoid.offset),
            ]);
        }
        start.controller = scenario
            .gains
            .iter()
            .map(|&(name, value)| (name.to_owned(), value))
            .collect();
        let uncertainty = &scenario.uncertainty;
        let plant = &mut start.plant;
        for i in 0..N {
            plant.push((joint("q0", i), scenario.initial.q[i]));
            plant.push((joint("qd0", i), scenario.initial.qd[i]));
            plant.push((joint("friction", i), uncertainty.friction[i]));
        }
        plant.extend([
            ("internal_step".to_owned(), scenario.config.internal_step),
            ("uncertainty".to_owned(), uncertainty.perturbation.relative_size),
            ("seed".to_owned(), uncertainty.perturbation.seed as f64),
            ("payload_mass".to_owned(), uncertainty.payload_mass),
        ]);
        match &uncertainty.disturbance {
            Disturbance::None => plant.push(("disturbance_kind".to_owned(), 0.0)),
            Disturbance::Constant { torque } => {
                plant.push(("disturbance_kind".to_owned(), 1.0));
                plant.extend((0..N).map(|i| (joint("disturbance_amplitude", i), torque[i])));
            }
            Disturbance::Sinusoidal {
                amplitude,
                omega,
                phase,
            } => {
                plant.push(("disturbance_kind".to_owned(), 2.0));
                for i in 0..N {
                    plant.push((joint("disturbance_amplitude", i), amplitude[i]));
                    plant.push((joint("disturbance_omega", i), omega[i]));
                    plant.push((joint("disturbance_phase", i), phase[i]));
                }
            }
        }
        start
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum BaseType {
    Real,
    Integer,
    Other,
}

/// One co-simulation instance with name-based access to its variables.
pub struct Unit {
    model_identifier: String,
    instance: InstanceCS,
    variables: HashMap<String, (u32, BaseType)>,
}

impl Unit {
    /// `fmi2Instantiate` through the `fmi` crate (logging off, not visible).
    pub fn instantiate(import: &Fmi2Import, instance_name: &str) -> Result<Self, String> {
        let description = import.model_description();
        let model_identifier = description
            .co_simulation
            .as_ref()
            .map_or(description.model_name.clone(), |cs| cs.model_identifier.clone());
        let variables = description
            .model_variables
            .variables
            .iter()
            .map(|variable| {
                let base = match variable.elem {
                    ScalarVariableElement::Real(_) => BaseType::Real,
                    ScalarVariableElement::Integer(_) => BaseType::Integer,
                    _ => BaseType::Other,
                };
                (variable.name.clone(), (variable.value_reference, base))
            })
            .collect();
        let instance = import
            .instantiate_cs(instance_name, false, false)
            .map_err(|e| format!("{model_identifier}: fmi2Instantiate({instance_name}) failed: {e}"))?;
        Ok(Self {
            model_identifier,
            instance,
            variables,
        })
    }

    fn variable(&self, name: &str) -> Result<(u32, BaseType), String> {
        self.variables
            .get(name)
            .copied()
            .ok_or(format!("{} declares no variable {name:?}", self.model_identifier))
    }

    /// The value references of `names`, which must be Real variables.
    pub fn real_vrs(&self, names: &[String]) -> Result<Vec<u32>, String> {
        names
            .iter()
            .map(|name| match self.variable(name)? {
                (vr, BaseType::Real) => Ok(vr),
                _ => Err(format!("{}: {name} is not a Real variable", self.model_identifier)),
            })
            .collect()
    }

    fn check(&self, function: &str, result: Result<Fmi2Res, Fmi2Error>) -> Result<(), String> {
        match result {
            Ok(Fmi2Res::OK) => Ok(()),
            other => Err(format!("{}: {function} returned {other:?}", self.model_identifier)),
        }
    }

    /// Start values by name, with the setter of each variable's type.
    pub fn set_start_values(&mut self, values: &[(String, f64)]) -> Result<(), String> {
        for (name, value) in values {
            let result = match self.variable(name)? {
                (vr, BaseType::Real) => self.instance.set_real(&[vr], &[*value]),
                (vr, BaseType::Integer) if value.fract() == 0.0 && value.abs() <= i32::MAX as f64 => {
                    self.instance.set_integer(&[vr], &[*value as i32])
                }
                _ => return Err(format!("{}: cannot set {name} to {value}", self.model_identifier)),
            };
            self.check(&format!("fmi2Set*({name})"), result)?;
        }
        Ok(())
    }

    pub fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<(), String> {
        let result = self.instance.get_real(vrs, values);
        self.check("fmi2GetReal", result)
    }

    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), String> {
        let result = self.instance.set_real(vrs, values);
        self.check("fmi2SetReal", result)
    }

    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), String> {
        let result = self.instance.do_step(t, h, true);
        self.check(&format!("fmi2DoStep({t}, {h})"), result)
    }

    fn setup_experiment(&mut self) -> Result<(), String> {
        let result = self.instance.setup_experiment(None, 0.0, None);
        self.check("fmi2SetupExperiment", result)
    }

    fn enter_initialization_mode(&mut self) -> Result<(), String> {
        let result = self.instance.enter_initialization_mode();
        self.check("fmi2EnterInitializationMode", result)
    }

    fn exit_initialization_mode(&mut self) -> Result<(), String> {
        let result = self.instance.exit_initialization_mode();
        self.check("fmi2ExitInitializationMode", result)
    }

    fn terminate(&mut self) -> Result<(), String> {
        let result = self.instance.terminate();
        self.check("fmi2Terminate", result)
    }
}

/// The signals of one run, a row per communication point (t = 0 and t = T included).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Record {
    pub time: Vec<f64>,
    pub q: Vec<Vec<f64>>,
    pub qd: Vec<Vec<f64>>,
    pub q_ref: Vec<Vec<f64>>,
    pub tau: Vec<Vec<f64>>,
    pub rho: Vec<f64>,
}

/// One closed loop of three instances, advanced one communication point at a time, so that
/// loops over the same FMUs can be interleaved.
pub struct ClosedLoop {
    dof: usize,
    step: f64,
    steps: usize,
    next_point: usize,
    trajectory: Unit,
    controller: Unit,
    plant: Unit,
    /// `q[1..n]`, `qd[1..n]` of the plant.
    plant_outputs: Vec<u32>,
    /// `tau[1..n]` of the plant.
    plant_inputs: Vec<u32>,
    /// `q_ref`, `qd_ref`, `qdd_ref` of the trajectory.
    trajectory_outputs: Vec<u32>,
    /// `q`, `qd`, `q_ref`, `qd_ref`, `qdd_ref` of the controller.
    controller_inputs: Vec<u32>,
    /// `tau[1..n]`, `rho` of the controller.
    controller_outputs: Vec<u32>,
    /// The plant's and then the trajectory's outputs: the controller's inputs, in order.
    measured: Vec<f64>,
    commanded: Vec<f64>,
    record: Record,
}

fn names(bases: &[&str], n: usize) -> Vec<String> {
    bases
        .iter()
        .flat_map(|base| (0..n).map(move |i| joint(base, i)))
        .collect()
}

impl ClosedLoop {
    /// Instantiates the three FMUs (instance names end in `suffix`), sets the start values and
    /// initializes them, ready for `duration / step` steps.
    pub fn start(fmus: &LoopFmus, suffix: &str, start: &StartValues, duration: f64, step: f64) -> Result<Self, String> {
        let steps = (duration / step).round() as usize;
        if (steps as f64 * step - duration).abs() > 1e-9 * duration {
            return Err(format!("duration {duration} is not a multiple of the step {step}"));
        }
        let n = fmus.dof;
        // The order of robofmu.master (python/robofmu/master.py): plant, trajectory, controller.
        let mut plant = Unit::instantiate(&fmus.plant, &format!("plant{suffix}"))?;
        plant.set_start_values(&start.plant)?;
        plant.setup_experiment()?;
        let mut trajectory = Unit::instantiate(&fmus.trajectory, &format!("trajectory{suffix}"))?;
        trajectory.set_start_values(&start.trajectory)?;
        trajectory.setup_experiment()?;
        let mut controller = Unit::instantiate(&fmus.controller, &format!("controller{suffix}"))?;
        controller.set_start_values(&start.controller)?;
        controller.setup_experiment()?;
        for unit in [&mut plant, &mut trajectory, &mut controller] {
            unit.enter_initialization_mode()?;
        }
        for unit in [&mut plant, &mut trajectory, &mut controller] {
            unit.exit_initialization_mode()?;
        }
        let mut controller_output_names = names(&["tau"], n);
        controller_output_names.push("rho".to_owned());
        Ok(Self {
            dof: n,
            step,
            steps,
            next_point: 0,
            plant_outputs: plant.real_vrs(&names(&["q", "qd"], n))?,
            plant_inputs: plant.real_vrs(&names(&["tau"], n))?,
            trajectory_outputs: trajectory.real_vrs(&names(&["q_ref", "qd_ref", "qdd_ref"], n))?,
            controller_inputs: controller.real_vrs(&names(&["q", "qd", "q_ref", "qd_ref", "qdd_ref"], n))?,
            controller_outputs: controller.real_vrs(&controller_output_names)?,
            measured: vec![0.0; 5 * n],
            commanded: vec![0.0; n + 1],
            record: Record::default(),
            trajectory,
            controller,
            plant,
        })
    }

    /// Whether every communication point has been done.
    pub fn finished(&self) -> bool {
        self.next_point > self.steps
    }

    /// The next communication point t_k: read, set, read τ, record, and step unless k = n.
    pub fn communication_point(&mut self) -> Result<(), String> {
        let (k, n, h) = (self.next_point, self.dof, self.step);
        if self.finished() {
            return Err("the run is over".to_owned());
        }
        let t = k as f64 * h;
        let (from_plant, from_trajectory) = self.measured.split_at_mut(2 * n);
        self.plant.get_real(&self.plant_outputs, from_plant)?;
        self.trajectory.get_real(&self.trajectory_outputs, from_trajectory)?;
        self.controller.set_real(&self.controller_inputs, &self.measured)?;
        self.controller
            .get_real(&self.controller_outputs, &mut self.commanded)?;
        let record = &mut self.record;
        record.time.push(t);
        record.q.push(self.measured[..n].to_vec());
        record.qd.push(self.measured[n..2 * n].to_vec());
        record.q_ref.push(self.measured[2 * n..3 * n].to_vec());
        record.tau.push(self.commanded[..n].to_vec());
        record.rho.push(self.commanded[n]);
        if k < self.steps {
            self.plant.set_real(&self.plant_inputs, &self.commanded[..n])?;
            self.plant.do_step(t, h)?;
            self.trajectory.do_step(t, h)?;
            self.controller.do_step(t, h)?;
        }
        self.next_point += 1;
        Ok(())
    }

    /// The rest of the run; terminates the instances (they are freed on drop).
    pub fn run(mut self) -> Result<Record, String> {
        while !self.finished() {
            self.communication_point()?;
        }
        self.finish()
    }

    /// Terminates the instances of a finished run and returns its record.
    pub fn finish(mut self) -> Result<Record, String> {
        if !self.finished() {
            return Err(format!("finish after {} of {} points", self.next_point, self.steps + 1));
        }
        for unit in [&mut self.plant, &mut self.trajectory, &mut self.controller] {
            unit.terminate()?;
        }
        Ok(std::mem::take(&mut self.record))
    }
}
