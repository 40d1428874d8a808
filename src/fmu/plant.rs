//! The plant FMUs `<robot>_plant`: the ("true", possibly perturbed) arm integrated with RK4.
//! Input `tau[i]`; outputs `q[i]`, `qd[i]` and the end-effector position `ee_pos[1..3]`,
//! all functions of the state only (no direct feedthrough, `dependencies=""`).
//! Parameters: initial state, internal step, the uncertainty of `crate::uncertainty`, and
//! the plant-side imperfections of `crate::imperfection` (torque limit, measurement noise
//! on `q`/`qd`; docs/interface.md).

use modeldesc::{FmiModelDescription, ModelDeclaration, VariableDecl, VariableValue};

use super::catalogue::{FmuKind, Robot};
use super::model::{Model, StateError, StepFailure, ValueReference, VariableError};
use super::state::{StateReader, StateWriter};
use super::{FmuDefinition, VrBlock, base_declaration};
use crate::dynamics::{Arm, ArmState, JointVector, Workspace, substep_count};
use crate::imperfection::{ImperfectionError, Imperfections, NoiseRng, saturate};
use crate::uncertainty::{Disturbance, DisturbanceKind, Perturbation, PlantModel, Uncertainty, UncertaintyError};

/// The smallest `internal_step` (the declared minimum): smaller ones are refused, since
/// every communication step would need more than [`MAX_SUBSTEPS_PER_STEP`] sub-steps.
const MIN_INTERNAL_STEP: f64 = 1e-9;

/// The most RK4 sub-steps one `fmi2DoStep` takes (about 5 s of computing for the UR10):
/// a step that would need more is discarded at once, so that a huge communication step
/// (or a tiny internal step) cannot keep `fmi2DoStep` busy for hours. 10⁶ sub-steps of the
/// default 1 ms are a communication step of 1000 s.
const MAX_SUBSTEPS_PER_STEP: usize = 1_000_000;

/// The definition of `<robot>_plant`.
pub struct PlantFmu {
    pub robot: Robot,
}

/// Declared types of a joint's position, velocity and effort.
fn joint_types(prismatic: bool) -> [&'static str; 3] {
    if prismatic {
        ["Length", "Velocity", "Force"]
    } else {
        ["Angle", "AngularVelocity", "Torque"]
    }
}

/// Computes the preset's limits when `torque_limit_preset = 1` asks for them (only then: it
/// runs the arm's reference through its inverse dynamics), or why they cannot be had.
type RatedEffort<const N: usize> = Box<dyn Fn() -> Result<JointVector<N>, String> + Send + Sync>;

/// What `torque_limit_preset = 1` means for `robot`, for the variable's description.
fn rated_effort_text(robot: Robot) -> String {
    if let Robot::Builtin(arm) = robot
        && let Some(text) = arm.rated_effort_text
    {
        return text();
    }
    match robot {
        Robot::Loaded(_) => format!(
            "the arm file's effort limits where every joint has one, else {} x the peak nominal \
             effort along the default reference",
            crate::scenarios::RATED_EFFORT_FACTOR
        ),
        _ => format!(
            "{} x the peak effort of the nominal arm carrying the tables' {} kg payload along the \
             thesis reference, crate::scenarios::rated_effort",
            crate::scenarios::RATED_EFFORT_FACTOR,
            crate::scenarios::rated_payload_mass(robot.name())
        ),
    }
}

impl FmuDefinition for PlantFmu {
    fn model_identifier(&self) -> String {
        FmuKind::Plant(self.robot).model_identifier()
    }

    fn summary(&self) -> String {
        format!(
            "{}: rigid-body dynamics D(q) q'' + C q' + F q' + g(q) = tau + d(t), RK4 over sub-steps \
             of at most internal_step; optional seeded parameter perturbation, payload, friction \
             and disturbance",
            self.robot.title()
        )
    }

