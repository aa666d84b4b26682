//! The reduced coupling Ĥ_N: the rows of H of the nulled base coordinates N
//! with the free base coordinates F eliminated,
//!
//! ```text
//! Ĥ_Nx = H_Nx − H_NF H_FF⁻¹ H_Fx,
//! ```
//!
//! what the compensating joints must null when F moves freely (no spring:
//! ν̇_F = −H_FF⁻¹(H_Fx ẍ + c_F)) and N is to stay still. With no free
//! coordinates Ĥ_N = H_N. Evaluated at a configuration given by the
//! compensating and driven joints, every other coordinate at its start
//! value. Used by the reactionless path check and the holonomy plan.
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector};

use crate::coupling::crba_independent;
use crate::model::Model;
use crate::partition::Partition;
use crate::{Data, IndependentData};

/// Where a reactionless motion starts, what the reactionless path and the
/// holonomy plan both start from.
#[derive(Clone, Copy)]
pub struct CouplingStart<'a> {
    pub model: &'a Model,
    pub partition: &'a Partition,
    /// The nulled base rows N (indices into the base coordinates); the
    /// other base coordinates are free.
    pub rows: &'a [usize],
    /// The start (independent coordinates, base and actuated): it also
    /// holds every coordinate that is neither driven nor compensating.
    pub q0: &'a [f64],
}

impl CouplingStart<'_> {
    /// q_c at the start.
    pub fn q_c(&self) -> DVector<f64> {
        let c = &self.partition.c;
        DVector::from_iterator(c.len(), c.iter().map(|&i| self.q0[i]))
    }
}

/// Ĥ_Nc and Ĥ_Nr at any (q_c, q_r), for one model, partition and N.
pub struct ReducedCoupling<'a> {
    model: &'a Model,
    partition: &'a Partition,
    rows: &'a [usize],
    free: Vec<usize>,
    data: Data,
    ind: IndependentData,
    /// The configuration last evaluated (independent coordinates).
    pub q: Vec<f64>,
}

impl<'a> ReducedCoupling<'a> {
    /// At `from`'s start, for its model, partition and nulled rows.
    pub fn new(from: &CouplingStart<'a>) -> ReducedCoupling<'a> {
        let CouplingStart { model, partition, rows, q0 } = *from;
        let free = (0..model.nb()).filter(|k| !rows.contains(k)).collect();
        ReducedCoupling {
            model,
            partition,
            rows,
            free,
            data: Data::new(model),
            ind: IndependentData::new(model),
            q: q0.to_vec(),
        }
    }

    /// (Ĥ_Nc, Ĥ_Nr) at (q_c, q_r), and whether H_FF was singular (then the
    /// blocks are H_Nc, H_Nr, without the elimination).
    pub fn blocks(&mut self, q_c: &DVector<f64>, q_r: &[f64]) -> (DMatrix<f64>, DMatrix<f64>, bool) {
        let p = self.partition;
        for (j, &i) in p.c.iter().enumerate() {
            self.q[i] = q_c[j];
        }
        for (j, &i) in p.r.iter().enumerate() {
            self.q[i] = q_r[j];
        }
        crba_independent(self.model, &mut self.data, &mut self.ind, &self.q);
        let H = &self.ind.H;
        let rows = self.rows;
        let F = &self.free;
        // H_FF's factor once for both blocks.
        let H_FF = DMatrix::from_fn(F.len(), F.len(), |a, b| H[(F[a], F[b])]);
        let factor = if F.is_empty() { None } else { H_FF.cholesky() };
        let singular = !F.is_empty() && factor.is_none();
        let block = |cols: &[usize]| {
            let mut out = DMatrix::from_fn(rows.len(), cols.len(), |a, j| H[(rows[a], cols[j])]);
            if let Some(f) = &factor {
                let H_Fx = DMatrix::from_fn(F.len(), cols.len(), |a, j| H[(F[a], cols[j])]);
                let H_NF = DMatrix::from_fn(rows.len(), F.len(), |a, b| H[(rows[a], F[b])]);
                out -= H_NF * f.solve(&H_Fx);
            }
            out
        };
        (block(&p.c), block(&p.r), singular)
    }
}
