//! The controller FMUs `<robot>_<law>`: one control law of chapter 4 on the nominal arm.
//! Inputs `q[i]`, `qd[i]`, `q_ref[i]`, `qd_ref[i]`, `qdd_ref[i]`; output `tau[i]`, a direct
//! feedthrough of the inputs (docs/interface.md: after `fmi2SetReal` of the inputs,
//! `fmi2GetReal(tau)` is the law at the current time and those inputs); diagnostics `rho`,
//! `V`, `Vdot`, `s[i]`; every gain of [`Law::parameters`] as a parameter, and
//! `delay_steps`, the measurement delay of `crate::imperfection` (the law at communication
//! point k sees the `q`, `qd` set at point max(k − d, 0); docs/interface.md). Adaptive
//! states advance in `fmi2DoStep`.

use modeldesc::{FmiModelDescription, ModelDeclaration, VariableDecl};

use super::catalogue::{FmuKind, Robot};
use super::model::{Model, StateError, StepFailure, ValueReference, VariableError};
use super::state::{StateReader, StateWriter};
use super::{FmuDefinition, VrBlock, base_declaration};
use crate::control::{ControlInput, Controller, ControllerSnapshot, Diagnostics, Law, SampledLoop};
use crate::dynamics::{Arm, JointVector};
use crate::imperfection::{DelayLine, MAX_DELAY_STEPS};

/// One measurement (q, q̇) as the delay line holds it.
type Measurement<const N: usize> = (JointVector<N>, JointVector<N>);

/// The definition of `<robot>_<law>`.
pub struct ControllerFmu {
    pub robot: Robot,
    pub law: Law,
}

/// The five input vectors, in declaration order.
const INPUTS: [(&str, usize, &str); 5] = [
    ("q", 0, "Measured position"),
    ("qd", 1, "Measured velocity"),
    ("q_ref", 0, "Desired position"),
    ("qd_ref", 1, "Desired velocity"),
    ("qdd_ref", 2, "Desired acceleration"),
];

fn joint_types(prismatic: bool) -> [&'static str; 4] {
    if prismatic {
        ["Length", "Velocity", "Acceleration", "Force"]
    } else {
        ["Angle", "AngularVelocity", "AngularAcceleration", "Torque"]
    }
}

impl ControllerFmu {
    fn parameters(&self) -> Vec<crate::control::params::ParameterInfo> {
        // The gain rule on the arm (its joint count checked when it was loaded).
        crate::with_joint_count!(self.robot.dof(), N => match self.robot.arm::<N>() {
            Ok(nominal) => self.law.parameters_for(&nominal),
            Err(_) => Vec::new(),
        }, else Vec::new())
    }

    /// The inputs `tau` really depends on: the open-loop law reads only the reference.
    fn feedthrough_inputs(&self) -> Vec<String> {
        let n = self.robot.dof();
        INPUTS
            .iter()
            .filter(|(name, _, _)| self.law.is_feedback() || name.ends_with("_ref"))
            .flat_map(|(name, _, _)| (1..=n).map(move |i| format!("{name}[{i}]")))
            .collect()
    }
}

impl FmuDefinition for ControllerFmu {
    fn model_identifier(&self) -> String {
        FmuKind::Controller(self.robot, self.law).model_identifier()
    }

    fn summary(&self) -> String {
        format!(
            "{}: {} on the nominal model",
            self.robot.title(),
            self.law.description()
        )
    }

