//! Recursive Newton–Euler inverse dynamics (Featherstone, RBDA §5.3):
//! τ = H(q) q̈ + C(q, q̇) q̇ + g(q), full coordinates.
#![allow(non_snake_case)]

use nalgebra::Vector6;

use crate::data::{check, Data};
use crate::kinematics::{s_dot, s_mul, update_joint_transforms};
use crate::model::Model;
use crate::spatial::{cross_force, cross_motion};

/// τ(q, q̇, q̈) into `data.tau`, including gravity.
pub fn rnea(model: &Model, data: &mut Data, q: &[f64], qd: &[f64], qdd: &[f64]) {
    let n = model.nq_full();
    check(model, data, &[("q", q.len(), n), ("qd", qd.len(), n), ("qdd", qdd.len(), n)]);
    update_joint_transforms(model, data, q);
    rnea_at_current_transforms(model, data, qd, |i| qdd[i]);
}

/// The bias `C(q, q̇) q̇ + g(q)` = RNEA with q̈ = 0 into `data.tau`
/// (Pinocchio's `nonLinearEffects`); bitwise the same as [`rnea`] with a
/// zero q̈, without a zero vector to pass.
pub fn nonlinear_effects(model: &Model, data: &mut Data, q: &[f64], qd: &[f64]) {
    let n = model.nq_full();
    check(model, data, &[("q", q.len(), n), ("qd", qd.len(), n)]);
    update_joint_transforms(model, data, q);
    // `S_i · 0.0` is still computed: the operations (and so the signs of
    // zeros) are those of `rnea` with q̈ = 0.
    rnea_at_current_transforms(model, data, qd, |_| 0.0);
}

/// RNEA with `data.X_up` current; `qdd(i)` is joint i's acceleration.
#[inline]
pub(crate) fn rnea_at_current_transforms(model: &Model, data: &mut Data, qd: &[f64], qdd: impl Fn(usize) -> f64) {
    let n = model.nq_full();
    let g = model.gravity;
    let a0 = Vector6::new(0.0, 0.0, 0.0, -g.x, -g.y, -g.z);
    for (i, body) in model.bodies.iter().enumerate() {
        let vJ = s_mul(body, qd[i]);
        let (vp, ap) = match body.parent {
            Some(p) => (data.v[p], data.a[p]),
            None => (Vector6::zeros(), a0),
        };
        let v = data.X_up[i].apply_motion(&vp) + vJ;
        let a = data.X_up[i].apply_motion(&ap) + s_mul(body, qdd(i)) + cross_motion(&v, &vJ);
        data.v[i] = v;
        data.a[i] = a;
        data.f[i] = body.inertia.mul_motion(&a) + cross_force(&v, &body.inertia.mul_motion(&v));
    }
    for i in (0..n).rev() {
        let body = &model.bodies[i];
        data.tau[i] = s_dot(body, &data.f[i]);
        if let Some(p) = body.parent {
            let fp = data.X_up[i].tr_apply_force(&data.f[i]);
            data.f[p] += fp;
        }
    }
}
