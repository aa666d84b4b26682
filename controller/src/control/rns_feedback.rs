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
//!
//!    *Its damping must not act on the raw velocity.* During the motion
//!    ė_c = q̇_c is the RNS motion itself, −H_bc⁺ H_br q̇_rᵈ, which lies in the
//!    row space of H_bc: `−2ω_ret H_bc ė_c = 2ω_ret H_br q̇_rᵈ` brakes the
//!    compensation (the same ~24 Nm in the three paper sets, whatever the
//!    gains; measured with `range_damping = "velocity"`). The damping that
//!    only sees the return is on the velocity relative to the RNS velocity,
//!    `H_bc (q̇_c + H_bc⁺ H_br q̇_rᵈ) = H_bc q̇_c + H_br q̇_rᵈ`, the coupling
//!    momentum: `H_bc r = −ω_ret² H_bc e_c − 2ω_ret (p − p₀)` with the
//!    measured `p = H_ba q̇_a` (`range_damping = "momentum"`, the default).
//!    (The velocity of an *integrated* RNS reference would do the same while
//!    moving, but keeps whatever velocity the integration of eq. (10)
//!    accumulates from the changing H_bc after the motion, and damps towards it.)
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
//!     = ρ + ω_ret² H_bc e_c + (2ω_ret + k_m)(p − p₀)      (momentum damping)
//! Δ_c = −H_bc⁺ ν
//! τ_fb = τ_PD + H_ac Δ_c
//! predicted reaction = ρ − H_bc H_bc⁺ ν  = H_bc r − k_m (p − p₀)   (full rank)
//! ```
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::config::non_negative;
use super::law::{BuildContext, ControlLaw, LawSpec};
use super::steps::FeedbackParts;
use super::track::TrackedReference;
use super::{ControlError, Tick, VelocityTerm};
use crate::cholesky;
use crate::error::FieldError;
use crate::partition::Partition;

/// What the damping of the range-space return acts on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum RangeDamping {
    /// The coupling momentum p − p₀ = H_ba q̇_a − p₀: zero while the RNS
    /// motion compensates, so the return does not brake the compensation.
    #[default]
    Momentum,
    /// H_bc ė_c, the raw compensating velocity (the first version): during
    /// the motion ė_c is the RNS motion itself, which this brakes.
    Velocity,
}

/// `[controller.law.rns_feedback]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// ω_ret, rad/s: natural frequency of the critically damped range-space
    /// return of the compensating subsystem to its desired pose. It is the
    /// only feedback allowed to cause a base reaction (H_bc r, bounded by
    /// ω_ret² |e_c| + 2 ω_ret |ė_c|). 0 = regulate in the null space only.
    pub range_return_omega: f64,
    /// k_m, 1/s: coupling-momentum feedback, drives p = H_ba q̇_a (measured)
    /// back to its value at reset with ṗ = −k_m (p − p₀). 0 = off.
    pub momentum_gain: f64,
    /// What the return's damping acts on: `momentum` (H_ba q̇_a − p₀, the
    /// default) or `velocity` (H_bc ė_c: brakes the RNS motion itself).
    pub range_damping: RangeDamping,
}

impl Default for Params {
    fn default() -> Self {
        Params { range_return_omega: 1.0, momentum_gain: 0.0, range_damping: RangeDamping::Momentum }
    }
}

/// The registry entry.
pub fn spec() -> LawSpec {
    LawSpec::new(
        "rns_feedback",
        "RNS with the feedback routed through the Reaction Null Space (beyond the paper)",
        build,
    )
}

fn build(ctx: &BuildContext, p: Params) -> Result<Box<dyn ControlLaw>, Vec<FieldError>> {
    let mut errs: Vec<FieldError> =
        [non_negative("range_return_omega", p.range_return_omega), non_negative("momentum_gain", p.momentum_gain)]
            .into_iter()
            .flatten()
            .collect();
    let nulled = &ctx.config.nulled_base;
    if !nulled.is_empty() && nulled.len() != ctx.nb() {
        errs.push(
            FieldError::new("", "rns_feedback nulls every base coordinate")
                .expected("all base coordinates in controller.nulled_base, or another law"),
        );
    }
    if !errs.is_empty() {
        return Err(errs);
    }
    Ok(Box::new(Law {
        params: p,
        track: TrackedReference::new(ctx.config.compensating_reference, ctx.nc()),
        fb: RnsFeedback::new(ctx.nb(), ctx.na(), ctx.nc()),
    }))
}

struct Law {
    params: Params,
    track: TrackedReference,
    fb: RnsFeedback,
}

impl ControlLaw for Law {
    fn reset(&mut self, q_a: &[f64], partition: &Partition) {
        self.track.reset(q_a, partition);
        self.fb.p0_valid = false;
    }

    fn tick(&mut self, tick: &mut Tick<'_>) -> Result<(), ControlError> {
        self.track.apply(tick);
        // Always on measured velocities: with desired ones, c_b leaves out the
        // compensating subsystem's own velocity terms and "zero predicted
        // reaction" no longer holds the coupling momentum (pitfall 2 above).
        tick.dynamics(VelocityTerm::Measured)?;
        tick.rns_acceleration()?;
        tick.feedforward()?;
        tick.pd()?;
        let qd_a = tick.measured.qd;
        self.fb.route(tick.feedback_parts()?, qd_a, &self.params);
        self.track.integrate(tick)
    }
}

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

    /// `x.tau_fb` holds τ_PD on entry and τ_PD + H_ac Δ_c on return.
    pub fn route(&mut self, x: FeedbackParts, qd_a: &[f64], params: &Params) {
        let part = x.partition;
        let nb = part.b.len();
        let na = x.tau_fb.len();
        let H: &DMatrix<f64> = x.H;
        let mut coupling = x.coupling;
        self.v.copy_from(x.tau_fb);
        cholesky::solve(x.L_aa, &mut self.v);
        let w = params.range_return_omega;
        for i in 0..nb {
            let mut rho = 0.0;
            let mut p = 0.0;
            for k in 0..na {
                rho += H[(i, nb + k)] * self.v[k];
                p += H[(i, nb + k)] * qd_a[k];
            }
            self.rho[i] = rho;
            self.p[i] = p;
        }
        if !self.p0_valid {
            self.p0.copy_from(&self.p);
            self.p0_valid = true;
        }
        for i in 0..nb {
            // H_bc r, r = −ω² e_c − 2ω ė_c; its damping part on the momentum: −2ω (p − p₀)
            let mut Hr = 0.0;
            for (j, &cj) in part.c.iter().enumerate() {
                let k = cj - nb;
                let damping = match params.range_damping {
                    RangeDamping::Momentum => 0.0,
                    RangeDamping::Velocity => 2.0 * w * x.ed[k],
                };
                Hr += x.H_bc[(i, j)] * (-w * w * x.e[k] - damping);
            }
            if params.range_damping == RangeDamping::Momentum {
                Hr -= 2.0 * w * (self.p[i] - self.p0[i]);
            }
            self.nu[i] = self.rho[i] - Hr + params.momentum_gain * (self.p[i] - self.p0[i]);
        }
        coupling.apply(&self.nu, &mut self.delta_c);
        self.delta_c.neg_mut();
        for k in 0..na {
            let mut s = 0.0;
            for (j, &cj) in part.c.iter().enumerate() {
                s += H[(nb + k, cj)] * self.delta_c[j];
            }
            x.tau_fb[k] += s;
        }
    }
}
