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
    factor_rows(U.as_mut_slice(), n, 0, inv_diag.as_mut_slice(), None)
}

/// The trailing part of the factor of the symmetric `A = [A_bb A_ba; A_ab A_aa]`
/// already in `U` (upper triangle read; b the first `nb` rows): rows
/// `n−1 … nb` of L only, i.e. the columns `nb..` of `U = Lᵀ`, which hold
/// `U_aa` (the factor of `A_aa`: these rows of L do not depend on the rows
/// before them) and `U_ba = L_abᵀ`, with `A_ba = U_ba U_aaᵀ`. The columns
/// before `nb` (`L_bb`) are left unfinished. The reciprocals of the diagonal
/// go to `inv_diag[nb..]`. Errors with the first non-positive pivot, counted
/// in `A_aa` (from its last row): `A_aa` is not positive definite.
///
/// With [`solve_trailing`], `A_ba A_aa⁻¹ x = U_ba U_aa⁻¹ x` (`A_aa⁻¹ =
/// U_aa⁻ᵀ U_aa⁻¹`): the coupling of `x` into the first rows costs one
/// triangular pass and no factor of `A_aa` apart.
pub fn factor_trailing(U: &mut DMatrix<f64>, inv_diag: &mut DVector<f64>, nb: usize) -> Result<(), usize> {
    let n = U.nrows();
    assert!(U.ncols() == n && inv_diag.len() == n && nb <= n, "LTL factor of another size");
    factor_rows(U.as_mut_slice(), n, nb, inv_diag.as_mut_slice(), None).map_err(|k| k - nb)
}

/// Rows `n−1 … nb` of the factor of the n × n column-major `u`, updating
/// only the columns from `nb` on (all their rows).
fn factor_rows(
    u: &mut [f64],
    n: usize,
    nb: usize,
    inv_diag: &mut [f64],
    mut rhs: Option<&mut [f64]>,
) -> Result<(), usize> {
    // With a right-hand side, each row's step of the back substitution
    // right after its pivot (its column of U is final then; the steps run
    // in the order of `back_substitute`, so the same values).
    let mut step = |col: &[f64], k: usize, inv_diag: &[f64]| {
        if let Some(b) = rhs.as_deref_mut() {
            substitute_step(col, k, inv_diag[k], b);
        }
    };
    // Four rows k+3 … k per pass over the columns before them (one load and
    // store of each column per four updates), then pairs, then one row.
    // Each column still takes the rows' updates in the order of one row at
    // a time (k+3 first): `x − c₃a₃ − c₂a₂ − c₁a₁ − c₀a₀` from the left.
    let mut k = n;
    while k >= nb + 4 {
        k -= 4;
        let (before, rows) = u.split_at_mut(k * n);
        let (c0, rest) = rows.split_at_mut(n);
        let (c1, rest) = rest.split_at_mut(n);
        let (c2, c3) = rest.split_at_mut(n);
        let (c0, c1, c2, c3) = (&mut c0[..=k], &mut c1[..=k + 1], &mut c2[..=k + 2], &mut c3[..=k + 3]);
        // The block's own rows, one after the other; a column takes the
        // updates of all the block's rows after it in one pass.
        pivot(c3, k + 3, inv_diag)?;
        step(c3, k + 3, inv_diag);
        // Each next pivot's diagonal entry first (the same operations), so
        // that its root and division need not wait for the rest of its column.
        let a3 = c3[k + 2];
        c2[k + 2] -= c3[k + 2] * a3;
        update(&mut c2[..k + 2], &c3[..k + 2], a3);
        pivot(c2, k + 2, inv_diag)?;
        step(c2, k + 2, inv_diag);
        let (a3, a2) = (c3[k + 1], c2[k + 1]);
        c1[k + 1] = c1[k + 1] - c3[k + 1] * a3 - c2[k + 1] * a2;
        update2(&mut c1[..k + 1], &c3[..k + 1], a3, &c2[..k + 1], a2);
        pivot(c1, k + 1, inv_diag)?;
        step(c1, k + 1, inv_diag);
        let (a3, a2, a1) = (c3[k], c2[k], c1[k]);
        c0[k] = c0[k] - c3[k] * a3 - c2[k] * a2 - c1[k] * a1;
        update3(&mut c0[..k], [&c3[..k], &c2[..k], &c1[..k]], [a3, a2, a1]);
        pivot(c0, k, inv_diag)?;
        step(c0, k, inv_diag);
        // The four rows' updates of the columns nb ≤ j < k, nearest first
        // (a zero factor of a row that has one is multiplied out: it
        // changes at most the sign of a zero).
        update_block4(before, n, nb, [&c3[..k], &c2[..k], &c1[..k], &c0[..k]]);
    }
    while k >= nb + 2 {
        k -= 2;
        let (before, rows) = u.split_at_mut(k * n);
        let (lower, upper) = rows.split_at_mut(n);
        let (lo, hi) = (&mut lower[..=k], &mut upper[..=k + 1]);
        // Row k + 1, and its update of column k.
        pivot(hi, k + 1, inv_diag)?;
        step(hi, k + 1, inv_diag);
        let u_k = hi[k];
        if u_k != 0.0 {
            update(lo, hi, u_k);
        }
        pivot(lo, k, inv_diag)?;
        step(lo, k, inv_diag);
        // Both rows' updates of the columns nb ≤ j < k, nearest first.
        let (hi, lo) = (&hi[..k], &lo[..k]);
        for j in (nb..k).rev() {
            let (a, b) = (hi[j], lo[j]);
            let dst = &mut before[j * n..j * n + j + 1];
            match (a != 0.0, b != 0.0) {
                (true, true) => update2(dst, &hi[..=j], a, &lo[..=j], b),
                (true, false) => update(dst, hi, a),
                (false, true) => update(dst, lo, b),
                (false, false) => {}
            }
        }
    }
    if k == nb + 1 {
        // The last row: no column from nb on is left to update.
        pivot(&mut u[nb * n..nb * n + nb + 1], nb, inv_diag)?;
        step(&u[nb * n..nb * n + nb + 1], nb, inv_diag);
    }
    Ok(())
}

