//! The plug-in point for control laws: [`ControlLaw`], what a law is built
//! from ([`BuildContext`] and its own parameter table) and how it is
//! registered ([`LawSpec`]).
//!
//! A law is a small state machine the [`super::Controller`] calls once per
//! tick with a [`Tick`] context. The context holds the measured state, the
//! driven reference and the desired state the controller derived from it,
//! and computes on request, lazily and at most once per tick, what laws are
//! made of: the dynamics H, c (for the velocity reference the law asks for)
//! and g; H_bc⁺ with the configured nulled base rows; the RNS acceleration
//! of eq. (10); the feedforward of eq. (11); the gains and the PD feedback.
//! The law fills `tau_ff` and `tau_fb`; the controller adds them, checks
//! them and computes the diagnostics. Everything is allocation-free after
//! the first tick, and so must a law's own tick be (its workspace is
//! allocated in its `build`).
//!
//! Adding a law: one file with a parameter type (serde `Deserialize`,
//! `Default`, and `schemars::JsonSchema` when the `schema` feature is on) and
//! a type implementing [`ControlLaw`], plus one [`super::Registry::register`]
//! call. docs/adding-a-law.md walks through it.

use std::sync::Arc;

use serde::de::DeserializeOwned;

use super::{ControlError, ControllerConfig, Tick};
use crate::error::FieldError;
use crate::model::Model;
use crate::partition::Partition;

pub use super::VelocityTerm as VelocityRef;

/// A control law: fills the torques of one tick and keeps its own state.
pub trait ControlLaw: Send {
    /// Capture the initial state (`q_a`: the measured actuated joints,
    /// independent order). Called by [`super::Controller::reset`] and before
    /// the first tick.
    fn reset(&mut self, _q_a: &[f64], _partition: &Partition) {}

    /// Before the run, for a law that plans ahead: the driven reference of
    /// the whole run and the start state. Called by
    /// [`super::Controller::plan`] after the reset; the default does nothing.
    /// May allocate (it is not part of the tick).
    fn plan(&mut self, _ctx: &PlanContext<'_>) -> Result<(), ControlError> {
        Ok(())
    }

    /// One tick: fill `tick.out.tau_ff` and `tick.out.tau_fb`, from the
    /// steps of [`Tick`]. Allocation-free.
    fn tick(&mut self, tick: &mut Tick<'_>) -> Result<(), ControlError>;
}

/// The driven reference at t: (q_r, q̇_r, q̈_r) into the three slices.
pub type ReferenceAt<'a> = dyn Fn(f64, &mut [f64], &mut [f64], &mut [f64]) + 'a;

/// The driven reference ahead of time: at t = k·period, k = 0..=ticks, or at
/// any t in between.
pub struct Preview<'a> {
    pub period: f64,
    pub ticks: usize,
    /// (q_r, q̇_r, q̈_r) at t into the three slices (driven order).
    pub reference: &'a ReferenceAt<'a>,
    /// A text that determines `reference` completely (the harness: its
    /// trajectory, printed exactly), or None. Two previews with the same
    /// identity are the same function of t, so a law may reuse what it
    /// planned for one on the other (`rns_return`'s holonomy plan:
    /// [`crate::control::plan_cache`]).
    pub identity: Option<&'a str>,
}

/// What [`ControlLaw::plan`] sees.
pub struct PlanContext<'a> {
    /// The model the controller believes in.
    pub model: &'a Model,
    pub partition: &'a Partition,
    pub config: &'a ControllerConfig,
    /// The start: full independent coordinates (base, then actuated).
    pub q0: &'a [f64],
    pub preview: &'a Preview<'a>,
}

/// What a law is built from (besides its own parameters).
pub struct BuildContext<'a> {
    pub model: &'a Model,
    pub partition: &'a Partition,
    /// The options every law shares (groups, gains, Kd, velocity term, ...).
    pub config: &'a ControllerConfig,
}

impl BuildContext<'_> {
    /// Number of base coordinates.
    pub fn nb(&self) -> usize {
        self.model.nb()
    }
    /// Number of actuated joints.
    pub fn na(&self) -> usize {
        self.model.nq() - self.model.nb()
    }
    /// Number of compensating joints.
    pub fn nc(&self) -> usize {
        self.partition.c.len()
    }
}

/// The parameter type of a law: read from `[controller.law.<name>]`, with a
/// JSON Schema when the `schema` feature is on.
pub trait LawParams: DeserializeOwned + Default + MaybeSchema + 'static {}
impl<T: DeserializeOwned + Default + MaybeSchema + 'static> LawParams for T {}

/// `schemars::JsonSchema` when the `schema` feature is on, nothing otherwise.
#[cfg(feature = "schema")]
pub trait MaybeSchema: schemars::JsonSchema {}
#[cfg(feature = "schema")]
impl<T: schemars::JsonSchema> MaybeSchema for T {}
/// `schemars::JsonSchema` when the `schema` feature is on, nothing otherwise.
#[cfg(not(feature = "schema"))]
pub trait MaybeSchema {}
#[cfg(not(feature = "schema"))]
impl<T> MaybeSchema for T {}

/// What building a law gives: the law, or every problem with its parameters.
pub type Built = Result<Box<dyn ControlLaw>, Vec<FieldError>>;

type Build = dyn Fn(&BuildContext, &toml::Table) -> Built + Send + Sync;

/// A registered law: its name (what a scenario's `modes` lists), a one-line
/// summary, and how to build it from its parameter table.
#[derive(Clone)]
pub struct LawSpec {
    pub name: String,
    pub summary: String,
    build: Arc<Build>,
    #[cfg(feature = "schema")]
    schema: fn(&mut schemars::SchemaGenerator) -> schemars::Schema,
}

impl std::fmt::Debug for LawSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LawSpec").field("name", &self.name).field("summary", &self.summary).finish()
    }
}

impl LawSpec {
    /// A law named `name` whose parameters are a `P`; `build` checks them
    /// (errors name fields relative to the law's table) and builds the law.
    pub fn new<P: LawParams>(name: &str, summary: &str, build: fn(&BuildContext, P) -> Built) -> LawSpec {
        let erased = move |ctx: &BuildContext, table: &toml::Table| -> Built {
            let params: P = toml::Value::Table(table.clone())
                .try_into()
                .map_err(|e: toml::de::Error| vec![FieldError::new("", e.message().trim().to_string())])?;
            build(ctx, params)
        };
        LawSpec {
            name: name.to_string(),
            summary: summary.to_string(),
            build: Arc::new(erased),
            #[cfg(feature = "schema")]
            schema: <P as schemars::JsonSchema>::json_schema,
        }
    }

    /// Build the law from its parameter table.
    pub fn build(&self, ctx: &BuildContext, params: &toml::Table) -> Built {
        (self.build)(ctx, params)
    }

    /// The JSON Schema of the law's parameter table.
    #[cfg(feature = "schema")]
    pub fn params_schema(&self, generator: &mut schemars::SchemaGenerator) -> schemars::Schema {
        (self.schema)(generator)
    }
}

/// A law without parameters: `[controller.law.<name>]` must be empty.
#[derive(Clone, Debug, Default, PartialEq, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct NoParams {}
