//! H(q), `c = C(q, q̇) q̇_ref` and g(q) together in full coordinates (the
//! control tick's dynamics): [`crate::crba`], [`crate::velocity_term`] and
//! g from the composite inertias ([`crate::gravity::gravity_acceleration`],
//! [`crate::gravity::gravity_torque`]) interleaved body by body in
//! one outward and one inward pass, instead of seven passes over the tree.
//!
//! ```text
//! outward, i = 0, 1, …:   X_up,i = X_J(q_i) X_tree,i;  IC_i = I_i;
//!                         v_i, w_i, a_i, f_i;  a_g,i = E_i a_g,p
//! inward,  i = n−1, …, 0: c_i = S_iᵀ f_i, f_p += X_upᵀ f_i;
//!                         IC_i is complete (every body after i in the
//!                         order has been added): column i of H,
//!                         g_i = S_iᵀ IC_i a_g,i;  IC_p += X_upᵀ IC_i X_up
//! ```
//!
//! Every entry of H and c sees the same operations in the same order as in
//! the separate algorithms (the inward sums run over i in the same
//! descending order, and each entry of H is written once, whichever column
//! comes first), so they are [`crate::crba::crba`]'s and
//! [`crate::velocity_term::velocity_term`]'s bit for bit; g is the
//! composite-inertia formula's, which rounds differently from
//! [`crate::gravity::gravity`]'s Newton–Euler pass (measured 4e-16
//! relative; `tests/dynamics.rs`: `fused_dynamics_equal_the_separate_calls`).
//! What is saved is the second transform pass and, for every body, the
//! loads of X_up and IC_i in passes of their own: on Justin, in independent
//! coordinates (reduction included), 3.17 µs against 3.56-3.58 µs for the
//! passes it replaced, in paired runs of the dynamics bench (README).
#![allow(non_snake_case)]

use crate::crba::{add_composite_to_parent, column};
use crate::data::Data;
use crate::gravity::{gravity_acceleration, gravity_torque};
use crate::model::Model;
use crate::velocity_term::{inward, outward};

/// H into `data.H`, c into `data.c`, g into `data.g` at (q, q̇, q̇_ref), full
/// coordinates; the composite inertias stay in `data.IC`. The caller has
/// checked the sizes.
pub(crate) fn dynamics(model: &Model, data: &mut Data, q: &[f64], qd: &[f64], qd_ref: &[f64]) {
    let n = model.nq_full();
    for (i, body) in model.bodies.iter().enumerate() {
        data.X_up[i] = body.X_up(q[i]);
        data.IC[i] = body.inertia;
        outward(model, data, i, qd[i], qd_ref[i]);
        gravity_acceleration(model, data, i);
    }
    // memset; DMatrix::fill goes through a slower element iterator.
    data.H.as_mut_slice().fill(0.0);
    for i in (0..n).rev() {
        inward(model, data, i);
        column(model, data, i);
        gravity_torque(model, data, i);
        add_composite_to_parent(model, data, i);
    }
}
