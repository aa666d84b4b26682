//! The simulated robot: the "real robot" of every scenario.
//!
//! INTERFACE CONTRACT (written before the implementation; the plant work
//! fills it in and may extend it, but keeps these names and meanings so the
//! runner can be written against them).
//!
//! Coordinates: the plant is built from a *truth* [`Model`] (the nominal
//! model with the plant's own overrides). "Actuated joints" are the model's
//! independent coordinates without the base coordinates, in the model's
//! independent order (`model.independent_names()[model.nb()..]`): for
//! Justin 17 joints (torso 1-3, right arm 1-7, left arm 1-7). The coupled
//! torso joint 4 is not actuated; the plant realises its coupling with the
//! variant's cable.
#![allow(non_snake_case)]

use nalgebra::DVector;
use rns_controller::Model;
use serde::{Deserialize, Serialize};

/// Which simulator.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PlantKind {
    /// rapier3d-f64 reduced-coordinate multibody (default).
    #[default]
    Rapier,
    /// Our own forward dynamics, RK4, on a separate Model instance.
    Reference,
}

/// Sensor noise, seeded (ChaCha8).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseOptions {
    pub seed: u64,
    /// Standard deviation of the joint position noise, rad.
    #[serde(default)]
    pub q_std: f64,
    /// Standard deviation of the joint velocity noise, rad/s.
    #[serde(default)]
    pub qd_std: f64,
    /// Standard deviation of the base torque sensor noise, Nm.
    #[serde(default)]
    pub base_torque_std: f64,
}

/// Plant options (from the scenario's `[plant]` table).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantOptions {
    #[serde(default)]
    pub kind: PlantKind,
    /// Integration step, s (one substep's length is dt).
    pub dt: f64,
    /// Plant steps per control period are computed by the runner as
    /// period / dt; `substeps` is rapier's internal substep count per dt.
    #[serde(default = "one")]
    pub substeps: usize,
    /// Viscous friction per actuated joint, Nm·s/rad (empty = none; one value = all joints).
    #[serde(default)]
    pub viscous_friction: Vec<f64>,
    /// Coulomb friction per actuated joint, Nm (empty = none; one value = all joints).
    #[serde(default)]
    pub coulomb_friction: Vec<f64>,
    /// Apply the URDF effort limits as torque saturation.
    #[serde(default)]
    pub torque_limits: bool,
    #[serde(default)]
    pub noise: Option<NoiseOptions>,
    /// Encoder resolution, rad (0 = none): positions are quantised to it.
    #[serde(default)]
    pub encoder_resolution: f64,
}

fn one() -> usize {
    1
}

/// What the controller may see, plus truth for logs.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensors {
    pub t: f64,
    /// Actuated joint positions and velocities (noisy / quantised if set).
    pub q: DVector<f64>,
    pub qd: DVector<f64>,
    /// Base coordinates (deflection) and their rates.
    pub base_q: DVector<f64>,
    pub base_qd: DVector<f64>,
    /// Base spring-damper torques τ_b = −k(Δξ − rest) − d Δξ̇ (the paper's
    /// base force sensors), one per base coordinate.
    pub base_tau: DVector<f64>,
    /// Coupling violation per coupling: q_joint − (offset + Σ a·q_source), rad.
    pub coupling_violation: DVector<f64>,
    /// Torque actually applied per actuated joint over the last period (after saturation).
    pub tau_applied: DVector<f64>,
    /// How many actuated-joint torques were saturated in the last period.
    pub saturated: usize,
}

#[derive(Debug, thiserror::Error)]
pub enum PlantError {
    #[error("plant: {0}")]
    Build(String),
    #[error("plant: non-finite torque for joint `{joint}` at t = {t:.6} s")]
    NonFiniteInput { joint: String, t: f64 },
    #[error("plant: simulation diverged at t = {t:.6} s: {what}")]
    Diverged { t: f64, what: String },
}

/// A simulated robot.
pub trait Plant: Send {
    /// Advance by `period` seconds holding the actuated torques `tau` constant.
    fn step(&mut self, tau: &[f64], period: f64) -> Result<(), PlantError>;
    /// The latest sensor readings.
    fn sensors(&self) -> &Sensors;
    /// The true full-coordinate state (q_full, qd_full) in the model's full order.
    fn state_full(&self) -> (DVector<f64>, DVector<f64>);
}

/// Build a plant from the truth model, starting at rest at the independent
/// configuration `q0` (length `model.nq()`, base coordinates first).
pub fn build(model: &Model, options: &PlantOptions, q0: &[f64]) -> Result<Box<dyn Plant>, PlantError> {
    let _ = (model, options, q0);
    Err(PlantError::Build("not implemented yet (issue #3)".into()))
}
