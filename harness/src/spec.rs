//! The scenario file format (`specs/*.toml`), as serde types.
//!
//! These types are the single source of the format: `cargo xtask schema`
//! generates `specs/scenario.schema.json` from them (doc comments become the
//! schema's descriptions) and the defaults table of docs/spec-format.md from
//! that schema. Where a table belongs to a library, the library's type is
//! used directly: `[truth]`/`[belief]` are `rns_controller::ModelOverrides`,
//! `[plant]` is [`crate::plant::PlantOptions`], the controller options are
//! the controller crate's enums and defaults, and `[controller.law.<name>]`
//! is the registered law's own parameter type. Only what no library knows
//! lives here: per-group gains, the trajectory, phases, criteria and sweeps.
//! Every table denies unknown fields. Parsing gives a [`Spec`];
//! [`crate::validate`] checks it against the robot model and turns it into
//! a runnable [`crate::validate::Scenario`].

use std::collections::BTreeMap;

use rns_controller::control::{
    BaseState, CompensatingReference, KdPolicy, PinvWeights, Registry, VelocityTerm, DEFAULT_SIGMA_THRESHOLD,
};
use rns_controller::ModelOverrides;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::plant::PlantOptions;

/// One scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// Robot variant: a name (`justin` → `models/justin.toml`, `testbot/testbot_standing` →
    /// `models/testbot/testbot_standing.toml`) or a path relative to the spec file.
    pub robot: String,
    pub scenario: ScenarioSection,
    /// Parameter overrides for the plant (the "real robot", the truth).
    #[serde(default)]
    pub truth: ModelOverrides,
    /// Parameter overrides for the controller's model (its belief).
    #[serde(default)]
    pub belief: ModelOverrides,
    /// The simulated robot.
    #[serde(default)]
    pub plant: PlantOptions,
    pub controller: ControllerSection,
    #[serde(default)]
    pub initial: Initial,
    /// Point-to-point segments of the driven joints.
    #[serde(default)]
    pub trajectory: Vec<Segment>,
    /// Named time windows `[start, end)`: seconds, `"end"` or `"end-<s>"` (relative to the
    /// end of the run); half-open, a window reaching the end is closed. `acceleration`,
    /// `deceleration` and `settling` are derived from the trajectory unless given here;
    /// `all` is the whole run and cannot be redefined.
    #[serde(default)]
    pub phases: BTreeMap<String, [PhaseTime; 2]>,
    /// Pass criteria; a criterion that cannot be evaluated fails.
    #[serde(default)]
    pub criteria: Vec<Criterion>,
    /// Injected faults (sensor delay and dropout, encoder bias, weak or failed actuators,
    /// base stiffness drift), seeded and deterministic; none when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub faults: Option<crate::faults::Faults>,
    /// Expand this spec into several named cases.
    #[serde(default)]
    pub sweep: Option<Sweep>,
}

/// A phase boundary: seconds, `"end"`, or `"end-<seconds>"`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(untagged)]
pub enum PhaseTime {
    Seconds(f64),
    /// `"end"` or `"end-0.5"`.
    FromEnd(String),
}

impl PhaseTime {
    /// The time in s for a run of `duration` s, or what is wrong.
    pub fn resolve(&self, duration: f64) -> Result<f64, String> {
        match self {
            PhaseTime::Seconds(t) => Ok(*t),
            PhaseTime::FromEnd(s) => {
                let rest = s.trim().strip_prefix("end").ok_or_else(|| format!("`{s}` is not `end` or `end-<s>`"))?;
                let rest = rest.trim();
                if rest.is_empty() {
                    return Ok(duration);
                }
                let back: f64 = rest
                    .strip_prefix('-')
                    .map(str::trim)
                    .and_then(|x| x.parse().ok())
                    .ok_or_else(|| format!("`{s}` is not `end` or `end-<s>`"))?;
                Ok(duration - back)
            }
        }
    }
}

