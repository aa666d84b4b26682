//! The LTL factorisation `H = Lᵀ L` (L lower triangular) and its solve, in
//! place and allocation-free: Featherstone's factorisation for joint-space
//! inertia matrices with branch-induced sparsity (RBDA §6.5, Tables 6.3 and
//! 6.4), in dense storage.
//!
//! A kinematic tree's H has `H_ij = 0` unless one of i, j is an ancestor of
//! the other. With the joints numbered parents first (every tree order
//! here), factoring from the last row up fills in no new entry: L has H's
//! sparsity. The factor is stored as `U = Lᵀ` in the upper triangle, so
//! row k of L is the contiguous column k of U, and each step is
//!
//! ```text
//! for k = n−1 … 0:   U_kk = √H_kk,   U_jk = H_jk / U_kk     (j < k)
//!                    H_0..=j, j −= U_0..=j, k · U_jk     (j < k, U_jk ≠ 0)
//! ```
//!
//! down contiguous columns. A zero `U_jk` (a joint j that is no ancestor
//! of k) is skipped: its update would subtract zeros. On Justin's 17
//! actuated joints (a torso of 3, two arms of 7) that is 473 multiply-adds
//! in vectorisable runs instead of the dense Cholesky's 816, and the solve
//! two triangular passes down contiguous columns.
//!
//! Each step waits for the one before (its pivot is the last one's
//! update), so latency sets much of the cost: the factorisation divides
//! once per row (and keeps the reciprocals `1 / U_kk` for the solve, which
//! then only multiplies) and updates the next pivot's column first; it
//! takes two rows per pass over the columns before them.
//!
//! The result is `H⁻¹ b` to rounding, but not bit for bit what the dense
//! [`crate::cholesky`] gives: the operations differ.
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector};

/// Factor the symmetric `A` into `U = Lᵀ` (upper triangle; the strict
/// lower triangle is left as copied from A) and the reciprocals of its
/// diagonal into `inv_diag`. Returns the first non-positive pivot
/// (counting from the last row) on failure.
pub fn factor(A: &DMatrix<f64>, U: &mut DMatrix<f64>, inv_diag: &mut DVector<f64>) -> Result<(), usize> {
    assert!(A.shape() == U.shape(), "LTL factor of another size");
    U.as_mut_slice().copy_from_slice(A.as_slice());
    factor_in_place(U, inv_diag)
}

/// [`factor`] of the symmetric matrix already in `U` (only its upper
/// triangle is read), for a caller that gathered A into `U` itself.
pub fn factor_in_place(U: &mut DMatrix<f64>, inv_diag: &mut DVector<f64>) -> Result<(), usize> {
    let n = U.nrows();
    assert!(U.ncols() == n && inv_diag.len() == n, "LTL factor of another size");
    let u = U.as_mut_slice();
    // Two rows k, k − 1 per pass over the columns before them (one load and
    // store of each column per two updates).
    let mut k = n;
    while k >= 2 {
        k -= 2;
        let (before, rows) = u.split_at_mut(k * n);
        let (lower, upper) = rows.split_at_mut(n);
        let (lo, hi) = (&mut lower[..=k], &mut upper[..=k + 1]);
        // Row k + 1, and its update of column k.
        pivot(hi, k + 1, inv_diag)?;
        let u_k = hi[k];
        if u_k != 0.0 {
            for (x, &y) in lo.iter_mut().zip(hi.iter()) {
                *x -= y * u_k;
            }
        }
        pivot(lo, k, inv_diag)?;
        // Both rows' updates of the columns j < k, nearest first.
        let (hi, lo) = (&hi[..k], &lo[..k]);
        for (j, dst) in before.chunks_exact_mut(n).enumerate().rev() {
            let (a, b) = (hi[j], lo[j]);
            match (a != 0.0, b != 0.0) {
                (true, true) => {
                    for ((x, &y), &z) in dst[..=j].iter_mut().zip(hi).zip(lo) {
                        *x = *x - y * a - z * b;
                    }
                }
                (true, false) => update(&mut dst[..=j], hi, a),
                (false, true) => update(&mut dst[..=j], lo, b),
                (false, false) => {}
            }
        }
    }
    if k == 1 {
        pivot(&mut u[..1], 0, inv_diag)?;
    }
    Ok(())
}

/// Row k of L from column k of U (`col = U[..=k, k]`, updated by every
/// row after k): `U_kk = √H_kk`, `U_jk = H_jk / U_kk`, and `1 / U_kk`.
#[inline(always)]
fn pivot(col: &mut [f64], k: usize, inv_diag: &mut DVector<f64>) -> Result<(), usize> {
    let d = col[k];
    if !(d > 0.0 && d.is_finite()) {
        return Err(k);
    }
    // 1/√d as √d · (1/d): the root and the division run side by side
    // (each row waits for the last, so their latency is the cost).
    let root = d.sqrt();
    let inv = root * (1.0 / d);
    col[k] = root;
    inv_diag[k] = inv;
    for x in &mut col[..k] {
        *x *= inv;
    }
    Ok(())
}

