//! Independent (coupled) coordinates: `q_full = S q + q_offset`.
//!
//! With S constant, `q̇_full = S q̇`, `q̈_full = S q̈`, and the reduced
//! dynamics are `H_ind = Sᵀ H S`, `c_ind = Sᵀ C(q_full, S q̇) S q̇_ref`,
//! `g_ind = Sᵀ g`, `τ_ind = Sᵀ τ`. `Ḣ_ind − 2 C_ind = Sᵀ (Ḣ − 2C) S` stays
//! skew-symmetric. Forward dynamics in these coordinates keeps the coupling
//! exactly by construction.
//!
//! Every algorithm here expands its inputs into an [`IndependentData`], runs
//! the full-coordinate algorithm in a [`Data`], and reduces the result back
//! into the `IndependentData` (`ind.H`, `ind.c`, `ind.g`, `ind.tau`, `ind.qdd`).

#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector};

use crate::cholesky;
use crate::crba::crba_at_current_transforms;
use crate::data::{check_lengths, Data};
use crate::forward_dynamics::NotPositiveDefinite;
use crate::gravity::{gravity, gravity_from_composite};
use crate::independent_data::IndependentData;
use crate::kinematics::update_joint_transforms;
use crate::model::Model;
use crate::rnea::{rnea, rnea_at_current_transforms};
use crate::velocity_term::{velocity_term, velocity_term_at_current_transforms};

/// `out = S q + q_offset`.
pub fn expand_position(model: &Model, q: &[f64], out: &mut DVector<f64>) {
    out.copy_from(&model.q_offset);
    for &(i, c, s) in &model.S_entries {
        out[i] += s * q[c];
    }
}

/// `out = S q̇` (also for accelerations).
pub fn expand_velocity(model: &Model, qd: &[f64], out: &mut DVector<f64>) {
    out.fill(0.0);
    for &(i, c, s) in &model.S_entries {
        out[i] += s * qd[c];
    }
}

/// `out = Sᵀ v`.
pub fn reduce_vector(model: &Model, v: &DVector<f64>, out: &mut DVector<f64>) {
    out.fill(0.0);
    for &(i, c, s) in &model.S_entries {
        out[c] += s * v[i];
    }
}

/// `out = Sᵀ A S`.
pub fn reduce_matrix(model: &Model, A: &DMatrix<f64>, out: &mut DMatrix<f64>) {
    out.fill(0.0);
    for &(i, a, s) in &model.S_entries {
        for &(j, b, t) in &model.S_entries {
            out[(a, b)] += s * t * A[(i, j)];
        }
    }
}

/// The independent coordinates of a full configuration (drops dependent joints).
pub fn independent_of(model: &Model, q_full: &[f64], out: &mut DVector<f64>) {
    for (c, &i) in model.independent.iter().enumerate() {
        out[c] = q_full[i];
    }
}

/// CRBA at the current transforms: H into `data.H`, `Sᵀ H S` into `ind.H`.
fn crba_reduced(model: &Model, data: &mut Data, ind: &mut IndependentData) {
    crba_at_current_transforms(model, data);
    reduce_matrix(model, &data.H, &mut ind.H);
}

/// Panics clearly when a workspace or an input does not fit the model.
fn check(model: &Model, data: &Data, ind: &IndependentData, vecs: &[(&str, usize)]) {
    let name = &model.name;
    assert!(data.fits(model), "Data does not fit model `{name}`: build it with Data::new(&model)");
    assert!(ind.fits(model), "IndependentData does not fit model `{name}`: build it with IndependentData::new(&model)");
    for &(v, len) in vecs {
        check_lengths(model, &[(v, len, model.nq())]);
    }
}

/// `ind.H = Sᵀ H S` at q (and H of the full system in `data.H`).
pub fn crba_independent(model: &Model, data: &mut Data, ind: &mut IndependentData, q: &[f64]) {
    check(model, data, ind, &[("q", q.len())]);
    expand_position(model, q, &mut ind.q_full);
    update_joint_transforms(model, data, ind.q_full.as_slice());
    crba_reduced(model, data, ind);
}

/// `ind.g = Sᵀ g` at q.
pub fn gravity_independent(model: &Model, data: &mut Data, ind: &mut IndependentData, q: &[f64]) {
    check(model, data, ind, &[("q", q.len())]);
    expand_position(model, q, &mut ind.q_full);
    gravity(model, data, ind.q_full.as_slice());
    reduce_vector(model, &data.g, &mut ind.g);
}

