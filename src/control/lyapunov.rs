//! The continuous Lyapunov equation Aᵀ Q + Q A = −P (eq. 4.17) for any size, solved once
//! at construction (it allocates; no control step calls it).
//!
//! Kronecker (vec) form: vec(AᵀQ + QA) = (I ⊗ Aᵀ + Aᵀ ⊗ I) vec(Q), a dense (n²×n²) linear
//! system solved by LU with one step of iterative refinement. For the error system of
//! robust FBL, n = 2N ≤ 12, so the system is at most 144×144: microseconds, and exact to
//! rounding, unlike an iterative method. The solution is unique when A is Hurwitz (no two
//! eigenvalues sum to zero), which holds for H̃ of eq. 4.16 whenever K_P, K_D are SPD.

use nalgebra::DMatrix;

/// Q with Aᵀ Q + Q A = −P, symmetrised; `None` when the system is singular.
pub fn solve_lyapunov(a: &DMatrix<f64>, p: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    assert!(
        a.is_square() && p.shape() == (n, n),
        "A and P must be square and of one size"
    );
    let identity = DMatrix::<f64>::identity(n, n);
    let at = a.transpose();
    let operator = identity.kronecker(&at) + at.kronecker(&identity);
    let rhs = -DMatrix::from_column_slice(n * n, 1, p.as_slice());
    let lu = operator.clone().lu();
    let mut x = lu.solve(&rhs)?;
    // One refinement step: the residual of the first solve, solved again.
    let residual = &rhs - &operator * &x;
    x += lu.solve(&residual)?;
    let q = DMatrix::from_column_slice(n, n, x.as_slice());
    let symmetric = (&q + q.transpose()) * 0.5;
    symmetric.iter().all(|v| v.is_finite()).then_some(symmetric)
}

/// ‖Aᵀ Q + Q A + P‖_max: how well `q` solves eq. 4.17.
pub fn lyapunov_residual(a: &DMatrix<f64>, p: &DMatrix<f64>, q: &DMatrix<f64>) -> f64 {
    (a.transpose() * q + q * a + p).abs().max()
}