    fn declaration(&self) -> ModelDeclaration {
        let n = self.robot.dof();
        let types: Vec<[&str; 3]> = (0..n).map(|j| joint_types(self.robot.is_prismatic(j))).collect();
        let per_joint = |name: &str, j: usize| format!("{name}[{}]", j + 1);
        base_declaration(&self.model_identifier(), &self.summary())
            .variables((0..n).map(|j| {
                VariableDecl::input(per_joint("tau", j), 0.0)
                    .declared_type(types[j][2])
                    .description(format!("Actuator effort of joint {}", j + 1))
            }))
            .variables((0..n).map(|j| {
                VariableDecl::output(per_joint("q", j))
                    .declared_type(types[j][0])
                    .description(format!("Position of joint {}", j + 1))
                    .depends_on_nothing()
            }))
            .variables((0..n).map(|j| {
                VariableDecl::output(per_joint("qd", j))
                    .declared_type(types[j][1])
                    .description(format!("Velocity of joint {}", j + 1))
                    .depends_on_nothing()
            }))
            .variables(["x", "y", "z"].into_iter().enumerate().map(|(k, axis)| {
                VariableDecl::output(format!("ee_pos[{}]", k + 1))
                    .declared_type("Length")
                    .description(format!("End-effector origin, {axis} in the base frame"))
                    .depends_on_nothing()
            }))
            .variables((0..n).map(|j| {
                VariableDecl::parameter(per_joint("q0", j), 0.0)
                    .declared_type(types[j][0])
                    .description(format!("Initial position of joint {}", j + 1))
            }))
            .variables((0..n).map(|j| {
                VariableDecl::parameter(per_joint("qd0", j), 0.0)
                    .declared_type(types[j][1])
                    .description(format!("Initial velocity of joint {}", j + 1))
            }))
            .variable(
                VariableDecl::parameter("internal_step", self.robot.default_internal_step())
                    .declared_type("Time")
                    .min(MIN_INTERNAL_STEP)
                    .description("Largest RK4 sub-step; a communication step h is split into ceil(h / internal_step) equal sub-steps (at most 1e6; a step that needs more is discarded)"),
            )
            .variable(
                VariableDecl::parameter("uncertainty", 0.0)
                    .min(0.0)
                    .max(0.999)
                    .description("Relative size p of the seeded perturbation: each link's mass, centre-of-mass components and principal inertias are scaled by factors uniform in [1-p, 1+p)"),
            )
            .variable(
                VariableDecl::parameter("seed", 0.0)
                    .integer(Some(0), Some(0), None)
                    .description("Seed of the perturbation (PCG32, the same arm on every platform)"),
            )
            .variable(
                VariableDecl::parameter("payload_mass", 0.0)
                    .declared_type("Mass")
                    .min(0.0)
                    .description("Point mass rigidly attached at the end-effector origin"),
            )
            .variables((0..n).map(|j| {
                // The arm's own viscous friction (a URDF's <dynamics damping>) is the start
                // value: what is shown is what acts, and zero means zero.
                VariableDecl::parameter(per_joint("friction", j), self.robot.description().joints[j].friction)
                    .min(0.0)
                    .description(format!(
                        "Viscous friction coefficient of joint {} ({} per unit velocity); the start value is the arm's own",
                        j + 1,
                        if self.robot.is_prismatic(j) { "N" } else { "N.m" }
                    ))
            }))
            .variables((0..n).map(|j| {
                VariableDecl::parameter(
                    per_joint("coulomb_friction", j),
                    self.robot.description().joints[j].coulomb_friction,
                )
                .declared_type(types[j][2])
                .min(0.0)
                .description(format!(
                    "Coulomb friction of joint {}: the effort coulomb_friction*tanh(qd/{}) opposes the motion; the start value is the arm's own (a URDF's <dynamics friction>)",
                    j + 1,
                    crate::dynamics::COULOMB_SMOOTHING_SPEED
                ))
            }))
            .variable(
                VariableDecl::parameter("disturbance_kind", 0.0)
                    .integer(Some(0), Some(0), Some(2))
                    .description("External disturbance d(t) added to tau: 0 none, 1 constant (amplitude), 2 sinusoidal (amplitude*sin(omega*t + phase))"),
            )
            .variables((0..n).map(|j| {
                VariableDecl::parameter(per_joint("disturbance_amplitude", j), 0.0)
                    .declared_type(types[j][2])
                    .description(format!("Disturbance amplitude on joint {}", j + 1))
            }))
            .variables((0..n).map(|j| {
                VariableDecl::parameter(per_joint("disturbance_omega", j), 0.0)
                    .unit("rad/s")
                    .description(format!("Disturbance angular frequency on joint {}", j + 1))
            }))
            .variables((0..n).map(|j| {
                VariableDecl::parameter(per_joint("disturbance_phase", j), 0.0)
                    .declared_type("Angle")
                    .description(format!("Disturbance phase on joint {}", j + 1))
            }))
            .variables((0..n).map(|j| {
                VariableDecl::parameter(per_joint("torque_limit", j), 0.0)
                    .declared_type(types[j][2])
                    .min(0.0)
                    .description(format!(
                        "Actuator limit of joint {}: the effort reaching the joint is tau clamped to [-limit, limit]; 0 = no limit",
                        j + 1
                    ))
            }))
            .variable(
                VariableDecl::parameter("torque_limit_preset", 0.0)
                    .integer(Some(0), Some(0), Some(1))
                    .description(format!(
                        "1: joints whose torque_limit is 0 take the rated effort ({}); 0: torque_limit only",
                        rated_effort_text(self.robot)
                    )),
            )
            .variables((0..n).map(|j| {
                VariableDecl::parameter(per_joint("noise_q_std", j), 0.0)
                    .declared_type(types[j][0])
                    .min(0.0)
                    .description(format!(
                        "Standard deviation of the Gaussian noise added to the output q[{}] at every communication point (never to the state)",
                        j + 1
                    ))
            }))
            .variables((0..n).map(|j| {
                VariableDecl::parameter(per_joint("noise_qd_std", j), 0.0)
                    .declared_type(types[j][1])
                    .min(0.0)
                    .description(format!(
                        "Standard deviation of the Gaussian noise added to the output qd[{}] at every communication point (never to the state)",
                        j + 1
                    ))
            }))
            .variable(
                VariableDecl::parameter("noise_seed", 0.0)
                    .integer(Some(0), Some(0), None)
                    .description("Seed of the measurement noise (PCG32 stream of crate::imperfection; 2N normals per communication point, q then qd)"),
            )
    }

