//! The simulated robot: the "real robot" of every scenario.
//!
//! A plant is built by [`build`] from a *truth* [`Model`] (the nominal model
//! with the plant's own overrides) at rest at an independent configuration,
//! and advanced by [`Plant::step`] over one control period with the actuated
//! torques held. The actuated joints are the model's independent coordinates
//! without the base coordinates, in the model's independent order
//! (`model.independent_names()[model.nb()..]`): for Justin 17 joints (torso
//! 1-3, right arm 1-7, left arm 1-7). The coupled torso joint 4 is not
//! actuated; the plant realises its coupling with the variant's cable.
//! [`Sensors`] is what the controller may read (sign conventions in
//! `sensors.rs`); [`Plant::state_full`], [`Plant::energy`] and
//! [`Plant::momentum`] are truth, for logs and tests.
//!
//! Two plants share all but the integrator (`simulated.rs`): input checks,
//! torque saturation (counted), friction (`actuation.rs`), base spring-dampers
//! and coupling cables (`passive.rs`), the sensor model (`sensors.rs`) and
//! divergence detection. [`rapier`] is the default "real robot";
//! [`reference`](mod@reference) (our dynamics, RK4) is its yardstick, and stays
//! one: the scenario results are worth something because the plant's dynamics
//! are not the controller's code. Bad input (NaN torque, wrong lengths, a
//! period that is not a whole number of plant steps, bad options) is a
//! [`PlantError`] with the simulation time, never a panic; so is a non-finite
//! state or a joint speed above 1000 rad/s.
//!
//! ## Convergence (measured; `tests/plant_agreement.rs`, `convergence_table`)
//!
//! Paper-like motion on Justin: from `arms_extended`, right_arm_joint_2
//! moves 30° in 0.55 s (cubic) under a joint PD + gravity compensation at
//! 1 kHz; base roll torque τ_b compared with the reference plant at RK4
//! dt = 1.25e-4 (itself within 2.4e-7 Nm of RK4 at 2.5e-4). Peak 201.58 Nm.
//! The figures are machine-independent (deterministic floating point).
//!
//! | rapier dt | substeps | peak τ_roll rel. diff | max abs diff (Nm) | max diff / peak |
//! |---|---|---|---|---|
//! | 1e-3    | 1 | 4.76e-3 | 1.195 | 5.93e-3 |
//! | 5e-4    | 1 | 2.39e-3 | 0.599 | 2.97e-3 |
//! | 3.33e-4 | 1 | 1.59e-3 | 0.399 | 1.98e-3 |
//! | 2.5e-4  | 1 | 1.20e-3 | 0.300 | 1.49e-3 |
//! | 1.25e-4 | 1 | 5.99e-4 | 0.150 | 7.43e-4 |
//! | 1e-3    | 4 | 1.04e-4 | 1.227 | 6.09e-3 |
//! | 5e-4    | 4 | 5.16e-5 | 0.613 | 3.04e-3 |
//!
//! First order: the error halves with dt. Substeps do not reduce the
//! trajectory error (the explicit spring, cable and friction forces are
//! sampled once per dt), they only move the peak. Nor does evaluating those
//! forces and the sensors at the velocity extrapolated to the step's time
//! (rapier's velocity is half a step late, as in any symplectic Euler step):
//! tried, it cut the error by only ~30 % (peak 1.65e-3 at dt 5e-4) and made
//! dt = 1e-3 diverge, so most of the first-order error is inside rapier's
//! step. The scenario suite uses
//! [`DEFAULT_DT`] = 5e-4 s with [`DEFAULT_SUBSTEPS`] = 1: peak within 0.24 %
//! (bound 1 %), two plant steps per 1 kHz control period.
//!
//! On the paper-set scenarios themselves: `cargo xtask converge
//! specs/<spec>.toml --dt 5e-4 --dt 2.5e-4 --dt 1.25e-4 --reference-dt
//! 1.25e-4` ([`crate::convergence`]) on the four 1.5 s paper-set specs (set 1
//! left arm + torso, set 1 track, set 2, set 3; 14 modes), comparing the
//! peaks of τ_b and of its change (roll and pitch; whole run, acceleration,
//! deceleration, settling) with the reference plant at dt = 1.25e-4 (which
//! moves by at most 2.5e-6 Nm from 2.5e-4). Worst over the four specs:
//!
//! | rapier dt | steps per 1 ms | worst Δ peak | ÷ the `off` mode's peak τ_roll (140 Nm) | `off` modes' whole-run peak τ_roll | compensated modes' whole-run peak τ_roll, ÷ own | any peak ÷ own | observed order | wall per mode (median of each spec) |
//! |---|---|---|---|---|---|---|---|---|
//! | 5e-4    | 2 | 0.244 Nm | 0.174 % | 0.024 % | 0.92 % | 4.3 % | — | 0.21-0.25 s |
//! | 2.5e-4  | 4 | 0.122 Nm | 0.087 % | 0.011 % | 0.46 % | 1.7 % | 0.87-1.11 | 0.40-0.47 s |
//! | 1.25e-4 | 8 | 0.061 Nm | 0.044 % | 0.0055 % | 0.23 % | 0.77 % | 1.00 | 0.76-0.98 s |
//!
//! (2026-12-15, the other core busy with a build.) The absolute error is
//! about the same in every mode (0.15-0.24 Nm at 5e-4), so relative to a
//! compensated mode's own peak, which can be small (3.7 Nm: set 3 rns,
//! settling), it is up to 25× larger than relative to the motion's
//! uncompensated peak. The order is 1 throughout: a given own-peak accuracy
//! costs proportionally more rapier steps.
//!
//! Whether the findings hang on that error: `cargo xtask verify --set
//! plant.kind=reference --set plant.dt=2.5e-4 --out DIR` runs every spec
//! (but the cases that set their plant themselves) on the converged
//! reference plant instead. 2026-12-15: all 118 scenarios pass, and 46 of
//! the 48 claims keep their verdicts; the two that change,
//! `return-ets7-plan-rapier` and `return-ets7-momentum-hold`, are claims
//! about rapier's own integration error (their `source` says so), which
//! the reference plant does not have.
//!
//! Justin's stiffest mode is the torso cable at ~450 rad/s (not the 16 Hz
//! the variant's comment estimates: the cable's effective inertia is ~0.5
//! kg·m²); keep `dt · 450 ≪ 1`.
//!
//! ## Cost (measured; `benches/plant.rs`, callgrind instruction counts)
//!
//! A rapier step on Justin (20 DOF) is ~0.97 M instructions, a reference RK4
//! step ~0.29 M. Of the rapier step, ~94 % is rapier's multibody dynamics:
//! `Multibody::update_mass_matrix` alone is 80 % (per link, two 20×20
//! quadratic forms of the 6×20 body Jacobian, the mass matrix with and
//! without the gyroscopic term, plus the implicit Coriolis product, then two
//! LU factorisations), forward kinematics (twice per step) 11 %,
//! accelerations and velocities 3 %. The rest of rapier's pipeline (user
//! changes, islands, an empty broad and narrow phase, the solver's stages) is
//! ~4 % and this crate's own part of a step (forces, state, checks) ~1 %.
//! rapier 0.36 keeps the multibody's dynamics entry points crate-private, so
//! `PhysicsWorld::step` is the only way to have it integrate; the mass-matrix
//! work is O(links · DOF²) per step (`plant_scaling` in the bench), and at a
//! given dt it sets the plant's speed. Compiling for the host CPU with fat
//! LTO and one codegen unit gives bitwise the same trajectories (all 24
//! scenarios) and no measurable speed-up: the dynamic-size nalgebra loops do
//! not vectorise.
//!
//! A 1.5 s paper-set mode (`paper-set2-left-arm`, dt 2.5e-4: 6000 rapier
//! steps, 1500 control ticks) is 6.56 G instructions, 0.43-0.46 s on one core:
//! 89 % plant (rapier's mass matrix alone 71 %), 11 % controller. At that dt
//! a mode cannot get below ~0.35 s without changing rapier itself; at dt 5e-4
//! it is ~3.6 G instructions, ~0.25 s.
#![allow(non_snake_case)]
// Index loops over several parallel arrays read like the math here.
#![allow(clippy::needless_range_loop)]

