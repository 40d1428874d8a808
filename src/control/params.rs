//! The law factory and the flat parameter view of every gain set.
//!
//! One source of truth: each gain struct implements [`Gains`], whose `for_arm` gives the
//! defaults per arm and whose `visit` walks every gain as a named scalar (`kp[1]`,
//! `epsilon`, …, 1-based like the FMU's variables). [`Law::parameters`] lists them with
//! their defaults, [`Law::build`] starts from the defaults and applies overrides by name:
//! the FMU layer exposes exactly that list as tunable parameters and passes the start
//! values back, the simulator does the same with a scenario's gains.

use std::fmt;

use crate::dynamics::{Arm, JointMatrix, JointVector};

use super::Controller;
use super::gain_rule::{DesignSpec, GainRule};

/// A gain set that cannot make a working controller (negative gain, α ≥ 1, unknown
/// parameter name, …).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GainError(pub String);

impl fmt::Display for GainError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for GainError {}

/// One scalar gain as an FMU exposes it.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterInfo {
    /// FMU variable name, 1-based for vectors: `kp[1]`, `rho`, `epsilon`.
    pub name: String,
    /// Default for the arm the list was made for.
    pub default: f64,
    /// SI unit for a revolute joint ("" when dimensionless or a flag). Gains that act on
    /// a joint's effort or variable take the prismatic unit on prismatic joints (the
    /// description says so).
    pub unit: &'static str,
    pub description: &'static str,
}

/// Walks the scalar gains of a gain set; each call may read or overwrite the value.
pub struct ParameterVisitor<'a> {
    visit: &'a mut dyn FnMut(&str, &'static str, &'static str, &mut f64),
}

impl<'a> ParameterVisitor<'a> {
    pub fn new(visit: &'a mut dyn FnMut(&str, &'static str, &'static str, &mut f64)) -> Self {
        Self { visit }
    }

    pub fn scalar(&mut self, name: &str, unit: &'static str, description: &'static str, value: &mut f64) {
        (self.visit)(name, unit, description, value);
    }

    /// A 0/1 flag (any non-zero value reads as true).
    pub fn flag(&mut self, name: &str, description: &'static str, value: &mut bool) {
        let mut number = if *value { 1.0 } else { 0.0 };
        (self.visit)(name, "", description, &mut number);
        *value = number != 0.0;
    }

    /// `name[1]` … `name[N]`.
    pub fn vector<const N: usize>(
        &mut self,
        name: &str,
        unit: &'static str,
        description: &'static str,
        values: &mut JointVector<N>,
    ) {
        for (i, value) in values.iter_mut().enumerate() {
            (self.visit)(&format!("{name}[{}]", i + 1), unit, description, value);
        }
    }

    /// The diagonal of a gain matrix as `name[1]` … `name[N]`; off-diagonal entries are
    /// not parameters (they stay as constructed, zero for every default).
    pub fn diagonal<const N: usize>(
        &mut self,
        name: &str,
        unit: &'static str,
        description: &'static str,
        matrix: &mut JointMatrix<N>,
    ) {
        for i in 0..N {
            (self.visit)(&format!("{name}[{}]", i + 1), unit, description, &mut matrix[(i, i)]);
        }
    }
}

