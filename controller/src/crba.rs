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
/// leaves the composite inertias in `data.IC` for
/// [`crate::gravity::gravity_from_composite`].
pub(crate) fn crba_at_current_transforms(model: &Model, data: &mut Data) {
    let n = model.nq_full();
    for i in 0..n {
        data.IC[i] = model.bodies[i].inertia;
    }
    for i in (0..n).rev() {
        if let Some(p) = model.bodies[i].parent {
            let Ic = data.IC[i].transform_to_parent(&data.X_up[i]);
            data.IC[p] += Ic;
        }
    }
    // memset; DMatrix::fill goes through a slower element iterator.
    data.H.as_mut_slice().fill(0.0);
    for i in 0..n {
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
}
