//! Configuration-dependent damping by double diagonalisation
//! (Albu-Schäffer, Ott, Frese & Hirzinger 2003; Ott 2008, §3.3), as in
//! Justin's impedance controller, recomputed every tick without allocation.
//!
//! Given the actuated inertia block M = H_aa(q) (symmetric positive definite)
//! and the diagonal stiffness Kp ⪰ 0, find a non-singular Q with
//!
//! ```text
//! M = Qᵀ Q,   Kp = Qᵀ Ω² Q   (Ω² diagonal)
//! ```
//!
//! and set `Kd = 2ζ Qᵀ Ω Q`. In modal coordinates x = Q e the linearised
//! closed loop `M ë + Kd ė + Kp e = 0` becomes n decoupled
//! `ẍᵢ + 2ζ ωᵢ ẋᵢ + ωᵢ² xᵢ = 0`: every mode has damping ratio ζ.
//!
//! **Construction.** `Kd/2ζ` is M's and Kp's matrix geometric mean,
//! `M # Kp = L (L⁻¹ Kp L⁻ᵀ)^{1/2} Lᵀ` for any `M = L Lᵀ`. The geometric mean
//! is symmetric in its arguments, so with all kp > 0 (every scenario)
//! `M # Kp = P (P⁻¹ M P⁻¹)^{1/2} P`, `P = diag(√kp)`: a diagonal scaling
//! instead of triangular solves and products. With `C = P⁻¹ M P⁻¹ = W Λ Wᵀ`,
//! `Kd = 2ζ Y Yᵀ`, `Y = P W Λ^{1/4}`, and ωᵢ² = 1/λᵢ (the stiffness form).
//! A joint with kp = 0 takes the factor form: Cholesky `M = L Lᵀ`,
//! `B = L⁻¹ Kp L⁻ᵀ = W Ω² Wᵀ`, `Y = L W Ω^{1/2}` (the form used before).
//! Either way Q = Λ^{-1/2}Wᵀ P resp. Wᵀ Lᵀ, and Kd is symmetric positive
//! semi-definite by construction. M's Cholesky factor is computed in both
//! forms: the caller reuses it.
//!
//! **The eigen-solver.** C (or B) is decomposed by Householder
//! tridiagonalisation and implicit QL ([`super::eigen::SymmetricEigenQl`]),
//! about 5n³ flops every tick, cold or warm alike. The warm-started Jacobi
//! used before needed two or three sweeps even along a smooth 3 kHz path
//! (6n³ flops each, plus the 2n³ of turning the previous eigenvectors into
//! a start), so it cost more warm than QL costs cold, and eight sweeps after
//! a reset. QL's cost is mostly latency: each sweep is a recurrence of
//! dependent square roots and divisions (about 250 of them on Justin).
//!
//! **Precision budget.** QL's eigenvalues carry an absolute error of a few
//! ε‖C‖ and its eigenvectors are orthonormal to a few ε, so Kd is exact to
//! a few ε‖Kd‖ and a mode's damping ratio ζᵢ to about ε·κ relative
//! (κ = ω²_max/ω²_min, about 10⁴ on Justin): far inside the 1e-9 the tests
//! ask for (measured 3e-13). Jacobi's better relative accuracy for the tiny
//! eigenvalues of graded matrices is not needed: the spread here is the
//! spread of the squared modal frequencies, not 10¹⁵.
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector};

use super::dense;
use super::eigen::SymmetricEigenQl;
use crate::cholesky;

/// Workspace of the double diagonalisation for an n × n inertia block.
#[derive(Clone, Debug)]
pub struct DoubleDiagonalization {
    /// Cholesky factor of the last M (lower triangle), reusable by the caller.
    pub L: DMatrix<f64>,
    /// Modal frequencies squared, ωᵢ² (unsorted).
    pub omega_sq: DVector<f64>,
    /// QL iterations of the last call (about 1.8 per mode on Justin).
    pub iterations: usize,
    /// Whether the last QL iteration converged (always observed so; if not,
    /// Kd is still symmetric positive semi-definite, from a near-diagonal
    /// similarity).
    pub converged: bool,
    B: DMatrix<f64>,
    Y: DMatrix<f64>,
    /// √kp.
    p: DVector<f64>,
    eig: SymmetricEigenQl,
}

