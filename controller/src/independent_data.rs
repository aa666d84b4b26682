//! `IndependentData`: the workspace of the algorithms in independent
//! (coupled) coordinates, `q_full = S q + q_offset` (see [`crate::coupling`]).
//!
//! It holds the inputs expanded to full coordinates and the results reduced
//! with Sᵀ. The full-coordinate algorithms read the expanded inputs from here
//! and work in [`Data`](crate::Data), so `crba_independent(model, data, ind, q)`
//! can hand `&ind.q_full` to CRBA while CRBA writes `data`: inputs and
//! workspace never share a struct, and no buffer is moved out and back.
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector};

use crate::coupling::StructureOfS;
use crate::model::Model;

#[derive(Clone, Debug)]
pub struct IndependentData {
    /// `S q + q_offset`: the full configuration (nq_full).
    pub q_full: DVector<f64>,
    /// `S q̇`, `S q̇_ref`, `S q̈`: full velocities and accelerations (nq_full).
    pub qd_full: DVector<f64>,
    pub qdr_full: DVector<f64>,
    pub qdd_full: DVector<f64>,
    /// `Sᵀ H S`: the inertia matrix in independent coordinates (nq × nq).
    pub H: DMatrix<f64>,
    /// `Sᵀ C(q_full, S q̇) S q̇_ref`: the velocity term (nq).
    pub c: DVector<f64>,
    /// `Sᵀ g`: the gravity term (nq).
    pub g: DVector<f64>,
    /// `Sᵀ τ`: inverse dynamics (nq).
    pub tau: DVector<f64>,
    /// Forward dynamics result (nq); the full accelerations are `S qdd`.
    pub qdd: DVector<f64>,
    /// Cholesky factor of `H` (forward dynamics), lower triangle.
    pub L: DMatrix<f64>,
    /// The structure of S for the fast expansion and reduction (checked
    /// against the model by [`IndependentData::fits`]).
    pub(crate) S: StructureOfS,
}

impl IndependentData {
    pub fn new(model: &Model) -> IndependentData {
        let (n, m) = (model.nq_full(), model.nq());
        IndependentData {
            q_full: DVector::zeros(n),
            qd_full: DVector::zeros(n),
            qdr_full: DVector::zeros(n),
            qdd_full: DVector::zeros(n),
            H: DMatrix::zeros(m, m),
            c: DVector::zeros(m),
            g: DVector::zeros(m),
            tau: DVector::zeros(m),
            qdd: DVector::zeros(m),
            L: DMatrix::zeros(m, m),
            S: StructureOfS::new(model),
        }
    }

    /// Whether this workspace was made for a model of this shape: every
    /// buffer has the model's size.
    pub fn fits(&self, model: &Model) -> bool {
        let (n, m) = (model.nq_full(), model.nq());
        let full = [self.q_full.len(), self.qd_full.len(), self.qdr_full.len(), self.qdd_full.len()];
        let reduced = [self.c.len(), self.g.len(), self.tau.len(), self.qdd.len()];
        full.iter().all(|&len| len == n)
            && reduced.iter().all(|&len| len == m)
            && self.H.shape() == (m, m)
            && self.L.shape() == (m, m)
            && self.S.fits(model)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A field name and how to give that buffer a wrong size.
    type Spoiler = (&'static str, fn(&mut IndependentData));

    fn planar2() -> Model {
        Model::load(concat!(env!("CARGO_MANIFEST_DIR"), "/../models/planar2.toml")).unwrap()
    }

    #[test]
    fn fits_checks_every_buffer() {
        let m = Model::load(concat!(env!("CARGO_MANIFEST_DIR"), "/../models/justin.toml")).unwrap();
        let ind = IndependentData::new(&m);
        assert!(ind.fits(&m));
        // Each spoiler gives one buffer a wrong size (Justin: 20 full, 19 independent).
        let spoilers: [Spoiler; 11] = [
            ("q_full", |d| d.q_full = DVector::zeros(19)),
            ("qd_full", |d| d.qd_full = DVector::zeros(19)),
            ("qdr_full", |d| d.qdr_full = DVector::zeros(21)),
            ("qdd_full", |d| d.qdd_full = DVector::zeros(0)),
            ("H", |d| d.H = DMatrix::zeros(20, 20)),
            ("L", |d| d.L = DMatrix::zeros(19, 20)),
            ("c", |d| d.c = DVector::zeros(20)),
            ("g", |d| d.g = DVector::zeros(18)),
            ("tau", |d| d.tau = DVector::zeros(20)),
            ("qdd", |d| d.qdd = DVector::zeros(20)),
            ("S", |d| d.S = StructureOfS::new(&planar2())),
        ];
        assert_eq!((m.nq_full(), m.nq()), (20, 19));
        for (field, spoil) in &spoilers {
            let mut bad = ind.clone();
            spoil(&mut bad);
            assert!(!bad.fits(&m), "a wrong-sized `{field}` still fits");
        }
    }
}
