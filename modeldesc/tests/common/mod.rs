//! Sample declarations shared by the integration tests: an RR plant and an RR controller,
//! shaped like the interface of docs/interface.md.

#![allow(dead_code)] // each test binary uses its own subset

use modeldesc::{Dependencies, ModelDeclaration, VariableDecl};

pub const JOINTS: usize = 2;

/// A fixed stamp so that the tests do not depend on the environment's SOURCE_DATE_EPOCH.
pub const STAMP: &str = "2024-01-01T00:00:00Z";

fn joints() -> impl Iterator<Item = usize> {
    1..=JOINTS
}

pub fn rr_plant() -> ModelDeclaration {
    let mut declaration = ModelDeclaration::new("rr_plant")
        .description("RR planar arm: rigid-body dynamics integrated with RK4")
        .author("robofmu")
        .version("0.1.0")
        .variables(joints().map(|i| {
            VariableDecl::input(format!("tau[{i}]"), 0.0)
                .declared_type("Torque")
                .description(format!("Joint {i} torque"))
        }))
        .variables(joints().map(|i| {
            VariableDecl::output(format!("q[{i}]"))
                .declared_type("Angle")
                .description(format!("Joint {i} angle"))
                .depends_on_nothing()
                .initial_dependencies(Dependencies::On(vec![format!("q0[{i}]")]))
        }))
        .variables(joints().map(|i| {
            VariableDecl::output(format!("qd[{i}]"))
                .declared_type("AngularVelocity")
                .description(format!("Joint {i} velocity"))
                .depends_on_nothing()
                .initial_dependencies(Dependencies::On(vec![format!("qd0[{i}]")]))
        }))
        .variables(joints().map(|i| {
            VariableDecl::parameter(format!("q0[{i}]"), 0.0)
                .declared_type("Angle")
                .description(format!("Initial angle of joint {i}"))
        }))
        .variables(joints().map(|i| {
            VariableDecl::parameter(format!("qd0[{i}]"), 0.0)
                .declared_type("AngularVelocity")
                .description(format!("Initial velocity of joint {i}"))
        }))
        .variable(
            VariableDecl::parameter("internal_step", 1e-3)
                .unit("s")
                .min(1e-7)
                .max(1.0)
                .description("Largest RK4 sub-step"),
        )
        .variable(
            VariableDecl::parameter("seed", 0.0)
                .integer(Some(0), Some(0), None)
                .description("Seed of the parameter perturbation"),
        );
    declaration.generation_date_and_time = Some(STAMP.to_owned());
    declaration
}

/// Controller inputs, in declaration order.
pub fn controller_inputs() -> Vec<String> {
    ["q", "qd", "q_ref", "qd_ref", "qdd_ref"]
        .iter()
        .flat_map(|base| joints().map(move |i| format!("{base}[{i}]")))
        .collect()
}

pub fn rr_fbl() -> ModelDeclaration {
    let unit_of = |name: &str| {
        if name.starts_with("qdd") {
            "rad/s2"
        } else if name.starts_with("qd") {
            "rad/s"
        } else {
            "rad"
        }
    };
    let mut declaration = ModelDeclaration::new("rr_fbl")
        .description("RR feedback linearisation")
        .variables(
            controller_inputs()
                .into_iter()
                .map(|name| VariableDecl::input(&name, 0.0).unit(unit_of(&name))),
        )
        .variables(joints().map(|i| {
            VariableDecl::output(format!("tau[{i}]"))
                .unit("N.m")
                .depends_on(controller_inputs())
        }))
        .variables(joints().map(|i| VariableDecl::parameter(format!("Kp[{i}]"), 120.0).unit("1/s2").min(0.0)))
        .variables(joints().map(|i| VariableDecl::parameter(format!("Kd[{i}]"), 15.0).unit("1/s").min(0.0)));
    declaration.generation_date_and_time = Some(STAMP.to_owned());
    declaration
}