    fn instantiate(&self, description: &FmiModelDescription) -> Result<Box<dyn Model>, String> {
        let robot = self.robot;
        Ok(crate::with_joint_count!(robot.dof(), N => {
            Box::new(PlantFmuModel::<N>::new(description, robot.arm::<N>()?, Box::new(move || robot.rated_effort::<N>()))?)
        }, else return Err(format!("{} joints are not supported", robot.dof()))))
    }

    fn example_html(&self) -> String {
        let robot = self.robot.name();
        format!(
            "<pre>from fmpy import simulate_fmu\n\
             # the arm falling under gravity from q0, with a 30 % perturbed model\n\
             result = simulate_fmu('{robot}_plant.fmu', stop_time=2.0, output_interval=1e-3,\n\
             \x20                     start_values={{'q0[1]': 0.5, 'uncertainty': 0.3, 'seed': 7}})\n\
             print(result['q[1]'][-1])</pre>\n\
             <p>In a closed loop, connect <code>q[i]</code> and <code>qd[i]</code> to a \
             <code>{robot}_&lt;law&gt;</code> controller and its <code>tau[i]</code> back to \
             <code>tau[i]</code>.</p>"
        )
    }
}

#[derive(Clone, Copy, Debug)]
struct Layout {
    tau: VrBlock,
    q: VrBlock,
    qd: VrBlock,
    ee_pos: VrBlock,
    q0: VrBlock,
    qd0: VrBlock,
    internal_step: ValueReference,
    uncertainty: ValueReference,
    seed: ValueReference,
    payload_mass: ValueReference,
    friction: VrBlock,
    coulomb_friction: VrBlock,
    disturbance_kind: ValueReference,
    disturbance_amplitude: VrBlock,
    disturbance_omega: VrBlock,
    disturbance_phase: VrBlock,
    torque_limit: VrBlock,
    torque_limit_preset: ValueReference,
    noise_q_std: VrBlock,
    noise_qd_std: VrBlock,
    noise_seed: ValueReference,
}

/// Every parameter of a plant, as set through start values.
#[derive(Clone, Copy, Debug, PartialEq)]
struct PlantParameters<const N: usize> {
    q0: JointVector<N>,
    qd0: JointVector<N>,
    internal_step: f64,
    uncertainty: f64,
    seed: i32,
    payload_mass: f64,
    friction: JointVector<N>,
    coulomb_friction: JointVector<N>,
    disturbance_kind: i32,
    disturbance_amplitude: JointVector<N>,
    disturbance_omega: JointVector<N>,
    disturbance_phase: JointVector<N>,
    torque_limit: JointVector<N>,
    torque_limit_preset: i32,
    noise_q_std: JointVector<N>,
    noise_qd_std: JointVector<N>,
    noise_seed: i32,
}