/// `ind.c = C_ind(q, q̇) q̇_ref`.
pub fn velocity_term_independent(
    model: &Model,
    data: &mut Data,
    ind: &mut IndependentData,
    q: &[f64],
    qd: &[f64],
    qd_ref: &[f64],
) {
    check(model, data, ind, &[("q", q.len()), ("qd", qd.len()), ("qd_ref", qd_ref.len())]);
    expand_position(model, q, &mut ind.q_full);
    expand_velocity(model, qd, &mut ind.qd_full);
    expand_velocity(model, qd_ref, &mut ind.qdr_full);
    velocity_term(model, data, ind.q_full.as_slice(), ind.qd_full.as_slice(), ind.qdr_full.as_slice());
    reduce_vector(model, &data.c, &mut ind.c);
}

/// `ind.tau = τ_ind(q, q̇, q̈) = Sᵀ τ(q_full, S q̇, S q̈)`.
pub fn rnea_independent(model: &Model, data: &mut Data, ind: &mut IndependentData, q: &[f64], qd: &[f64], qdd: &[f64]) {
    check(model, data, ind, &[("q", q.len()), ("qd", qd.len()), ("qdd", qdd.len())]);
    expand_position(model, q, &mut ind.q_full);
    expand_velocity(model, qd, &mut ind.qd_full);
    expand_velocity(model, qdd, &mut ind.qdd_full);
    rnea(model, data, ind.q_full.as_slice(), ind.qd_full.as_slice(), ind.qdd_full.as_slice());
    reduce_vector(model, &data.tau, &mut ind.tau);
}

/// `ind.H`, `ind.c = C_ind(q, q̇) q̇_ref` and `ind.g` in one call (the control
/// tick's dynamics). The joint transforms are computed once, and g comes
/// from CRBA's composite inertias; the results equal the separate calls.
pub fn dynamics_independent(
    model: &Model,
    data: &mut Data,
    ind: &mut IndependentData,
    q: &[f64],
    qd: &[f64],
    qd_ref: &[f64],
) {
    check(model, data, ind, &[("q", q.len()), ("qd", qd.len()), ("qd_ref", qd_ref.len())]);
    expand_position(model, q, &mut ind.q_full);
    expand_velocity(model, qd, &mut ind.qd_full);
    expand_velocity(model, qd_ref, &mut ind.qdr_full);
    update_joint_transforms(model, data, ind.q_full.as_slice());
    crba_reduced(model, data, ind);
    gravity_from_composite(model, data);
    velocity_term_at_current_transforms(model, data, ind.qd_full.as_slice(), ind.qdr_full.as_slice());
    reduce_vector(model, &data.c, &mut ind.c);
    reduce_vector(model, &data.g, &mut ind.g);
}

/// q̈ of the coupled system, `H_ind⁻¹ (τ − Sᵀ(C q̇ + g))`, into `ind.qdd`
/// (the full accelerations are `S q̈`, so the coupling holds exactly). Leaves
/// the bias `Sᵀ(C q̇ + g)` in `ind.tau` and `H_ind` in `ind.H`.
pub fn forward_dynamics_independent(
    model: &Model,
    data: &mut Data,
    ind: &mut IndependentData,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
) -> Result<(), NotPositiveDefinite> {
    check(model, data, ind, &[("q", q.len()), ("qd", qd.len()), ("tau", tau.len())]);
    expand_position(model, q, &mut ind.q_full);
    expand_velocity(model, qd, &mut ind.qd_full);
    // The bias (RNEA with q̈ = 0) and H, from one transform pass.
    update_joint_transforms(model, data, ind.q_full.as_slice());
    rnea_at_current_transforms(model, data, ind.qd_full.as_slice(), |_| 0.0);
    crba_reduced(model, data, ind);
    reduce_vector(model, &data.tau, &mut ind.tau);
    cholesky::factor(&ind.H, &mut ind.L).map_err(|pivot| NotPositiveDefinite { pivot })?;
    for i in 0..model.nq() {
        ind.qdd[i] = tau[i] - ind.tau[i];
    }
    cholesky::solve(&ind.L, &mut ind.qdd);
    Ok(())
}