impl DoubleDiagonalization {
    pub fn new(n: usize) -> DoubleDiagonalization {
        DoubleDiagonalization {
            L: DMatrix::zeros(n, n),
            omega_sq: DVector::zeros(n),
            iterations: 0,
            converged: true,
            B: DMatrix::zeros(n, n),
            Y: DMatrix::zeros(n, n),
            p: DVector::zeros(n),
            eig: SymmetricEigenQl::new(n),
        }
    }

    /// Nothing to forget: the decomposition keeps no state between calls
    /// (kept so that a controller reset need not know which method runs).
    pub fn reset(&mut self) {}

    /// `Kd = 2ζ Qᵀ Ω Q` for inertia `M` and stiffness `diag(kp)`.
    /// Errors with the Cholesky pivot when M is not positive definite.
    pub fn compute(
        &mut self,
        M: &DMatrix<f64>,
        kp: &DVector<f64>,
        zeta: f64,
        Kd: &mut DMatrix<f64>,
    ) -> Result<(), usize> {
        let n = M.nrows();
        cholesky::factor(M, &mut self.L)?;
        if kp.iter().all(|&k| k > 0.0) {
            self.stiffness_form(M, kp)
        } else {
            self.factor_form(kp)
        }
        dense::mul_aat(2.0 * zeta, self.Y.as_slice(), Kd.as_mut_slice(), n);
        Ok(())
    }

    /// `Y = P W Λ^{1/4}` from the eigen-decomposition `W Λ Wᵀ` of
    /// `C = P⁻¹ M P⁻¹`, `P = diag(√kp)` (all kp > 0): the geometric mean is
    /// symmetric in its arguments, `M # Kp = Kp # M = P C^{1/2} P`, so no
    /// triangular solves or products are needed. ωᵢ² = 1/λᵢ.
    fn stiffness_form(&mut self, M: &DMatrix<f64>, kp: &DVector<f64>) {
        let n = M.nrows();
        for (p, &k) in self.p.iter_mut().zip(kp.iter()) {
            *p = k.sqrt();
        }
        let (m, c, p) = (M.as_slice(), self.B.as_mut_slice(), self.p.as_slice());
        for j in 0..n {
            for i in j..n {
                c[i + j * n] = m[i + j * n] / (p[i] * p[j]);
            }
        }
        self.decompose();
        let (w, y, p) = (self.eig.vectors.as_slice(), self.Y.as_mut_slice(), self.p.as_slice());
        for k in 0..n {
            let lambda = self.eig.values[k].max(f64::MIN_POSITIVE);
            self.omega_sq[k] = 1.0 / lambda;
            let f = lambda.sqrt().sqrt();
            for ((y, &w), &p) in y[k * n..(k + 1) * n].iter_mut().zip(&w[k * n..(k + 1) * n]).zip(p) {
                *y = p * w * f;
            }
        }
    }

    /// `Y = L W Ω^{1/2}` from the eigen-decomposition `W Ω² Wᵀ` of
    /// `B = L⁻¹ Kp L⁻ᵀ` (any kp ⪰ 0: a joint without stiffness has a
    /// zero-frequency mode and no damping).
    fn factor_form(&mut self, kp: &DVector<f64>) {
        let n = self.L.nrows();
        inverse_factor_times_sqrt_kp(self.L.as_slice(), kp, self.Y.as_mut_slice(), n);
        lower_times_transpose(self.Y.as_slice(), self.B.as_mut_slice(), n);
        self.decompose();
        let y = self.Y.as_mut_slice();
        lower_times(self.L.as_slice(), self.eig.vectors.as_slice(), y, n);
        for j in 0..n {
            let w2 = self.eig.values[j].max(0.0);
            self.omega_sq[j] = w2;
            let f = w2.sqrt().sqrt();
            for x in dense::col_mut(y, n, j) {
                *x *= f;
            }
        }
    }

