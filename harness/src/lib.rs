//! `rns-harness`: scenario specs, simulated plants, the closed loop,
//! metrics and criteria, golden snapshots, MCAP logs and reports.

pub mod plant;
