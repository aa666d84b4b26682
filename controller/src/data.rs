//! `Data`: the preallocated workspace of every algorithm. Built once per
//! model; no algorithm allocates afterwards.
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector, Vector3, Vector6};

use crate::model::Model;
use crate::spatial::{SpatialInertia, Transform};

#[derive(Clone, Debug)]
pub struct Data {
    /// `X_up[i]`: from the parent body's frame to body i's frame, at the last q.
    pub X_up: Vec<Transform>,
    /// From the root (world) frame to body i's frame: `X_world[i].pose()` is
    /// body i's pose in the world.
    pub X_world: Vec<Transform>,
    /// Body velocities, reference velocities, accelerations and forces (body frames).
    pub v: Vec<Vector6<f64>>,
    pub w: Vec<Vector6<f64>>,
    pub a: Vec<Vector6<f64>>,
    pub f: Vec<Vector6<f64>>,
    /// Composite inertias (CRBA).
    pub IC: Vec<SpatialInertia>,

    // Full coordinates.
    /// Joint-space inertia matrix H(q).
    pub H: DMatrix<f64>,
    /// Inverse dynamics result.
    pub tau: DVector<f64>,
    /// Velocity term C(q, q̇) q̇_ref.
    pub c: DVector<f64>,
    /// Gravity term g(q).
    pub g: DVector<f64>,
    /// Forward dynamics result.
    pub qdd: DVector<f64>,
    /// Cholesky factor workspace.
    pub L: DMatrix<f64>,
    /// Total mass and centre of mass in the world (forward kinematics).
    pub mass: f64,
    pub com: Vector3<f64>,

    // Independent (coupled) coordinates: q_full = S q + q_offset.
    pub q_full: DVector<f64>,
    pub qd_full: DVector<f64>,
    pub qdr_full: DVector<f64>,
    pub qdd_full: DVector<f64>,
    pub tau_full: DVector<f64>,
    pub H_ind: DMatrix<f64>,
    pub c_ind: DVector<f64>,
    pub g_ind: DVector<f64>,
    pub tau_ind: DVector<f64>,
    pub qdd_ind: DVector<f64>,
    pub L_ind: DMatrix<f64>,
    pub tmp_ind: DVector<f64>,
    pub tmp_full: DVector<f64>,
}

impl Data {
    pub fn new(model: &Model) -> Data {
        let n = model.nq_full();
        let m = model.nq();
        let v6 = vec![Vector6::zeros(); n];
        Data {
            X_up: vec![Transform::identity(); n],
            X_world: vec![Transform::identity(); n],
            v: v6.clone(),
            w: v6.clone(),
            a: v6.clone(),
            f: v6,
            IC: vec![SpatialInertia::zero(); n],
            H: DMatrix::zeros(n, n),
            tau: DVector::zeros(n),
            c: DVector::zeros(n),
            g: DVector::zeros(n),
            qdd: DVector::zeros(n),
            L: DMatrix::zeros(n, n),
            mass: 0.0,
            com: Vector3::zeros(),
            q_full: DVector::zeros(n),
            qd_full: DVector::zeros(n),
            qdr_full: DVector::zeros(n),
            qdd_full: DVector::zeros(n),
            tau_full: DVector::zeros(n),
            H_ind: DMatrix::zeros(m, m),
            c_ind: DVector::zeros(m),
            g_ind: DVector::zeros(m),
            tau_ind: DVector::zeros(m),
            qdd_ind: DVector::zeros(m),
            L_ind: DMatrix::zeros(m, m),
            tmp_ind: DVector::zeros(m),
            tmp_full: DVector::zeros(n),
        }
    }

    /// Whether this workspace was made for a model of this shape.
    pub fn fits(&self, model: &Model) -> bool {
        self.X_up.len() == model.nq_full() && self.H_ind.nrows() == model.nq()
    }
}

/// Panics with a clear message when an algorithm is called with a workspace
/// or a vector that does not fit the model (a programming error, not input).
#[inline]
pub(crate) fn check(model: &Model, data: &Data, vecs: &[(&str, usize, usize)]) {
    assert!(data.fits(model), "Data does not fit model `{}`: build it with Data::new(&model)", model.name);
    for &(name, len, expected) in vecs {
        assert!(len == expected, "{name} has length {len}, model `{}` expects {expected}", model.name);
    }
}