    fn declaration(&self) -> ModelDeclaration {
        let n = self.robot.dof();
        let types: Vec<[&str; 4]> = (0..n).map(|j| joint_types(self.robot.is_prismatic(j))).collect();
        let feedthrough = self.feedthrough_inputs();
        let mut declaration = base_declaration(&self.model_identifier(), &self.summary());
        for (name, kind, what) in INPUTS {
            declaration = declaration.variables((0..n).map(|j| {
                VariableDecl::input(format!("{name}[{}]", j + 1), 0.0)
                    .declared_type(types[j][kind])
                    .description(format!("{what} of joint {}", j + 1))
            }));
        }
        declaration = declaration.variables((0..n).map(|j| {
            VariableDecl::output(format!("tau[{}]", j + 1))
                .declared_type(types[j][3])
                .description(format!("Commanded effort of joint {}", j + 1))
                .depends_on(feedthrough.clone())
        }));
        if self.law.is_feedback() {
            let diagnostic = |name: String, text: String| {
                VariableDecl::output(name)
                    .description(text)
                    .depends_on(feedthrough.clone())
            };
            declaration = declaration
                .variable(diagnostic(
                    "rho".into(),
                    "Robust gain rho (largest rho_i for per-joint laws)".into(),
                ))
                .variable(diagnostic(
                    "V".into(),
                    "Lyapunov function V of the tracking error".into(),
                ))
                .variable(diagnostic(
                    "Vdot".into(),
                    "Estimate of dV/dt (backward difference over the last communication step)".into(),
                ))
                .variables((0..n).map(|j| {
                    diagnostic(
                        format!("s[{}]", j + 1),
                        format!("Sliding variable s (SMC) or z = G'Q xi (robust FBL) of joint {}", j + 1),
                    )
                }));
        }
        declaration
            .variables(self.parameters().into_iter().map(|parameter| {
                let variable =
                    VariableDecl::parameter(parameter.name, parameter.default).description(parameter.description);
                if parameter.unit.is_empty() {
                    variable
                } else {
                    variable.unit(parameter.unit)
                }
            }))
            .variable(
                VariableDecl::parameter("delay_steps", 0.0)
                    .integer(Some(0), Some(0), Some(MAX_DELAY_STEPS as i32))
                    .description(
                        "Measurement delay d in communication steps: the law at point k sees the q, qd set at \
                         point max(k - d, 0), with the reference and time of point k",
                    ),
            )
    }

    fn instantiate(&self, description: &FmiModelDescription) -> Result<Box<dyn Model>, String> {
        let parameters = self.parameters();
        let robot = self.robot;
        Ok(crate::with_joint_count!(robot.dof(), N => {
            Box::new(ControllerModel::<N>::new(description, self.law, robot.arm::<N>()?, &parameters)?)
        }, else return Err(format!("{} joints are not supported", robot.dof()))))
    }

    fn example_html(&self) -> String {
        let robot = self.robot.name();
        let id = self.model_identifier();
        format!(
            "<p>A master connects, every communication step: <code>{robot}_plant</code>'s \
             <code>q[i]</code>, <code>qd[i]</code> and <code>{robot}_trajectory</code>'s \
             <code>q_ref[i]</code>, <code>qd_ref[i]</code>, <code>qdd_ref[i]</code> to this FMU's \
             inputs of the same names, then reads <code>tau[i]</code> (direct feedthrough) and sets \
             the plant's <code>tau[i]</code>, then steps every FMU.</p>\n\
             <pre>from fmpy import simulate_fmu\n\
             # standalone: the law's effort for a held 0.1 rad position error on joint 1\n\
             result = simulate_fmu('{id}.fmu', stop_time=1.0, output_interval=1e-3,\n\
             \x20                     start_values={{'q_ref[1]': 0.1}})\n\
             print(result['tau[1]'][:3])</pre>"
        )
    }
}

#[derive(Clone, Copy, Debug)]
struct Layout {
    inputs: [VrBlock; 5],
    tau: VrBlock,
    /// `rho`, `V`, `Vdot` and `s`, for the feedback laws.
    diagnostics: Option<(ValueReference, ValueReference, ValueReference, VrBlock)>,
    /// `Law::parameters` in order, at consecutive value references.
    parameters: VrBlock,
    delay_steps: ValueReference,
}