mod actuation;
pub mod linear;
mod passive;
pub mod rapier;
pub mod reference;
mod sensors;
mod simulated;

use nalgebra::{DVector, Vector6};
use rns_controller::control::config::{non_negative, positive};
use rns_controller::error::FieldError;
use rns_controller::Model;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

pub use simulated::Simulated;

/// Which simulator.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum PlantKind {
    /// rapier3d-f64 reduced-coordinate multibody (default).
    #[default]
    Rapier,
    /// Our own forward dynamics (CRBA + RNEA + Cholesky), RK4, on a separate Model instance: the yardstick.
    Reference,
}

/// Sensor noise, seeded (ChaCha8).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct NoiseOptions {
    /// ChaCha8 seed.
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

/// Plant options: the scenario's `[plant]` table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PlantOptions {
    /// Which simulator.
    #[serde(default)]
    pub kind: PlantKind,
    /// Integration step, s; the control period must be a whole number of steps (within a
    /// relative 1e-6, then the rounded count is used). Leave it out when `steps_per_tick` is given.
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Plant steps per control period (1..=10000), instead of `dt`: the step is then
    /// `1 / (controller.rate · steps_per_tick)`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps_per_tick: Option<u32>,
    /// rapier's internal substeps per `dt` (the plant steps per control
    /// period are period / dt).
    #[serde(default = "default_substeps")]
    pub substeps: usize,
    /// Viscous friction per actuated joint, Nm·s/rad (empty = none; one value = all joints).
    #[serde(default)]
    pub viscous_friction: Vec<f64>,
    /// Coulomb friction per actuated joint, Nm (empty = none; one value = all joints).
    #[serde(default)]
    pub coulomb_friction: Vec<f64>,
    /// Saturate torques at the URDF effort limits (on by default; every
    /// saturation is counted: the `saturated` signal and its standard metric).
    #[serde(default = "default_torque_limits")]
    pub torque_limits: bool,
    /// Seeded sensor noise (none when absent).
    #[serde(default)]
    pub noise: Option<NoiseOptions>,
    /// Encoder resolution, rad (0 = none): positions are quantised to it.
    #[serde(default)]
    pub encoder_resolution: f64,
    /// Coulomb friction is smoothed as `-F_c tanh(q̇ / v_c)`; `v_c` in rad/s
    /// (default 0.05). It adds an effective damping `F_c / v_c` near rest that
    /// the explicit integrators must resolve: keep `dt · F_c / (v_c · I) < 1`.
    #[serde(default = "default_coulomb_velocity")]
    pub coulomb_velocity: f64,
}

