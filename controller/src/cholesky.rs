//! In-place dense Cholesky factorisation and solve, allocation-free.
//!
//! Column-oriented: every inner loop runs down a contiguous column of the
//! column-major L, so it vectorises and needs no bounds checks. Each entry
//! still sums its terms over k in ascending order, exactly as the textbook
//! row-by-row form with `(i, j)` indexing does, so the results are that
//! form's, bit for bit (tested against it, and against nalgebra's
//! Cholesky). (An up-looking form with contiguous dot products, tried too,
//! costs more: its sums are serial.)
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector};

/// Factor the symmetric matrix `A` into `L` (lower triangle, `A = L Lᵀ`).
/// Returns the index of the first non-positive pivot on failure.
/// Always inlined (as is [`factor_in_place`]), so that a caller compiled
/// for AVX (the double diagonalisation's) gets four lanes: the same bits,
/// every lane its own entry.
#[inline(always)]
pub fn factor(A: &DMatrix<f64>, L: &mut DMatrix<f64>) -> Result<(), usize> {
    let n = A.nrows();
    assert!(A.ncols() == n && L.shape() == (n, n), "Cholesky factor of another size");
    L.as_mut_slice().copy_from_slice(A.as_slice());
    factor_in_place(L)
}

/// [`factor`] of the symmetric matrix already in `L` (only its lower
/// triangle is read), for a caller that gathered A into `L` itself.
/// Two columns at a time: one pass over the finished columns serves both.
#[inline(always)]
pub fn factor_in_place(L: &mut DMatrix<f64>) -> Result<(), usize> {
    let n = L.nrows();
    assert!(L.ncols() == n, "Cholesky factor of a non-square matrix");
    let l = L.as_mut_slice();
    let mut j = 0;
    while j < n {
        let (done, rest) = l.split_at_mut(j * n);
        let (cj, right) = rest.split_at_mut(n);
        let next: &mut [f64] = if j + 1 < n { &mut right[j + 1..n] } else { &mut [] };
        subtract_finished(done, n, j, &mut cj[j..], next);
        finish_column(cj, j)?;
        if j + 1 < n {
            // Column j + 1's last term, k = j.
            let cj1 = &mut right[..n];
            let l_j1 = cj[j + 1];
            for (x, &y) in cj1[j + 1..].iter_mut().zip(&cj[j + 1..]) {
                *x -= y * l_j1;
            }
            finish_column(cj1, j + 1)?;
        }
        j += 2;
    }
    Ok(())
}

/// `x = A[j.., j] − Σ_{k<j} L[j.., k] L[j, k]` and `y = A[j+1.., j+1] −
/// Σ_{k<j} L[j+1.., k] L[j+1, k]` in place (y empty for the last column),
/// from the finished columns k < j in `done`: four at a time (one load and
/// store of x and y per four terms), each entry still subtracting its
/// terms in ascending k.
#[inline(always)]
fn subtract_finished(done: &[f64], n: usize, j: usize, x: &mut [f64], y: &mut [f64]) {
    let len = n - j;
    let below = |k: usize| &done[k * n + j..][..len];
    let row_j1 = |c: &[f64]| c.get(1).copied().unwrap_or(0.0);
    let mut k = 0;
    while k + 4 <= j {
        let (c0, c1, c2, c3) = (below(k), below(k + 1), below(k + 2), below(k + 3));
        let (l0, l1, l2, l3) = (c0[0], c1[0], c2[0], c3[0]);
        let (m0, m1, m2, m3) = (row_j1(c0), row_j1(c1), row_j1(c2), row_j1(c3));
        x[0] = x[0] - l0 * l0 - l1 * l1 - l2 * l2 - l3 * l3;
        let rows = x[1..].iter_mut().zip(y.iter_mut()).zip(&c0[1..]).zip(&c1[1..]).zip(&c2[1..]).zip(&c3[1..]);
        for (((((x, y), &y0), &y1), &y2), &y3) in rows {
            *x = *x - y0 * l0 - y1 * l1 - y2 * l2 - y3 * l3;
            *y = *y - y0 * m0 - y1 * m1 - y2 * m2 - y3 * m3;
        }
        k += 4;
    }
    for k in k..j {
        let c = below(k);
        let (ljk, mjk) = (c[0], row_j1(c));
        x[0] -= ljk * ljk;
        for ((x, y), &v) in x[1..].iter_mut().zip(y.iter_mut()).zip(&c[1..]) {
            *x -= v * ljk;
            *y -= v * mjk;
        }
    }
}

