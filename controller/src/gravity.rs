//! Gravity term g(q): the joint torques that hold the robot still.
#![allow(non_snake_case)]

use nalgebra::Vector6;

use crate::data::{check, Data};
use crate::kinematics::{s_dot, s_dot_inertia_linear, update_joint_transforms};
use crate::model::Model;
use crate::spatial::mul3v;

/// g(q) into `data.g` (full coordinates). A Newton–Euler pass with zero
/// velocity and acceleration: each body's gravity wrench, accumulated to the root.
pub fn gravity(model: &Model, data: &mut Data, q: &[f64]) {
    let n = model.nq_full();
    check(model, data, &[("q", q.len(), n)]);
    update_joint_transforms(model, data, q);
    let g = model.gravity;
    let a0 = Vector6::new(0.0, 0.0, 0.0, -g.x, -g.y, -g.z);
    for (i, body) in model.bodies.iter().enumerate() {
        let ap = match body.parent {
            Some(p) => data.a[p],
            None => a0,
        };
        data.a[i] = data.X_up[i].apply_motion(&ap);
        data.f[i] = body.inertia.mul_motion(&data.a[i]);
    }
    for i in (0..n).rev() {
        let body = &model.bodies[i];
        data.g[i] = s_dot(body, &data.f[i]);
        if let Some(p) = body.parent {
            let fp = data.X_up[i].tr_apply_force(&data.f[i]);
            data.f[p] += fp;
        }
    }
}

/// g(q) from the composite inertias (the fused tick dynamics,
/// [`crate::fused_dynamics`]): in a static state every body of the subtree
/// at i has the same spatial acceleration, the fictitious base acceleration
/// `a_0 = [0; −g]` expressed in frame i, so `g_i = S_iᵀ IC_i a_i`: one
/// outward step per body ([`gravity_acceleration`]) and one product once
/// `IC_i` is complete ([`gravity_torque`]), instead of a Newton–Euler pass
/// in both directions. The acceleration stays purely linear on the way out
/// (`X [0; a] = [0; E a]`), so only E a is formed and `IC_i a_i` reduces to
/// `h × a` or `m a`: the general operations' values (they only add zeros;
/// a zero may differ in sign).
///
/// The outward step at body i (with `data.X_up[i]` current and the
/// parent's done): the linear part `E a_p` into `data.a_g[i]`.
#[inline(always)]
pub(crate) fn gravity_acceleration(model: &Model, data: &mut Data, i: usize) {
    let ap = match model.bodies[i].parent {
        Some(p) => data.a_g[p],
        None => -model.gravity,
    };
    data.a_g[i] = mul3v(&data.X_up[i].E, &ap);
}

/// `g_i = S_iᵀ IC_i a_i` (see [`gravity_acceleration`]), once `data.IC[i]` is complete.
#[inline(always)]
pub(crate) fn gravity_torque(model: &Model, data: &mut Data, i: usize) {
    data.g[i] = s_dot_inertia_linear(&model.bodies[i], &data.IC[i], &data.a_g[i]);
}
