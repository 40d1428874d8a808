//! docs/conventions.md check values and the RR closed forms.

use robofmu::dynamics::{JointVector, Workspace, rr, scara, ur10};

/// `actual` rounds to the value as docs/conventions.md prints it (every printed digit reproduced).
fn assert_printed(actual: f64, printed: &str, what: &str) {
    let expected: f64 = printed.parse().unwrap();
    let decimals = printed.split('.').nth(1).map_or(0, str::len) as i32;
    let tolerance = 0.5 * 10f64.powi(-decimals) * (1.0 + 1e-9);
    assert!(
        (actual - expected).abs() <= tolerance,
        "{what}: {actual} does not round to {printed}"
    );
}

#[test]
fn rr_check_values_at_zero() {
    let arm = rr();
    let mut ws = Workspace::new();
    let q = JointVector::<2>::zeros();
    let d = arm.mass_matrix(&q, &mut ws);
    let expected = [["0.929031", "0.104046"], ["0.104046", "0.048685"]];
    for i in 0..2 {
        for j in 0..2 {
            assert_printed(d[(i, j)], expected[i][j], "RR D");
        }
    }
    let g = arm.gravity_torque(&q, &mut ws);
    assert_printed(g[0], "26.98847", "RR g1");
    assert_printed(g[1], "1.810328", "RR g2");
}

#[test]
fn scara_and_ur10_gravity_at_zero() {
    let g = scara().gravity_torque(&JointVector::zeros(), &mut Workspace::new());
    for (a, e) in g.iter().zip(["0.000000", "0.000000", "147.150000", "0.000000"]) {
        assert_printed(*a, e, "SCARA g");
    }
    let g = ur10().gravity_torque(&JointVector::zeros(), &mut Workspace::new());
    for (a, e) in g
        .iter()
        .zip(["0.000000", "-118.727", "-38.2297", "0.1962", "0.000000", "0.000000"])
    {
        assert_printed(*a, e, "UR10 g");
    }
}