impl<const N: usize> PlantParameters<N> {
    /// The declared start values; `internal_step` is the arm's (read from the
    /// description), the frictions are the nominal arm's.
    fn defaults(internal_step: f64, nominal: &Arm<N>) -> Self {
        Self {
            q0: JointVector::zeros(),
            qd0: JointVector::zeros(),
            internal_step,
            uncertainty: 0.0,
            seed: 0,
            payload_mass: 0.0,
            friction: nominal.friction,
            coulomb_friction: nominal.coulomb_friction,
            disturbance_kind: 0,
            disturbance_amplitude: JointVector::zeros(),
            disturbance_omega: JointVector::zeros(),
            disturbance_phase: JointVector::zeros(),
            torque_limit: JointVector::zeros(),
            torque_limit_preset: 0,
            noise_q_std: JointVector::zeros(),
            noise_qd_std: JointVector::zeros(),
            noise_seed: 0,
        }
    }
}

/// A running plant: its parameters, the arm they make, the held effort and the state.
struct PlantFmuModel<const N: usize> {
    layout: Layout,
    /// The nominal arm; its frictions are the start values of `friction[i]` and
    /// `coulomb_friction[i]`, which are the whole of the plant's friction.
    nominal: Arm<N>,
    parameters: PlantParameters<N>,
    /// The declared start of `internal_step` (1 ms, or a loaded arm's stable step).
    default_internal_step: f64,
    /// The arm with the uncertainty applied; built when initialization ends.
    plant: Option<PlantModel<N>>,
    tau: JointVector<N>,
    state: ArmState<N>,
    /// The end-effector position of `state`, computed on the first read after a change
    /// (forward kinematics is not free, and most masters never read it).
    end_effector: Option<[f64; 3]>,
    workspace: Workspace<N>,
    /// The rated effort of `torque_limit_preset = 1` (`crate::scenarios::rated_effort`).
    rated_effort: RatedEffort<N>,
    /// Torque limit, noise and seed in effect; set when initialization ends.
    imperfections: Imperfections<N>,
    noise: NoiseRng,
    /// The noise on the outputs q, q̇ at the current communication point (drawn when
    /// initialization ends and after every successful step, if any σ > 0).
    output_noise: Option<(JointVector<N>, JointVector<N>)>,
}

impl<const N: usize> PlantFmuModel<N> {
    fn new(description: &FmiModelDescription, nominal: Arm<N>, rated_effort: RatedEffort<N>) -> Result<Self, String> {
        let block = |name, n| VrBlock::find(description, name, n);
        let scalar = |name: &str| {
            description
                .value_reference(name)
                .ok_or(format!("{name} is not declared"))
        };
        let default_internal_step = description
            .variable("internal_step")
            .and_then(|variable| match &variable.value {
                VariableValue::Real(real) => real.start,
                _ => None,
            })
            .ok_or("internal_step has no Real start value")?;
        let mut model = Self {
            layout: Layout {
                tau: block("tau", N)?,
                q: block("q", N)?,
                qd: block("qd", N)?,
                ee_pos: block("ee_pos", 3)?,
                q0: block("q0", N)?,
                qd0: block("qd0", N)?,
                internal_step: scalar("internal_step")?,
                uncertainty: scalar("uncertainty")?,
                seed: scalar("seed")?,
                payload_mass: scalar("payload_mass")?,
                friction: block("friction", N)?,
                coulomb_friction: block("coulomb_friction", N)?,
                disturbance_kind: scalar("disturbance_kind")?,
                disturbance_amplitude: block("disturbance_amplitude", N)?,
                disturbance_omega: block("disturbance_omega", N)?,
                disturbance_phase: block("disturbance_phase", N)?,
                torque_limit: block("torque_limit", N)?,
                torque_limit_preset: scalar("torque_limit_preset")?,
                noise_q_std: block("noise_q_std", N)?,
                noise_qd_std: block("noise_qd_std", N)?,
                noise_seed: scalar("noise_seed")?,
            },
            parameters: PlantParameters::defaults(default_internal_step, &nominal),
            nominal,
            default_internal_step,
            plant: None,
            tau: JointVector::zeros(),
            state: ArmState::zeros(),
            end_effector: None,
            workspace: Workspace::new(),
            rated_effort,
            imperfections: Imperfections::none(),
            noise: NoiseRng::new(0),
            output_noise: None,
        };
        model.reset();
        Ok(model)
    }

