//! Forward dynamics: q̈ = H(q)⁻¹ (τ − C(q, q̇) q̇ − g(q)), by CRBA and a
//! Cholesky solve, full coordinates.
#![allow(non_snake_case)]

use crate::cholesky;
use crate::crba::crba_at_current_transforms;
use crate::data::{check, Data};
use crate::kinematics::update_joint_transforms;
use crate::model::Model;
use crate::rnea::rnea_at_current_transforms;

/// The inertia matrix was not positive definite (a degenerate model or state).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("the joint-space inertia matrix is not positive definite (pivot {pivot})")]
pub struct NotPositiveDefinite {
    pub pivot: usize,
}

/// q̈ into `data.qdd`. Uses `data.tau` (bias), `data.H` and `data.L` as scratch.
pub fn forward_dynamics(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
) -> Result<(), NotPositiveDefinite> {
    let n = model.nq_full();
    check(model, data, &[("q", q.len(), n), ("qd", qd.len(), n), ("tau", tau.len(), n)]);
    // The bias C q̇ + g (RNEA with q̈ = 0) and H, from one transform pass.
    update_joint_transforms(model, data, q);
    rnea_at_current_transforms(model, data, qd, |_| 0.0);
    crba_at_current_transforms(model, data);
    cholesky::factor(&data.H, &mut data.L).map_err(|pivot| NotPositiveDefinite { pivot })?;
    for i in 0..n {
        data.qdd[i] = tau[i] - data.tau[i];
    }
    cholesky::solve(&data.L, &mut data.qdd);
    Ok(())
}
