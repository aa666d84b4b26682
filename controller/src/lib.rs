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
//! [`forward_dynamics`], [`ltl`] (H = LᵀL, cheap on a tree's sparsity),
//! [`ltl_tree`] (its trailing part packed on a known tree, left-looking)
//! and [`coupling`] for independent coordinates (with
//! their own workspace, [`IndependentData`]).
//!
//! Model loading ([`Model::load`], `models/README.md`), one step per file:
//! [`urdf_source`] (the XML pass: positions, located attribute errors,
//! visuals dropped), [`variant`] and [`variant_source`] (the variant file and
//! its positions), [`virtual_base`] (base coordinates declared in the
//! variant), [`lock`] (locked joints), [`inertia_check`] (which inertias are
//! accepted, repaired or rejected), [`urdf`] (the tree), [`cable`] (cables
//! chosen for couplings), [`overrides`] (parameter overrides and their
//! validator). Every independent error comes back at once in [`ModelErrors`].

// Index loops read like the equations in numeric code.
#![allow(clippy::needless_range_loop)]

pub mod base_pivot;
pub mod base_tuning;
pub mod cable;
pub mod cholesky;
pub mod control;
pub mod coupling;
pub(crate) mod coupling_spec;
pub mod crba;
pub mod data;
pub mod equilibrium;
pub mod error;
pub mod forward_dynamics;
pub(crate) mod fused_dynamics;
pub mod gravity;
pub mod independent_data;
pub mod inertia_check;
pub mod kinematics;
pub mod lock;
pub mod ltl;
pub mod ltl_tree;
pub mod model;
pub mod overrides;
pub mod partition;
pub mod reactionless_path;
pub mod reduced_coupling;
pub mod rnea;
pub mod spatial;
#[cfg(test)]
mod test_rand;
pub mod urdf;
pub mod urdf_source;
pub mod variant;
pub mod variant_source;
pub mod velocity_term;
pub mod virtual_base;

pub use data::Data;
pub use error::{ModelError, ModelErrors};
pub use independent_data::IndependentData;
pub use model::{Model, ModelOverrides};
pub use partition::{Partition, Set};