    /// The Real parameter behind `vr`, if it is one.
    fn real_parameter(&mut self, vr: ValueReference) -> Option<&mut f64> {
        let l = self.layout;
        let p = &mut self.parameters;
        for (block, values) in [
            (l.q0, &mut p.q0),
            (l.qd0, &mut p.qd0),
            (l.friction, &mut p.friction),
            (l.coulomb_friction, &mut p.coulomb_friction),
            (l.disturbance_amplitude, &mut p.disturbance_amplitude),
            (l.disturbance_omega, &mut p.disturbance_omega),
            (l.disturbance_phase, &mut p.disturbance_phase),
            (l.torque_limit, &mut p.torque_limit),
            (l.noise_q_std, &mut p.noise_q_std),
            (l.noise_qd_std, &mut p.noise_qd_std),
        ] {
            if let Some(i) = block.index_of(vr) {
                return Some(&mut values[i]);
            }
        }
        match vr {
            _ if vr == l.internal_step => Some(&mut p.internal_step),
            _ if vr == l.uncertainty => Some(&mut p.uncertainty),
            _ if vr == l.payload_mass => Some(&mut p.payload_mass),
            _ => None,
        }
    }

    fn invalidate_end_effector(&mut self) {
        self.end_effector = None;
    }

    fn end_effector(&mut self) -> [f64; 3] {
        if let Some(position) = self.end_effector {
            return position;
        }
        let arm = self.plant.as_ref().map_or(&self.nominal, |plant| &plant.arm);
        let position = arm
            .forward_kinematics(&self.state.q, &mut self.workspace)
            .translation
            .vector;
        let position = [position.x, position.y, position.z];
        self.end_effector = Some(position);
        position
    }

    /// The uncertainty the parameters describe, or the parameter that is wrong.
    fn uncertainty(&self) -> Result<Uncertainty<N>, VariableError> {
        let l = self.layout;
        let p = &self.parameters;
        let kind = DisturbanceKind::from_code(p.disturbance_kind).ok_or(VariableError::new(
            l.disturbance_kind,
            "must be 0 (none), 1 (constant) or 2 (sinusoidal)",
        ))?;
        Ok(Uncertainty {
            perturbation: Perturbation::new(p.uncertainty, p.seed as u64),
            payload_mass: p.payload_mass,
            // None added: `friction[i]` replaces the arm's own (check_parameters).
            friction: JointVector::zeros(),
            disturbance: Disturbance::from_parameters(
                kind,
                p.disturbance_amplitude,
                p.disturbance_omega,
                p.disturbance_phase,
            ),
        })
    }

    /// Torque limit and noise the parameters describe (the preset filled in), or the
    /// parameter that is wrong (the messages of [`ImperfectionError`]).
    fn imperfections(&self) -> Result<Imperfections<N>, VariableError> {
        let l = self.layout;
        let p = &self.parameters;
        if !(0..=1).contains(&p.torque_limit_preset) {
            return Err(VariableError::new(l.torque_limit_preset, "must be 0 or 1"));
        }
        if p.noise_seed < 0 {
            return Err(VariableError::new(l.noise_seed, "must be >= 0"));
        }
        let given = Imperfections {
            torque_limit: p.torque_limit,
            noise_q_std: p.noise_q_std,
            noise_qd_std: p.noise_qd_std,
            noise_seed: p.noise_seed as u64,
            delay_steps: 0,
        };
        given.check().map_err(|error| {
            let vr = match error {
                ImperfectionError::TorqueLimit(i) => l.torque_limit.get(i),
                ImperfectionError::NoiseQ(i) => l.noise_q_std.get(i),
                ImperfectionError::NoiseQd(i) => l.noise_qd_std.get(i),
                // delay_steps is the controller's (0 here): never reported.
                ImperfectionError::Delay(_) => l.torque_limit_preset,
            };
            // The ABI names the variable; the reason is the rest of the message.
            VariableError::new(vr, "must be finite and >= 0")
        })?;
        let mut imperfections = given;
        if p.torque_limit_preset == 1 {
            let rated = (self.rated_effort)().map_err(|error| {
                VariableError::new(l.torque_limit_preset, format!("has no rated effort to give: {error}"))
            })?;
            for i in 0..N {
                if imperfections.torque_limit[i] == 0.0 {
                    imperfections.torque_limit[i] = rated[i];
                }
            }
        }
        Ok(imperfections)
    }

    /// Seeds the noise and draws that of the first communication point.
    fn start_noise(&mut self) {
        self.noise = NoiseRng::new(self.imperfections.noise_seed);
        self.output_noise = None;
        self.draw_output_noise();
    }