/// `[scenario]`: identity and length of the run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSection {
    /// Unique name: `[a-z0-9_-]+`; the golden file is `golden/<name>.snap`.
    pub name: String,
    /// What the scenario shows (reports; not part of the numbers).
    #[serde(default)]
    pub description: String,
    /// Labels for selecting and grouping scenarios.
    #[serde(default)]
    pub tags: Vec<String>,
    /// Simulated time, s: at most 600 s (`MAX_DURATION`) unless `allow_long = true`.
    pub duration: f64,
    /// Allow a `duration` above 600 s (a long run is slow: say so on purpose).
    // Left out of the serialised spec when false (the spec hash stays that of
    // a spec without it); the schema still states the default.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    #[schemars(extend("default" = false))]
    pub allow_long: bool,
}

/// The longest simulated run without `allow_long = true`, s: 400× the paper's
/// 1.5 s experiments, about 4 minutes of a Justin run at dt = 5e-4 per mode.
pub const MAX_DURATION: f64 = 600.0;
/// The most control ticks of one run, even with `allow_long` (1e9 ticks: 11.6 days at 1 kHz).
pub const MAX_TICKS: f64 = 1e9;
/// The fastest control rate, Hz: 30× the paper's 3 kHz loop.
pub const MAX_RATE: f64 = 1e5;
/// The most cases one sweep may expand to.
pub const MAX_SWEEP_CASES: usize = 1_000;

/// Kp (and constant Kd) per group: one value per joint of the group.
pub type PerGroup = BTreeMap<String, Vec<f64>>;

fn default_modes() -> Vec<String> {
    vec!["off".into(), "rns".into()]
}
fn default_rate() -> f64 {
    1000.0
}
fn default_sigma() -> f64 {
    DEFAULT_SIGMA_THRESHOLD
}
fn is_identity(w: &PinvWeights) -> bool {
    *w == PinvWeights::Identity
}

/// `[controller]`: the control laws and their gains.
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
    pub kp: PerGroup,
    /// Optional scale on a group's Kp (sweeps use it: `controller.kp_scale.left_arm`).
    #[serde(default)]
    pub kp_scale: BTreeMap<String, f64>,
    /// Kd: `{ kind = "constant", kd = { <group> = [..] } }` (Nm·s/rad per joint) or
    /// `{ kind = "double_diagonalization", zeta = 0.7 }` (with `from = "unscaled"`: designed for
    /// the Kp before `kp_scale`, so scaling P leaves D unchanged).
    pub kd: KdPolicy<PerGroup>,
    /// Control laws to run and compare (registered names: `off`, `rns`, `rns_feedback`, ...).
    #[serde(default = "default_modes")]
    pub modes: Vec<String>,
    /// Base coordinates in the controller's model: `measured` or `assumed_zero` (the paper).
    #[serde(default)]
    pub base_state: BaseState,
    /// Which velocity multiplies C(q, q̇) in the velocity term: `desired` (the paper) or `measured`.
    #[serde(default)]
    pub velocity_term: VelocityTerm,
    /// The compensating subsystem's reference: `regulate` (velocity 0 at the initial pose, the
    /// paper) or `track` (integrate the commanded compensating acceleration).
    #[serde(default)]
    pub compensating_reference: CompensatingReference,
    /// Below this σ_min(H_bc) the pseudo-inverse is damped.
    #[serde(default = "default_sigma")]
    pub sigma_threshold: f64,
    /// Weights W of the compensating pseudo-inverse (minimum ‖q̈_c‖_W): `identity` (the
    /// paper), `kp`, `inertia` (H_cc, dynamically consistent) or `{ diagonal = [..] }`.
    #[serde(default, skip_serializing_if = "is_identity")]
    pub pinv_weights: PinvWeights,
    /// Base coordinates whose reaction the compensation nulls (empty = all),
    /// e.g. the attitude rows of a free-floating base: `["float_roll", "float_pitch", "float_yaw"]`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub nulled_base: Vec<String>,
    /// Each law's own parameters, `[controller.law.<name>]`.
    #[serde(default, skip_serializing_if = "LawTables::is_empty")]
    pub law: LawTables,
}

