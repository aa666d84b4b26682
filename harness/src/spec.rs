//! The scenario file format (`specs/*.toml`), as serde types.
//!
//! These types are the single source of the format: `docs/spec-format.md`
//! describes them and `cargo xtask schema` generates
//! `specs/scenario.schema.json` from them (doc comments become the schema's
//! descriptions). Every table denies unknown fields. Parsing gives a [`Spec`];
//! [`crate::validate`] checks it against the robot model and turns it into a
//! runnable [`crate::validate::Scenario`].
//!
//! The plant's options and the model overrides are mirrored here (instead of
//! using `harness::plant::PlantOptions` and `rns_controller::ModelOverrides`
//! directly) so that the schema can be derived; the `into_*` conversions
//! name every field, so a field added to either contract fails to compile
//! here until the mirror follows.

use std::collections::BTreeMap;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// One scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// Robot variant: a name (`justin` → `models/justin.toml`) or a path relative to the spec file.
    pub robot: String,
    pub scenario: ScenarioSection,
    /// Parameter overrides for the plant (the "real robot", the truth).
    #[serde(default)]
    pub truth: Overrides,
    /// Parameter overrides for the controller's model (its belief).
    #[serde(default)]
    pub belief: Overrides,
    #[serde(default)]
    pub plant: PlantSection,
    pub controller: ControllerSection,
    #[serde(default)]
    pub initial: Initial,
    /// Point-to-point segments of the driven joints.
    #[serde(default)]
    pub trajectory: Vec<Segment>,
    /// Named time windows `[start, end]` in s; `acceleration`, `deceleration`
    /// and `settling` are derived from the trajectory unless given here; `all`
    /// is the whole run and cannot be redefined.
    #[serde(default)]
    pub phases: BTreeMap<String, [f64; 2]>,
    /// Pass criteria; a criterion that cannot be evaluated fails.
    #[serde(default)]
    pub criteria: Vec<Criterion>,
    /// Expand this spec into several named cases.
    #[serde(default)]
    pub sweep: Option<Sweep>,
}

/// `[scenario]`: identity and length of the run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSection {
    /// Unique name: `[a-z0-9_-]+`; the golden file is `golden/<name>.snap`.
    pub name: String,
    #[serde(default)]
    pub description: String,
    #[serde(default)]
    pub tags: Vec<String>,
    /// Simulated time, s.
    pub duration: f64,
}

/// Model parameter overrides (mirror of `rns_controller::ModelOverrides`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Overrides {
    /// Scale on every link's mass and inertia.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_scale: Option<f64>,
    /// Scale on the named links' mass and inertia (after `mass_scale`).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub link_mass_scale: BTreeMap<String, f64>,
    /// Links whose mass is dropped (e.g. hands not in the model).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub unmodelled: Vec<String>,
    /// Extra masses fixed to links (e.g. a hand the model does not know).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub payloads: Vec<Payload>,
    /// Scale on every base coordinate's stiffness.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_stiffness_scale: Option<f64>,
    /// Scale on every base coordinate's damping.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_damping_scale: Option<f64>,
    /// Gravity replacement, m/s².
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity: Option<[f64; 3]>,
}

/// A mass fixed to a link.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Payload {
    pub link: String,
    /// kg.
    pub mass: f64,
    /// Centre of mass in the link frame, m.
    #[serde(default)]
    pub com: [f64; 3],
    /// Principal moments about the CoM (link axes), kg·m².
    #[serde(default)]
    pub inertia: [f64; 3],
}

impl Overrides {
    pub fn to_model(&self) -> rns_controller::ModelOverrides {
        let Overrides {
            mass_scale,
            link_mass_scale,
            unmodelled,
            payloads,
            base_stiffness_scale,
            base_damping_scale,
            gravity,
        } = self.clone();
        rns_controller::ModelOverrides {
            mass_scale,
            link_mass_scale,
            unmodelled,
            payloads: payloads
                .into_iter()
                .map(|Payload { link, mass, com, inertia }| rns_controller::model::Payload { link, mass, com, inertia })
                .collect(),
            base_stiffness_scale,
            base_damping_scale,
            gravity,
        }
    }
}