/// A running controller: gains as set, the held inputs, and the law built from them.
struct ControllerModel<const N: usize> {
    layout: Layout,
    law: Law,
    nominal: Arm<N>,
    defaults: Vec<f64>,
    gains: Vec<f64>,
    /// Per parameter: set through `fmi2SetReal` since the last reset (a gain set, even to
    /// its default value, is used as given; one not set follows the rule for the design).
    set: Vec<bool>,
    controller: Option<Box<dyn Controller<N>>>,
    input: ControlInput<N>,
    /// The `delay_steps` parameter as set.
    delay_steps: i32,
    /// The measurements of the past points; d + 1 slots, allocated when initialization
    /// ends (never in `fmi2DoStep`).
    delay_line: DelayLine<Measurement<N>>,
    /// τ and diagnostics of the law at the held inputs; `None` once an input changes.
    evaluated: Option<(JointVector<N>, Diagnostics<N>)>,
    /// The longest communication step the sampled loop was checked at: a loop stable at
    /// h is stable at every shorter step (the conditions of `SampledLoop::is_stable` are
    /// monotone in h), so only a longer step is checked again. Infinite once an unstable
    /// loop was found: it is reported once per instantiation or reset.
    checked_step: Option<f64>,
    /// The gain that makes the loop unstable, until the logger has it.
    warning: Option<SampledLoop>,
}

impl<const N: usize> ControllerModel<N> {
    fn new(
        description: &FmiModelDescription,
        law: Law,
        nominal: Arm<N>,
        parameters: &[crate::control::params::ParameterInfo],
    ) -> Result<Self, String> {
        let block = |name: &str, n| VrBlock::find(description, name, n);
        let vr = |name: &str| {
            description
                .value_reference(name)
                .ok_or(format!("{name} is not declared"))
        };
        let inputs = [
            block("q", N)?,
            block("qd", N)?,
            block("q_ref", N)?,
            block("qd_ref", N)?,
            block("qdd_ref", N)?,
        ];
        let diagnostics = if law.is_feedback() {
            Some((vr("rho")?, vr("V")?, vr("Vdot")?, block("s", N)?))
        } else {
            None
        };
        let parameter_vrs: Vec<ValueReference> = parameters.iter().map(|p| vr(&p.name)).collect::<Result<_, _>>()?;
        if parameter_vrs.windows(2).any(|pair| pair[1] != pair[0] + 1) {
            return Err("controller parameters must have consecutive value references".into());
        }
        let first = parameter_vrs.first().copied().unwrap_or(ValueReference::MAX);
        let defaults: Vec<f64> = parameters.iter().map(|p| p.default).collect();
        let mut model = Self {
            layout: Layout {
                inputs,
                tau: block("tau", N)?,
                diagnostics,
                parameters: VrBlock::new(first, defaults.len()),
                delay_steps: vr("delay_steps")?,
            },
            law,
            nominal,
            gains: defaults.clone(),
            set: vec![false; defaults.len()],
            defaults,
            controller: None,
            input: ControlInput::default(),
            delay_steps: 0,
            delay_line: DelayLine::new(0, (JointVector::zeros(), JointVector::zeros())),
            evaluated: None,
            checked_step: None,
            warning: None,
        };
        model.reset();
        Ok(model)
    }

    fn input_slot(&mut self, vr: ValueReference) -> Option<&mut f64> {
        let [q, qd, q_ref, qd_ref, qdd_ref] = self.layout.inputs;
        let input = &mut self.input;
        for (block, values) in [
            (q, &mut input.q),
            (qd, &mut input.qd),
            (q_ref, &mut input.q_ref),
            (qd_ref, &mut input.qd_ref),
            (qdd_ref, &mut input.qdd_ref),
        ] {
            if let Some(i) = block.index_of(vr) {
                return Some(&mut values[i]);
            }
        }
        None
    }

    /// The law built from the current gains, or the gain that is wrong.
    fn build(&self) -> Result<Box<dyn Controller<N>>, VariableError> {
        self.law
            .build_from_set_values(self.nominal.clone(), &self.gains, &self.set)
            .map_err(|error| {
                let culprit = self.culprit(&error.0);
                VariableError::new(self.layout.parameters.get(culprit), format!("is rejected: {}", error.0))
            })
    }

