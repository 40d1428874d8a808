//! The trajectory FMUs `<robot>_trajectory`: outputs `q_ref[i]`, `qd_ref[i]`, `qdd_ref[i]`
//! of `offset + amplitude·cos(omega·t + phase)` per joint; outputs depend on time only.

use modeldesc::{FmiModelDescription, ModelDeclaration, VariableDecl};

use super::catalogue::{FmuKind, Robot};
use super::model::{Model, StateError, StepFailure, ValueReference, VariableError};
use super::state::{StateReader, StateWriter};
use super::{FmuDefinition, VrBlock, base_declaration};
use crate::trajectory::{self, Trajectory};

/// The definition of `<robot>_trajectory`.
pub struct TrajectoryFmu {
    pub robot: Robot,
}

/// Declared types of a joint's position, velocity, acceleration (modeldesc's catalogue).
fn joint_types(prismatic: bool) -> [&'static str; 3] {
    if prismatic {
        ["Length", "Velocity", "Acceleration"]
    } else {
        ["Angle", "AngularVelocity", "AngularAcceleration"]
    }
}

/// The thesis' sinusoids (a loaded arm's: `default_sinusoid`) as `(amplitude, omega, phase, offset)` per joint: the start values.
fn thesis_trajectory(robot: Robot) -> Vec<(f64, f64, f64, f64)> {
    fn terms_of(joints: &[trajectory::Sinusoid]) -> Vec<(f64, f64, f64, f64)> {
        joints
            .iter()
            .map(|joint| (joint.amplitude, joint.omega, joint.phase, joint.offset))
            .collect()
    }
    terms_of(&robot.reference())
}

impl FmuDefinition for TrajectoryFmu {
    fn model_identifier(&self) -> String {
        FmuKind::Trajectory(self.robot).model_identifier()
    }

    fn summary(&self) -> String {
        format!(
            "{}: reference trajectory offset + amplitude*cos(omega*t + phase) per joint, \
             with exact first and second derivatives (thesis defaults)",
            self.robot.title()
        )
    }

    fn declaration(&self) -> ModelDeclaration {
        let n = self.robot.dof();
        let types: Vec<[&str; 3]> = (0..n).map(|j| joint_types(self.robot.is_prismatic(j))).collect();
        let output = |name: &str, j: usize, kind: usize, what: &str| {
            VariableDecl::output(format!("{name}[{}]", j + 1))
                .declared_type(types[j][kind])
                .description(format!("Desired {what} of joint {}", j + 1))
                .depends_on_nothing()
        };
        let defaults = thesis_trajectory(self.robot);
        let parameter = |name: &str, j: usize, start: f64, text: &str| {
            VariableDecl::parameter(format!("{name}[{}]", j + 1), start)
                .description(format!("{text} of joint {}", j + 1))
        };
        base_declaration(&self.model_identifier(), &self.summary())
            .variables((0..n).map(|j| output("q_ref", j, 0, "position")))
            .variables((0..n).map(|j| output("qd_ref", j, 1, "velocity")))
            .variables((0..n).map(|j| output("qdd_ref", j, 2, "acceleration")))
            .variables((0..n).map(|j| parameter("amplitude", j, defaults[j].0, "Amplitude").declared_type(types[j][0])))
            .variables((0..n).map(|j| parameter("omega", j, defaults[j].1, "Angular frequency").unit("rad/s")))
            .variables((0..n).map(|j| parameter("phase", j, defaults[j].2, "Phase").declared_type("Angle")))
            .variables(
                (0..n).map(|j| parameter("offset", j, defaults[j].3, "Constant offset").declared_type(types[j][0])),
            )
    }

    fn instantiate(&self, description: &FmiModelDescription) -> Result<Box<dyn Model>, String> {
        let robot = self.robot;
        Ok(crate::with_joint_count!(robot.dof(), N => {
            let joints = robot.reference();
            Box::new(TrajectoryModel::<N>::new(description, Trajectory::new(std::array::from_fn(|i| joints[i])))?)
        }, else return Err(format!("{} joints are not supported", robot.dof()))))
    }

    fn example_html(&self) -> String {
        let id = self.model_identifier();
        format!(
            "<pre>from fmpy import simulate_fmu\n\
             result = simulate_fmu('{id}.fmu', stop_time=10.0, output_interval=1e-3,\n\
             \x20                     start_values={{'omega[1]': 2.0}})\n\
             print(result['q_ref[1]'][:5])</pre>\n\
             <p>Connect <code>q_ref[i]</code>, <code>qd_ref[i]</code>, <code>qdd_ref[i]</code> \
             to the inputs of the same names of a <code>{robot}_&lt;law&gt;</code> controller.</p>",
            robot = self.robot.name()
        )
    }
}

#[derive(Clone, Copy, Debug)]
struct Layout {
    q_ref: VrBlock,
    qd_ref: VrBlock,
    qdd_ref: VrBlock,
    amplitude: VrBlock,
    omega: VrBlock,
    phase: VrBlock,
    offset: VrBlock,
}

/// The running trajectory: parameters as set, and the current time.
struct TrajectoryModel<const N: usize> {
    layout: Layout,
    start_values: Trajectory<N>,
    trajectory: Trajectory<N>,
    time: f64,
}

impl<const N: usize> TrajectoryModel<N> {
    fn new(description: &FmiModelDescription, start: Trajectory<N>) -> Result<Self, String> {
        let block = |name| VrBlock::find(description, name, N);
        Ok(Self {
            layout: Layout {
                q_ref: block("q_ref")?,
                qd_ref: block("qd_ref")?,
                qdd_ref: block("qdd_ref")?,
                amplitude: block("amplitude")?,
                omega: block("omega")?,
                phase: block("phase")?,
                offset: block("offset")?,
            },
            start_values: start,
            trajectory: start,
            time: 0.0,
        })
    }

