//! `rns-controller`: the robot model, rigid-body dynamics and the Reaction
//! Null Space control law. Pure nalgebra, no simulator dependency.
//!
//! The split follows Pinocchio and MuJoCo: a [`Model`] is immutable, a
//! [`Data`] is the preallocated workspace of every algorithm, and an
//! algorithm is a function `crba(&model, &mut data, q)`. No algorithm call
//! allocates after `Data::new`.
//!
//! Algorithms, one per file: [`kinematics`] (forward kinematics, centre of
//! mass), [`crba`] (H), [`rnea`] (inverse dynamics), [`gravity`] (g),
//! [`velocity_term`] (c = C(q, q̇) q̇_ref with Ḣ − 2C skew),
//! [`forward_dynamics`], and [`coupling`] for independent coordinates (with
//! their own workspace, [`IndependentData`]).

// Index loops read like the equations in numeric code.
#![allow(clippy::needless_range_loop)]

pub mod cholesky;
pub mod control;
pub mod coupling;
pub mod crba;
pub mod data;
pub mod error;
pub mod forward_dynamics;
pub mod gravity;
pub mod independent_data;
pub mod kinematics;
pub mod model;
pub mod partition;
pub mod rnea;
pub mod spatial;
pub mod urdf;
pub mod variant;
pub mod velocity_term;

pub use data::Data;
pub use error::ModelError;
pub use independent_data::IndependentData;
pub use model::{Model, ModelOverrides};
pub use partition::{Partition, Set};
