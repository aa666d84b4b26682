//! The control laws and the tick that runs them.
//!
//! A control law is a [`ControlLaw`]: built from the model, the partition and
//! its own parameter table, it fills the torques of one tick from a
//! [`Tick`] context and keeps its own state between ticks. The laws are
//! registered by name in a [`Registry`]: [`off`] (augmented PD, no
//! compensating feedforward), [`rns`] (the paper's Reaction Null Space
//! feedforward, eqs. (7)-(14)) and [`rns_feedback`] (beyond the paper: the
//! feedback routed through the RNS as well). A law of one's own is one new
//! file and one [`Registry::register`] call (docs/adding-a-law.md).
//!
//! "Actuated joints" are the model's independent coordinates without the
//! base coordinates, in independent order (`model.independent_names()[nb..]`).
//! Index sets (see [`crate::Partition`]): b base, r driven, c compensating,
//! o held (actuated, neither driven nor compensating), a = r ∪ c ∪ o.
//!
//! One concept per file: [`controller`] the tick every law shares
//! ([`Controller`]), [`law`] the plug-in trait and its tick context,
//! [`registry`] the laws by name, [`steps`] the computations laws are made
//! of (each named by the equation it computes), [`config`] validation of the
//! options every law shares, [`pinv`] H_bc⁺ with the damped fallback,
//! [`gains`] the double diagonalisation, [`eigen`] the in-place symmetric
//! eigen-solvers (Jacobi for pinv's Gram matrix, tridiagonal QL for the
//! gains), [`track`] the integrated compensating reference.
//!
//! # The law, all built-in modes (paper notation)
//!
//! With measured q (base coordinates measured or assumed zero) and the
//! desired velocity q̇ᵈ = [0; q̇_rᵈ; q̇_cᵈ; 0] (q̇_cᵈ = 0 under `Regulate`):
//!
//! ```text
//! c = C(q, q̇) q̇ᵈ    (VelocityTerm::Desired, the paper)   or C(q, q̇) q̇ (Measured)
//! q̈_cᵈ = −H_bc⁺ (H_br q̈_rᵈ + c_b)                          (10); 0 in `off`
//! q̈ᵈ = [0; q̈_rᵈ; q̈_cᵈ; 0]
//! τ_ff = [H q̈ᵈ + c + g]_a                                   (11), = (13), (14)
//! τ_PD = −K_d ė − K_p e,   e = q_a − q_aᵈ,  ė = q̇_a − q̇_aᵈ
//! τ_fb = τ_PD                          (off, rns)
//! τ_fb = τ_PD − H_ac H_bc⁺ ν           (rns_feedback, see [`rns_feedback`])
//! τ = τ_ff + τ_fb
//! ```
//!
//! q_aᵈ: the driven reference for r; the initial pose for o and, under
//! `Regulate`, for c; under `Track` q_cᵈ, q̇_cᵈ integrate q̈_cᵈ (semi-implicit
//! Euler with `period`). The base rows of eq. (11) are not actuated and are
//! dropped (e_b = Δξ only enters them).
//!
//! Diagnostics: the predicted base reaction (on request after a tick,
//! [`Controller::predict_base_reaction`]: no law needs it for τ) is `H_ba q̈*_a + c_b` with the
//! accelerations q̈*_a = H_aa⁻¹ (τ − c_a − g_a) that the commanded torque
//! produces on the controller's model with the base held still (ν_b = 0,
//! ν̇_b = 0): feedforward *and* feedback. `base_reaction_ff` is the same with
//! the feedforward accelerations q̈ᵈ only (zero in `rns` unless H_bc is
//! damped or cannot span the base reactions).
#![allow(non_snake_case)]

pub mod config;
pub mod controller;
pub mod dense;
pub mod eigen;
pub mod gains;
pub mod holonomy_plan;
pub mod law;
pub mod off;
pub mod pinv;
pub mod plan_cache;
pub mod range_return;
pub mod registry;
pub mod rns;
pub mod rns_feedback;
pub mod rns_return;
pub mod steps;
pub mod track;

pub use controller::Controller;
pub use gains::DoubleDiagonalization;
pub use law::{BuildContext, ControlLaw, LawSpec, NoParams, PlanContext, Preview, VelocityRef};
pub use pinv::CouplingInverse;
pub use registry::Registry;
pub use steps::Tick;

use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use crate::error::FieldError;

/// Kd policy. `K` is how the constant gains are given: one value per
/// actuated joint in the library (`Vec<f64>`), per group in a scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum KdPolicy<K = Vec<f64>> {
    /// Constant diagonal Kd, Nm·s/rad.
    Constant { kd: K },
    /// Configuration-dependent Kd by double diagonalisation of (H_aa, Kp)
    /// with damping ratio ζ, every tick (Justin's impedance controller).
    DoubleDiagonalization {
        zeta: f64,
        /// The stiffness the damping is designed for: `scaled` (the Kp in use)
        /// or `unscaled` (the Kp before a scenario's `kp_scale`: scaling P then
        /// leaves D as it was, so the damping ratio changes).
        #[serde(default)]
        from: KdFrom,
    },
}

/// The stiffness a double-diagonalised Kd is designed for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum KdFrom {
    /// The Kp in use (every mode keeps the damping ratio ζ).
    #[default]
    Scaled,
    /// [`ControllerConfig::kd_stiffness`]: the Kp before scaling.
    Unscaled,
}