    /// The output noise of a new communication point, if any σ > 0 (no allocation).
    fn draw_output_noise(&mut self) {
        if self.imperfections.has_noise() {
            self.output_noise = Some(
                self.noise
                    .sample(&self.imperfections.noise_q_std, &self.imperfections.noise_qd_std),
            );
        }
    }

    fn check_parameters(&self) -> Result<PlantModel<N>, VariableError> {
        let l = self.layout;
        let p = &self.parameters;
        let internal_step = p.internal_step;
        if !(internal_step.is_finite() && internal_step >= MIN_INTERNAL_STEP) {
            return Err(VariableError::new(l.internal_step, "must be finite and >= 1e-9"));
        }
        if p.seed < 0 {
            return Err(VariableError::new(l.seed, "must be >= 0"));
        }
        for (block, values) in [(l.q0, &p.q0), (l.qd0, &p.qd0)] {
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                return Err(VariableError::new(block.get(i), "must be finite"));
            }
        }
        for (block, values) in [
            (l.disturbance_amplitude, &p.disturbance_amplitude),
            (l.disturbance_omega, &p.disturbance_omega),
            (l.disturbance_phase, &p.disturbance_phase),
        ] {
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                return Err(VariableError::new(block.get(i), "must be finite"));
            }
        }
        for (block, values) in [(l.friction, &p.friction), (l.coulomb_friction, &p.coulomb_friction)] {
            if let Some(i) = values.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
                return Err(VariableError::new(block.get(i), "must be finite and >= 0"));
            }
        }
        let mut plant = self.uncertainty()?.apply(&self.nominal).map_err(|error| match error {
            UncertaintyError::PerturbationSize(_) => VariableError::new(l.uncertainty, "must be in [0, 1)"),
            UncertaintyError::PayloadMass(_) => VariableError::new(l.payload_mass, "must be finite and >= 0"),
            other => VariableError::new(l.uncertainty, format!("makes an invalid arm: {other}")),
        })?;
        // The parameters are the whole friction, the nominal arm's only their start values
        // (the uncertainty adds none: `uncertainty` leaves its friction at zero); checked
        // finite and >= 0 above.
        plant.arm.friction = p.friction;
        plant.arm.coulomb_friction = p.coulomb_friction;
        Ok(plant)
    }
}

impl<const N: usize> Model for PlantFmuModel<N> {
    fn get_real(&mut self, vr: ValueReference) -> Result<f64, VariableError> {
        let l = self.layout;
        if let Some(i) = l.q.index_of(vr) {
            Ok(match &self.output_noise {
                Some((noise_q, _)) => self.state.q[i] + noise_q[i],
                None => self.state.q[i],
            })
        } else if let Some(i) = l.qd.index_of(vr) {
            Ok(match &self.output_noise {
                Some((_, noise_qd)) => self.state.qd[i] + noise_qd[i],
                None => self.state.qd[i],
            })
        } else if let Some(k) = l.ee_pos.index_of(vr) {
            Ok(self.end_effector()[k])
        } else if let Some(i) = l.tau.index_of(vr) {
            Ok(self.tau[i])
        } else {
            self.real_parameter(vr)
                .map(|value| *value)
                .ok_or(VariableError::unknown(vr))
        }
    }

    fn set_real(&mut self, vr: ValueReference, value: f64) -> Result<(), VariableError> {
        if let Some(i) = self.layout.tau.index_of(vr) {
            self.tau[i] = value;
            return Ok(());
        }
        let is_initial_state = self.layout.q0.index_of(vr).is_some() || self.layout.qd0.index_of(vr).is_some();
        *self.real_parameter(vr).ok_or(VariableError::unknown(vr))? = value;
        if is_initial_state && self.plant.is_none() {
            // Before initialization ends the outputs show the initial state being set.
            self.state = ArmState::new(self.parameters.q0, self.parameters.qd0);
            self.invalidate_end_effector();
        }
        Ok(())
    }

    fn get_integer(&mut self, vr: ValueReference) -> Result<i32, VariableError> {
        let (l, p) = (&self.layout, &self.parameters);
        match vr {
            _ if vr == l.seed => Ok(p.seed),
            _ if vr == l.disturbance_kind => Ok(p.disturbance_kind),
            _ if vr == l.torque_limit_preset => Ok(p.torque_limit_preset),
            _ if vr == l.noise_seed => Ok(p.noise_seed),
            _ => Err(VariableError::unknown(vr)),
        }
    }

