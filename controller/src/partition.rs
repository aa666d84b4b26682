//! The partition of the independent coordinates into base `b`, driven `r`,
//! compensating `c` and the rest `o` (held joints: neither driven nor
//! compensating, e.g. the torso when only the left arm compensates), with
//! the paper's block views H_bb, H_br, H_bc, H_rr, H_rc, H_cc, c_b, ...
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector};

use crate::error::ModelError;
use crate::model::Model;

#[derive(Clone, Debug, PartialEq)]
pub struct Partition {
    /// Base coordinates (indices into independent coordinates).
    pub b: Vec<usize>,
    /// Driven joints, in the order of the driven groups.
    pub r: Vec<usize>,
    /// Compensating joints, in the order of the compensating groups.
    pub c: Vec<usize>,
    /// Every other actuated joint, ascending.
    pub o: Vec<usize>,
    pub driven: Vec<String>,
    pub compensating: Vec<String>,
}

/// Which index set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Set {
    B,
    R,
    C,
    O,
}

impl Partition {
    /// From group names. Errors on unknown or repeated groups and on a
    /// group that is both driven and compensating.
    pub fn new(model: &Model, driven: &[&str], compensating: &[&str]) -> Result<Partition, ModelError> {
        let mut seen: Vec<String> = Vec::new();
        let mut take = |names: &[&str], role: &str| -> Result<Vec<usize>, ModelError> {
            let mut idx = Vec::new();
            for &g in names {
                if seen.iter().any(|s| s == g) {
                    return Err(ModelError::Partition {
                        message: format!("group `{g}` is named twice (it cannot be {role} as well)"),
                    });
                }
                seen.push(g.to_string());
                idx.extend_from_slice(&model.group(g)?.indices);
            }
            Ok(idx)
        };
        let r = take(driven, "driven")?;
        let c = take(compensating, "compensating")?;
        if r.is_empty() {
            return Err(ModelError::Partition { message: "no driven joints".into() });
        }
        if c.is_empty() {
            return Err(ModelError::Partition { message: "no compensating joints".into() });
        }
        let b: Vec<usize> = (0..model.nb()).collect();
        let o = (model.nb()..model.nq()).filter(|i| !r.contains(i) && !c.contains(i)).collect();
        Ok(Partition {
            b,
            r,
            c,
            o,
            driven: driven.iter().map(|s| s.to_string()).collect(),
            compensating: compensating.iter().map(|s| s.to_string()).collect(),
        })
    }

    pub fn set(&self, s: Set) -> &[usize] {
        match s {
            Set::B => &self.b,
            Set::R => &self.r,
            Set::C => &self.c,
            Set::O => &self.o,
        }
    }

    /// Copy the block `A[rows, cols]` into `out` (allocation-free; `out` must fit).
    pub fn fill_block(&self, A: &DMatrix<f64>, rows: Set, cols: Set, out: &mut DMatrix<f64>) {
        let (ri, ci) = (self.set(rows), self.set(cols));
        assert!(out.nrows() == ri.len() && out.ncols() == ci.len(), "block output has the wrong shape");
        for (a, &i) in ri.iter().enumerate() {
            for (b, &j) in ci.iter().enumerate() {
                out[(a, b)] = A[(i, j)];
            }
        }
    }

    /// Copy the sub-vector `v[rows]` into `out`.
    pub fn fill_sub(&self, v: &DVector<f64>, rows: Set, out: &mut DVector<f64>) {
        let ri = self.set(rows);
        assert!(out.len() == ri.len(), "sub-vector output has the wrong length");
        for (a, &i) in ri.iter().enumerate() {
            out[a] = v[i];
        }
    }

    /// `A[rows, cols]` as a new matrix (allocates; for tools and tests).
    pub fn block(&self, A: &DMatrix<f64>, rows: Set, cols: Set) -> DMatrix<f64> {
        let mut out = DMatrix::zeros(self.set(rows).len(), self.set(cols).len());
        self.fill_block(A, rows, cols, &mut out);
        out
    }

    /// `v[rows]` as a new vector (allocates).
    pub fn sub(&self, v: &DVector<f64>, rows: Set) -> DVector<f64> {
        let mut out = DVector::zeros(self.set(rows).len());
        self.fill_sub(v, rows, &mut out);
        out
    }

    pub fn H_bb(&self, H: &DMatrix<f64>) -> DMatrix<f64> {
        self.block(H, Set::B, Set::B)
    }
    pub fn H_br(&self, H: &DMatrix<f64>) -> DMatrix<f64> {
        self.block(H, Set::B, Set::R)
    }
    pub fn H_bc(&self, H: &DMatrix<f64>) -> DMatrix<f64> {
        self.block(H, Set::B, Set::C)
    }
    pub fn H_rr(&self, H: &DMatrix<f64>) -> DMatrix<f64> {
        self.block(H, Set::R, Set::R)
    }
    pub fn H_rc(&self, H: &DMatrix<f64>) -> DMatrix<f64> {
        self.block(H, Set::R, Set::C)
    }
    pub fn H_cc(&self, H: &DMatrix<f64>) -> DMatrix<f64> {
        self.block(H, Set::C, Set::C)
    }
}

/// The paper's vector blocks c_b, c_r, c_c (velocity term) and g_b, g_r, g_c (gravity).
impl Partition {
    pub fn c_b(&self, c: &DVector<f64>) -> DVector<f64> {
        self.sub(c, Set::B)
    }
    pub fn c_r(&self, c: &DVector<f64>) -> DVector<f64> {
        self.sub(c, Set::R)
    }
    pub fn c_c(&self, c: &DVector<f64>) -> DVector<f64> {
        self.sub(c, Set::C)
    }
    pub fn g_b(&self, g: &DVector<f64>) -> DVector<f64> {
        self.sub(g, Set::B)
    }
    pub fn g_r(&self, g: &DVector<f64>) -> DVector<f64> {
        self.sub(g, Set::R)
    }
    pub fn g_c(&self, g: &DVector<f64>) -> DVector<f64> {
        self.sub(g, Set::C)
    }
}
