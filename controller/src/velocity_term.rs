//! The velocity term `c(q, q̇, q̇_ref) = C(q, q̇) q̇_ref` with a Coriolis
//! matrix C for which `Ḣ − 2C` is skew-symmetric (the factorisation the
//! augmented PD controller of the paper's eq. (11) needs; Murray, Li &
//! Sastry pp. 194–195).
//!
//! A modified Newton–Euler pass (after Niemeyer & Slotine 1991 and Echeandia
//! & Wensing 2021, written here in body coordinates). With body velocities
//! `v_i = J_i q̇`, reference velocities `w_i = J_i q̇_ref`, and the body-frame
//! Jacobian derivative applied to `q̇_ref`:
//!
//! ```text
//! w_i = X_up w_p + S_i q̇_ref,i
//! a_i = X_up a_p + w_i × (S_i q̇_i)                  (= J̇_i q̇_ref)
//! f_i = I_i a_i + B_i(v_i) w_i
//! B(v) = ½ [ (v×*) I + (I v)×̄* + I (v×) ]           ((f ×̄*) w := w ×* f)
//! τ_i = S_iᵀ f_i,   f_p += X_upᵀ f_i
//! ```
//!
//! so `C = Σ J_iᵀ (I_i J̇_i + B_i J_i)`. `B(v) v = v ×* I v` gives back the
//! ordinary RNEA bias for `q̇_ref = q̇`; and `(v×*)I + I(v×)` and `(I v)×̄*`
//! are both skew, so `Ḣ − 2C = Σ (J̇ᵀ I J − Jᵀ I J̇) − 2 Σ Jᵀ B J` is skew
//! (in body coordinates I_i is constant, so `Ḣ = Σ J̇ᵀ I J + Jᵀ I J̇`).
#![allow(non_snake_case)]

use nalgebra::Vector6;

use crate::data::{check, Data};
use crate::kinematics::{s_dot, s_mul, update_joint_transforms};
use crate::model::Model;
use crate::spatial::{cross_force, cross_motion};

/// `C(q, q̇) q̇_ref` into `data.c` (full coordinates).
pub fn velocity_term(model: &Model, data: &mut Data, q: &[f64], qd: &[f64], qd_ref: &[f64]) {
    let n = model.nq_full();
    check(model, data, &[("q", q.len(), n), ("qd", qd.len(), n), ("qd_ref", qd_ref.len(), n)]);
    update_joint_transforms(model, data, q);
    velocity_term_at_current_transforms(model, data, qd, qd_ref);
}

/// [`velocity_term`] with `data.X_up` already current for this q.
pub(crate) fn velocity_term_at_current_transforms(model: &Model, data: &mut Data, qd: &[f64], qd_ref: &[f64]) {
    let n = model.nq_full();
    for i in 0..n {
        outward(model, data, i, qd[i], qd_ref[i]);
    }
    for i in (0..n).rev() {
        inward(model, data, i);
    }
}

/// The outward step at body i (its parent's done): `v_i`, `w_i`, `a_i`, `f_i`.
#[inline(always)]
pub(crate) fn outward(model: &Model, data: &mut Data, i: usize, qd_i: f64, qd_ref_i: f64) {
    let body = &model.bodies[i];
    let vJ = s_mul(body, qd_i);
    let (vp, wp, ap) = match body.parent {
        Some(p) => (data.v[p], data.w[p], data.a[p]),
        None => (Vector6::zeros(), Vector6::zeros(), Vector6::zeros()),
    };
    let X = &data.X_up[i];
    let v = X.apply_motion(&vp) + vJ;
    let w = X.apply_motion(&wp) + s_mul(body, qd_ref_i);
    let a = X.apply_motion(&ap) + cross_motion(&w, &vJ);
    let I = &body.inertia;
    let Iv = I.mul_motion(&v);
    let Iw = I.mul_motion(&w);
    let Bw = 0.5 * (cross_force(&v, &Iw) + cross_force(&w, &Iv) + I.mul_motion(&cross_motion(&v, &w)));
    data.v[i] = v;
    data.w[i] = w;
    data.a[i] = a;
    data.f[i] = I.mul_motion(&a) + Bw;
}

/// The inward step at body i (its children's done): `c_i = S_iᵀ f_i`, `f_p += X_upᵀ f_i`.
#[inline(always)]
pub(crate) fn inward(model: &Model, data: &mut Data, i: usize) {
    let body = &model.bodies[i];
    data.c[i] = s_dot(body, &data.f[i]);
    if let Some(p) = body.parent {
        let fp = data.X_up[i].tr_apply_force(&data.f[i]);
        data.f[p] += fp;
    }
}