/// Which simulator (mirror of `harness::plant::PlantKind`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum PlantKind {
    /// rapier3d-f64 reduced-coordinate multibody.
    #[default]
    Rapier,
    /// The project's own forward dynamics (RK4) on a separate model instance.
    Reference,
}

/// Default plant step, s (a 1 kHz control period is 4 steps): the plant's
/// measured suite default (`harness::plant::DEFAULT_DT`).
pub const DEFAULT_DT: f64 = crate::plant::DEFAULT_DT;

fn default_dt() -> f64 {
    DEFAULT_DT
}
fn one() -> usize {
    crate::plant::DEFAULT_SUBSTEPS
}

/// `[plant]`: the simulated robot (mirror of `harness::plant::PlantOptions`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PlantSection {
    #[serde(default)]
    pub kind: PlantKind,
    /// Integration step, s; the control period must be a whole number of steps.
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// rapier's internal substeps per `dt`.
    #[serde(default = "one")]
    pub substeps: usize,
    /// Viscous friction per actuated joint, Nm·s/rad (empty = none; one value = all joints).
    #[serde(default)]
    pub viscous_friction: Vec<f64>,
    /// Coulomb friction per actuated joint, Nm (empty = none; one value = all joints).
    #[serde(default)]
    pub coulomb_friction: Vec<f64>,
    /// Saturate torques at the URDF effort limits.
    #[serde(default)]
    pub torque_limits: bool,
    /// Seeded sensor noise (none when absent).
    #[serde(default)]
    pub noise: Option<Noise>,
    /// Encoder resolution, rad (0 = exact).
    #[serde(default)]
    pub encoder_resolution: f64,
    /// Coulomb friction is smoothed as −F_c·tanh(q̇ / v_c); v_c in rad/s.
    #[serde(default = "default_coulomb_velocity")]
    pub coulomb_velocity: f64,
}

fn default_coulomb_velocity() -> f64 {
    0.05
}

impl Default for PlantSection {
    fn default() -> Self {
        PlantSection {
            kind: PlantKind::default(),
            dt: DEFAULT_DT,
            substeps: crate::plant::DEFAULT_SUBSTEPS,
            viscous_friction: Vec::new(),
            coulomb_friction: Vec::new(),
            torque_limits: false,
            noise: None,
            encoder_resolution: 0.0,
            coulomb_velocity: default_coulomb_velocity(),
        }
    }
}

/// Sensor noise (mirror of `harness::plant::NoiseOptions`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Noise {
    /// ChaCha8 seed.
    pub seed: u64,
    /// Joint position noise σ, rad.
    #[serde(default)]
    pub q_std: f64,
    /// Joint velocity noise σ, rad/s.
    #[serde(default)]
    pub qd_std: f64,
    /// Base torque sensor noise σ, Nm.
    #[serde(default)]
    pub base_torque_std: f64,
}

impl PlantSection {
    pub fn to_options(&self) -> crate::plant::PlantOptions {
        let PlantSection {
            kind,
            dt,
            substeps,
            viscous_friction,
            coulomb_friction,
            torque_limits,
            noise,
            encoder_resolution,
            coulomb_velocity,
        } = self.clone();
        crate::plant::PlantOptions {
            kind: match kind {
                PlantKind::Rapier => crate::plant::PlantKind::Rapier,
                PlantKind::Reference => crate::plant::PlantKind::Reference,
            },
            dt,
            substeps,
            viscous_friction,
            coulomb_friction,
            torque_limits,
            noise: noise.map(|Noise { seed, q_std, qd_std, base_torque_std }| crate::plant::NoiseOptions {
                seed,
                q_std,
                qd_std,
                base_torque_std,
            }),
            encoder_resolution,
            coulomb_velocity,
        }
    }
}