fn default_torque_limits() -> bool {
    true
}
fn default_dt() -> f64 {
    DEFAULT_DT
}
fn default_substeps() -> usize {
    DEFAULT_SUBSTEPS
}

fn default_coulomb_velocity() -> f64 {
    0.05
}

impl Default for PlantOptions {
    /// The scenario suite's default: rapier at dt = DEFAULT_DT, 1 substep, effort limits on, no friction or noise.
    fn default() -> Self {
        PlantOptions {
            kind: PlantKind::Rapier,
            dt: DEFAULT_DT,
            steps_per_tick: None,
            substeps: DEFAULT_SUBSTEPS,
            viscous_friction: Vec::new(),
            coulomb_friction: Vec::new(),
            torque_limits: default_torque_limits(),
            noise: None,
            encoder_resolution: 0.0,
            coulomb_velocity: default_coulomb_velocity(),
        }
    }
}

/// The plant step the scenario suite uses (see the convergence table in the module doc).
pub const DEFAULT_DT: f64 = 5e-4;
/// rapier substeps per plant step for the scenario suite.
pub const DEFAULT_SUBSTEPS: usize = 1;

/// Relative tolerance of "the control period is a whole number of plant
/// steps", the one used by validation and by the plants: a period within
/// `STEP_TOLERANCE · n` of `n` steps is `n` steps. 1e-6 accepts a step
/// written with 8 significant digits (`dt = 8.3333333e-5` at 3 kHz is 4
/// steps, 4e-9 off) and rejects any real mismatch (the nearest one, one step
/// in 10 000, is 1e-4 off).
pub const STEP_TOLERANCE: f64 = 1e-6;

/// The most plant steps per control period (`plant.steps_per_tick`, `period / dt`).
pub const MAX_STEPS_PER_TICK: u64 = 10_000;

/// The whole number of plant steps of `dt` in `period`, or what is wrong
/// (the rule of validation and of [`Plant::step`]).
pub fn steps_per_period(period: f64, dt: f64) -> Result<u64, String> {
    if !(period.is_finite() && period > 0.0) {
        return Err(format!("the control period must be finite and > 0 s, found {period} s"));
    }
    if !(dt.is_finite() && dt > 0.0) {
        return Err(format!("the plant step must be finite and > 0 s, found {dt} s"));
    }
    let x = period / dt;
    let n = x.round();
    if n < 1.0 {
        return Err(format!("the plant step {dt} s is longer than the control period {period} s"));
    }
    if (x - n).abs() > STEP_TOLERANCE * n {
        return Err(format!(
            "the control period {period} s is {x} plant steps of {dt} s, not a whole number (within a relative {STEP_TOLERANCE:e})"
        ));
    }
    if n > MAX_STEPS_PER_TICK as f64 {
        return Err(format!(
            "the control period {period} s is {n} plant steps of {dt} s, more than {MAX_STEPS_PER_TICK}"
        ));
    }
    Ok(n as u64)
}