/// Row k of L from column k of U (`col = U[..=k, k]`, updated by every
/// row after k): `U_kk = √H_kk`, `U_jk = H_jk / U_kk`, and `1 / U_kk`.
#[inline(always)]
fn pivot(col: &mut [f64], k: usize, inv_diag: &mut [f64]) -> Result<(), usize> {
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

// The updates, as functions of their own: their slice arguments do not
// alias, so the loops vectorise without run-time overlap checks.

/// `dst −= col · u`.
#[inline(never)]
fn update(dst: &mut [f64], col: &[f64], u: f64) {
    for (x, &y) in dst.iter_mut().zip(col) {
        *x -= y * u;
    }
}

/// `dst = dst − y · a − z · b` (`dst`, `y`, `z` of one length).
#[inline(never)]
fn update2(dst: &mut [f64], y: &[f64], a: f64, z: &[f64], b: f64) {
    let m = dst.len();
    let (y, z) = (&y[..m], &z[..m]);
    for i in 0..m {
        dst[i] = dst[i] - y[i] * a - z[i] * b;
    }
}

/// `dst = dst − y₀ a₀ − y₁ a₁ − y₂ a₂` (from the left; one length).
#[inline(never)]
fn update3(dst: &mut [f64], y: [&[f64]; 3], a: [f64; 3]) {
    let m = dst.len();
    let (y0, y1, y2) = (&y[0][..m], &y[1][..m], &y[2][..m]);
    for i in 0..m {
        dst[i] = dst[i] - y0[i] * a[0] - y1[i] * a[1] - y2[i] * a[2];
    }
}

/// The columns nb ≤ j < k of `before` (n rows each) take the updates of
/// the four rows whose columns (rows ..k) are `y`, nearest column first:
/// `x = x − y₀ a₀ − y₁ a₁ − y₂ a₂ − y₃ a₃` from the left, `a = y[..][j]`
/// (a zero `a` of a row that has another multiplied out: it changes at most
/// the sign of a zero).
#[inline(never)]
fn update_block4(before: &mut [f64], n: usize, nb: usize, y: [&[f64]; 4]) {
    let k = y[0].len();
    let (y0, y1, y2, y3) = (y[0], &y[1][..k], &y[2][..k], &y[3][..k]);
    for j in (nb..k).rev() {
        let a = [y0[j], y1[j], y2[j], y3[j]];
        if a == [0.0; 4] {
            continue;
        }
        let m = j + 1;
        if a[..3] == [0.0; 3] {
            // Only row k (the block's last pivot) reaches column j: e.g. a
            // block of one branch's last joint and the next branch's first ones.
            for (x, &y) in before[j * n..j * n + m].iter_mut().zip(&y3[..m]) {
                *x -= y * a[3];
            }
            continue;
        }
        let (x, y0, y1, y2, y3) = (&mut before[j * n..j * n + m], &y0[..m], &y1[..m], &y2[..m], &y3[..m]);
        for i in 0..m {
            x[i] = x[i] - y0[i] * a[0] - y1[i] * a[1] - y2[i] * a[2] - y3[i] * a[3];
        }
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

/// After [`factor_trailing`]: `x[nb..] ← U_aa⁻¹ x[nb..]` and
/// `x[..nb] ← x[..nb] − U_ba U_aa⁻¹ x[nb..]`, the first triangular pass of
/// [`solve`] stopped before the first rows. With `x = [0; t]`, `−x[..nb]`
/// is `A_ba A_aa⁻¹ t`.
pub fn solve_trailing(U: &DMatrix<f64>, inv_diag: &DVector<f64>, x: &mut DVector<f64>, nb: usize) {
    let n = U.nrows();
    assert!(U.ncols() == n && x.len() == n && inv_diag.len() == n && nb <= n, "LTL solve of another size");
    back_substitute(U.as_slice(), inv_diag.as_slice(), x.as_mut_slice(), nb);
}

/// One step of [`back_substitute`]: `y_k = b_k / U_kk`, `b[..k] −= U[..k, k] y_k`
/// (`col` = column k of U from row 0, at least k long).
#[inline(never)]
fn substitute_step(col: &[f64], k: usize, inv: f64, b: &mut [f64]) {
    let yk = b[k] * inv;
    b[k] = yk;
    for (x, &y) in b[..k].iter_mut().zip(&col[..k]) {
        *x -= y * yk;
    }
}

/// [`factor_trailing`] and then [`solve_trailing`] of `x`, with each row's
/// step of the solve made as soon as its column is factored (the same
/// values; the solve's chain of steps overlaps the factorisation's).
pub fn factor_solve_trailing(
    U: &mut DMatrix<f64>,
    inv_diag: &mut DVector<f64>,
    nb: usize,
    x: &mut DVector<f64>,
) -> Result<(), usize> {
    let n = U.nrows();
    assert!(U.ncols() == n && inv_diag.len() == n && x.len() == n && nb <= n, "LTL factor of another size");
    factor_rows(U.as_mut_slice(), n, nb, inv_diag.as_mut_slice(), Some(x.as_mut_slice())).map_err(|k| k - nb)
}

/// [`solve_trailing`] on the slices (function arguments do not alias, so
/// the loops vectorise without run-time overlap checks).
#[inline(never)]
fn back_substitute(u: &[f64], inv: &[f64], b: &mut [f64], nb: usize) {
    let n = b.len();
    for k in (nb..n).rev() {
        let yk = b[k] * inv[k];
        b[k] = yk;
        for (x, &y) in b[..k].iter_mut().zip(&u[k * n..k * n + k]) {
            *x -= y * yk;
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// No parent (a root), in the tests' parent arrays.
    pub(crate) const NONE: usize = usize::MAX;

    /// Justin's shape: a chain of `c` rows (base coordinates and torso) and
    /// two arms of 7 on its last row.
    pub(crate) fn justin_parents(c: usize) -> Vec<usize> {
        let mut parent: Vec<usize> = (0..c).map(|i| if i == 0 { NONE } else { i - 1 }).collect();
        for arm in 0..2 {
            for k in 0..7 {
                parent.push(if k == 0 { c - 1 } else { c + 7 * arm + k - 1 });
            }
        }
        parent
    }

    /// A random SPD matrix with the sparsity of the tree `parent`:
    /// `Σ_k J_kᵀ J_k` over "bodies" k, J_k non-zero on k and its ancestors
    /// (also `ltl_tree`'s tests).
    pub(crate) fn tree_spd(parent: &[usize], rand: &mut impl FnMut() -> f64) -> DMatrix<f64> {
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
        let mut rand = crate::test_rand::uniform(5);
        // Justin's actuated joints: a torso chain of 3 and two arms of 7 on it;
        // a chain (dense); a star.
        let justin = justin_parents(3);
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

    /// The trailing factor gives `A_ba A_aa⁻¹ t` (against nalgebra's
    /// Cholesky of A_aa), its U_aa is bitwise the factor of A_aa alone, and
    /// a non-positive-definite A_aa fails at its pivot (A_aa's index).
    #[test]
    fn trailing_factor_couples_into_the_first_rows() {
        let mut rand = crate::test_rand::uniform(7);
        // Justin's independent coordinates: two base rows on top of a torso
        // chain of 3 and two arms of 7; a chain; and nb = 0, 1, 3.
        let justin = justin_parents(5);
        let chain: Vec<usize> = (0..7).map(|i| if i == 0 { NONE } else { i - 1 }).collect();
        for (parent, nb) in [(justin, 2), (chain.clone(), 0), (chain.clone(), 1), (chain, 3)] {
            let n = parent.len();
            let na = n - nb;
            let A = tree_spd(&parent, &mut rand);
            let t = DVector::from_fn(na, |_, _| rand());
            let (mut U, mut inv) = (A.clone(), DVector::zeros(n));
            factor_trailing(&mut U, &mut inv, nb).unwrap();
            let mut x = DVector::zeros(n);
            x.rows_mut(nb, na).copy_from(&t);
            solve_trailing(&U, &inv, &mut x, nb);
            // The fused factor and solve: the same bits.
            let (mut U2, mut inv2, mut x2) = (A.clone(), DVector::zeros(n), DVector::zeros(n));
            x2.rows_mut(nb, na).copy_from(&t);
            factor_solve_trailing(&mut U2, &mut inv2, nb, &mut x2).unwrap();
            assert_eq!(
                x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                x2.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
            );
            let A_aa = A.view((nb, nb), (na, na)).clone_owned();
            let w = A_aa.clone().cholesky().unwrap().solve(&t);
            let coupled = A.view((0, nb), (nb, na)) * &w;
            let got = -x.rows(0, nb);
            assert!((&got - &coupled).amax() <= 1e-12 * coupled.amax().max(1.0), "{got} vs {coupled}");
            let (mut U_aa, mut inv_aa) = (DMatrix::zeros(na, na), DVector::zeros(na));
            factor(&A_aa, &mut U_aa, &mut inv_aa).unwrap();
            for j in 0..na {
                for i in 0..=j {
                    assert_eq!(U[(nb + i, nb + j)].to_bits(), U_aa[(i, j)].to_bits(), "U_aa ({i}, {j})");
                }
                assert_eq!(inv[nb + j].to_bits(), inv_aa[j].to_bits());
            }
        }
        // A_aa not positive definite: its pivot, in A_aa's numbering; the first rows are not factored.
        let mut A = DMatrix::identity(4, 4);
        A[(2, 2)] = -1.0;
        A[(0, 0)] = -1.0;
        let mut inv = DVector::zeros(4);
        assert_eq!(factor_trailing(&mut A.clone(), &mut inv, 1), Err(1));
        A[(2, 2)] = 1.0;
        assert_eq!(factor_trailing(&mut A, &mut inv, 1), Ok(()));
    }
}
