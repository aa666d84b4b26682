//! `rns-harness`: scenario specs, simulated plants, the closed loop,
//! metrics and criteria, golden snapshots, MCAP logs and reports.
//!
//! Flow: [`validate::load`] (spec file → checked [`validate::Scenario`]s) →
//! [`runner::run_all`] (closed loop per scenario and mode, each tick into a
//! [`stream::Recording`]: online metrics, bounded [`trace::Trace`], golden
//! traces, MCAP log spooled by [`spool`]) →
//! [`runner::evaluate`] (criteria over the runs' metrics) → [`golden`] (snapshot check) →
//! [`report`], [`record`], [`plot`], [`page`] (matrix, results.json, junit.xml, MCAP, SVG,
//! index.html), written atomically ([`output`]).
//! [`pipeline`] strings them together for the command line.

pub mod claims;
pub mod convergence;
pub mod criteria;
pub mod diagnostic;
pub mod docs;
pub mod env;
pub mod faults;
pub mod fmt;
pub mod golden;
pub mod loop_stability;
pub mod metrics;
pub mod motion_check;
pub mod numbers;
pub mod output;
pub mod overrides;
pub mod page;
pub mod pipeline;
pub mod plant;
pub mod plot;
pub mod record;
pub mod report;
pub mod robots;
pub mod runner;
pub mod scaffold;
pub mod spec;
pub mod spec_hash;
pub mod spool;
pub mod stream;
pub mod sweep;
pub mod trace;
pub mod trajectory;
pub mod unit;
pub mod validate;
