//! Symmetric eigen-decompositions, in place and allocation-free (nalgebra's
//! `SymmetricEigen` allocates for dynamic sizes). Two methods, for two jobs:
//!
//! - [`jacobi`]: cyclic Jacobi rotations. Accurate to the last bits for the
//!   small eigenvalues of graded matrices, and it warm-starts (`A ← Vᵀ A V`
//!   with the previous eigenvectors is already almost diagonal). Its cost is
//!   about 6n³ flops per sweep, two or three sweeps warm, eight cold: right
//!   for the 2 × 2 Gram matrix of H_bc ([`super::pinv`]), too slow for a
//!   17 × 17 matrix every tick.
//! - [`SymmetricEigenQl`]: Householder tridiagonalisation, the orthogonal
//!   factor formed explicitly, then implicit-shift QL on the tridiagonal
//!   with the rotations applied to it (EISPACK's `tred2`/`tql2`, in
//!   LAPACK's `dsytd2`/`dorg2r` column-oriented form so every inner loop
//!   runs down a contiguous column). About 4/3 n³ for the reduction and Q,
//!   plus ~3n³ for the rotations, the same cold or warm: no warm state, so
//!   a tick's cost does not depend on how far the robot moved. The
//!   eigenvalues carry an absolute error of a few ε‖A‖ (relative error ε·κ
//!   for the smallest), the eigenvectors are orthonormal to a few ε; that is
//!   the budget [`super::gains`] works with.
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector};

use super::dense::{self, rotate_columns};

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
///
/// A cold 2 × 2 (the Gram matrix of Justin's H_bc, every tick) takes
/// `jacobi2`: the same operations on the entries that matter, without the
/// loops.
pub fn jacobi(A: &mut DMatrix<f64>, V: &mut DMatrix<f64>, scratch: &mut DMatrix<f64>, warm: bool) -> Option<usize> {
    if A.nrows() == 2 && !warm {
        debug_assert!(A.ncols() == 2 && V.nrows() == 2 && V.ncols() == 2);
        return Some(jacobi2(A.as_mut_slice(), V.as_mut_slice()));
    }
    jacobi_loops(A, V, scratch, warm)
}

/// [`jacobi`] cold on a 2 × 2 (column-major `a`, `v`): at most one rotation,
/// with the general loops' operations and bits (V's columns rotated from
/// the identity; A's rotated columns are overwritten there, so they are not
/// computed here). Returns the sweeps the loops count: 0 without a rotation,
/// 1 with one.
fn jacobi2(a: &mut [f64], v: &mut [f64]) -> usize {
    v.copy_from_slice(&[1.0, 0.0, 0.0, 1.0]);
    let mut scale = 0.0_f64.max(a[0].abs()).max(a[3].abs());
    if scale == 0.0 {
        scale = a.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        if scale == 0.0 {
            return 0;
        }
    }
    let tol = 1e-15 * scale;
    let apq = a[2];
    if apq.abs() <= tol {
        return 0;
    }
    let (app, aqq) = (a[0], a[3]);
    let theta = (aqq - app) / (2.0 * apq);
    let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
    let c = 1.0 / (t * t + 1.0).sqrt();
    let s = t * c;
    a[0] = app - t * apq;
    a[3] = aqq + t * apq;
    a[1] = 0.0;
    a[2] = 0.0;
    // The identity's columns (p, q) rotated row by row, as
    // `rotate_columns` does them.
    let (row0_p, row0_q) = dense::rotate(c, s, 1.0, 0.0);
    let (row1_p, row1_q) = dense::rotate(c, s, 0.0, 1.0);
    v.copy_from_slice(&[row0_p, row1_p, row0_q, row1_q]);
    1
}

