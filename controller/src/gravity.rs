//! Gravity term g(q): the joint torques that hold the robot still.
#![allow(non_snake_case)]

use nalgebra::{Vector3, Vector6};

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

/// g(q) from the composite inertias that CRBA leaves in `data.IC` (with
/// `data.X_up` current): in a static state every body of the subtree at i
/// has the same spatial acceleration, the fictitious base acceleration
/// `a_0 = [0; −g]` expressed in frame i, so `g_i = S_iᵀ IC_i a_i`. One
/// outward pass instead of a Newton–Euler pass in both directions. The
/// acceleration stays purely linear on the way out (`X [0; a] = [0; E a]`),
/// so only E a is formed and `IC_i a_i` reduces to `h × a` or `m a`: the
/// general operations' values (they only add zeros; a zero may differ in sign).
pub(crate) fn gravity_from_composite(model: &Model, data: &mut Data) {
    let g = model.gravity;
    let a0 = Vector3::new(-g.x, -g.y, -g.z);
    for (i, body) in model.bodies.iter().enumerate() {
        let ap = match body.parent {
            Some(p) => {
                let a = &data.a[p];
                Vector3::new(a[3], a[4], a[5])
            }
            None => a0,
        };
        let a = mul3v(&data.X_up[i].E, &ap);
        data.a[i] = Vector6::new(0.0, 0.0, 0.0, a.x, a.y, a.z);
        data.g[i] = s_dot_inertia_linear(body, &data.IC[i], &a);
    }
}
