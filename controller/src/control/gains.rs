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
//! Construction: Cholesky `M = L Lᵀ`; `B = L⁻¹ Kp L⁻ᵀ = W Ω² Wᵀ` (Jacobi,
//! warm-started from the previous tick's W); `Q = Wᵀ Lᵀ`. Then
//! `Kd = 2ζ (L W) Ω (L W)ᵀ = 2ζ Y Yᵀ` with `Y = L W Ω^{1/2}`.
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector};

use super::dense;
use super::eigen::jacobi;
use crate::cholesky;

/// Workspace of the double diagonalisation for an n × n inertia block.
#[derive(Clone, Debug)]
pub struct DoubleDiagonalization {
    /// Cholesky factor of the last M (lower triangle), reusable by the caller.
    pub L: DMatrix<f64>,
    /// Modal frequencies squared, ωᵢ² (eigenvalues of L⁻¹ Kp L⁻ᵀ).
    pub omega_sq: DVector<f64>,
    /// Jacobi sweeps of the last call (0–2 when warm, about 8 when cold).
    pub sweeps: usize,
    B: DMatrix<f64>,
    W: DMatrix<f64>,
    Y: DMatrix<f64>,
    scratch: DMatrix<f64>,
    warm: bool,
}

impl DoubleDiagonalization {
    pub fn new(n: usize) -> DoubleDiagonalization {
        DoubleDiagonalization {
            L: DMatrix::zeros(n, n),
            omega_sq: DVector::zeros(n),
            sweeps: 0,
            B: DMatrix::zeros(n, n),
            W: DMatrix::identity(n, n),
            Y: DMatrix::zeros(n, n),
            scratch: DMatrix::zeros(n, n),
            warm: false,
        }
    }

    /// Forget the warm start (the next call decomposes from scratch).
    pub fn reset(&mut self) {
        self.warm = false;
    }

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
        let L = self.L.as_slice();
        // Y = L⁻¹ diag(√kp): column-oriented forward substitution.
        let y = self.Y.as_mut_slice();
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
        dense::mul_aat(1.0, y, self.B.as_mut_slice(), n);
        match jacobi(&mut self.B, &mut self.W, &mut self.scratch, self.warm) {
            Some(s) => {
                self.sweeps = s;
                self.warm = true;
            }
            None => {
                self.sweeps = super::eigen::MAX_SWEEPS;
                self.warm = false;
            }
        }
        // Y = L W diag(ωᵢ^{1/2}), Kd = 2ζ Y Yᵀ.
        let y = self.Y.as_mut_slice();
        dense::mul(L, self.W.as_slice(), y, n);
        for j in 0..n {
            let w2 = self.B[(j, j)].max(0.0);
            self.omega_sq[j] = w2;
            let f = w2.sqrt().sqrt();
            for x in dense::col_mut(y, n, j) {
                *x *= f;
            }
        }
        dense::mul_aat(2.0 * zeta, y, Kd.as_mut_slice(), n);
        Ok(())
    }
}
