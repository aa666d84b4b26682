//! Composite-rigid-body algorithm: the joint-space inertia matrix H(q)
//! (Featherstone, RBDA §6.2), full coordinates.
#![allow(non_snake_case)]

use crate::data::{check, Data};
use crate::kinematics::{s_dot, update_joint_transforms};
use crate::model::Model;

/// H(q) into `data.H`.
pub fn crba(model: &Model, data: &mut Data, q: &[f64]) {
    check(model, data, &[("q", q.len(), model.nq_full())]);
    update_joint_transforms(model, data, q);
    crba_at_current_transforms(model, data);
}

/// CRBA with `data.X_up` already current (after [`update_joint_transforms`]);
/// leaves the composite inertias in `data.IC`. Its steps are also
/// interleaved with other passes in [`crate::fused_dynamics`].
pub(crate) fn crba_at_current_transforms(model: &Model, data: &mut Data) {
    let n = model.nq_full();
    for i in 0..n {
        data.IC[i] = model.bodies[i].inertia;
    }
    for i in (0..n).rev() {
        add_composite_to_parent(model, data, i);
    }
    // memset; DMatrix::fill goes through a slower element iterator.
    data.H.as_mut_slice().fill(0.0);
    for i in 0..n {
        column(model, data, i);
    }
}

/// `IC_p += X_upᵀ IC_i X_up` for body i's parent p (once `IC_i` is complete).
#[inline(always)]
pub(crate) fn add_composite_to_parent(model: &Model, data: &mut Data, i: usize) {
    if let Some(p) = model.bodies[i].parent {
        let Ic = data.IC[i].transform_to_parent(&data.X_up[i]);
        data.IC[p] += Ic;
    }
}

/// Column and row i of H from the complete `IC_i`: `H_ii = S_iᵀ IC_i S_i`,
/// then `F = IC_i S_i` carried to each ancestor j, `H_ij = H_ji = S_jᵀ F`.
/// Each entry is written once, so the columns may be made in any order.
#[inline(always)]
pub(crate) fn column(model: &Model, data: &mut Data, i: usize) {
    let bi = &model.bodies[i];
    let mut F = data.IC[i].mul_motion(&bi.S());
    data.H[(i, i)] = s_dot(bi, &F);
    let mut j = i;
    while let Some(p) = model.bodies[j].parent {
        F = data.X_up[j].tr_apply_force(&F);
        j = p;
        let Hij = s_dot(&model.bodies[j], &F);
        data.H[(i, j)] = Hij;
        data.H[(j, i)] = Hij;
    }
}