impl PlantOptions {
    /// Check the options against a model with `n_actuated` actuated joints;
    /// every problem names its field (relative to `[plant]`).
    pub fn validate(&self, n_actuated: usize) -> Vec<FieldError> {
        let mut errs: Vec<FieldError> = Vec::new();
        errs.extend(positive("dt", self.dt).map(|e| e.expected("a finite time step > 0 s")));
        if let Some(n) = self.steps_per_tick {
            if n == 0 || u64::from(n) > MAX_STEPS_PER_TICK {
                errs.push(
                    FieldError::new("steps_per_tick", format!("{n} steps"))
                        .expected(format!("1..={MAX_STEPS_PER_TICK} plant steps per control period")),
                );
            }
        }
        if self.substeps == 0 || self.substeps > 1000 {
            errs.push(FieldError::new("substeps", format!("{} substeps", self.substeps)).expected("1..=1000"));
        }
        for (field, v) in [("viscous_friction", &self.viscous_friction), ("coulomb_friction", &self.coulomb_friction)] {
            if !(v.is_empty() || v.len() == 1 || v.len() == n_actuated) {
                errs.push(
                    FieldError::new(field, format!("{} values", v.len()))
                        .expected(format!("0, 1 or {n_actuated} values (one per actuated joint)")),
                );
            }
            errs.extend(v.iter().enumerate().filter_map(|(i, x)| non_negative(format!("{field}[{i}]"), *x)));
        }
        errs.extend(
            positive("coulomb_velocity", self.coulomb_velocity).map(|e| e.expected("a finite value > 0 rad/s")),
        );
        errs.extend(non_negative("encoder_resolution", self.encoder_resolution));
        if let Some(n) = &self.noise {
            for (field, x) in [("q_std", n.q_std), ("qd_std", n.qd_std), ("base_torque_std", n.base_torque_std)] {
                errs.extend(non_negative(format!("noise.{field}"), x));
            }
        }
        errs
    }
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
    /// How many (joint, period) saturations since the start.
    pub saturated_total: usize,
}

#[derive(Debug, thiserror::Error)]
pub enum PlantError {
    #[error("plant: {0}")]
    Build(String),
    #[error("plant: non-finite torque for joint `{joint}` at t = {t:.6} s")]
    NonFiniteInput { joint: String, t: f64 },
    #[error("plant: simulation diverged at t = {t:.6} s: {what}")]
    Diverged { t: f64, what: String },
    #[error("plant: bad input at t = {t:.6} s: {what}")]
    BadInput { t: f64, what: String },
}

/// A simulated robot.
pub trait Plant: Send {
    /// Advance by `period` seconds holding the actuated torques `tau` constant.
    fn step(&mut self, tau: &[f64], period: f64) -> Result<(), PlantError>;
    /// The latest sensor readings.
    fn sensors(&self) -> &Sensors;
    /// The true full-coordinate state (q_full, qd_full) in the model's full order.
    fn state_full(&self) -> (DVector<f64>, DVector<f64>);
    /// Simulated time, s (an integer number of plant steps times dt).
    fn time(&self) -> f64;
    /// Total mechanical energy: kinetic + gravity + base springs + cables, J,
    /// computed from the simulator's own state (rapier: its bodies' velocities
    /// and mass properties; reference: ½ q̇ᵀH q̇ from our CRBA).
    fn energy(&mut self) -> f64;
    /// Spatial momentum of all bodies in the world frame, `[angular about the
    /// world origin; linear]`.
    fn momentum(&mut self) -> Vector6<f64>;
    /// Scale every base spring's stiffness to `scale` × its model value from
    /// now on (a drifting base, `[faults] base_stiffness_drift`).
    fn set_base_stiffness_scale(&mut self, scale: f64);
}

/// Build a plant from the truth model, starting at rest at the independent
/// configuration `q0` (length `model.nq()`, base coordinates first).
pub fn build(model: &Model, options: &PlantOptions, q0: &[f64]) -> Result<Box<dyn Plant>, PlantError> {
    Ok(match options.kind {
        PlantKind::Rapier => Box::new(rapier::build(model, options, q0)?),
        PlantKind::Reference => Box::new(reference::build(model, options, q0)?),
    })
}
