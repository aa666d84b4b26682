//! Independent (coupled) coordinates: `q_full = S q + q_offset`.
//!
//! With S constant, `q̇_full = S q̇`, `q̈_full = S q̈`, and the reduced
//! dynamics are `H_ind = Sᵀ H S`, `c_ind = Sᵀ C(q_full, S q̇) S q̇_ref`,
//! `g_ind = Sᵀ g`, `τ_ind = Sᵀ τ`. `Ḣ_ind − 2 C_ind = Sᵀ (Ḣ − 2C) S` stays
//! skew-symmetric. Forward dynamics in these coordinates keeps the coupling
//! exactly by construction.
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector};

use crate::cholesky;
use crate::crba::{crba, crba_at_current_transforms};
use crate::data::Data;
use crate::forward_dynamics::NotPositiveDefinite;
use crate::gravity::{gravity, gravity_from_composite};
use crate::kinematics::update_joint_transforms;
use crate::model::Model;
use crate::rnea::rnea;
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

fn checked(model: &Model, data: &Data, v: &[(&str, usize)]) {
    assert!(data.fits(model), "Data does not fit model `{}`: build it with Data::new(&model)", model.name);
    for &(name, len) in v {
        assert!(len == model.nq(), "{name} has length {len}, model `{}` expects {}", model.name, model.nq());
    }
}

macro_rules! with_full {
    ($data:ident . $field:ident, |$name:ident| $body:expr) => {{
        let $name = std::mem::take(&mut $data.$field);
        let r = $body;
        $data.$field = $name;
        r
    }};
}

/// H_ind(q) into `data.H_ind` (and H of the full system into `data.H`).
pub fn crba_independent(model: &Model, data: &mut Data, q: &[f64]) {
    assert_eq!(q.len(), model.nq(), "q has the wrong length for model `{}`", model.name);
    expand_position(model, q, &mut data.q_full);
    with_full!(data.q_full, |qf| crba(model, data, qf.as_slice()));
    reduce_matrix(model, &data.H, &mut data.H_ind);
}

/// g_ind(q) into `data.g_ind`.
pub fn gravity_independent(model: &Model, data: &mut Data, q: &[f64]) {
    assert_eq!(q.len(), model.nq(), "q has the wrong length for model `{}`", model.name);
    expand_position(model, q, &mut data.q_full);
    with_full!(data.q_full, |qf| gravity(model, data, qf.as_slice()));
    reduce_vector(model, &data.g, &mut data.g_ind);
}

/// c_ind = C_ind(q, q̇) q̇_ref into `data.c_ind`.
pub fn velocity_term_independent(model: &Model, data: &mut Data, q: &[f64], qd: &[f64], qd_ref: &[f64]) {
    if cfg!(debug_assertions) {
        checked(model, data, &[("q", q.len()), ("qd", qd.len()), ("qd_ref", qd_ref.len())]);
    }
    expand_position(model, q, &mut data.q_full);
    expand_velocity(model, qd, &mut data.qd_full);
    expand_velocity(model, qd_ref, &mut data.qdr_full);
    let qf = std::mem::take(&mut data.q_full);
    let qdf = std::mem::take(&mut data.qd_full);
    let qrf = std::mem::take(&mut data.qdr_full);
    velocity_term(model, data, qf.as_slice(), qdf.as_slice(), qrf.as_slice());
    data.q_full = qf;
    data.qd_full = qdf;
    data.qdr_full = qrf;
    reduce_vector(model, &data.c, &mut data.c_ind);
}

/// τ_ind(q, q̇, q̈) into `data.tau_ind`.
pub fn rnea_independent(model: &Model, data: &mut Data, q: &[f64], qd: &[f64], qdd: &[f64]) {
    assert_eq!(q.len(), model.nq(), "q has the wrong length for model `{}`", model.name);
    expand_position(model, q, &mut data.q_full);
    expand_velocity(model, qd, &mut data.qd_full);
    expand_velocity(model, qdd, &mut data.qdd_full);
    let qf = std::mem::take(&mut data.q_full);
    let qdf = std::mem::take(&mut data.qd_full);
    let qddf = std::mem::take(&mut data.qdd_full);
    rnea(model, data, qf.as_slice(), qdf.as_slice(), qddf.as_slice());
    data.q_full = qf;
    data.qd_full = qdf;
    data.qdd_full = qddf;
    reduce_vector(model, &data.tau, &mut data.tau_ind);
}

/// H_ind, c_ind = C_ind(q, q̇) q̇_ref and g_ind in one call (the control
/// tick's dynamics). The joint transforms are computed once, and g comes
/// from CRBA's composite inertias; the results equal the separate calls.
pub fn dynamics_independent(model: &Model, data: &mut Data, q: &[f64], qd: &[f64], qd_ref: &[f64]) {
    checked(model, data, &[("q", q.len()), ("qd", qd.len()), ("qd_ref", qd_ref.len())]);
    expand_position(model, q, &mut data.q_full);
    expand_velocity(model, qd, &mut data.qd_full);
    expand_velocity(model, qd_ref, &mut data.qdr_full);
    let qf = std::mem::take(&mut data.q_full);
    update_joint_transforms(model, data, qf.as_slice());
    data.q_full = qf;
    crba_at_current_transforms(model, data);
    gravity_from_composite(model, data);
    let qdf = std::mem::take(&mut data.qd_full);
    let qrf = std::mem::take(&mut data.qdr_full);
    velocity_term_at_current_transforms(model, data, qdf.as_slice(), qrf.as_slice());
    data.qd_full = qdf;
    data.qdr_full = qrf;
    reduce_matrix(model, &data.H, &mut data.H_ind);
    reduce_vector(model, &data.c, &mut data.c_ind);
    reduce_vector(model, &data.g, &mut data.g_ind);
}

/// q̈ of the coupled system, `H_ind⁻¹ (τ − Sᵀ(C q̇ + g))`, into `data.qdd_ind`
/// (the full accelerations are `S q̈`, so the coupling holds exactly).
pub fn forward_dynamics_independent(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
) -> Result<(), NotPositiveDefinite> {
    assert_eq!(tau.len(), model.nq(), "tau has the wrong length for model `{}`", model.name);
    data.tmp_ind.fill(0.0);
    let zero = std::mem::take(&mut data.tmp_ind);
    rnea_independent(model, data, q, qd, zero.as_slice());
    data.tmp_ind = zero;
    // rnea_independent left q_full expanded; H of the full system at it.
    with_full!(data.q_full, |qf| crba(model, data, qf.as_slice()));
    reduce_matrix(model, &data.H, &mut data.H_ind);
    cholesky::factor(&data.H_ind, &mut data.L_ind).map_err(|pivot| NotPositiveDefinite { pivot })?;
    for i in 0..model.nq() {
        data.qdd_ind[i] = tau[i] - data.tau_ind[i];
    }
    cholesky::solve(&data.L_ind, &mut data.qdd_ind);
    Ok(())
}
