//! The control law: augmented PD (mode `off`), the paper's Reaction Null
//! Space feedforward (mode `rns`, eqs. (7)-(14)), and `rns_feedback`.
//!
//! INTERFACE CONTRACT (written before the implementation; the controller
//! work fills it in and may extend it, but keeps these names and meanings
//! so the harness can be written against them).
//!
//! "Actuated joints" are the model's independent coordinates without the
//! base coordinates, in independent order (`model.independent_names()[nb..]`).
#![allow(non_snake_case)]

use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use crate::model::Model;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    Off,
    Rns,
    RnsFeedback,
}

/// Kd policy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum KdPolicy {
    /// Constant diagonal, one value per actuated joint.
    Constant { kd: Vec<f64> },
    /// Double diagonalisation of (H_aa, Kp) with damping ratio ζ, every tick.
    DoubleDiagonalization { zeta: f64 },
}

/// Base coordinates in the controller's model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BaseState {
    /// Use the measured deflection and rate.
    #[default]
    Measured,
    /// Assume Δξ = 0, Δξ̇ = 0 (the paper's stationary-base assumption).
    AssumedZero,
}

/// Which velocity multiplies C(q, q̇) in c = C(q, q̇)·q̇_ref.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VelocityTerm {
    /// The paper: desired velocities.
    #[default]
    Desired,
    Measured,
}

/// The compensating subsystem's reference.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CompensatingReference {
    /// The paper: desired velocity 0 and the initial pose.
    #[default]
    Regulate,
    /// Integrate q̈_c^d into q̇_c^d and q_c^d.
    Track,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ControllerConfig {
    pub mode: Mode,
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
    /// Model-predicted base reaction H_bb ν̇_b + H_br q̈_r + H_bc q̈_c + c_b (nb).
    pub predicted_base_reaction: DVector<f64>,
    /// Commanded compensating acceleration q̈_c^d (len c).
    pub qdd_c: DVector<f64>,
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
    #[error("controller: {field}: {message}")]
    Config { field: String, message: String },
    #[error(transparent)]
    Model(#[from] crate::error::ModelError),
    #[error("controller: t = {t:.6} s: {message}")]
    Runtime { t: f64, message: String },
}

/// The controller: owns its Model (the belief) and a preallocated workspace.
pub struct Controller {
    pub model: Model,
    pub config: ControllerConfig,
}

impl Controller {
    pub fn new(model: Model, config: ControllerConfig) -> Result<Controller, ControlError> {
        let _ = (&model, &config);
        Err(ControlError::Config { field: "controller".into(), message: "not implemented yet (issue #5)".into() })
    }
    /// Capture the initial measured state: the compensating (and held)
    /// joints' desired pose is their initial one.
    pub fn reset(&mut self, measured: &Measured) {
        let _ = measured;
    }
    /// One control tick; allocation-free.
    pub fn tick(&mut self, t: f64, measured: &Measured, reference: &Reference) -> Result<&Output, ControlError> {
        let _ = (t, measured, reference);
        Err(ControlError::Runtime { t, message: "not implemented yet (issue #5)".into() })
    }
}
