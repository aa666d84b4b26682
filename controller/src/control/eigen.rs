//! Symmetric eigen-decomposition by cyclic Jacobi rotations, in place and
//! allocation-free (nalgebra's `SymmetricEigen` allocates for dynamic sizes).
//!
//! Jacobi is chosen over Householder + QL for two reasons: it is accurate to
//! the last bits for the small eigenvalues of graded matrices, and it warm-
//! starts: the control loop calls it every tick on a matrix that changed
//! little since the last tick, so `A ← Vᵀ A V` with the previous eigenvectors
//! `V` is already almost diagonal and one or two sweeps finish the job.
#![allow(non_snake_case)]

use nalgebra::DMatrix;

use super::dense;

/// Most sweeps before giving up (a cold start on 17×17 needs about 8).
pub const MAX_SWEEPS: usize = 60;

/// Diagonalise the symmetric `A` in place: on return `A` is diagonal (the
/// eigenvalues on its diagonal, unsorted) and `A_in = V diag(A) Vᵀ`.
///
/// With `warm`, `V` must hold an orthogonal matrix on entry (the previous
/// eigenvectors) and `A` is first replaced by `Vᵀ A V` (using `scratch`);
/// otherwise `V` is set to the identity. Returns the number of sweeps, or
/// `None` if `MAX_SWEEPS` did not converge (not observed; the result is
/// still an orthogonal similarity of `A`).
pub fn jacobi(A: &mut DMatrix<f64>, V: &mut DMatrix<f64>, scratch: &mut DMatrix<f64>, warm: bool) -> Option<usize> {
    let n = A.nrows();
    debug_assert!(A.ncols() == n && V.nrows() == n && V.ncols() == n && scratch.nrows() == n);
    let a = A.as_mut_slice();
    let v = V.as_mut_slice();
    if warm {
        // scratch = A V, then A = Vᵀ scratch (symmetric).
        let s = scratch.as_mut_slice();
        dense::mul(a, v, s, n);
        dense::mul_tr_sym(v, s, a, n);
    } else {
        v.fill(0.0);
        for i in 0..n {
            v[i + i * n] = 1.0;
        }
    }
    let mut scale = 0.0_f64;
    for i in 0..n {
        scale = scale.max(a[i + i * n].abs());
    }
    if scale == 0.0 {
        scale = a.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        if scale == 0.0 {
            return Some(0);
        }
    }
    // An off-diagonal element below `tol` is zero for our purposes: it moves
    // an eigenvalue by at most tol²/gap and the eigenvector by tol/gap.
    let tol = 1e-15 * scale;
    for sweep in 0..MAX_SWEEPS {
        let mut rotated = false;
        for p in 0..n {
            for q in (p + 1)..n {
                let apq = a[p + q * n];
                if apq.abs() <= tol {
                    continue;
                }
                rotated = true;
                let (app, aqq) = (a[p + p * n], a[q + q * n]);
                let theta = (aqq - app) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                // Columns p and q (contiguous), then rows by symmetry.
                rotate_columns(a, n, p, q, c, s);
                for r in 0..n {
                    a[p + r * n] = a[r + p * n];
                    a[q + r * n] = a[r + q * n];
                }
                a[p + p * n] = app - t * apq;
                a[q + q * n] = aqq + t * apq;
                a[p + q * n] = 0.0;
                a[q + p * n] = 0.0;
                rotate_columns(v, n, p, q, c, s);
            }
        }
        if !rotated {
            return Some(sweep);
        }
    }
    None
}

/// Columns p < q of an n-row column-major matrix: (x_p, x_q) ← (c x_p − s x_q, s x_p + c x_q).
#[inline]
fn rotate_columns(m: &mut [f64], n: usize, p: usize, q: usize, c: f64, s: f64) {
    let (left, right) = m.split_at_mut(q * n);
    let xp = &mut left[p * n..(p + 1) * n];
    let xq = &mut right[..n];
    for (u, w) in xp.iter_mut().zip(xq.iter_mut()) {
        let (a, b) = (*u, *w);
        *u = c * a - s * b;
        *w = s * a + c * b;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reconstructs_a_random_symmetric_matrix_cold_and_warm() {
        let n = 9;
        let mut A0 = DMatrix::<f64>::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
        A0 = &A0 + A0.transpose();
        let mut A = A0.clone();
        let mut V = DMatrix::zeros(n, n);
        let mut S = DMatrix::zeros(n, n);
        jacobi(&mut A, &mut V, &mut S, false).expect("converges");
        let D = DMatrix::from_diagonal(&A.diagonal());
        let err = (&V * &D * V.transpose() - &A0).abs().max();
        // measured ~1e-14 on entries of size ~10
        assert!(err < 1e-12, "cold reconstruction error {err:e}");
        let mut A1 = A0.clone();
        A1[(0, 1)] += 1e-3;
        A1[(1, 0)] += 1e-3;
        let mut A = A1.clone();
        let sweeps = jacobi(&mut A, &mut V, &mut S, true).expect("converges");
        let D = DMatrix::from_diagonal(&A.diagonal());
        let err = (&V * &D * V.transpose() - &A1).abs().max();
        assert!(err < 1e-12, "warm reconstruction error {err:e}");
        assert!(sweeps <= 4, "warm start took {sweeps} sweeps");
    }
}
