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
    debug_assert!(A.ncols() == n && V.nrows() == n && V.ncols() == n);
    if warm {
        // scratch = A V, then A = Vᵀ scratch (lower triangle, mirrored).
        // Plain loops: nalgebra's gemm hands large dynamic products to
        // matrixmultiply, which allocates packing buffers.
        for j in 0..n {
            for i in 0..n {
                let mut s = 0.0;
                for k in 0..n {
                    s += A[(i, k)] * V[(k, j)];
                }
                scratch[(i, j)] = s;
            }
        }
        for j in 0..n {
            for i in j..n {
                let mut s = 0.0;
                for k in 0..n {
                    s += V[(k, i)] * scratch[(k, j)];
                }
                A[(i, j)] = s;
                A[(j, i)] = s;
            }
        }
    } else {
        V.fill_with_identity();
    }
    let mut scale = 0.0_f64;
    for i in 0..n {
        scale = scale.max(A[(i, i)].abs());
    }
    if scale == 0.0 {
        for i in 0..n {
            for j in 0..n {
                scale = scale.max(A[(i, j)].abs());
            }
        }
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
                let apq = A[(p, q)];
                if apq.abs() <= tol {
                    continue;
                }
                rotated = true;
                let theta = (A[(q, q)] - A[(p, p)]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                A[(p, p)] -= t * apq;
                A[(q, q)] += t * apq;
                A[(p, q)] = 0.0;
                A[(q, p)] = 0.0;
                for r in 0..n {
                    if r != p && r != q {
                        let arp = A[(r, p)];
                        let arq = A[(r, q)];
                        let np = c * arp - s * arq;
                        let nq = s * arp + c * arq;
                        A[(r, p)] = np;
                        A[(p, r)] = np;
                        A[(r, q)] = nq;
                        A[(q, r)] = nq;
                    }
                }
                for r in 0..n {
                    let vrp = V[(r, p)];
                    let vrq = V[(r, q)];
                    V[(r, p)] = c * vrp - s * vrq;
                    V[(r, q)] = s * vrp + c * vrq;
                }
            }
        }
        if !rotated {
            return Some(sweep);
        }
    }
    None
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