    fn set_integer(&mut self, vr: ValueReference, value: i32) -> Result<(), VariableError> {
        let (l, p) = (&self.layout, &mut self.parameters);
        match vr {
            _ if vr == l.seed => p.seed = value,
            _ if vr == l.disturbance_kind => p.disturbance_kind = value,
            _ if vr == l.torque_limit_preset => p.torque_limit_preset = value,
            _ if vr == l.noise_seed => p.noise_seed = value,
            _ => return Err(VariableError::unknown(vr)),
        }
        Ok(())
    }

    fn enter_initialization(&mut self, _start_time: f64) {}

    fn exit_initialization(&mut self) -> Result<(), VariableError> {
        let plant = self.check_parameters()?;
        self.imperfections = self.imperfections()?;
        self.plant = Some(plant);
        self.state = ArmState::new(self.parameters.q0, self.parameters.qd0);
        self.invalidate_end_effector();
        self.start_noise();
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<(), StepFailure> {
        let Some(plant) = self.plant.as_ref() else {
            return Err(StepFailure::Error {
                reason: "the plant is not initialized",
            });
        };
        if substep_count(h, self.parameters.internal_step) > MAX_SUBSTEPS_PER_STEP {
            return Err(StepFailure::Discard {
                reason: "the step would need more than 1e6 RK4 sub-steps of internal_step; \
                         the state is kept at the start of the step (take shorter communication steps)",
                last_successful_time: t,
            });
        }
        // The actuator passes at most the limit (no limit: τ unchanged, bit for bit).
        let applied = saturate(&self.tau, &self.imperfections.torque_limit);
        match plant.advance(
            t,
            &self.state,
            h,
            self.parameters.internal_step,
            &applied,
            &mut self.workspace,
        ) {
            Ok(next) => {
                self.state = next;
                self.invalidate_end_effector();
                self.draw_output_noise();
                Ok(())
            }
            // The state is left at t: the master may roll back or retry with a smaller step.
            Err(error) => Err(StepFailure::Discard {
                reason: match error {
                    crate::dynamics::DynamicsError::SingularMassMatrix => {
                        "the mass matrix became singular; the state is kept at the start of the step"
                    }
                    crate::dynamics::DynamicsError::NonFinite => {
                        "the integration diverged (non-finite state); the state is kept at the start of the step"
                    }
                },
                last_successful_time: t,
            }),
        }
    }

    fn reset(&mut self) {
        self.parameters = PlantParameters::defaults(self.default_internal_step, &self.nominal);
        self.plant = None;
        self.tau = JointVector::zeros();
        self.state = ArmState::new(self.parameters.q0, self.parameters.qd0);
        self.invalidate_end_effector();
        self.imperfections = Imperfections::none();
        self.noise = NoiseRng::new(0);
        self.output_noise = None;
    }

    fn save_state(&self, out: &mut StateWriter) {
        let p = &self.parameters;
        for vector in [
            &p.q0,
            &p.qd0,
            &p.friction,
            &p.disturbance_amplitude,
            &p.disturbance_omega,
            &p.disturbance_phase,
            &p.torque_limit,
            &p.noise_q_std,
            &p.noise_qd_std,
        ] {
            out.vector(vector);
        }
        out.f64(p.internal_step);
        out.f64(p.uncertainty);
        out.u32(p.seed as u32);
        out.f64(p.payload_mass);
        out.u32(p.disturbance_kind as u32);
        out.bool(self.plant.is_some());
        out.u32(p.torque_limit_preset as u32);
        out.u32(p.noise_seed as u32);
        out.vector(&self.tau);
        out.vector(&self.state.q);
        out.vector(&self.state.qd);
        // The noise generator (seed and draws) and the noise of the current point.
        out.u64(self.noise.draws());
        out.bool(self.output_noise.is_some());
        let (noise_q, noise_qd) = self
            .output_noise
            .unwrap_or((JointVector::zeros(), JointVector::zeros()));
        out.vector(&noise_q);
        out.vector(&noise_qd);
        out.vector(&p.coulomb_friction);
    }

    fn restore_state(&mut self, input: &mut StateReader<'_>) -> Result<(), StateError> {
        let mut parameters = PlantParameters::<N>::defaults(self.default_internal_step, &self.nominal);
        parameters.q0 = input.vector()?;
        parameters.qd0 = input.vector()?;
        parameters.friction = input.vector()?;
        parameters.disturbance_amplitude = input.vector()?;
        parameters.disturbance_omega = input.vector()?;
        parameters.disturbance_phase = input.vector()?;
        parameters.torque_limit = input.vector()?;
        parameters.noise_q_std = input.vector()?;
        parameters.noise_qd_std = input.vector()?;
        parameters.internal_step = input.f64()?;
        parameters.uncertainty = input.f64()?;
        parameters.seed = input.u32()? as i32;
        parameters.payload_mass = input.f64()?;
        parameters.disturbance_kind = input.u32()? as i32;
        let initialized = input.bool()?;
        parameters.torque_limit_preset = input.u32()? as i32;
        parameters.noise_seed = input.u32()? as i32;
        let tau = input.vector()?;
        let state = ArmState::new(input.vector()?, input.vector()?);
        let draws = input.u64()?;
        let has_output_noise = input.bool()?;
        let output_noise = (input.vector()?, input.vector()?);
        parameters.coulomb_friction = input.vector()?;
        // Everything read: commit. The perturbed arm, the limits and the noise generator
        // are pure functions of the parameters (and the number of draws).
        let previous = std::mem::replace(&mut self.parameters, parameters);
        let (plant, imperfections) = if initialized {
            match (self.check_parameters(), self.imperfections()) {
                (Ok(plant), Ok(imperfections)) => (Some(plant), imperfections),
                _ => {
                    self.parameters = previous;
                    return Err(StateError("the saved parameters do not make a valid plant"));
                }
            }
        } else {
            (None, Imperfections::none())
        };
        self.plant = plant;
        self.imperfections = imperfections;
        self.noise = NoiseRng::resume(imperfections.noise_seed, draws);
        self.output_noise = has_output_noise.then_some(output_noise);
        self.tau = tau;
        self.state = state;
        self.invalidate_end_effector();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{rr, ur10};
    use crate::fmu::runtime_description;

    #[test]
    fn every_declared_variable_is_known_to_the_model() {
        for robot in Robot::all() {
            let definition = PlantFmu { robot };
            let description = runtime_description(&definition).unwrap();
            let mut model = definition.instantiate(&description).unwrap();
            for variable in &description.model_variables.variables {
                let vr = variable.value_reference;
                let known = model.get_real(vr).is_ok() || model.get_integer(vr).is_ok();
                assert!(known, "{}", variable.name);
            }
        }
    }

    #[test]
    fn holding_gravity_torque_keeps_the_arm_still() {
        let definition = PlantFmu {
            robot: Robot::builtin("ur10").unwrap(),
        };
        let description = runtime_description(&definition).unwrap();
        let mut model = PlantFmuModel::new(&description, ur10(), Box::new(|| Ok(JointVector::zeros()))).unwrap();
        model.exit_initialization().unwrap();
        let gravity = ur10().gravity_torque(&JointVector::zeros(), &mut Workspace::new());
        for i in 0..6 {
            model.set_real(model.layout.tau.get(i), gravity[i]).unwrap();
        }
        for k in 0..100 {
            model.do_step(k as f64 * 1e-3, 1e-3).unwrap();
        }
        assert!(model.state.q.abs().max() < 1e-12 && model.state.qd.abs().max() < 1e-12);
    }

    #[test]
    fn invalid_parameters_name_the_variable() {
        let definition = PlantFmu {
            robot: Robot::builtin("rr").unwrap(),
        };
        let description = runtime_description(&definition).unwrap();
        let mut model = PlantFmuModel::new(&description, rr(), Box::new(|| Ok(JointVector::zeros()))).unwrap();
        let vr = |name: &str| description.value_reference(name).unwrap();
        model.set_real(vr("internal_step"), 0.0).unwrap();
        assert_eq!(
            model.exit_initialization().unwrap_err().value_reference,
            vr("internal_step")
        );
        model.reset();
        model.set_real(vr("uncertainty"), 1.5).unwrap();
        assert_eq!(
            model.exit_initialization().unwrap_err().value_reference,
            vr("uncertainty")
        );
        model.reset();
        model.set_real(vr("payload_mass"), -1.0).unwrap();
        assert_eq!(
            model.exit_initialization().unwrap_err().value_reference,
            vr("payload_mass")
        );
        model.reset();
        model.set_integer(vr("disturbance_kind"), 5).unwrap();
        assert_eq!(
            model.exit_initialization().unwrap_err().value_reference,
            vr("disturbance_kind")
        );
    }
}