/// A controller mode (mirror of `rns_controller::control::Mode`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Augmented PD, no compensating feedforward.
    Off,
    /// The paper's Reaction Null Space feedforward.
    Rns,
    /// RNS with the feedback terms decomposed through the RNS as well.
    RnsFeedback,
}

impl Mode {
    pub const ALL: [Mode; 3] = [Mode::Off, Mode::Rns, Mode::RnsFeedback];
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Off => "off",
            Mode::Rns => "rns",
            Mode::RnsFeedback => "rns_feedback",
        }
    }
    pub fn parse(s: &str) -> Option<Mode> {
        Mode::ALL.into_iter().find(|m| m.as_str() == s)
    }
    pub fn to_control(self) -> rns_controller::control::Mode {
        match self {
            Mode::Off => rns_controller::control::Mode::Off,
            Mode::Rns => rns_controller::control::Mode::Rns,
            Mode::RnsFeedback => rns_controller::control::Mode::RnsFeedback,
        }
    }
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

fn default_modes() -> Vec<Mode> {
    vec![Mode::Off, Mode::Rns]
}
fn default_rate() -> f64 {
    1000.0
}
fn default_sigma() -> f64 {
    1e-3
}

/// `[controller]`: the control law and its gains.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ControllerSection {
    /// Control rate, Hz.
    #[serde(default = "default_rate")]
    pub rate: f64,
    /// Groups of the driven subsystem (they follow the trajectory).
    pub driven: Vec<String>,
    /// Groups of the compensating subsystem.
    pub compensating: Vec<String>,
    /// Kp per group, one value per joint of the group, Nm/rad; every actuated joint needs one.
    pub kp: BTreeMap<String, Vec<f64>>,
    /// Optional scale on a group's Kp (sweeps use it: `controller.kp_scale.left_arm`).
    #[serde(default)]
    pub kp_scale: BTreeMap<String, f64>,
    pub kd: Kd,
    /// Modes to run and compare.
    #[serde(default = "default_modes")]
    pub modes: Vec<Mode>,
    #[serde(default)]
    pub base_state: BaseState,
    #[serde(default)]
    pub velocity_term: VelocityTerm,
    #[serde(default)]
    pub compensating_reference: CompensatingReference,
    /// Below this σ_min(H_bc) the pseudo-inverse is damped.
    #[serde(default = "default_sigma")]
    pub sigma_threshold: f64,
    /// Tuning of mode `rns_feedback` (ignored by the other modes).
    #[serde(default)]
    pub feedback: FeedbackTuning,
    /// Base coordinates whose reaction the compensation nulls (empty = all),
    /// e.g. the attitude rows of a free-floating base: `["float_roll", "float_pitch", "float_yaw"]`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub nulled_base: Vec<String>,
}

/// `[controller.feedback]` (mirror of `rns_controller::control::FeedbackTuning`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct FeedbackTuning {
    /// ω_ret, rad/s: the critically damped range-space return of the compensating subsystem (0 = null space only).
    pub range_return_omega: f64,
    /// k_m, 1/s: coupling-momentum feedback gain (0 = off).
    pub momentum_gain: f64,
}

impl Default for FeedbackTuning {
    fn default() -> Self {
        let rns_controller::control::FeedbackTuning { range_return_omega, momentum_gain } =
            rns_controller::control::FeedbackTuning::default();
        FeedbackTuning { range_return_omega, momentum_gain }
    }
}

/// The Kd policy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Kd {
    /// Constant diagonal: per group, one value per joint, Nm·s/rad.
    Constant { kd: BTreeMap<String, Vec<f64>> },
    /// Configuration-dependent Kd by double diagonalisation of (H, Kp) with damping ratio ζ.
    DoubleDiagonalization { zeta: f64 },
}

/// Base coordinates in the controller's model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum BaseState {
    /// Use the measured deflection and rate.
    #[default]
    Measured,
    /// Assume the base does not move (the paper).
    AssumedZero,
}

/// Which velocity multiplies C(q, q̇) in the velocity term.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum VelocityTerm {
    /// Desired velocities (the paper).
    #[default]
    Desired,
    Measured,
}

