//! The pseudo-inverse of the inertia coupling matrix H_bc (nb × nc, nb ≪ nc),
//! with a damped least-squares fallback, in place.
//!
//! **Method.** With the SVD `H_bc = U Σ Vᵀ`, the Gram matrix is
//! `G = H_bc H_bcᵀ = U Σ² Uᵀ` (nb × nb: 2 × 2 on Justin), and
//!
//! ```text
//! H_bc⁺ = H_bcᵀ G⁺ = H_bcᵀ U diag(1/σᵢ²) Uᵀ          (exact, σᵢ > 0)
//! H_bc⁺_λ = H_bcᵀ (G + λ² I)⁻¹ = H_bcᵀ U diag(1/(σᵢ² + λ²)) Uᵀ   (damped)
//! ```
//!
//! so the SVD reduces to the symmetric eigen-decomposition of the small G
//! ([`super::eigen::jacobi`]), and applying H_bc⁺ to a vector costs two small
//! products; H_bc⁺ is never formed. Squaring halves the usable precision:
//! σᵢ is accurate to about ε·σ_max²/σᵢ, and values below about 1e-7·σ_max
//! read as zero. That is far below any sensible damping threshold.
//!
//! **Damping.** When σ_min < `sigma_threshold` = ε, the damped inverse is
//! used with the variable damping factor λ² = ε² − σ_min² (Chiaverini's
//! choice; continuous at σ_min = ε, and the weakest direction's gain
//! σ/(σ² + λ²) = σ_min/ε² stays below 1/ε). A compensating set that
//! cannot produce some base reaction at all (nc < nb, or a structural
//! zero) has σ_min = 0 and is always damped; it is reported, not inverted.
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector};

use super::eigen::jacobi;

/// H_bc⁺ (or its damped version) for the current H_bc, with its conditioning.
#[derive(Clone, Debug)]
pub struct CouplingInverse {
    /// (G + λ² I)⁺ (nb × nb), exact or damped.
    pub G_inv: DMatrix<f64>,
    /// Singular values of H_bc (nb of them, unsorted; zeros when nc < nb).
    pub sigma: DVector<f64>,
    pub sigma_min: f64,
    pub sigma_max: f64,
    /// σ_max / σ_min (infinite for a singular H_bc).
    pub condition: f64,
    /// The damped least-squares inverse is in use.
    pub damped: bool,
    /// λ² of the damped inverse (0 when exact).
    pub lambda_sq: f64,
    G: DMatrix<f64>,
    U: DMatrix<f64>,
    scratch: DMatrix<f64>,
    tmp: DVector<f64>,
}

impl CouplingInverse {
    pub fn new(nb: usize) -> CouplingInverse {
        CouplingInverse {
            G_inv: DMatrix::zeros(nb, nb),
            sigma: DVector::zeros(nb),
            sigma_min: 0.0,
            sigma_max: 0.0,
            condition: f64::INFINITY,
            damped: false,
            lambda_sq: 0.0,
            G: DMatrix::zeros(nb, nb),
            U: DMatrix::zeros(nb, nb),
            scratch: DMatrix::zeros(nb, nb),
            tmp: DVector::zeros(nb),
        }
    }

    /// Decompose `H_bc` (nb × nc); below `sigma_threshold` switch to damping.
    pub fn update(&mut self, H_bc: &DMatrix<f64>, sigma_threshold: f64) {
        let nb = H_bc.nrows();
        assert!(self.G.nrows() == nb, "CouplingInverse built for nb = {}, H_bc has {nb} rows", self.G.nrows());
        // Column by column of H_bc (contiguous), each sum still over k in order.
        let h = H_bc.as_slice();
        for i in 0..nb {
            for j in 0..=i {
                let mut s = 0.0;
                for col in h.chunks_exact(nb) {
                    s += col[i] * col[j];
                }
                self.G[(i, j)] = s;
                self.G[(j, i)] = s;
            }
        }
        jacobi(&mut self.G, &mut self.U, &mut self.scratch, false);
        let mut s2_max = 0.0_f64;
        for i in 0..nb {
            s2_max = s2_max.max(self.G[(i, i)]);
        }
        // Eigenvalues of G carry an absolute error of about ε_mach·σ_max²:
        // below this they are zero.
        let cutoff = 1e-14 * nb as f64 * s2_max;
        let mut s2_min = f64::INFINITY;
        for i in 0..nb {
            let s2 = self.G[(i, i)];
            let s2 = if s2 <= cutoff { 0.0 } else { s2 };
            self.sigma[i] = s2.sqrt();
            s2_min = s2_min.min(s2);
        }
        self.sigma_max = s2_max.max(0.0).sqrt();
        self.sigma_min = s2_min.sqrt();
        self.condition = if self.sigma_min > 0.0 { self.sigma_max / self.sigma_min } else { f64::INFINITY };
        self.damped = self.sigma_min < sigma_threshold;
        self.lambda_sq = if self.damped { sigma_threshold * sigma_threshold - s2_min } else { 0.0 };
        // G_inv = U diag(w) Uᵀ
        for i in 0..nb {
            for j in 0..=i {
                let mut s = 0.0;
                for k in 0..nb {
                    let s2 = self.sigma[k] * self.sigma[k];
                    let d = s2 + self.lambda_sq;
                    if d > 0.0 {
                        s += self.U[(i, k)] * self.U[(j, k)] / d;
                    }
                }
                self.G_inv[(i, j)] = s;
                self.G_inv[(j, i)] = s;
            }
        }
    }

    /// `out = H_bc⁺ x` (nc) for `x` (nb), with the H_bc given to [`Self::update`].
    pub fn apply(&mut self, H_bc: &DMatrix<f64>, x: &DVector<f64>, out: &mut DVector<f64>) {
        let nb = H_bc.nrows();
        for i in 0..nb {
            let mut s = 0.0;
            for k in 0..nb {
                s += self.G_inv[(i, k)] * x[k];
            }
            self.tmp[i] = s;
        }
        assert!(out.len() == H_bc.ncols(), "H_bc⁺ x has {} entries, out {}", H_bc.ncols(), out.len());
        if nb == 0 {
            out.fill(0.0);
            return;
        }
        // Column j of H_bc (contiguous) against tmp, summing over i in order.
        let tmp = self.tmp.as_slice();
        for (o, col) in out.as_mut_slice().iter_mut().zip(H_bc.as_slice().chunks_exact(nb)) {
            let mut s = 0.0;
            for (&h, &t) in col.iter().zip(tmp) {
                s += h * t;
            }
            *o = s;
        }
    }

    /// H_bc⁺ as a matrix (nc × nb). Allocates; for tests and tools.
    pub fn matrix(&self, H_bc: &DMatrix<f64>) -> DMatrix<f64> {
        H_bc.transpose() * &self.G_inv
    }
}
