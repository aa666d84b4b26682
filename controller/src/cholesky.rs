//! In-place dense Cholesky factorisation and solve, allocation-free.
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector};

/// Factor the symmetric matrix `A` into `L` (lower triangle, `A = L Lᵀ`).
/// Returns the index of the first non-positive pivot on failure.
pub fn factor(A: &DMatrix<f64>, L: &mut DMatrix<f64>) -> Result<(), usize> {
    let n = A.nrows();
    L.copy_from(A);
    for j in 0..n {
        let mut d = L[(j, j)];
        for k in 0..j {
            d -= L[(j, k)] * L[(j, k)];
        }
        if !(d > 0.0 && d.is_finite()) {
            return Err(j);
        }
        let d = d.sqrt();
        L[(j, j)] = d;
        for i in (j + 1)..n {
            let mut s = L[(i, j)];
            for k in 0..j {
                s -= L[(i, k)] * L[(j, k)];
            }
            L[(i, j)] = s / d;
        }
        for i in 0..j {
            L[(i, j)] = 0.0;
        }
    }
    Ok(())
}

/// Solve `L Lᵀ x = b` in place (`b` becomes `x`).
pub fn solve(L: &DMatrix<f64>, b: &mut DVector<f64>) {
    let n = L.nrows();
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= L[(i, k)] * b[k];
        }
        b[i] = s / L[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in (i + 1)..n {
            s -= L[(k, i)] * b[k];
        }
        b[i] = s / L[(i, i)];
    }
}