/// Column j of L from its updated entries: the pivot's square root, the
/// rows below divided by it, zeros above. Errors with j on a pivot that is
/// not positive (or not finite).
#[inline(always)]
fn finish_column(col: &mut [f64], j: usize) -> Result<(), usize> {
    let d = col[j];
    // Positive and finite, in two compares (both false for NaN).
    if !(d > 0.0 && d < f64::INFINITY) {
        return Err(j);
    }
    let d = d.sqrt();
    col[j] = d;
    for x in &mut col[j + 1..] {
        *x /= d;
    }
    col[..j].fill(0.0);
    Ok(())
}

/// Solve `L Lᵀ x = b` in place (`b` becomes `x`).
pub fn solve(L: &DMatrix<f64>, b: &mut DVector<f64>) {
    let n = L.nrows();
    let (l, b) = (L.as_slice(), b.as_mut_slice());
    // L y = b: once y_k is known, b[k+1..] −= L[k+1.., k] y_k.
    for k in 0..n {
        let col = &l[k * n + k..(k + 1) * n];
        let yk = b[k] / col[0];
        b[k] = yk;
        for (x, &y) in b[k + 1..].iter_mut().zip(&col[1..]) {
            *x -= y * yk;
        }
    }
    // Lᵀ x = y: x_i = (y_i − L[i+1.., i] · x[i+1..]) / L[i, i].
    for i in (0..n).rev() {
        let col = &l[i * n + i..(i + 1) * n];
        let mut s = b[i];
        for (&y, &x) in col[1..].iter().zip(&b[i + 1..]) {
            s -= y * x;
        }
        b[i] = s / col[0];
    }
}