    /// Eigen-decomposition of `self.B` (lower triangle).
    fn decompose(&mut self) {
        let r = self.eig.compute(&mut self.B);
        self.converged = r.is_ok();
        self.iterations = self.eig.iterations;
    }
}

/// `y = L⁻¹ diag(√kp)` (lower triangular): column-oriented forward substitution.
fn inverse_factor_times_sqrt_kp(L: &[f64], kp: &DVector<f64>, y: &mut [f64], n: usize) {
    y.fill(0.0);
    for j in 0..n {
        let yj = dense::col_mut(y, n, j);
        yj[j] = kp[j].max(0.0).sqrt();
        for k in j..n {
            let yk = yj[k] / L[k + k * n];
            yj[k] = yk;
            if yk != 0.0 {
                dense::axpy(-yk, &dense::col(L, n, k)[k + 1..], &mut yj[k + 1..]);
            }
        }
    }
}

/// The lower triangle of `b = y yᵀ` for a lower-triangular y (the upper
/// triangle of b is not written: the eigen-solver reads the lower one).
fn lower_times_transpose(y: &[f64], b: &mut [f64], n: usize) {
    for j in 0..n {
        let bj = &mut dense::col_mut(b, n, j)[j..];
        bj.fill(0.0);
        // b[j.., j] = Σ_{k ≤ j} y[j, k] y[j.., k]
        for k in 0..=j {
            let yjk = y[j + k * n];
            if yjk != 0.0 {
                dense::axpy(yjk, &dense::col(y, n, k)[j..], bj);
            }
        }
    }
}

/// `c = L a` for a lower-triangular L and a full a (n × n).
fn lower_times(L: &[f64], a: &[f64], c: &mut [f64], n: usize) {
    for j in 0..n {
        let cj = dense::col_mut(c, n, j);
        cj.fill(0.0);
        for k in 0..n {
            let akj = a[k + j * n];
            if akj != 0.0 {
                dense::axpy(akj, &dense::col(L, n, k)[k..], &mut cj[k..]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The stiffness form and the factor form are two constructions of the
    /// same Kd: they agree on a random positive definite M.
    #[test]
    fn the_two_forms_agree() {
        let n = 9;
        let X = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 11) as f64 / 11.0 - 0.4);
        let M = &X * X.transpose() + DMatrix::identity(n, n) * 0.05;
        let kp = DVector::from_fn(n, |i, _| 10.0 + 90.0 * (i % 4) as f64);
        let (mut a, mut b) = (DoubleDiagonalization::new(n), DoubleDiagonalization::new(n));
        let (mut Kd_a, mut Kd_b) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
        a.compute(&M, &kp, 0.7, &mut Kd_a).unwrap();
        cholesky::factor(&M, &mut b.L).unwrap();
        b.factor_form(&kp);
        dense::mul_aat(1.4, b.Y.as_slice(), Kd_b.as_mut_slice(), n);
        let err = (&Kd_a - &Kd_b).amax() / Kd_b.amax();
        let mut w_a: Vec<f64> = a.omega_sq.iter().copied().collect();
        let mut w_b: Vec<f64> = b.omega_sq.iter().copied().collect();
        w_a.sort_by(f64::total_cmp);
        w_b.sort_by(f64::total_cmp);
        let err_w = w_a.iter().zip(&w_b).map(|(x, y)| (x - y).abs() / y).fold(0.0, f64::max);
        println!("stiffness vs factor form: Kd {err:.1e}, omega^2 {err_w:.1e} (relative)");
        // Measured 4.9e-15 and 2.4e-14: bounds 20-40× above.
        assert!(err < 1e-13 && err_w < 1e-12, "{err:e} {err_w:e}");
    }
}