/// A law's gain set: the thesis preset, the gain rule, and a flat named-scalar view.
pub trait Gains<const N: usize>: Clone + Sized {
    /// The thesis' preset for the arm named `arm_name` ("rr", "scara", "ur10"): the
    /// thesis' printed values where it gives them, documented choices otherwise. Any other
    /// name gets generic values.
    fn for_arm(arm_name: &str) -> Self;
    /// The gains the rule of [`super::gain_rule`] gives (the defaults).
    fn from_rule(rule: &GainRule<N>) -> Self;
    /// Visits every scalar gain, in a fixed order.
    fn visit(&mut self, visitor: &mut ParameterVisitor<'_>);

    /// The parameter list of this gain set as it is now.
    fn parameter_list(&self) -> Vec<ParameterInfo> {
        let mut copy = self.clone();
        list_of(&mut |v| copy.visit(v))
    }

    /// Sets the named gains; an unknown name is an error (a typo must not pass silently).
    fn set_by_name(&mut self, values: &[(&str, f64)]) -> Result<(), GainError> {
        set_by_name_of(&mut |v| self.visit(v), values)
    }

    /// Sets every gain from a slice in [`Gains::parameter_list`] order.
    fn set_in_order(&mut self, values: &[f64]) -> Result<(), GainError> {
        set_in_order_of(&mut |v| self.visit(v), values)
    }
}

fn list_of(visit: &mut dyn FnMut(&mut ParameterVisitor<'_>)) -> Vec<ParameterInfo> {
    let mut list = Vec::new();
    let mut collect = |name: &str, unit: &'static str, description: &'static str, value: &mut f64| {
        list.push(ParameterInfo {
            name: name.to_owned(),
            default: *value,
            unit,
            description,
        });
    };
    visit(&mut ParameterVisitor::new(&mut collect));
    list
}

fn set_by_name_of(visit: &mut dyn FnMut(&mut ParameterVisitor<'_>), values: &[(&str, f64)]) -> Result<(), GainError> {
    let mut found = vec![false; values.len()];
    let mut apply = |name: &str, _unit: &'static str, _description: &'static str, value: &mut f64| {
        for (k, (wanted, new_value)) in values.iter().enumerate() {
            if *wanted == name {
                *value = *new_value;
                found[k] = true;
            }
        }
    };
    visit(&mut ParameterVisitor::new(&mut apply));
    match found.iter().position(|f| !f) {
        Some(k) => Err(GainError(format!("unknown parameter {:?}", values[k].0))),
        None => Ok(()),
    }
}

fn set_in_order_of(visit: &mut dyn FnMut(&mut ParameterVisitor<'_>), values: &[f64]) -> Result<(), GainError> {
    let mut index = 0;
    let mut apply = |_name: &str, _unit: &'static str, _description: &'static str, value: &mut f64| {
        if let Some(new_value) = values.get(index) {
            *value = *new_value;
        }
        index += 1;
    };
    visit(&mut ParameterVisitor::new(&mut apply));
    if index == values.len() {
        Ok(())
    } else {
        Err(GainError(format!(
            "expected {index} parameter values, got {}",
            values.len()
        )))
    }
}

fn values_of<const N: usize, G: Gains<N>>(gains: &G) -> Vec<f64> {
    gains.parameter_list().into_iter().map(|p| p.default).collect()
}

/// The design parameters (feedback laws only) followed by the law's gains: what an FMU
/// and a scenario set. A gain left at its default follows the rule (or the thesis preset)
/// for the design as set; a gain set to any other value is taken as given.
#[derive(Clone)]
struct Tuned<const N: usize, G> {
    design: Option<DesignSpec<N>>,
    gains: G,
}

impl<const N: usize, G: Gains<N>> Tuned<N, G> {
    fn defaults(nominal: &Arm<N>, feedback: bool) -> Result<Self, GainError> {
        let design = DesignSpec::default_for(nominal);
        Ok(Self {
            design: feedback.then_some(design),
            gains: G::from_rule(&GainRule::new(nominal, design)?),
        })
    }

    fn visit(&mut self, visitor: &mut ParameterVisitor<'_>) {
        if let Some(design) = self.design.as_mut() {
            design.visit(visitor);
        }
        self.gains.visit(visitor);
    }

    /// The gains for the design as set (see the type's docs); `defaults` is the untouched
    /// parameter set.
    fn resolve(&self, nominal: &Arm<N>, defaults: &Self) -> Result<G, GainError> {
        let base = match self.design {
            Some(design) if design.thesis_preset => G::for_arm(&nominal.name),
            Some(design) => G::from_rule(&GainRule::new(nominal, design)?),
            None => G::for_arm(&nominal.name),
        };
        let set = values_of(&self.gains);
        let untouched = values_of(&defaults.gains);
        let mut resolved: Vec<f64> = values_of(&base);
        for k in 0..resolved.len() {
            if set[k].to_bits() != untouched[k].to_bits() {
                resolved[k] = set[k];
            }
        }
        let mut gains = base;
        gains.set_in_order(&resolved)?;
        Ok(gains)
    }
}

/// The built-in arm called `name` ([`crate::arms::BUILTIN_ARMS`]) when it has N joints.
pub fn builtin_arm<const N: usize>(name: &str) -> Option<Arm<N>> {
    crate::arms::builtin(name)?.arm::<N>().ok()
}

pub use super::Law;
use super::{LawSpec, with_law};

impl Law {
    /// Every parameter of the law (design parameters, then gains) with its default for
    /// the built-in arm `arm_name`; an unknown arm gets the thesis preset's gains only.
    pub fn parameters<const N: usize>(self, arm_name: &str) -> Vec<ParameterInfo> {
        match builtin_arm::<N>(arm_name) {
            Some(arm) => self.parameters_for(&arm),
            None => self.thesis_parameters::<N>(arm_name),
        }
    }

    /// Every parameter of the law on `nominal`, with the rule's defaults.
    pub fn parameters_for<const N: usize>(self, nominal: &Arm<N>) -> Vec<ParameterInfo> {
        fn list<const N: usize, G: Gains<N>>(nominal: &Arm<N>, feedback: bool) -> Vec<ParameterInfo> {
            match Tuned::<N, G>::defaults(nominal, feedback) {
                Ok(mut tuned) => list_of(&mut |v| tuned.visit(v)),
                Err(_) => G::for_arm(&nominal.name).parameter_list(),
            }
        }
        let f = self.is_feedback();
        with_law!(self, S => list::<N, <S as LawSpec>::Gains<N>>(nominal, f))
    }

    /// The law's gains in the thesis' preset for `arm_name` (no design parameters).
    pub fn thesis_parameters<const N: usize>(self, arm_name: &str) -> Vec<ParameterInfo> {
        with_law!(self, S => <S as LawSpec>::Gains::<N>::for_arm(arm_name).parameter_list())
    }

    /// The gains in effect for the named overrides (design parameters resolved), as a
    /// parameter list: what a built law uses.
    pub fn resolved_parameters<const N: usize>(
        self,
        nominal: &Arm<N>,
        overrides: &[(&str, f64)],
    ) -> Result<Vec<ParameterInfo>, GainError> {
        fn resolve<const N: usize, G: Gains<N>>(
            nominal: &Arm<N>,
            feedback: bool,
            overrides: &[(&str, f64)],
        ) -> Result<Vec<ParameterInfo>, GainError> {
            let defaults = Tuned::<N, G>::defaults(nominal, feedback)?;
            let mut tuned = defaults.clone();
            set_by_name_of(&mut |v| tuned.visit(v), overrides)?;
            let mut resolved = Tuned {
                design: tuned.design,
                gains: tuned.resolve(nominal, &defaults)?,
            };
            Ok(list_of(&mut |v| resolved.visit(v)))
        }
        let f = self.is_feedback();
        with_law!(self, S => resolve::<N, <S as LawSpec>::Gains<N>>(nominal, f, overrides))
    }

    /// The law on the nominal arm `nominal`, with the defaults (the gain rule) and the
    /// named overrides applied.
    pub fn build<const N: usize>(
        self,
        nominal: Arm<N>,
        overrides: &[(&str, f64)],
    ) -> Result<Box<dyn Controller<N>>, GainError> {
        self.build_with(nominal, |visit| set_by_name_of(visit, overrides))
    }

    /// As [`Law::build`], with every parameter given in [`Law::parameters`] order.
    pub fn build_from_values<const N: usize>(
        self,
        nominal: Arm<N>,
        values: &[f64],
    ) -> Result<Box<dyn Controller<N>>, GainError> {
        self.build_with(nominal, |visit| set_in_order_of(visit, values))
    }

    fn build_with<const N: usize>(
        self,
        nominal: Arm<N>,
        mut configure: impl FnMut(&mut dyn FnMut(&mut ParameterVisitor<'_>)) -> Result<(), GainError>,
    ) -> Result<Box<dyn Controller<N>>, GainError> {
        type Configure<'a> = dyn FnMut(&mut dyn FnMut(&mut ParameterVisitor<'_>)) -> Result<(), GainError> + 'a;
        fn make<const N: usize, G: Gains<N>, C: Controller<N> + 'static>(
            nominal: Arm<N>,
            feedback: bool,
            configure: &mut Configure<'_>,
            construct: fn(Arm<N>, G) -> Result<C, GainError>,
        ) -> Result<Box<dyn Controller<N>>, GainError> {
            let defaults = Tuned::<N, G>::defaults(&nominal, feedback)?;
            let mut tuned = defaults.clone();
            configure(&mut |v| tuned.visit(v))?;
            let gains = tuned.resolve(&nominal, &defaults)?;
            Ok(Box::new(construct(nominal, gains)?))
        }
        let configure = &mut configure;
        let f = self.is_feedback();
        with_law!(self, S => make(nominal, f, configure, <S as LawSpec>::new::<N>))
    }
}