/// `[controller.law.<name>]` tables, keyed by law name; each table is the
/// registered law's parameter type (its schema comes from that type).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct LawTables(pub BTreeMap<String, toml::Table>);

impl LawTables {
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

impl JsonSchema for LawTables {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "LawTables".into()
    }
    fn json_schema(generator: &mut schemars::SchemaGenerator) -> schemars::Schema {
        let mut props = serde_json::Map::new();
        for law in Registry::builtin().laws() {
            let mut s = law.params_schema(generator);
            s.insert("description".into(), format!("Parameters of `{}`: {}.", law.name, law.summary).into());
            props.insert(law.name.clone(), s.to_value());
        }
        schemars::json_schema!({
            "type": "object",
            "description": "Parameters per control law; a law of one's own adds its table.",
            "properties": props,
            "additionalProperties": { "type": "object" },
        })
    }
}

pub use crate::unit::Unit;

/// `[initial]`: the configuration at t = 0 (the robot starts at rest).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// A named pose of the robot variant (`[poses.*]` in `models/<robot>.toml`); none = all zero.
    #[serde(default)]
    pub pose: Option<String>,
    /// Unit of `joints` (required when `joints` is not empty; `deg` only for revolute joints: under `rad` a prismatic joint's value is in m).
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
    /// Unit of `by` / `to` (`deg` only for a revolute joint: under `rad` a prismatic joint's value is in m).
    pub unit: Unit,
    pub profile: Profile,
    /// Allow a peak speed above the joint's URDF velocity limit (otherwise an error).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub allow_over_limit: bool,
}

/// Two modes compared by `reduction = 1 − of / against`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Reduction {
    /// The improved mode, e.g. `rns`.
    pub of: String,
    /// The baseline, e.g. `off`.
    pub against: String,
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
    /// The mode whose metric is bounded (or give `reduction`).
    #[serde(default)]
    pub mode: Option<String>,
    /// The reduction `1 − of/against` that is bounded (or give `mode`).
    #[serde(default)]
    pub reduction: Option<Reduction>,
    /// Pass when the value is ≥ this.
    #[serde(default)]
    pub at_least: Option<f64>,
    /// Pass when the value is ≤ this.
    #[serde(default)]
    pub at_most: Option<f64>,
    /// Pass when the value is in `[low, high]`.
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
        /// Number of draws, 1..=1000.
        count: usize,
        /// Uniform ranges per key.
        ranges: BTreeMap<String, [f64; 2]>,
    },
    /// Explicit cases, in order: each a table of key = value, named from its
    /// keys' leaves (e.g. one factor at a time), or `{ name, set }`.
    Cases { cases: Vec<SweepCase> },
}

/// One case of a `kind = "cases"` sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(untagged)]
pub enum SweepCase {
    /// Named: `{ name = "delay-1", set = { "faults.sensor_delay" = 1 } }`.
    Named(NamedCase),
    /// `--set` paths and values, the case named from their leaves:
    /// `{ "controller.velocity_term" = false }` is `velocity_term=false`.
    Sets(#[schemars(with = "BTreeMap<String, serde_json::Value>")] BTreeMap<String, toml::Value>),
}

/// A case of a `kind = "cases"` sweep with a name of its own.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct NamedCase {
    /// The case's name after `@` (`[a-z0-9_-]+`).
    pub name: String,
    /// `--set` paths and values of this case (empty: the spec as written).
    #[serde(default)]
    #[schemars(with = "BTreeMap<String, serde_json::Value>")]
    pub set: BTreeMap<String, toml::Value>,
}

/// The JSON Schema of the spec format.
pub fn json_schema() -> String {
    let schema = schemars::schema_for!(Spec);
    let mut s = serde_json::to_string_pretty(&schema).expect("schema serialises");
    s.push('\n');
    s
}
