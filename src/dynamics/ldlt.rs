//! The solve of forward dynamics, `D(q) q̈ = τ − n`, by a root-free Cholesky factorization
//! `D = L Λ Lᵀ` (L unit lower triangular, Λ diagonal).
//!
//! Why not nalgebra's `Cholesky`: a 6×6 factorization and its two substitutions are bound
//! by latency, not by arithmetic. Each column of `L Lᵀ` waits for a square root and then a
//! division, and nalgebra's substitutions divide by the diagonal on every row. Here no
//! square root is taken, each pivot is inverted once while the factorization proceeds, and
//! both substitutions only multiply. In `examples/dynamics_ab.rs` the UR10 forward dynamics
//! through this solve took 1.59–1.64× the control workload, through nalgebra's Cholesky
//! 1.71–1.75× (three interleaved runs): about 6 % less.

use super::forward::DynamicsError;
use super::model::JointVector;

/// Solves `D x = rhs` for a symmetric positive-definite `D` given by its upper triangle
/// column by column: `upper_columns[j][i] = D_ij` for `i ≤ j` (entries below the diagonal
/// are not read). A pivot that is not positive means D is not positive definite; a NaN or
/// infinite pivot means a non-finite input.
#[inline(always)]
pub(crate) fn solve_symmetric_positive_definite<const N: usize>(
    upper_columns: &[[f64; N]; N],
    rhs: &JointVector<N>,
) -> Result<JointVector<N>, DynamicsError> {
    // unit_lower[i][k] = L_ik for k < i; D_ik (k ≤ i) is upper_columns[i][k].
    let mut unit_lower = [[0.0; N]; N];
    let mut pivots = [0.0; N];
    let mut inverse_pivots = [0.0; N];
    for j in 0..N {
        // L_jk Λ_k, shared by the pivot and by every entry of column j below it.
        let mut scaled_row = [0.0; N];
        let mut pivot = upper_columns[j][j];
        for k in 0..j {
            scaled_row[k] = unit_lower[j][k] * pivots[k];
            pivot -= unit_lower[j][k] * scaled_row[k];
        }
        if !pivot.is_finite() {
            return Err(DynamicsError::NonFinite);
        }
        if pivot <= 0.0 {
            return Err(DynamicsError::SingularMassMatrix);
        }
        let inverse_pivot = pivot.recip();
        pivots[j] = pivot;
        inverse_pivots[j] = inverse_pivot;
        for i in j + 1..N {
            let mut entry = upper_columns[i][j];
            for k in 0..j {
                entry -= unit_lower[i][k] * scaled_row[k];
            }
            unit_lower[i][j] = entry * inverse_pivot;
        }
    }
    // L y = rhs, then Lᵀ x = Λ⁻¹ y.
    let mut solution = [0.0; N];
    for i in 0..N {
        let mut value = rhs[i];
        for k in 0..i {
            value -= unit_lower[i][k] * solution[k];
        }
        solution[i] = value;
    }
    for i in (0..N).rev() {
        let mut value = solution[i] * inverse_pivots[i];
        for k in i + 1..N {
            value -= unit_lower[k][i] * solution[k];
        }
        solution[i] = value;
    }
    Ok(JointVector::from(solution))
}

#[cfg(test)]
mod tests {
    use nalgebra::SMatrix;
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64;

    use super::*;

    fn upper_columns<const N: usize>(matrix: &SMatrix<f64, N, N>) -> [[f64; N]; N] {
        core::array::from_fn(|j| core::array::from_fn(|i| if i <= j { matrix[(i, j)] } else { f64::NAN }))
    }

    /// Against nalgebra's Cholesky on random SPD matrices, condition numbers up to ~1e6;
    /// the entries below the diagonal are NaN, which proves they are never read.
    #[test]
    fn matches_nalgebra_cholesky_on_random_spd_matrices() {
        let mut rng = Pcg64::seed_from_u64(7);
        let mut worst: f64 = 0.0;
        for trial in 0..2000 {
            let factor = SMatrix::<f64, 6, 6>::from_fn(|_, _| rng.random_range(-1.0..1.0));
            let shift = 10f64.powi(-(trial % 7));
            let matrix = factor * factor.transpose() + SMatrix::<f64, 6, 6>::identity() * shift;
            let rhs = JointVector::<6>::from_fn(|_, _| rng.random_range(-10.0..10.0));
            let ours = solve_symmetric_positive_definite(&upper_columns(&matrix), &rhs).expect("SPD");
            let reference = matrix.cholesky().expect("SPD").solve(&rhs);
            let residual = (matrix * ours - rhs).amax() / (matrix.amax() * ours.amax() + rhs.amax());
            worst = worst.max((ours - reference).amax() / reference.amax());
            assert!(residual < 1e-12, "trial {trial}: relative residual {residual:e}");
        }
        println!("largest relative difference to nalgebra's Cholesky: {worst:.1e}");
        assert!(worst < 1e-8, "{worst:e}");
    }

    #[test]
    fn refuses_indefinite_singular_and_nan_matrices() {
        let rhs = JointVector::<2>::new(1.0, 2.0);
        let indefinite = [[1.0, 0.0], [2.0, 1.0]]; // [[1, 2], [2, 1]]: eigenvalues 3 and −1
        let singular = [[1.0, 0.0], [1.0, 1.0]]; // [[1, 1], [1, 1]]
        let nan = [[1.0, 0.0], [f64::NAN, 1.0]];
        let infinite = [[f64::INFINITY, 0.0], [0.0, 1.0]];
        for (columns, expected) in [
            (indefinite, DynamicsError::SingularMassMatrix),
            (singular, DynamicsError::SingularMassMatrix),
            (nan, DynamicsError::NonFinite),
            (infinite, DynamicsError::NonFinite),
        ] {
            assert_eq!(
                solve_symmetric_positive_definite(&columns, &rhs),
                Err(expected),
                "{columns:?}"
            );
        }
        let identity = [[1.0, 0.0], [0.0, 1.0]];
        assert_eq!(solve_symmetric_positive_definite(&identity, &rhs), Ok(rhs));
    }
}