    /// The parameter a gain error is about. Messages start with the gain's name, either a
    /// scalar (`rho_max = …`) or a whole vector (`kp must be positive definite`); for a
    /// vector, the entry that is not finite and positive, or else the first one set.
    fn culprit(&self, message: &str) -> usize {
        let parameters = self.law.parameters::<N>(&self.nominal.name);
        let base = |name: &str| name.split('[').next().unwrap_or(name).to_owned();
        let named: Vec<usize> = (0..parameters.len())
            .filter(|&k| {
                let name = &parameters[k].name;
                message.starts_with(&format!("{name} ")) || message.starts_with(&format!("{} ", base(name)))
            })
            .collect();
        named
            .iter()
            .copied()
            .find(|&k| !(self.gains[k].is_finite() && self.gains[k] > 0.0))
            .or_else(|| named.iter().copied().find(|&k| self.set[k]))
            .or(named.first().copied())
            .unwrap_or(0)
    }

    /// What the law sees at the current point: the held reference and time, and the
    /// measurement of d points ago (the held one while d = 0 or fewer than d points passed
    /// since point 0, whose measurement it then is).
    fn law_input(&self) -> ControlInput<N> {
        let (q, qd) = self.delay_line.peek((self.input.q, self.input.qd));
        ControlInput { q, qd, ..self.input }
    }

    /// The delay line for `delay_steps` (checked): reused if the size matches.
    fn prepare_delay_line(&mut self) -> Result<(), VariableError> {
        let delay = usize::try_from(self.delay_steps)
            .ok()
            .filter(|d| *d <= MAX_DELAY_STEPS)
            .ok_or_else(|| VariableError::new(self.layout.delay_steps, format!("must be in 0..={MAX_DELAY_STEPS}")))?;
        if self.delay_line.delay() == delay {
            self.delay_line.clear();
        } else {
            self.delay_line = DelayLine::new(delay, (JointVector::zeros(), JointVector::zeros()));
        }
        Ok(())
    }

    /// τ and the diagnostics at the held inputs, evaluated once per change of the inputs.
    fn evaluate(&mut self) -> Result<(JointVector<N>, Diagnostics<N>), VariableError> {
        if let Some(evaluated) = self.evaluated {
            return Ok(evaluated);
        }
        if self.controller.is_none() {
            // Before initialization ends (libcosim reads outputs in initialization mode),
            // evaluate with the gains set so far.
            self.controller = Some(self.build()?);
        }
        let input = self.law_input();
        let controller = self.controller.as_mut().expect("built above");
        let tau = controller.torque(&input);
        let evaluated = (tau, controller.diagnostics());
        self.evaluated = Some(evaluated);
        Ok(evaluated)
    }
}

/// Why an output the law computed is refused: absurd (finite) inputs or gains, e.g. an
/// error of 1e300, overflow the law's arithmetic, and a NaN must not pass as a value.
const NOT_FINITE: &str = "is not finite: the law overflowed at the held inputs, gains and adaptive state";

/// Why a step is discarded: the same overflow in what `advance` integrates.
const STATE_NOT_FINITE: &str = "the law's adaptive state (rho or the V-dot estimate) is not finite after the step; \
                                the state is kept at the start of the step";

fn finite_output(vr: ValueReference, value: f64) -> Result<f64, VariableError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(VariableError::new(vr, NOT_FINITE))
    }
}

/// The saved layer ceiling of a controller that has none yet (its ceiling is infinite).
const NO_LAYER_CEILING: f64 = -1.0;

fn snapshot_is_finite<const N: usize>(snapshot: &ControllerSnapshot<N>) -> bool {
    let (t, v, c) = snapshot.rate_point.unwrap_or_default();
    let (ts, sliding) = snapshot.previous_sliding.unwrap_or((0.0, JointVector::zeros()));
    snapshot.adaptive_gain.iter().all(|g| g.is_finite())
        && [t, v, c, snapshot.last_rate, ts].iter().all(|x| x.is_finite())
        && sliding.iter().all(|x| x.is_finite())
}

