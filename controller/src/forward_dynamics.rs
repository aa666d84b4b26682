//! Forward dynamics: q̈ = H(q)⁻¹ (τ − C(q, q̇) q̇ − g(q)), by CRBA and a
//! Cholesky solve, full coordinates.
#![allow(non_snake_case)]

use crate::cholesky;
use crate::crba::crba;
use crate::data::{check, Data};
use crate::model::Model;
use crate::rnea::rnea;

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
    data.qdd.fill(0.0);
    let zero = std::mem::take(&mut data.qdd);
    rnea(model, data, q, qd, zero.as_slice());
    data.qdd = zero;
    crba(model, data, q);
    cholesky::factor(&data.H, &mut data.L).map_err(|pivot| NotPositiveDefinite { pivot })?;
    for i in 0..n {
        data.qdd[i] = tau[i] - data.tau[i];
    }
    cholesky::solve(&data.L, &mut data.qdd);
    Ok(())
}
