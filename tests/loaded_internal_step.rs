//! A loaded arm's plant picks an `internal_step` at which RK4 integrates its viscous
//! damping stably: a light body behind a strongly damped joint, which diverges at the
//! 1 ms of the thesis arms, gets 1 ms / k; an ordinary arm keeps 1 ms.

use robofmu::arm_file::{ArmFormat, arm_from_text};
use robofmu::dynamics::{ArmState, JointVector, RK4_REAL_STABILITY_LIMIT, Workspace, damping_stable_step};
use robofmu::fmu::loaded::{LoadedArm, NOMINAL_STEP, default_internal_step};
use robofmu::fmu::{FmuKind, Robot, runtime_description};

/// One revolute joint about a vertical axis (no gravity torque), its body a rod whose
/// moment about the joint is `izz + mass · 0.1²`, with viscous friction `friction`.
fn damped_joint(izz: f64, friction: f64) -> String {
    format!(
        r#"name = "damped"
gravity = [0.0, 0.0, -9.81]
[[joints]]
type = "revolute"
placement = {{ xyz = [0.0, 0.0, 0.0], rpy = [0.0, 0.0, 0.0] }}
axis = [0.0, 0.0, 1.0]
friction = {friction}
link = {{ mass = 0.01, center_of_mass = [0.1, 0.0, 0.0], inertia = {{ ixx = {izz}, iyy = {izz}, izz = {izz} }} }}
"#
    )
}

const MOMENT_OFFSET: f64 = 0.01 * 0.1 * 0.1;

#[test]
fn the_stable_step_is_rk4s_limit_over_the_damping_rate() {
    let (izz, friction) = (2e-4, 1.0);
    let description = arm_from_text(&damped_joint(izz, friction), ArmFormat::Toml).unwrap();
    let arm = description.to_arm::<1>().unwrap();
    let limit = damping_stable_step(&arm, [JointVector::<1>::zeros()]).unwrap();
    let rate = friction / (izz + MOMENT_OFFSET);
    assert!(
        (limit - RK4_REAL_STABILITY_LIMIT / rate).abs() <= 1e-12 * limit,
        "{limit}"
    );

    // Beyond the limit the velocity of the freely decaying joint grows; within it, it decays.
    let mut ws = Workspace::new();
    let mut speed_after = |dt: f64| {
        let mut state = ArmState::new(JointVector::<1>::zeros(), JointVector::<1>::repeat(1.0));
        for _ in 0..200 {
            state = arm
                .rk4_step(0.0, &state, dt, |_, _| JointVector::zeros(), &mut ws)
                .unwrap();
        }
        state.qd[0].abs()
    };
    assert!(speed_after(1.05 * limit) > 1.0, "unstable past the limit");
    assert!(speed_after(0.95 * limit) < 1.0, "stable within it");
}

#[test]
fn a_stiff_loaded_arm_gets_an_internal_step_that_divides_1_ms() {
    // Rate 1 / 3e-4 = 3 333/s: RK4 limit 0.84 ms, half of it 0.42 ms → 1 ms / 3.
    let description = arm_from_text(&damped_joint(2e-4, 1.0), ArmFormat::Toml).unwrap();
    let arm = LoadedArm::new("stiff_damped", &description).unwrap();
    let limit = RK4_REAL_STABILITY_LIMIT * (2e-4 + MOMENT_OFFSET);
    assert_eq!(arm.internal_step, NOMINAL_STEP / 3.0);
    assert_eq!(arm.internal_step, default_internal_step(limit));
    assert!(arm.internal_step <= limit / 2.0);

    // The plant FMU declares it as the start of internal_step.
    let plant = FmuKind::Plant(Robot::Loaded(arm)).definition().unwrap();
    let description = runtime_description(&*plant).unwrap();
    let declared = description.variable("internal_step").unwrap();
    match &declared.value {
        modeldesc::VariableValue::Real(real) => assert_eq!(real.start, Some(NOMINAL_STEP / 3.0)),
        other => panic!("internal_step is {other:?}"),
    }

    // An ordinary, lightly damped arm keeps the 1 ms of the thesis arms.
    let light = arm_from_text(&damped_joint(0.05, 0.1), ArmFormat::Toml).unwrap();
    assert_eq!(
        LoadedArm::new("light_damped", &light).unwrap().internal_step,
        NOMINAL_STEP
    );
    let undamped = arm_from_text(&damped_joint(2e-4, 0.0), ArmFormat::Toml).unwrap();
    assert_eq!(
        LoadedArm::new("undamped", &undamped).unwrap().internal_step,
        NOMINAL_STEP
    );
}

#[test]
fn the_thesis_arms_keep_1_ms() {
    for robot in Robot::all() {
        assert_eq!(robot.default_internal_step(), NOMINAL_STEP, "{}", robot.name());
    }
}