impl<const N: usize> Model for ControllerModel<N> {
    fn get_real(&mut self, vr: ValueReference) -> Result<f64, VariableError> {
        let l = self.layout;
        if let Some(i) = l.tau.index_of(vr) {
            return finite_output(vr, self.evaluate()?.0[i]);
        }
        if let Some((rho, lyapunov, lyapunov_rate, sliding)) = l.diagnostics {
            let pick = |d: &Diagnostics<N>| {
                if vr == rho {
                    Some(d.rho)
                } else if vr == lyapunov {
                    Some(d.lyapunov)
                } else if vr == lyapunov_rate {
                    Some(d.lyapunov_rate)
                } else {
                    sliding.index_of(vr).map(|i| d.sliding[i])
                }
            };
            if vr == rho || vr == lyapunov || vr == lyapunov_rate || sliding.index_of(vr).is_some() {
                let diagnostics = self.evaluate()?.1;
                return finite_output(vr, pick(&diagnostics).ok_or(VariableError::unknown(vr))?);
            }
        }
        if let Some(k) = l.parameters.index_of(vr) {
            return Ok(self.gains[k]);
        }
        self.input_slot(vr)
            .map(|value| *value)
            .ok_or(VariableError::unknown(vr))
    }

    fn set_real(&mut self, vr: ValueReference, value: f64) -> Result<(), VariableError> {
        if let Some(k) = self.layout.parameters.index_of(vr) {
            self.gains[k] = value;
            self.set[k] = true;
            // The ABI allows this only before initialization ends: rebuild on next use.
            self.controller = None;
            self.evaluated = None;
            return Ok(());
        }
        *self.input_slot(vr).ok_or(VariableError::unknown(vr))? = value;
        self.evaluated = None;
        Ok(())
    }

    fn get_integer(&mut self, vr: ValueReference) -> Result<i32, VariableError> {
        if vr == self.layout.delay_steps {
            Ok(self.delay_steps)
        } else {
            Err(VariableError::unknown(vr))
        }
    }

    fn set_integer(&mut self, vr: ValueReference, value: i32) -> Result<(), VariableError> {
        if vr != self.layout.delay_steps {
            return Err(VariableError::unknown(vr));
        }
        // Allowed only before initialization ends; checked and allocated when it ends.
        self.delay_steps = value;
        Ok(())
    }

    fn enter_initialization(&mut self, start_time: f64) {
        self.input.time = start_time;
        self.evaluated = None;
    }

