//! `Data`: the preallocated full-coordinate workspace of every algorithm.
//! Built once per model; no algorithm allocates afterwards.
//!
//! Algorithms in independent (coupled) coordinates take a second workspace,
//! [`crate::IndependentData`], for their expanded inputs and reduced results,
//! so that an input never shares a struct with the workspace it is read into.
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
    /// Gravity's fictitious base acceleration `−g` in each body frame (its
    /// linear part; the fused dynamics' g from composite inertias).
    pub a_g: Vec<Vector3<f64>>,
    /// Composite inertias (CRBA).
    pub IC: Vec<SpatialInertia>,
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
}

impl Data {
    pub fn new(model: &Model) -> Data {
        let n = model.nq_full();
        let v6 = vec![Vector6::zeros(); n];
        Data {
            X_up: vec![Transform::identity(); n],
            X_world: vec![Transform::identity(); n],
            v: v6.clone(),
            w: v6.clone(),
            a: v6.clone(),
            f: v6,
            a_g: vec![Vector3::zeros(); n],
            IC: vec![SpatialInertia::zero(); n],
            H: DMatrix::zeros(n, n),
            tau: DVector::zeros(n),
            c: DVector::zeros(n),
            g: DVector::zeros(n),
            qdd: DVector::zeros(n),
            L: DMatrix::zeros(n, n),
            mass: 0.0,
            com: Vector3::zeros(),
        }
    }

    /// Whether this workspace was made for a model of this shape: every
    /// buffer has the model's size (a workspace whose fields were replaced
    /// by hand does not fit).
    pub fn fits(&self, model: &Model) -> bool {
        let n = model.nq_full();
        let bodies = [self.X_up.len(), self.X_world.len(), self.v.len(), self.w.len(), self.a.len(), self.f.len()];
        let vectors = [self.tau.len(), self.c.len(), self.g.len(), self.qdd.len()];
        bodies.iter().chain(&vectors).all(|&len| len == n)
            && self.IC.len() == n
            && self.a_g.len() == n
            && self.H.shape() == (n, n)
            && self.L.shape() == (n, n)
    }
}

/// Panics with a clear message when an algorithm is called with a workspace
/// or a vector that does not fit the model (a programming error, not input).
#[inline]
pub(crate) fn check(model: &Model, data: &Data, vecs: &[(&str, usize, usize)]) {
    assert!(data.fits(model), "Data does not fit model `{}`: build it with Data::new(&model)", model.name);
    check_lengths(model, vecs);
}

/// The length checks of [`check`], for callers that checked their workspaces.
#[inline]
pub(crate) fn check_lengths(model: &Model, vecs: &[(&str, usize, usize)]) {
    for &(name, len, expected) in vecs {
        assert!(len == expected, "{name} has length {len}, model `{}` expects {expected}", model.name);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A field name and how to give that buffer a wrong size.
    type Spoiler = (&'static str, fn(&mut Data));

    fn planar2() -> Model {
        Model::load(concat!(env!("CARGO_MANIFEST_DIR"), "/../models/planar2.toml")).unwrap()
    }

    #[test]
    fn fits_checks_every_buffer() {
        let m = planar2();
        let d = Data::new(&m);
        assert!(d.fits(&m));
        // Each spoiler gives one buffer a wrong size.
        let spoilers: [Spoiler; 14] = [
            ("X_up", |d| d.X_up.truncate(1)),
            ("X_world", |d| d.X_world.truncate(1)),
            ("v", |d| d.v.truncate(1)),
            ("w", |d| d.w.truncate(1)),
            ("a", |d| d.a.truncate(1)),
            ("f", |d| d.f.truncate(1)),
            ("a_g", |d| d.a_g.truncate(1)),
            ("IC", |d| d.IC.truncate(1)),
            ("H", |d| d.H = DMatrix::zeros(d.H.nrows(), 1)),
            ("L", |d| d.L = DMatrix::zeros(1, d.L.ncols())),
            ("tau", |d| d.tau = DVector::zeros(1)),
            ("c", |d| d.c = DVector::zeros(1)),
            ("g", |d| d.g = DVector::zeros(1)),
            ("qdd", |d| d.qdd = DVector::zeros(1)),
        ];
        for (field, spoil) in &spoilers {
            let mut bad = d.clone();
            spoil(&mut bad);
            assert!(!bad.fits(&m), "a wrong-sized `{field}` still fits");
        }
    }
}