/// Weights of the compensating pseudo-inverse, H_bc⁺_W = W⁻¹ H_bcᵀ (H_bc W⁻¹ H_bcᵀ)⁻¹:
/// the minimum-‖q̈_c‖_W solution of eq. (10). The paper's is the identity.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum PinvWeights {
    /// W = I: the Moore–Penrose inverse (the paper).
    #[default]
    Identity,
    /// W = K_p of the compensating joints: stiff joints take a small share of
    /// the compensation, so their PD fights the feedforward less.
    Kp,
    /// W = H_cc: the dynamically consistent inverse (least kinetic energy of
    /// the compensating motion).
    Inertia,
    /// W = diag(w), one positive weight per compensating joint.
    Diagonal(Vec<f64>),
}

/// Base coordinates in the controller's model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum BaseState {
    /// Use the measured deflection and rate.
    #[default]
    Measured,
    /// Assume Δξ = 0, Δξ̇ = 0 (the paper's stationary-base assumption).
    AssumedZero,
}

/// Which velocity multiplies C(q, q̇) in c = C(q, q̇)·q̇_ref (a law may
/// override it: `rns_feedback` always uses the measured velocity).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum VelocityTerm {
    /// The paper: desired velocities.
    #[default]
    Desired,
    /// Measured velocities.
    Measured,
}

/// The compensating subsystem's reference.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum CompensatingReference {
    /// The paper: desired velocity 0 and the initial pose.
    #[default]
    Regulate,
    /// Integrate the commanded compensating acceleration q̈_cᵈ into q̇_cᵈ and q_cᵈ.
    Track,
}

/// Below this σ_min(H_bc) the pseudo-inverse is damped (the default of
/// [`ControllerConfig::sigma_threshold`] and of the scenario files).
pub const DEFAULT_SIGMA_THRESHOLD: f64 = 1e-3;

/// The default control law.
pub const DEFAULT_LAW: &str = "rns";

#[derive(Clone, Debug, PartialEq)]
pub struct ControllerConfig {
    /// The registered law to run (`off`, `rns`, `rns_feedback`, ...).
    pub law: String,
    /// The law's own parameters (`[controller.law.<name>]` of a scenario).
    pub params: toml::Table,
    pub driven: Vec<String>,
    pub compensating: Vec<String>,
    /// Kp per actuated joint.
    pub kp: Vec<f64>,
    pub kd: KdPolicy,
    pub base_state: BaseState,
    pub velocity_term: VelocityTerm,
    pub compensating_reference: CompensatingReference,
    /// Below this σ_min(H_bc), H_bc⁺ is replaced by a damped least-squares inverse.
    pub sigma_threshold: f64,
    /// Control period, s (for `Track` integration).
    pub period: f64,
    /// The Kp a double-diagonalised Kd is designed for under `from = "unscaled"` (per actuated joint).
    pub kd_stiffness: Option<Vec<f64>>,
    /// Weights of H_bc⁺ (every law that uses it).
    pub pinv_weights: PinvWeights,
    /// The base coordinates whose reaction the compensation nulls (the rows
    /// of H_bc in eq. (10)); empty = all. On a free-floating base a small
    /// compensating set can null the attitude rows only (Yoshida's
    /// reaction-null-space attitude control): `["float_roll", "float_pitch",
    /// "float_yaw"]`. Diagnostics still report every base coordinate.
    pub nulled_base: Vec<String>,
}

/// The measured state (all slices; actuated joints in independent order).
#[derive(Clone, Copy, Debug)]
pub struct Measured<'a> {
    pub q: &'a [f64],
    pub qd: &'a [f64],
    pub base_q: &'a [f64],
    pub base_qd: &'a [f64],
}

/// The driven subsystem's reference, in the driven groups' joint order.
#[derive(Clone, Copy, Debug)]
pub struct Reference<'a> {
    pub q_r: &'a [f64],
    pub qd_r: &'a [f64],
    pub qdd_r: &'a [f64],
}

/// Per-tick diagnostics.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Diagnostics {
    pub sigma_min: f64,
    pub condition: f64,
    pub damped: bool,
    /// Model-predicted base reaction H_bb ν̇_b + H_br q̈_r + H_bc q̈_c + c_b (nb):
    /// NaN after a tick until [`Controller::predict_base_reaction`] fills it.
    pub predicted_base_reaction: DVector<f64>,
    /// Commanded compensating acceleration q̈_c^d of eq. (10) (len c; 0 in `off`).
    pub qdd_c: DVector<f64>,
    /// H_br q̈_rᵈ + H_bc q̈_cᵈ + c_b: the feedforward part of the prediction.
    pub base_reaction_ff: DVector<f64>,
    /// Largest singular value of H_bc.
    pub sigma_max: f64,
}

/// Output of one tick, per actuated joint: tau = tau_ff + tau_fb.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Output {
    pub tau: DVector<f64>,
    pub tau_ff: DVector<f64>,
    pub tau_fb: DVector<f64>,
    /// The desired actuated configuration / velocity the PD acted on.
    pub q_des: DVector<f64>,
    pub qd_des: DVector<f64>,
    pub diagnostics: Diagnostics,
}

#[derive(Debug, thiserror::Error)]
pub enum ControlError {
    /// Configuration errors, each naming its field (relative to the
    /// controller configuration, e.g. `kd.zeta`, `law.rns_feedback.momentum_gain`).
    #[error("controller: {}", .0.iter().map(|e| e.to_string()).collect::<Vec<_>>().join("; "))]
    Config(Vec<FieldError>),
    #[error(transparent)]
    Model(#[from] crate::error::ModelError),
    #[error("controller: t = {t:.6} s: {message}")]
    Runtime { t: f64, message: String },
}

impl ControlError {
    /// One configuration error.
    pub fn config(field: impl Into<String>, message: impl Into<String>) -> ControlError {
        ControlError::Config(vec![FieldError::new(field, message)])
    }
}