    fn exit_initialization(&mut self) -> Result<(), VariableError> {
        self.prepare_delay_line()?;
        let mut controller = self.build()?;
        if let Some(built) = self.controller.as_ref() {
            // Outputs read during initialization must not have advanced anything, but
            // keep whatever state they would have: none, as `torque` changes no state.
            controller.restore(&built.snapshot());
        }
        self.controller = Some(controller);
        self.evaluated = None;
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<(), StepFailure> {
        let input = self.law_input();
        let Some(controller) = self.controller.as_mut() else {
            return Err(StepFailure::Error {
                reason: "the controller is not initialized",
            });
        };
        // The inputs held over [t, t + h] are those `tau` was evaluated at, time included
        // (the FMU's own time, which the ABI checked against t).
        if self.checked_step.is_none_or(|longest| h > longest) {
            // Is the loop, sampled at this h, stable with these gains? Reported once.
            self.warning = controller.sampled_loop(&input, h);
            self.checked_step = Some(if self.warning.is_some() { f64::INFINITY } else { h });
        }
        let before = controller.snapshot();
        controller.advance(&input, h);
        if !snapshot_is_finite(&controller.snapshot()) {
            controller.restore(&before);
            return Err(StepFailure::Discard {
                reason: STATE_NOT_FINITE,
                last_successful_time: t,
            });
        }
        // The point is over: its measurement joins the line (no allocation).
        self.delay_line.push((self.input.q, self.input.qd));
        self.input.time = t + h;
        self.evaluated = None;
        Ok(())
    }

    fn step_warning(&self) -> Option<&dyn std::fmt::Display> {
        self.warning.as_ref().map(|w| w as &dyn std::fmt::Display)
    }

    fn clear_step_warning(&mut self) {
        self.warning = None;
    }

    fn reset(&mut self) {
        self.gains.clone_from(&self.defaults);
        self.set.fill(false);
        self.checked_step = None;
        self.warning = None;
        self.controller = None;
        self.evaluated = None;
        self.input = ControlInput::default();
        self.delay_steps = 0;
        self.delay_line.clear();
    }

    fn save_state(&self, out: &mut StateWriter) {
        out.u32(self.gains.len() as u32);
        for gain in &self.gains {
            out.f64(*gain);
        }
        out.f64(self.input.time);
        for vector in [
            &self.input.q,
            &self.input.qd,
            &self.input.q_ref,
            &self.input.qd_ref,
            &self.input.qdd_ref,
        ] {
            out.vector(vector);
        }
        let snapshot = self.controller.as_ref().map(|c| c.snapshot());
        out.bool(snapshot.is_some());
        let snapshot = snapshot.unwrap_or_default();
        out.vector(&snapshot.adaptive_gain);
        out.bool(snapshot.rate_point.is_some());
        let (t, v, c) = snapshot.rate_point.unwrap_or((0.0, 0.0, 0.0));
        for value in [t, v, c, snapshot.last_rate] {
            out.f64(value);
        }
        out.bool(snapshot.previous_sliding.is_some());
        let (ts, sliding) = snapshot.previous_sliding.unwrap_or((0.0, JointVector::zeros()));
        out.f64(ts);
        out.vector(&sliding);
        out.u32(self.delay_steps as u32);
        let (slots, head, filled) = self.delay_line.parts();
        for count in [slots.len(), head, filled] {
            out.u32(count as u32);
        }
        for (q, qd) in slots {
            out.vector(q);
            out.vector(qd);
        }
        // Appended last, so that a state saved before the flags existed still loads.
        for flag in &self.set {
            out.bool(*flag);
        }
        // After them, likewise: the adaptive laws' layer ceiling (≥ 0), −1 for none yet (a
        // state holds finite numbers only).
        out.f64(if snapshot.layer_ceiling.is_finite() {
            snapshot.layer_ceiling
        } else {
            NO_LAYER_CEILING
        });
    }

    fn restore_state(&mut self, input: &mut StateReader<'_>) -> Result<(), StateError> {
        let count = input.u32()? as usize;
        if count != self.defaults.len() {
            return Err(StateError("the saved state has a different number of gains"));
        }
        let mut gains = Vec::with_capacity(count);
        for _ in 0..count {
            gains.push(input.f64()?);
        }
        let time = input.f64()?;
        let (q, qd, q_ref, qd_ref, qdd_ref) = (
            input.vector()?,
            input.vector()?,
            input.vector()?,
            input.vector()?,
            input.vector()?,
        );
        let built = input.bool()?;
        let adaptive_gain = input.vector()?;
        let has_point = input.bool()?;
        let (t, v, c, last_rate) = (input.f64()?, input.f64()?, input.f64()?, input.f64()?);
        let has_sliding = input.bool()?;
        let (ts, sliding) = (input.f64()?, input.vector()?);
        let delay_steps = input.u32()? as i32;
        let (capacity, head, filled) = (input.u32()? as usize, input.u32()? as usize, input.u32()? as usize);
        if !(1..=MAX_DELAY_STEPS + 1).contains(&capacity) {
            return Err(StateError("the saved delay line has an invalid size"));
        }
        let mut slots = Vec::with_capacity(capacity);
        for _ in 0..capacity {
            slots.push((input.vector()?, input.vector()?));
        }
        let delay_line =
            DelayLine::from_parts(slots, head, filled).ok_or(StateError("the saved delay line is inconsistent"))?;
        // The set-flags; a state without them (saved before they were recorded) counts a
        // gain as set where it differs from its default, as those versions did.
        let set = if input.is_empty() {
            gains
                .iter()
                .zip(&self.defaults)
                .map(|(gain, default)| gain.to_bits() != default.to_bits())
                .collect()
        } else {
            (0..count).map(|_| input.bool()).collect::<Result<Vec<bool>, _>>()?
        };
        // −1, or a state saved before the layer ceiling was recorded: none yet.
        let layer_ceiling = match if input.is_empty() {
            NO_LAYER_CEILING
        } else {
            input.f64()?
        } {
            NO_LAYER_CEILING => f64::INFINITY,
            c if c >= 0.0 => c,
            _ => return Err(StateError("the saved layer ceiling is negative")),
        };
        let snapshot = ControllerSnapshot {
            adaptive_gain,
            rate_point: has_point.then_some((t, v, c)),
            last_rate,
            previous_sliding: has_sliding.then_some((ts, sliding)),
            layer_ceiling,
        };
        // Everything read: commit.
        let previous = std::mem::replace(&mut self.gains, gains);
        let previous_set = std::mem::replace(&mut self.set, set);
        let controller = if built {
            match self.build() {
                Ok(mut controller) => {
                    controller.restore(&snapshot);
                    Some(controller)
                }
                Err(_) => {
                    self.gains = previous;
                    self.set = previous_set;
                    return Err(StateError("the saved gains do not make a valid controller"));
                }
            }
        } else {
            None
        };
        self.controller = controller;
        self.delay_steps = delay_steps;
        self.delay_line = delay_line;
        self.input = ControlInput {
            time,
            q,
            qd,
            q_ref,
            qd_ref,
            qdd_ref,
        };
        self.evaluated = None;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmu::runtime_description;

    #[test]
    fn every_declared_variable_is_known_to_every_controller() {
        for robot in Robot::all() {
            for law in Law::ALL {
                let definition = ControllerFmu { robot, law };
                let description = runtime_description(&definition).unwrap();
                let mut model = definition.instantiate(&description).unwrap();
                for variable in &description.model_variables.variables {
                    let vr = variable.value_reference;
                    assert!(
                        model.get_real(vr).is_ok() || model.get_integer(vr).is_ok(),
                        "{}: {}",
                        law.name(),
                        variable.name
                    );
                }
            }
        }
    }

    #[test]
    fn a_bad_gain_is_named() {
        let definition = ControllerFmu {
            robot: Robot::builtin("rr").unwrap(),
            law: Law::Fbl,
        };
        let description = runtime_description(&definition).unwrap();
        let mut model = definition.instantiate(&description).unwrap();
        let kp2 = description.value_reference("kp[2]").unwrap();
        model.set_real(kp2, -5.0).unwrap();
        let error = model.exit_initialization().unwrap_err();
        assert_eq!(error.value_reference, kp2, "{error:?}");
    }

    /// "Set" means set: a gain set to exactly its default while the bandwidth changes is
    /// used as set, also after a state round trip; a state saved without the layer ceiling,
    /// or without it and the flags (the formats before them), still loads, the latter
    /// reading a gain equal to its default as unset.
    #[test]
    fn a_gain_set_to_its_default_stays_set() {
        let definition = ControllerFmu {
            robot: Robot::builtin("rr").unwrap(),
            law: Law::Fbl,
        };
        let description = runtime_description(&definition).unwrap();
        let vr = |name: &str| description.value_reference(name).unwrap();
        let mut model = definition.instantiate(&description).unwrap();
        model.set_real(vr("design.bandwidth"), 30.0).unwrap();
        model.set_real(vr("kp[1]"), 400.0).unwrap();
        let input = ControlInput {
            q_ref: JointVector::from_element(0.1),
            ..ControlInput::default()
        };
        for (i, name) in ["q_ref[1]", "q_ref[2]"].into_iter().enumerate() {
            model.set_real(vr(name), input.q_ref[i]).unwrap();
        }
        model.exit_initialization().unwrap();
        let tau = |model: &mut Box<dyn Model>| model.get_real(vr("tau[1]")).unwrap();
        let set = Law::Fbl
            .build(crate::dynamics::rr(), &[("design.bandwidth", 30.0), ("kp[1]", 400.0)])
            .unwrap()
            .torque(&input)[0];
        let rule = Law::Fbl
            .build(crate::dynamics::rr(), &[("design.bandwidth", 30.0)])
            .unwrap()
            .torque(&input)[0];
        assert_ne!(set, rule);
        assert_eq!(tau(&mut model).to_bits(), set.to_bits());

        let mut out = StateWriter::new();
        model.save_state(&mut out);
        let bytes = out.into_bytes();
        let mut restored = definition.instantiate(&description).unwrap();
        let mut input_bytes = StateReader::new(&bytes);
        restored.restore_state(&mut input_bytes).unwrap();
        input_bytes.finish().unwrap();
        assert_eq!(tau(&mut restored).to_bits(), set.to_bits());

        // The layer ceiling (one f64) is the last entry, after the flags (one byte each).
        let ceiling = std::mem::size_of::<f64>();
        let mut without_ceiling = definition.instantiate(&description).unwrap();
        let mut reader = StateReader::new(&bytes[..bytes.len() - ceiling]);
        without_ceiling.restore_state(&mut reader).unwrap();
        reader.finish().unwrap();
        assert_eq!(tau(&mut without_ceiling).to_bits(), set.to_bits());

        let flags = Law::Fbl.parameters::<2>("rr").len();
        let mut old = definition.instantiate(&description).unwrap();
        let mut old_bytes = StateReader::new(&bytes[..bytes.len() - ceiling - flags]);
        old.restore_state(&mut old_bytes).unwrap();
        old_bytes.finish().unwrap();
        assert_eq!(tau(&mut old).to_bits(), rule.to_bits());
    }

    /// ARFBL's state round trip carries its ρ and layer ceiling: a second instance restored
    /// from a state taken with ρ above the ceiling continues bit for bit, also after a
    /// step long enough to make the ceiling 0 (k_d alone at the loop's limit).
    #[test]
    fn an_adaptive_state_round_trip_keeps_the_layer() {
        for long_step in [None, Some(0.02)] {
            let definition = ControllerFmu {
                robot: Robot::builtin("rr").unwrap(),
                law: Law::Arfbl,
            };
            let description = runtime_description(&definition).unwrap();
            let vr = |name: &str| description.value_reference(name).unwrap();
            let mut model = definition.instantiate(&description).unwrap();
            model.set_real(vr("rho0"), 1000.0).unwrap();
            model.set_real(vr("q_ref[1]"), 1e-3).unwrap();
            model.exit_initialization().unwrap();
            let mut t = 0.0;
            for _ in 0..200 {
                model.do_step(t, 1e-3).unwrap();
                t += 1e-3;
            }
            if let Some(h) = long_step {
                let _ = model.do_step(t, h);
                t += h;
            }
            assert!(
                model.get_real(vr("rho")).unwrap() >= 1000.0,
                "rho is not above the ceiling"
            );
            let mut out = StateWriter::new();
            model.save_state(&mut out);
            let bytes = out.into_bytes();
            let mut restored = definition.instantiate(&description).unwrap();
            let mut reader = StateReader::new(&bytes);
            restored.restore_state(&mut reader).unwrap();
            reader.finish().unwrap();
            // τ at the restored point (the layer it uses is the saved ceiling's), then a step on.
            let tau = |m: &mut Box<dyn Model>| m.get_real(vr("tau[1]")).unwrap().to_bits();
            for m in [&mut model, &mut restored] {
                m.set_real(vr("q_ref[1]"), 1.1e-3).unwrap();
            }
            assert_eq!(tau(&mut model), tau(&mut restored), "long step {long_step:?}");
            for m in [&mut model, &mut restored] {
                m.do_step(t, 1e-3).unwrap();
            }
            assert_eq!(
                tau(&mut model),
                tau(&mut restored),
                "long step {long_step:?}, a step on"
            );
        }
    }
}
