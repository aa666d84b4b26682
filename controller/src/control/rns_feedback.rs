//! `rns_feedback`: the feedback terms routed through the Reaction Null Space
//! (beyond the paper; its Section VI proposes decomposing "the error terms
//! via the Reaction Null Space to extract a reactionless component and a
//! minimum norm component").
//!
//! # Derivation (paper notation, a = r ∪ c ∪ o actuated, base held)
//!
//! Under the stationary-base assumption (ν_b = 0, ν̇_b = 0) the actuated rows
//! of eq. (5) give the accelerations a torque τ_a produces,
//! `H_aa q̈_a = τ_a − c_a − g_a`, and the base row the reaction
//! `τ_b = H_ba q̈_a + c_b`. The paper's law (13), (14) is
//! `τ_a = [H q̈ᵈ]_a + c_a + g_a + τ_PD` with `τ_PD = −K_d ė − K_p e`, so
//! `q̈_a = q̈ᵈ_a + v`, `v = H_aa⁻¹ τ_PD`, and since eq. (10) makes
//! `H_ba q̈ᵈ_a + c_b = 0`, the whole reaction is the feedback's:
//!
//! ```text
//! ρ = H_ba v = H_br v_r + H_bc v_c + H_bo v_o.
//! ```
//!
//! Decompose the compensating part of the feedback acceleration with
//! P = U − H_bc⁺ H_bc into its reactionless part P v_c and its range part, and
//! replace the range part and the driven/held feedback's reaction by the
//! minimum-norm compensating acceleration that cancels them:
//!
//! ```text
//! v'_c = P v_c − H_bc⁺ (H_br v_r + H_bo v_o) = v_c − H_bc⁺ ρ.
//! ```
//!
//! Then `H_ba v' = ρ − H_bc H_bc⁺ ρ = 0` for a full-rank H_bc: the feedback
//! causes no base reaction. The torque realising q̈_a = q̈ᵈ_a + v' is
//! `τ_fb = H_aa v' = τ_PD − H_ac H_bc⁺ ρ` (H_ac = the c columns of H_aa), so
//! only one solve with the (already factored) H_aa is needed. The driven and
//! held joints keep their PD behaviour (v_r, v_o unchanged, H_aa-coupling
//! included); the compensating subsystem is regulated in the null space.
//!
//! # The two pitfalls, and the terms that address them
//!
//! 1. *Range-space drift.* With regulation confined to the null space, the
//!    part of e_c in the row space of H_bc is unregulated, and the
//!    compensating subsystem ends displaced. A slow, critically damped return
//!    `r = −ω_ret² e_c − 2 ω_ret ė_c` is added in the range space only,
//!    `(U − P) r = H_bc⁺ H_bc r`. It is the one feedback allowed to cause a
//!    reaction, `H_bc r`, bounded by `ω_ret² |e_c| + 2ω_ret |ė_c|` times
//!    ‖H_bc‖: ω_ret trades residual base torque against final error.
//! 2. *Coupling momentum.* With c evaluated on the desired velocities, c_b
//!    misses the compensating subsystem's own velocity terms, and a zero
//!    predicted reaction no longer keeps the coupling momentum
//!    `p = H_ba q̇_a` constant (for a held base `ṗ = H_ba q̈_a + Ḣ_ba q̇_a`,
//!    which equals the reaction only with c on measured velocities). Run this
//!    mode with `VelocityTerm::Measured`; and optionally feed back the
//!    momentum error, `ṗ = −k_m (p − p₀)`, with p₀ the value at reset
//!    (zero from rest).
//!
//! All three combine into one nb-vector and one pseudo-inverse application:
//!
//! ```text
//! ν   = ρ − H_bc r + k_m (p − p₀)
//! Δ_c = −H_bc⁺ ν
//! τ_fb = τ_PD + H_ac Δ_c
//! predicted reaction = ρ − H_bc H_bc⁺ ν  = H_bc r − k_m (p − p₀)   (full rank)
//! ```
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector};

use super::pinv::CouplingInverse;
use super::FeedbackTuning;
use crate::cholesky;
use crate::partition::Partition;

/// Workspace of the feedback routing.
#[derive(Clone, Debug)]
pub struct RnsFeedback {
    /// v = H_aa⁻¹ τ_PD (na).
    pub v: DVector<f64>,
    /// ρ = H_ba v (nb).
    pub rho: DVector<f64>,
    /// ν (nb).
    pub nu: DVector<f64>,
    /// Δ_c = −H_bc⁺ ν (nc).
    pub delta_c: DVector<f64>,
    /// Coupling momentum p = H_ba q̇_a and its value at reset.
    pub p: DVector<f64>,
    pub p0: DVector<f64>,
    pub p0_valid: bool,
}

/// What the routing reads.
pub struct Inputs<'a> {
    /// H of the independent coordinates (nq × nq).
    pub H: &'a DMatrix<f64>,
    /// Cholesky factor of H_aa.
    pub L_aa: &'a DMatrix<f64>,
    pub H_bc: &'a DMatrix<f64>,
    /// Errors e, ė and measured q̇, actuated order (na).
    pub e: &'a DVector<f64>,
    pub ed: &'a DVector<f64>,
    pub qd_a: &'a [f64],
}

impl RnsFeedback {
    pub fn new(nb: usize, na: usize, nc: usize) -> RnsFeedback {
        RnsFeedback {
            v: DVector::zeros(na),
            rho: DVector::zeros(nb),
            nu: DVector::zeros(nb),
            delta_c: DVector::zeros(nc),
            p: DVector::zeros(nb),
            p0: DVector::zeros(nb),
            p0_valid: false,
        }
    }

    /// `tau_fb` holds τ_PD on entry and τ_PD + H_ac Δ_c on return.
    pub fn route(
        &mut self,
        x: &Inputs,
        part: &Partition,
        tuning: &FeedbackTuning,
        pinv: &mut CouplingInverse,
        tau_fb: &mut DVector<f64>,
    ) {
        let nb = part.b.len();
        let na = tau_fb.len();
        let H = x.H;
        self.v.copy_from(tau_fb);
        cholesky::solve(x.L_aa, &mut self.v);
        let w = tuning.range_return_omega;
        for i in 0..nb {
            let mut rho = 0.0;
            let mut p = 0.0;
            for k in 0..na {
                rho += H[(i, nb + k)] * self.v[k];
                p += H[(i, nb + k)] * x.qd_a[k];
            }
            self.rho[i] = rho;
            self.p[i] = p;
        }
        if !self.p0_valid {
            self.p0.copy_from(&self.p);
            self.p0_valid = true;
        }
        for i in 0..nb {
            // H_bc r, r = −ω² e_c − 2ω ė_c
            let mut Hr = 0.0;
            for (j, &cj) in part.c.iter().enumerate() {
                let k = cj - nb;
                Hr += x.H_bc[(i, j)] * (-w * w * x.e[k] - 2.0 * w * x.ed[k]);
            }
            self.nu[i] = self.rho[i] - Hr + tuning.momentum_gain * (self.p[i] - self.p0[i]);
        }
        pinv.apply(x.H_bc, &self.nu, &mut self.delta_c);
        self.delta_c.neg_mut();
        for k in 0..na {
            let mut s = 0.0;
            for (j, &cj) in part.c.iter().enumerate() {
                s += H[(nb + k, cj)] * self.delta_c[j];
            }
            tau_fb[k] += s;
        }
    }
}