    /// The parameter slot behind `vr`, if `vr` is a parameter.
    fn parameter(&mut self, vr: ValueReference) -> Option<&mut f64> {
        let l = self.layout;
        let joints = &mut self.trajectory.joints;
        if let Some(i) = l.amplitude.index_of(vr) {
            Some(&mut joints[i].amplitude)
        } else if let Some(i) = l.omega.index_of(vr) {
            Some(&mut joints[i].omega)
        } else if let Some(i) = l.phase.index_of(vr) {
            Some(&mut joints[i].phase)
        } else if let Some(i) = l.offset.index_of(vr) {
            Some(&mut joints[i].offset)
        } else {
            None
        }
    }
}

impl<const N: usize> Model for TrajectoryModel<N> {
    fn get_real(&mut self, vr: ValueReference) -> Result<f64, VariableError> {
        let l = self.layout;
        // One joint's closed form: cheaper than sampling all N joints per call.
        let joint = |i: usize| self.trajectory.joints[i].sample(self.time);
        // The parameters bound every output (exit_initialization), but at an absurd time
        // omega * t + phase itself can overflow: such a sample is refused, never returned.
        let finite = |value: f64| {
            if value.is_finite() {
                Ok(value)
            } else {
                Err(VariableError::new(
                    vr,
                    "is not finite at this time (omega * t + phase overflows)",
                ))
            }
        };
        if let Some(i) = l.q_ref.index_of(vr) {
            finite(joint(i).0)
        } else if let Some(i) = l.qd_ref.index_of(vr) {
            finite(joint(i).1)
        } else if let Some(i) = l.qdd_ref.index_of(vr) {
            finite(joint(i).2)
        } else {
            self.parameter(vr).map(|value| *value).ok_or(VariableError::unknown(vr))
        }
    }

    fn set_real(&mut self, vr: ValueReference, value: f64) -> Result<(), VariableError> {
        let slot = self.parameter(vr).ok_or(VariableError::unknown(vr))?;
        *slot = value;
        Ok(())
    }

    fn enter_initialization(&mut self, start_time: f64) {
        self.time = start_time;
    }

    fn exit_initialization(&mut self) -> Result<(), VariableError> {
        let l = self.layout;
        for (i, joint) in self.trajectory.joints.iter().enumerate() {
            for (block, value) in [
                (l.amplitude, joint.amplitude),
                (l.omega, joint.omega),
                (l.phase, joint.phase),
                (l.offset, joint.offset),
            ] {
                if !value.is_finite() {
                    return Err(VariableError::new(block.get(i), "must be finite"));
                }
            }
            // |q| <= |offset| + |amplitude|, |qd| <= |amplitude omega|, |qdd| <= |amplitude omega^2|.
            let bounds = [
                joint.offset.abs() + joint.amplitude.abs(),
                joint.amplitude * joint.omega,
                joint.amplitude * joint.omega * joint.omega,
            ];
            if bounds.iter().any(|bound| !bound.is_finite()) {
                return Err(VariableError::new(
                    l.amplitude.get(i),
                    "makes the reference overflow: |offset| + |amplitude| and amplitude * omega^2 must be finite",
                ));
            }
        }
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<(), StepFailure> {
        self.time = t + h;
        Ok(())
    }

    fn reset(&mut self) {
        self.trajectory = self.start_values;
        self.time = 0.0;
    }

    fn save_state(&self, out: &mut StateWriter) {
        out.f64(self.time);
        for joint in &self.trajectory.joints {
            for value in [joint.amplitude, joint.omega, joint.phase, joint.offset] {
                out.f64(value);
            }
        }
    }

    fn restore_state(&mut self, input: &mut StateReader<'_>) -> Result<(), StateError> {
        // Read everything first, then commit: a short payload changes nothing.
        let time = input.f64()?;
        let mut trajectory = self.trajectory;
        for joint in &mut trajectory.joints {
            joint.amplitude = input.f64()?;
            joint.omega = input.f64()?;
            joint.phase = input.f64()?;
            joint.offset = input.f64()?;
        }
        self.time = time;
        self.trajectory = trajectory;
        Ok(())
    }
}

impl<const N: usize> TrajectoryModel<N> {
    #[cfg(test)]
    fn reference(&self) -> crate::trajectory::Reference<N> {
        self.trajectory.sample(self.time)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmu::runtime_description;

    #[test]
    fn outputs_match_the_closed_form() {
        let definition = TrajectoryFmu {
            robot: Robot::builtin("ur10").unwrap(),
        };
        let description = runtime_description(&definition).unwrap();
        let mut model = TrajectoryModel::new(&description, trajectory::thesis_ur10()).unwrap();
        model.enter_initialization(0.0);
        model.do_step(0.0, 0.75).unwrap();
        let expected = model.reference();
        for i in 0..6 {
            let vr = |name: &str| description.value_reference(&format!("{name}[{}]", i + 1));
            assert_eq!(model.get_real(vr("q_ref").unwrap()), Ok(expected.q[i]));
            assert_eq!(model.get_real(vr("qd_ref").unwrap()), Ok(expected.qd[i]));
            assert_eq!(model.get_real(vr("qdd_ref").unwrap()), Ok(expected.qdd[i]));
        }
    }

    #[test]
    fn every_declared_variable_is_known_to_the_model() {
        for robot in Robot::all() {
            let definition = TrajectoryFmu { robot };
            let description = runtime_description(&definition).unwrap();
            let mut model = definition.instantiate(&description).unwrap();
            for variable in &description.model_variables.variables {
                assert!(model.get_real(variable.value_reference).is_ok(), "{}", variable.name);
            }
        }
    }
}
