//! The catalogue of units and simple types robofmu's FMUs draw on.
//!
//! A model description lists only the entries its variables use (see
//! [`crate::ModelDeclaration::build`]), so adding an entry here changes no existing GUID.

use crate::model::{BaseUnit, DisplayUnit, RealType, SimpleType, Unit};

/// Degrees per radian, `180/π`: the factor of the `deg` and `deg/s` display units.
pub const DEGREES_PER_RADIAN: f64 = 57.295_779_513_082_32;

fn unit(name: &str, base_unit: BaseUnit, display_units: Vec<DisplayUnit>) -> Unit {
    Unit {
        name: name.to_owned(),
        base_unit: Some(base_unit),
        display_units,
    }
}

fn degrees(name: &str) -> Vec<DisplayUnit> {
    vec![DisplayUnit {
        name: name.to_owned(),
        factor: Some(DEGREES_PER_RADIAN),
        offset: None,
    }]
}

/// SI units (FMI spelling: `.` multiplies, a trailing digit is an exponent), in the order
/// they are written. Angles carry `rad` as a base unit so a tool can tell `rad/s` from `1/s`.
pub fn si_units() -> Vec<Unit> {
    let base = BaseUnit::default;
    vec![
        unit("rad", BaseUnit { rad: Some(1), ..base() }, degrees("deg")),
        unit(
            "rad/s",
            BaseUnit {
                rad: Some(1),
                s: Some(-1),
                ..base()
            },
            degrees("deg/s"),
        ),
        unit(
            "rad/s2",
            BaseUnit {
                rad: Some(1),
                s: Some(-2),
                ..base()
            },
            vec![],
        ),
        unit("m", BaseUnit { m: Some(1), ..base() }, vec![]),
        unit(
            "m/s",
            BaseUnit {
                m: Some(1),
                s: Some(-1),
                ..base()
            },
            vec![],
        ),
        unit(
            "m/s2",
            BaseUnit {
                m: Some(1),
                s: Some(-2),
                ..base()
            },
            vec![],
        ),
        unit(
            "N.m",
            BaseUnit {
                kg: Some(1),
                m: Some(2),
                s: Some(-2),
                ..base()
            },
            vec![],
        ),
        unit(
            "N",
            BaseUnit {
                kg: Some(1),
                m: Some(1),
                s: Some(-2),
                ..base()
            },
            vec![],
        ),
        unit("kg", BaseUnit { kg: Some(1), ..base() }, vec![]),
        unit(
            "kg.m2",
            BaseUnit {
                kg: Some(1),
                m: Some(2),
                ..base()
            },
            vec![],
        ),
        unit("s", BaseUnit { s: Some(1), ..base() }, vec![]),
        // Gains: Kp in 1/s2 and Kd, λ in 1/s (tau = D(qdd_ref + Kd ė + Kp e) + ...).
        unit("1/s", BaseUnit { s: Some(-1), ..base() }, vec![]),
        unit("1/s2", BaseUnit { s: Some(-2), ..base() }, vec![]),
        // Adaptation rates of rho (ARFBL, MARFBL) and the inverse-inertia bound D_M (eq. 4.22).
        unit(
            "rad/s3",
            BaseUnit {
                rad: Some(1),
                s: Some(-3),
                ..base()
            },
            vec![],
        ),
        // Adaptation rates of ASMC's per-joint rho (eq. 4.35 per joint).
        unit(
            "N.m/s",
            BaseUnit {
                kg: Some(1),
                m: Some(2),
                s: Some(-3),
                ..base()
            },
            vec![],
        ),
        unit(
            "1/(kg.m2)",
            BaseUnit {
                kg: Some(-1),
                m: Some(-2),
                ..base()
            },
            vec![],
        ),
    ]
}

fn real_type(name: &str, quantity: &str, unit: &str, display_unit: Option<&str>) -> SimpleType {
    SimpleType {
        name: name.to_owned(),
        description: None,
        real: RealType {
            quantity: Some(quantity.to_owned()),
            unit: Some(unit.to_owned()),
            display_unit: display_unit.map(str::to_owned),
            ..RealType::default()
        },
    }
}

/// Real simple types for joint-space and Cartesian quantities, named after their quantity
/// (the names differ from every variable name, as the standard requires).
pub fn robot_types() -> Vec<SimpleType> {
    vec![
        real_type("Angle", "Angle", "rad", Some("deg")),
        real_type("AngularVelocity", "AngularVelocity", "rad/s", Some("deg/s")),
        real_type("AngularAcceleration", "AngularAcceleration", "rad/s2", None),
        real_type("Length", "Length", "m", None),
        real_type("Velocity", "Velocity", "m/s", None),
        real_type("Acceleration", "Acceleration", "m/s2", None),
        real_type("Torque", "Torque", "N.m", None),
        real_type("Force", "Force", "N", None),
        real_type("Mass", "Mass", "kg", None),
        real_type("MomentOfInertia", "MomentOfInertia", "kg.m2", None),
        real_type("Time", "Time", "s", None),
    ]
}