/// [`jacobi`] by its loops (any n, cold or warm).
fn jacobi_loops(A: &mut DMatrix<f64>, V: &mut DMatrix<f64>, scratch: &mut DMatrix<f64>, warm: bool) -> Option<usize> {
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

/// QL iterations allowed per eigenvalue before giving up (LAPACK's `dsteqr`
/// allows 30; two or three are typical).
pub const MAX_QL_ITERATIONS: usize = 30;

/// The QL iteration did not converge (not observed; the result is then an
/// orthogonal similarity that is not quite diagonal).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("the QL iteration did not converge for eigenvalue {index}")]
pub struct NotConverged {
    pub index: usize,
}

/// Workspace and result of a symmetric eigen-decomposition by Householder
/// tridiagonalisation and implicit QL: `A = V diag(values) Vᵀ`.
#[derive(Clone, Debug)]
pub struct SymmetricEigenQl {
    /// Eigenvalues, unsorted.
    pub values: DVector<f64>,
    /// Orthonormal eigenvectors, column k for `values[k]`.
    pub vectors: DMatrix<f64>,
    /// QL iterations of the last decomposition (all eigenvalues).
    pub iterations: usize,
    /// Subdiagonal of the tridiagonal matrix, Householder scalars, a vector.
    e: DVector<f64>,
    tau: DVector<f64>,
    w: DVector<f64>,
}

impl SymmetricEigenQl {
    pub fn new(n: usize) -> SymmetricEigenQl {
        SymmetricEigenQl {
            values: DVector::zeros(n),
            vectors: DMatrix::identity(n, n),
            iterations: 0,
            e: DVector::zeros(n),
            tau: DVector::zeros(n),
            w: DVector::zeros(n),
        }
    }

    /// Decompose the symmetric matrix given by the lower triangle of `A`
    /// (the upper triangle is not read; `A` is overwritten).
    pub fn compute(&mut self, A: &mut DMatrix<f64>) -> Result<(), NotConverged> {
        let n = A.nrows();
        assert!(A.ncols() == n && self.values.len() == n, "SymmetricEigenQl built for {}, A is {n}", self.values.len());
        let (d, e) = (self.values.as_mut_slice(), self.e.as_mut_slice());
        tridiagonalize(A.as_mut_slice(), n, d, e, self.tau.as_mut_slice(), self.w.as_mut_slice());
        form_q(A.as_slice(), n, self.tau.as_slice(), self.vectors.as_mut_slice());
        let r = implicit_ql(d, e, self.vectors.as_mut_slice(), n);
        self.iterations = match r {
            Ok(it) => it,
            Err(_) => MAX_QL_ITERATIONS * n,
        };
        r.map(|_| ()).map_err(|index| NotConverged { index })
    }
}

/// Householder reduction of the symmetric `a` (lower triangle, n × n,
/// column-major) to tridiagonal `T = Qᵀ A Q` (LAPACK `dsytd2`, lower):
/// diagonal into `d`, subdiagonal into `e` (`e[k] = T[k+1, k]`, `e[n-1] = 0`),
/// reflector k stored below the subdiagonal of column k with scalar `tau[k]`
/// (`H_k = I − τ v vᵀ`, `v = [0..; 1; a[k+2.., k]]`). `w`: scratch.
fn tridiagonalize(a: &mut [f64], n: usize, d: &mut [f64], e: &mut [f64], tau: &mut [f64], w: &mut [f64]) {
    e.fill(0.0);
    tau.fill(0.0);
    for k in 0..n.saturating_sub(2) {
        let (left, right) = a.split_at_mut((k + 1) * n);
        // x = a[k+1.., k] becomes v (v[0] = 1 implicitly, stored as β after).
        d[k] = left[k * n + k];
        let x = &mut left[k * n + k + 1..];
        let (beta, t) = householder(x);
        e[k] = beta;
        tau[k] = t;
        if t == 0.0 {
            continue;
        }
        x[0] = 1.0;
        // The trailing block A22 = a[k+1.., k+1..]: p = τ A22 v, then
        // w = p − ½ τ (pᵀ v) v, A22 −= v wᵀ + w vᵀ (lower triangle).
        let m = n - k - 1;
        let w = &mut w[..m];
        symv_lower(right, n, k + 1, x, w);
        w.iter_mut().for_each(|y| *y *= t);
        let alpha = -0.5 * t * dense::dot(w, x);
        dense::axpy(alpha, x, w);
        syr2_lower(right, n, k + 1, x, w);
        x[0] = beta;
    }
    if n >= 2 {
        d[n - 2] = a[(n - 2) * n + n - 2];
        e[n - 2] = a[(n - 2) * n + n - 1];
    }
    if n >= 1 {
        d[n - 1] = a[n * n - 1];
        e[n - 1] = 0.0;
    }
}

/// The reflector of `x` (LAPACK `dlarfg`): returns (β, τ) with
/// `(I − τ v vᵀ) x = β e₁`, `v = [1; x[1..]]` written into `x[1..]`.
fn householder(x: &mut [f64]) -> (f64, f64) {
    let alpha = x[0];
    let xnorm = dense::dot(&x[1..], &x[1..]).sqrt();
    if xnorm == 0.0 {
        return (alpha, 0.0);
    }
    let beta = -alpha.signum() * pythag(alpha, xnorm);
    let scale = 1.0 / (alpha - beta);
    x[1..].iter_mut().for_each(|v| *v *= scale);
    (beta, (beta - alpha) / beta)
}

/// `y = A22 v` for the block of `a` from row/column `o` on (lower triangle;
/// `right` holds columns o.. of `a`, `v` and `y` are indexed from row o).
/// One pass down each column serves both triangles.
fn symv_lower(right: &[f64], n: usize, o: usize, v: &[f64], y: &mut [f64]) {
    y.fill(0.0);
    for j in 0..v.len() {
        let col = &right[j * n + o + j..(j + 1) * n];
        let vj = v[j];
        let mut acc = col[0] * vj;
        for ((&a, yi), &vi) in col[1..].iter().zip(&mut y[j + 1..]).zip(&v[j + 1..]) {
            *yi += a * vj;
            acc += a * vi;
        }
        y[j] += acc;
    }
}

/// `A22 −= v wᵀ + w vᵀ` (lower triangle), indexing as [`symv_lower`].
fn syr2_lower(right: &mut [f64], n: usize, o: usize, v: &[f64], w: &[f64]) {
    for j in 0..v.len() {
        let col = &mut right[j * n + o + j..(j + 1) * n];
        let (vj, wj) = (v[j], w[j]);
        for ((c, &vi), &wi) in col.iter_mut().zip(&v[j..]).zip(&w[j..]) {
            *c -= vi * wj + wi * vj;
        }
    }
}

/// `Q = H_0 H_1 … H_{n−3}` from the reflectors [`tridiagonalize`] left in
/// `a` (LAPACK `dorg2r` on the trailing block), into the n × n `q`.
fn form_q(a: &[f64], n: usize, tau: &[f64], q: &mut [f64]) {
    q.fill(0.0);
    for i in 0..n {
        q[i + i * n] = 1.0;
    }
    for k in (0..n.saturating_sub(2)).rev() {
        let t = tau[k];
        // v = [1; a[k+2.., k]] on rows k+1..n.
        let v_tail = &a[k * n + k + 2..(k + 1) * n];
        for j in (k + 2)..n {
            let col = &mut q[j * n + k + 1..(j + 1) * n];
            let s = t * (col[0] + dense::dot(v_tail, &col[1..]));
            col[0] -= s;
            dense::axpy(-s, v_tail, &mut col[1..]);
        }
        let col = &mut q[(k + 1) * n + k + 1..(k + 2) * n];
        col[0] = 1.0 - t;
        for (c, &v) in col[1..].iter_mut().zip(v_tail) {
            *c = -t * v;
        }
    }
}

/// Implicit QL with shifts on the symmetric tridiagonal (d, e) (EISPACK
/// `tql2`), applying each rotation to the columns of `v` (n × n): on
/// return `d` holds the eigenvalues and `v ← v Z`. Returns the iteration
/// count, or the index whose eigenvalue did not converge.
fn implicit_ql(d: &mut [f64], e: &mut [f64], v: &mut [f64], n: usize) -> Result<usize, usize> {
    let mut f = 0.0;
    let mut tst1 = 0.0_f64;
    let mut iterations = 0;
    for l in 0..n {
        tst1 = tst1.max(d[l].abs() + e[l].abs());
        let mut iter = 0;
        loop {
            // Smallest m ≥ l with a negligible e[m] (e[n−1] = 0 ends the
            // search), searched again every step as LAPACK's `dsteqr` does:
            // a coupling that became negligible shortens the sweep.
            let mut m = l;
            while m < n - 1 && e[m].abs() > f64::EPSILON * tst1 {
                m += 1;
            }
            if m == l {
                break;
            }
            iter += 1;
            if iter > MAX_QL_ITERATIONS {
                return Err(l);
            }
            f += shift(d, e, l);
            sweep(d, e, v, n, l, m);
        }
        iterations += iter;
        d[l] += f;
        e[l] = 0.0;
    }
    Ok(iterations)
}

/// The shift of one QL step at l: the eigenvalue of the leading 2 × 2 block
/// nearer d[l], subtracted from d[l..] (`tql2`); returns it.
#[inline]
fn shift(d: &mut [f64], e: &[f64], l: usize) -> f64 {
    let g = d[l];
    let p = (d[l + 1] - g) / (2.0 * e[l]);
    let r = if p < 0.0 { -pythag(p, 1.0) } else { pythag(p, 1.0) };
    d[l] = e[l] / (p + r);
    d[l + 1] = e[l] * (p + r);
    let h = g - d[l];
    for x in &mut d[l + 2..] {
        *x -= h;
    }
    h
}

/// One QL sweep from m − 1 down to l with Givens rotations (`tql2`'s inner loop).
#[inline]
fn sweep(d: &mut [f64], e: &mut [f64], v: &mut [f64], n: usize, l: usize, m: usize) {
    let dl1 = d[l + 1];
    let el1 = e[l + 1];
    let mut p = d[m];
    let (mut c, mut c2, mut c3) = (1.0, 1.0, 1.0);
    let (mut s, mut s2) = (0.0, 0.0);
    for i in (l..m).rev() {
        c3 = c2;
        c2 = c;
        s2 = s;
        let g = c * e[i];
        let h = c * p;
        let r = pythag(p, e[i]);
        e[i + 1] = s * r;
        // p ← c d_i − s g, written as (p d_i − e_i g)/r so that the division
        // by r is the chain's only step after the square root (the sweep is
        // a serial recurrence: its latency is the cost).
        let p_next = (p * d[i] - e[i] * g) / r;
        s = e[i] / r;
        c = p / r;
        p = p_next;
        d[i + 1] = h + s * (c * g + s * d[i]);
        rotate_columns(v, n, i, i + 1, c, s);
    }
    let p = -s * s2 * c3 * el1 * e[l] / dl1;
    e[l] = s * p;
    d[l] = c * p;
}

/// `√(a² + b²)` without libm's `hypot` (a call per rotation): the plain form
/// when the squares neither overflow nor underflow, `hypot` otherwise.
#[inline]
fn pythag(a: f64, b: f64) -> f64 {
    let s = a * a + b * b;
    if s.is_normal() && s < 1e300 {
        s.sqrt()
    } else {
        a.hypot(b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cold 2 × 2 path gives the loops' bits (A, V and the sweep count)
    /// on random symmetric matrices and on the edge cases: zero, diagonal,
    /// an off-diagonal at and below the tolerance, equal diagonals with
    /// either sign of the off-diagonal, a huge θ, and non-finite entries.
    #[test]
    fn the_2x2_path_gives_the_loops_bits() {
        let mut rand = crate::test_rand::uniform(21);
        let mut cases: Vec<[f64; 3]> = (0..2000).map(|_| [rand() * 10.0, rand() * 1e-3, rand() * 10.0]).collect();
        cases.extend([
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 3.0],
            [2.0, 3e-15, 3.0],
            [2.0, 2.9e-15, 3.0],
            [1.0, 0.5, 1.0],
            [1.0, -0.5, 1.0],
            [-1.0, 0.25, -4.0],
            [1e200, 1e-180, -1e200],
            [0.0, 1.0, 0.0],
            [f64::NAN, 1.0, 2.0],
            [1.0, f64::NAN, 2.0],
            [f64::INFINITY, 1.0, 2.0],
            [1.0, f64::INFINITY, 2.0],
        ]);
        let bits = |m: &DMatrix<f64>| m.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for [a00, a01, a11] in cases {
            let A0 = DMatrix::from_row_slice(2, 2, &[a00, a01, a01, a11]);
            let (mut A1, mut V1) = (A0.clone(), DMatrix::from_element(2, 2, 7.0));
            let (mut A2, mut V2, mut S) = (A0.clone(), DMatrix::from_element(2, 2, 7.0), DMatrix::zeros(2, 2));
            let fast = jacobi(&mut A1, &mut V1, &mut S, false);
            let loops = jacobi_loops(&mut A2, &mut V2, &mut S, false);
            assert_eq!(fast, loops, "{A0}");
            assert_eq!(bits(&A1), bits(&A2), "A of {A0}");
            assert_eq!(bits(&V1), bits(&V2), "V of {A0}");
        }
    }

    /// max |V D Vᵀ − A| / max |A| and max |VᵀV − I| of a decomposition.
    fn residuals(A: &DMatrix<f64>, eig: &SymmetricEigenQl) -> (f64, f64) {
        let (V, n) = (&eig.vectors, A.nrows());
        let D = DMatrix::from_diagonal(&eig.values);
        let rec = (V * D * V.transpose() - A).amax() / A.amax().max(f64::MIN_POSITIVE);
        let orth = (V.transpose() * V - DMatrix::identity(n, n)).amax();
        (rec, orth)
    }

    fn sorted(v: &DVector<f64>) -> Vec<f64> {
        let mut v: Vec<f64> = v.iter().copied().collect();
        v.sort_by(f64::total_cmp);
        v
    }

    /// Householder + QL against nalgebra's `SymmetricEigen` (an independent
    /// implementation: it allocates, fine in a test) on random, graded,
    /// clustered, diagonal, tiny and zero matrices.
    #[test]
    fn ql_matches_nalgebra_symmetric_eigen() {
        let mut rand = crate::test_rand::uniform(7);
        let mut cases: Vec<DMatrix<f64>> = Vec::new();
        for n in [1, 2, 3, 5, 9, 17, 24] {
            let X = DMatrix::from_fn(n, n, |_, _| rand());
            cases.push(&X + X.transpose());
            // Graded (eigenvalues over 8 decades) and positive definite.
            let G = DMatrix::from_fn(n, n, |i, j| 10f64.powf(-4.0 * (i + j) as f64 / n as f64) * rand());
            cases.push(&G * G.transpose() + DMatrix::identity(n, n) * 1e-8);
            // Clustered: a rank-one perturbation of the identity.
            let u = DVector::from_fn(n, |_, _| rand());
            cases.push(DMatrix::identity(n, n) * 3.0 + &u * u.transpose() * 1e-9);
            cases.push(DMatrix::from_diagonal(&DVector::from_fn(n, |i, _| (i % 3) as f64)));
        }
        cases.push(DMatrix::zeros(4, 4));
        let (mut worst_rec, mut worst_orth, mut worst_val) = (0.0_f64, 0.0_f64, 0.0_f64);
        for A in &cases {
            let n = A.nrows();
            let mut eig = SymmetricEigenQl::new(n);
            // Only the lower triangle is read: spoil the upper one.
            let mut work = A.clone();
            for j in 1..n {
                for i in 0..j {
                    work[(i, j)] = f64::NAN;
                }
            }
            eig.compute(&mut work).expect("converges");
            let (rec, orth) = residuals(A, &eig);
            let reference = sorted(&nalgebra::SymmetricEigen::new(A.clone()).eigenvalues);
            let scale = A.amax().max(f64::MIN_POSITIVE);
            let val =
                sorted(&eig.values).iter().zip(&reference).map(|(a, b)| (a - b).abs() / scale).fold(0.0, f64::max);
            assert!(eig.iterations <= 3 * n.max(1), "{} QL iterations for n = {n}", eig.iterations);
            worst_rec = worst_rec.max(rec);
            worst_orth = worst_orth.max(orth);
            worst_val = worst_val.max(val);
        }
        println!("QL vs nalgebra: reconstruction {worst_rec:.1e}, orthogonality {worst_orth:.1e}, eigenvalues {worst_val:.1e} (relative to max |A|)");
        // Measured 4.7e-15, 2.9e-15, 6.5e-15 (n ≤ 24): bounds about 10× above.
        assert!(worst_rec < 5e-14 && worst_orth < 5e-14 && worst_val < 5e-14);
    }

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