/// The compensating subsystem's reference.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum CompensatingReference {
    /// Velocity 0 at the initial pose (the paper).
    #[default]
    Regulate,
    /// Integrate the commanded compensating acceleration.
    Track,
}

/// Angle unit; stated explicitly wherever angles are given.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Unit {
    Deg,
    Rad,
}

impl Unit {
    pub fn to_rad(self, v: f64) -> f64 {
        match self {
            Unit::Deg => v.to_radians(),
            Unit::Rad => v,
        }
    }
}

/// `[initial]`: the configuration at t = 0 (the robot starts at rest).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// A named pose of the robot variant (`[poses.*]` in models/<robot>.toml); none = all zero.
    #[serde(default)]
    pub pose: Option<String>,
    /// Unit of `joints` (required when `joints` is not empty).
    #[serde(default)]
    pub unit: Option<Unit>,
    /// Joint values applied on top of the pose.
    #[serde(default)]
    pub joints: BTreeMap<String, f64>,
    /// Initial base deflection: `equilibrium` (static, under gravity, in the
    /// plant's truth model: no start-up transient) or `rest` (the springs' rest positions).
    #[serde(default)]
    pub base: InitialBase,
}

/// Initial base deflection.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum InitialBase {
    #[default]
    Equilibrium,
    Rest,
}

/// Interpolation profile of a segment.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Profile {
    /// s(τ) = 3τ² − 2τ³: zero end velocities, acceleration jumps at both ends.
    Cubic,
    /// s(τ) = 10τ³ − 15τ⁴ + 6τ⁵: zero end velocities and accelerations.
    Quintic,
}

/// A point-to-point motion of one driven joint. Give exactly one of `by` (relative) and `to` (absolute).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Segment {
    pub joint: String,
    /// Start time, s.
    pub start: f64,
    /// Duration, s.
    pub duration: f64,
    /// Relative target: the joint moves by this much from where the previous segment left it.
    #[serde(default)]
    pub by: Option<f64>,
    /// Absolute target.
    #[serde(default)]
    pub to: Option<f64>,
    /// Unit of `by` / `to`.
    pub unit: Unit,
    pub profile: Profile,
}

/// Two modes compared by `reduction = 1 − of / against`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Reduction {
    /// The improved mode, e.g. `rns`.
    pub of: Mode,
    /// The baseline, e.g. `off`.
    pub against: Mode,
}

/// A pass criterion: a metric of one `mode` or the `reduction` between two
/// modes, and exactly one bound (`at_least`, `at_most`, `between`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Criterion {
    /// Label in reports (default: derived from the metric).
    #[serde(default)]
    pub name: Option<String>,
    /// `<signal>.<statistic>[.<phase>]`, see docs/spec-format.md.
    pub metric: String,
    #[serde(default)]
    pub mode: Option<Mode>,
    #[serde(default)]
    pub reduction: Option<Reduction>,
    #[serde(default)]
    pub at_least: Option<f64>,
    #[serde(default)]
    pub at_most: Option<f64>,
    #[serde(default)]
    pub between: Option<[f64; 2]>,
}

/// `[sweep]`: one case per grid point (cartesian product) or per seeded random draw.
/// Keys are `--set` paths into this spec, e.g. `"controller.kp_scale.left_arm"`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Sweep {
    Grid {
        /// Values per key; cases are the cartesian product in key order.
        #[schemars(with = "BTreeMap<String, Vec<serde_json::Value>>")]
        values: BTreeMap<String, Vec<toml::Value>>,
    },
    Random {
        seed: u64,
        count: usize,
        /// Uniform ranges per key.
        ranges: BTreeMap<String, [f64; 2]>,
    },
}

/// The JSON Schema of the spec format.
pub fn json_schema() -> String {
    let schema = schemars::schema_for!(Spec);
    let mut s = serde_json::to_string_pretty(&schema).expect("schema serialises");
    s.push('\n');
    s
}