/// `dst −= col · u`.
#[inline(always)]
fn update(dst: &mut [f64], col: &[f64], u: f64) {
    for (x, &y) in dst.iter_mut().zip(col) {
        *x -= y * u;
    }
}

/// Solve `Lᵀ L x = b` in place (`b` becomes `x`) with `U = Lᵀ` and the
/// reciprocals of its diagonal from [`factor`].
pub fn solve(U: &DMatrix<f64>, inv_diag: &DVector<f64>, b: &mut DVector<f64>) {
    let n = U.nrows();
    assert!(U.ncols() == n && b.len() == n && inv_diag.len() == n, "LTL solve of another size");
    let (u, inv, b) = (U.as_slice(), inv_diag.as_slice(), b.as_mut_slice());
    // U y = b, from the last row: once y_k is known, b[..k] −= U[..k, k] y_k.
    for k in (0..n).rev() {
        let col = &u[k * n..k * n + k];
        let yk = b[k] * inv[k];
        b[k] = yk;
        for (x, &y) in b[..k].iter_mut().zip(col) {
            *x -= y * yk;
        }
    }
    // Uᵀ x = y, from the first row: x_k = (y_k − U[..k, k] · x[..k]) / U_kk.
    for k in 0..n {
        let col = &u[k * n..k * n + k];
        let (done, rest) = b.split_at_mut(k);
        let mut s = rest[0];
        for (&y, &x) in col.iter().zip(done.iter()) {
            s -= y * x;
        }
        rest[0] = s * inv[k];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NONE: usize = usize::MAX;

    /// A random SPD matrix with the sparsity of the tree `parent`:
    /// `Σ_k J_kᵀ J_k` over "bodies" k, J_k non-zero on k and its ancestors.
    fn tree_spd(parent: &[usize], rand: &mut impl FnMut() -> f64) -> DMatrix<f64> {
        let n = parent.len();
        let mut A = DMatrix::identity(n, n) * 0.1;
        for k in 0..n {
            for _ in 0..3 {
                let mut row = DVector::zeros(n);
                let mut i = k;
                while i != NONE {
                    row[i] = rand();
                    i = parent[i];
                }
                A += &row * row.transpose();
            }
        }
        A
    }

    /// Solves tree-sparse and dense systems to rounding (against nalgebra's
    /// Cholesky), and fills in none of a tree's zeros.
    #[test]
    fn solves_tree_sparse_and_dense_systems() {
        let mut seed = 5_u64;
        let mut rand = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        // Justin's actuated joints: a torso chain of 3 and two arms of 7 on it;
        // a chain (dense); a star.
        let mut justin = vec![NONE, 0, 1];
        for arm in 0..2 {
            for k in 0..7 {
                justin.push(if k == 0 { 2 } else { 3 + 7 * arm + k - 1 });
            }
        }
        let chain: Vec<usize> = (0..6).map(|i| if i == 0 { NONE } else { i - 1 }).collect();
        let star: Vec<usize> = (0..6).map(|i| if i == 0 { NONE } else { 0 }).collect();
        for parent in [justin, chain, star] {
            let n = parent.len();
            let A = tree_spd(&parent, &mut rand);
            let b = DVector::from_fn(n, |_, _| rand());
            let (mut U, mut inv) = (DMatrix::zeros(n, n), DVector::zeros(n));
            factor(&A, &mut U, &mut inv).unwrap();
            for j in 0..n {
                for i in 0..j {
                    assert_eq!(U[(i, j)] == 0.0, A[(i, j)] == 0.0, "fill-in or cancellation at ({i}, {j})");
                }
            }
            let U_up = DMatrix::from_fn(n, n, |i, j| if i <= j { U[(i, j)] } else { 0.0 });
            assert!((&U_up * U_up.transpose() - &A).amax() < 1e-14 * A.amax());
            let mut x = b.clone();
            solve(&U, &inv, &mut x);
            let reference = A.clone().cholesky().unwrap().solve(&b);
            assert!((&x - &reference).amax() < 1e-12 * reference.amax(), "{}", (&x - &reference).amax());
        }
        // A matrix that is not positive definite fails at its pivot.
        let mut A = DMatrix::identity(3, 3);
        A[(1, 1)] = -1.0;
        let (mut U, mut inv) = (DMatrix::zeros(3, 3), DVector::zeros(3));
        assert_eq!(factor(&A, &mut U, &mut inv), Err(1));
    }
}
