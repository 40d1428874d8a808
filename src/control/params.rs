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
        set_by_name_of(&mut |v| self.visit(v), values).map(drop)
    }

    /// Sets every gain from a slice in [`Gains::parameter_list`] order.
    fn set_in_order(&mut self, values: &[f64]) -> Result<(), GainError> {
        set_in_order_of(&mut |v| self.visit(v), values, None).map(drop)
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

/// Sets the named parameters; an unknown name is an error. Returns, per visited parameter
/// (in visit order), whether it was set.
fn set_by_name_of(
    visit: &mut dyn FnMut(&mut ParameterVisitor<'_>),
    values: &[(&str, f64)],
) -> Result<Vec<bool>, GainError> {
    let mut found = vec![false; values.len()];
    let mut touched = Vec::new();
    let mut apply = |name: &str, _unit: &'static str, _description: &'static str, value: &mut f64| {
        let mut set = false;
        for (k, (wanted, new_value)) in values.iter().enumerate() {
            if *wanted == name {
                *value = *new_value;
                found[k] = true;
                set = true;
            }
        }
        touched.push(set);
    };
    visit(&mut ParameterVisitor::new(&mut apply));
    match found.iter().position(|f| !f) {
        Some(k) => Err(GainError(format!("unknown parameter {:?}", values[k].0))),
        None => Ok(touched),
    }
}

/// Sets every parameter from `values` in visit order. Returns, per parameter, whether it
/// counts as set: `explicit[k]` when given, else whether `values[k]` differs (in bits)
/// from the value it replaced (a list of values carries no record of what was set).
fn set_in_order_of(
    visit: &mut dyn FnMut(&mut ParameterVisitor<'_>),
    values: &[f64],
    explicit: Option<&[bool]>,
) -> Result<Vec<bool>, GainError> {
    if let Some(explicit) = explicit
        && explicit.len() != values.len()
    {
        return Err(GainError(format!(
            "got {} parameter values and {} set-flags",
            values.len(),
            explicit.len()
        )));
    }
    let mut index = 0;
    let mut touched = Vec::with_capacity(values.len());
    let mut apply = |_name: &str, _unit: &'static str, _description: &'static str, value: &mut f64| {
        if let Some(new_value) = values.get(index) {
            touched.push(explicit.map_or(new_value.to_bits() != value.to_bits(), |e| e[index]));
            *value = *new_value;
        }
        index += 1;
    };
    visit(&mut ParameterVisitor::new(&mut apply));
    if index == values.len() {
        Ok(touched)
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
/// and a scenario set. A gain that was not set follows the rule (or the thesis preset) for
/// the design as set; a gain that was set — by name, or through an FMU's setter — is taken
/// as given, even when it was set to exactly its default value.
#[derive(Clone)]
struct Tuned<const N: usize, G> {
    design: Option<DesignSpec<N>>,
    gains: G,
    /// Per gain, in the gains' parameter order: set explicitly.
    set: Vec<bool>,
}

impl<const N: usize, G: Gains<N>> Tuned<N, G> {
    fn defaults(nominal: &Arm<N>, feedback: bool) -> Result<Self, GainError> {
        let design = DesignSpec::default_for(nominal);
        let gains = G::from_rule(&GainRule::new(nominal, design)?);
        let count = gains.parameter_list().len();
        Ok(Self {
            design: feedback.then_some(design),
            gains,
            set: vec![false; count],
        })
    }

    fn visit(&mut self, visitor: &mut ParameterVisitor<'_>) {
        if let Some(design) = self.design.as_mut() {
            design.visit(visitor);
        }
        self.gains.visit(visitor);
    }

    /// Records which gains were set, from per-parameter flags in [`Tuned::visit`] order
    /// (design parameters first: they are always used as set, so their flags are dropped).
    fn mark(&mut self, touched: &[bool]) {
        let design_count = self.design.map_or(0, |mut d| list_of(&mut |v| d.visit(v)).len());
        for (flag, touched) in self.set.iter_mut().zip(touched.iter().skip(design_count)) {
            *flag |= *touched;
        }
    }

    /// The gains for the design as set (see the type's docs).
    fn resolve(&self, nominal: &Arm<N>) -> Result<G, GainError> {
        let base = match self.design {
            Some(design) if design.thesis_preset => G::for_arm(&nominal.name),
            Some(design) => G::from_rule(&GainRule::new(nominal, design)?),
            None => G::for_arm(&nominal.name),
        };
        let set = values_of(&self.gains);
        let mut resolved: Vec<f64> = values_of(&base);
        for k in 0..resolved.len() {
            if self.set[k] {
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
            let mut tuned = Tuned::<N, G>::defaults(nominal, feedback)?;
            let touched = set_by_name_of(&mut |v| tuned.visit(v), overrides)?;
            tuned.mark(&touched);
            let mut resolved = Tuned {
                design: tuned.design,
                gains: tuned.resolve(nominal)?,
                set: tuned.set,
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

    /// As [`Law::build`], with every parameter given in [`Law::parameters`] order. A plain
    /// list does not say which values were set: a gain counts as set when its value differs
    /// (in bits) from its default. [`Law::build_from_set_values`] takes the flags.
    pub fn build_from_values<const N: usize>(
        self,
        nominal: Arm<N>,
        values: &[f64],
    ) -> Result<Box<dyn Controller<N>>, GainError> {
        self.build_with(nominal, |visit| set_in_order_of(visit, values, None))
    }

    /// As [`Law::build_from_values`], with `set[k]` telling whether parameter k was set
    /// (what an FMU's setters record): a set gain is used as given even when it equals its
    /// default, an unset one follows the rule for the design as set.
    pub fn build_from_set_values<const N: usize>(
        self,
        nominal: Arm<N>,
        values: &[f64],
        set: &[bool],
    ) -> Result<Box<dyn Controller<N>>, GainError> {
        self.build_with(nominal, |visit| set_in_order_of(visit, values, Some(set)))
    }

    fn build_with<const N: usize>(
        self,
        nominal: Arm<N>,
        mut configure: impl FnMut(&mut dyn FnMut(&mut ParameterVisitor<'_>)) -> Result<Vec<bool>, GainError>,
    ) -> Result<Box<dyn Controller<N>>, GainError> {
        type Configure<'a> = dyn FnMut(&mut dyn FnMut(&mut ParameterVisitor<'_>)) -> Result<Vec<bool>, GainError> + 'a;
        fn make<const N: usize, G: Gains<N>, C: Controller<N> + 'static>(
            nominal: Arm<N>,
            feedback: bool,
            configure: &mut Configure<'_>,
            construct: fn(Arm<N>, G) -> Result<C, GainError>,
        ) -> Result<Box<dyn Controller<N>>, GainError> {
            let mut tuned = Tuned::<N, G>::defaults(&nominal, feedback)?;
            let touched = configure(&mut |v| tuned.visit(v))?;
            tuned.mark(&touched);
            let gains = tuned.resolve(&nominal)?;
            Ok(Box::new(construct(nominal, gains)?))
        }
        let configure = &mut configure;
        let f = self.is_feedback();
        with_law!(self, S => make(nominal, f, configure, <S as LawSpec>::new::<N>))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::ControlInput;
    use crate::dynamics::rr;

    fn value(list: &[ParameterInfo], name: &str) -> f64 {
        list.iter().find(|p| p.name == name).map(|p| p.default).unwrap()
    }

    /// A gain set to exactly its default while the bandwidth changes keeps the value set;
    /// the gains not set follow the rule at the new bandwidth.
    #[test]
    fn a_gain_set_to_its_default_counts_as_set() {
        let defaults = Law::Fbl.parameters_for(&rr());
        let kp_default = value(&defaults, "kp[1]");
        assert_eq!(kp_default, 400.0, "ω² at the default ω = 20 rad/s");
        let resolved = Law::Fbl
            .resolved_parameters(&rr(), &[("design.bandwidth", 30.0), ("kp[1]", kp_default)])
            .unwrap();
        assert_eq!(value(&resolved, "kp[1]"), kp_default, "set, so kept");
        assert_eq!(value(&resolved, "kp[2]"), 900.0, "not set: the rule at ω = 30");

        // The FMU path: values in parameter order with the setters' flags.
        let mut values: Vec<f64> = defaults.iter().map(|p| p.default).collect();
        let mut set = vec![false; values.len()];
        let bandwidth = defaults.iter().position(|p| p.name == "design.bandwidth").unwrap();
        let kp1 = defaults.iter().position(|p| p.name == "kp[1]").unwrap();
        values[bandwidth] = 30.0;
        set[bandwidth] = true;
        set[kp1] = true;
        let input = ControlInput {
            q_ref: JointVector::from_element(0.1),
            ..ControlInput::default()
        };
        let flagged = Law::Fbl
            .build_from_set_values(rr(), &values, &set)
            .unwrap()
            .torque(&input);
        let by_name = Law::Fbl
            .build(rr(), &[("design.bandwidth", 30.0), ("kp[1]", kp_default)])
            .unwrap()
            .torque(&input);
        let rule = Law::Fbl
            .build(rr(), &[("design.bandwidth", 30.0)])
            .unwrap()
            .torque(&input);
        assert_eq!(flagged, by_name);
        assert_ne!(flagged, rule, "kp[1] = 400 is not the rule's 900 at ω = 30");
        // Without flags a list cannot tell: the legacy reading takes the rule.
        assert_eq!(Law::Fbl.build_from_values(rr(), &values).unwrap().torque(&input), rule);
    }

    #[test]
    fn set_flags_must_match_the_values() {
        let values: Vec<f64> = Law::Fbl.parameters_for(&rr()).iter().map(|p| p.default).collect();
        assert!(Law::Fbl.build_from_set_values(rr(), &values, &[true]).is_err());
    }
}