/// `out[j] = a_jᵀ M⁻¹ t` for `M = L Lᵀ` and the columns `a_j` (each n
/// long, stored one after the other in `w[..n m]` on entry) as
/// `(L⁻¹ a_j) · (L⁻¹ t)`: one forward pass for all of them and t together
/// (their chains side by side; the reciprocals of the pivots off the
/// chains), then m dot products, instead of a full solve of t (forward and
/// back, each step waiting for the one before) and a product. `w` is
/// n (m + 1) long: the a_j, then t (put there by this call); it is
/// overwritten with their forward solutions.
pub fn forms_through_inverse(L: &DMatrix<f64>, t: &[f64], w: &mut [f64], out: &mut [f64]) {
    let n = L.nrows();
    let m = out.len();
    assert!(L.ncols() == n && t.len() == n && w.len() == n * (m + 1), "Cholesky forms of another size");
    let l = L.as_slice();
    w[n * m..].copy_from_slice(t);
    for k in 0..n {
        let col = &l[k * n + k..(k + 1) * n];
        let inv = 1.0 / col[0];
        for rhs in w.chunks_exact_mut(n) {
            let yk = rhs[k] * inv;
            rhs[k] = yk;
            for (x, &y) in rhs[k + 1..].iter_mut().zip(&col[1..]) {
                *x -= y * yk;
            }
        }
    }
    let (a, t) = w.split_at(n * m);
    for (o, aj) in out.iter_mut().zip(a.chunks_exact(n)) {
        *o = crate::control::dense::dot(aj, t);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The textbook row-by-row forms (what this file computed before).
    fn factor_rows(A: &DMatrix<f64>, L: &mut DMatrix<f64>) -> Result<(), usize> {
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

    fn solve_rows(L: &DMatrix<f64>, b: &mut DVector<f64>) {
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

    /// Bitwise the row forms, and within rounding of nalgebra's Cholesky
    /// (an independent implementation), on random SPD matrices of 1..24.
    #[test]
    fn column_forms_are_the_row_forms_bit_for_bit_and_match_nalgebra() {
        let mut rand = crate::test_rand::uniform(11);
        let mut worst = 0.0_f64;
        for n in [1, 2, 3, 5, 8, 17, 19, 24] {
            let X = DMatrix::from_fn(n, n, |_, _| rand());
            let A = &X * X.transpose() + DMatrix::identity(n, n) * 0.1;
            let b0 = DVector::from_fn(n, |_, _| rand());
            let (mut L, mut L_rows) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
            factor(&A, &mut L).unwrap();
            factor_rows(&A, &mut L_rows).unwrap();
            assert!(L.iter().zip(L_rows.iter()).all(|(a, b)| a.to_bits() == b.to_bits()), "factor, n = {n}");
            let (mut x, mut x_rows) = (b0.clone(), b0.clone());
            solve(&L, &mut x);
            solve_rows(&L, &mut x_rows);
            assert!(x.iter().zip(x_rows.iter()).all(|(a, b)| a.to_bits() == b.to_bits()), "solve, n = {n}");
            let reference = A.clone().cholesky().unwrap();
            worst = worst.max((&L - reference.l()).amax() / A.amax());
            worst = worst.max((&x - reference.solve(&b0)).amax() / x.amax());
        }
        // Measured ~1e-15 relative (κ(A) ≤ ~1e3 here): bound about 100× above.
        assert!(worst < 1e-13, "{worst:e}");
        // A matrix that is not positive definite fails at the same pivot.
        let mut A = DMatrix::identity(4, 4);
        A[(2, 2)] = -1.0;
        let mut L = DMatrix::zeros(4, 4);
        assert_eq!(factor(&A, &mut L), Err(2));
        assert_eq!(factor_rows(&A, &mut L), Err(2));
    }

    /// [`forms_through_inverse`] against aᵀ M⁻¹ t through [`solve`], on a
    /// random positive definite M (17 × 17, two forms): equal to rounding.
    #[test]
    fn forms_through_the_inverse_equal_a_solve() {
        let n = 17;
        let X = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 11) as f64 / 11.0 - 0.4);
        let M = &X * X.transpose() + DMatrix::identity(n, n) * 0.5;
        let mut L = DMatrix::zeros(n, n);
        factor(&M, &mut L).unwrap();
        let a: Vec<f64> = (0..2 * n).map(|i| (0.37 * i as f64).cos()).collect();
        let t: Vec<f64> = (0..n).map(|i| (1.1 * i as f64 + 0.3).sin()).collect();
        let mut x = DVector::from_column_slice(&t);
        solve(&L, &mut x);
        let mut w = a.clone();
        w.extend(std::iter::repeat_n(0.0, n));
        let mut out = [0.0; 2];
        forms_through_inverse(&L, &t, &mut w, &mut out);
        for (j, &o) in out.iter().enumerate() {
            let expected: f64 = a[j * n..(j + 1) * n].iter().zip(x.iter()).map(|(a, x)| a * x).sum();
            let scale: f64 = a[j * n..(j + 1) * n].iter().zip(x.iter()).map(|(a, x)| (a * x).abs()).sum();
            println!("form {j}: {:.1e} of the terms' sum", (o - expected).abs() / scale);
            // Measured 1.5e-17 and 3.0e-17 of the terms' sum.
            assert!((o - expected).abs() <= 1e-14 * scale, "form {j}: {o} vs {expected}");
        }
    }
}
