//! Independent (coupled) coordinates: `q_full = S q + q_offset`.
//!
//! With S constant, `q̇_full = S q̇`, `q̈_full = S q̈`, and the reduced
//! dynamics are `H_ind = Sᵀ H S`, `c_ind = Sᵀ C(q_full, S q̇) S q̇_ref`,
//! `g_ind = Sᵀ g`, `τ_ind = Sᵀ τ`. `Ḣ_ind − 2 C_ind = Sᵀ (Ḣ − 2C) S` stays
//! skew-symmetric. Forward dynamics in these coordinates keeps the coupling
//! exactly by construction.
//!
//! Every algorithm here expands its inputs into an [`IndependentData`], runs
//! the full-coordinate algorithm in a [`Data`], and reduces the result back
//! into the `IndependentData` (`ind.H`, `ind.c`, `ind.g`, `ind.tau`, `ind.qdd`).
//!
//! **The reduction.** S is the identity except in the rows of coupled joints
//! (Justin: 21 non-zeros in 20 × 19), so `Sᵀ H S` is mostly a gather: for two
//! independent coordinates a, b whose columns of S hold only their identity
//! entry, `(Sᵀ H S)_ab = H_{i(a) i(b)}`. Only the rows and columns of the
//! *coupled columns* (the sources of a coupling: Justin's torso joints 2 and
//! 3) need sums. Those sums run over the entries of S in the order of the
//! plain definition ([`reduce_matrix`]), so the result is bitwise the plain
//! one (tested), at a fraction of its nnz² bounds-checked updates; the
//! gathered entries are copied, so a −0 of H stays −0 where the plain sum
//! from 0 gives +0 (equal values, the only difference).
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector};

use crate::cholesky;
use crate::crba::crba_at_current_transforms;
use crate::data::{check_lengths, Data};
use crate::forward_dynamics::NotPositiveDefinite;
use crate::fused_dynamics;
use crate::gravity::gravity;
use crate::independent_data::IndependentData;
use crate::kinematics::update_joint_transforms;
use crate::model::Model;
use crate::rnea::{rnea, rnea_at_current_transforms};
use crate::velocity_term::velocity_term;

/// `out = S q + q_offset`.
pub fn expand_position(model: &Model, q: &[f64], out: &mut DVector<f64>) {
    out.copy_from(&model.q_offset);
    for &(i, c, s) in &model.S_entries {
        out[i] += s * q[c];
    }
}

/// `out = S q̇` (also for accelerations).
pub fn expand_velocity(model: &Model, qd: &[f64], out: &mut DVector<f64>) {
    out.fill(0.0);
    for &(i, c, s) in &model.S_entries {
        out[i] += s * qd[c];
    }
}

/// `out = Sᵀ v`, the plain definition (the algorithms use an equal, faster
/// reduction by columns).
pub fn reduce_vector(model: &Model, v: &DVector<f64>, out: &mut DVector<f64>) {
    out.fill(0.0);
    for &(i, c, s) in &model.S_entries {
        out[c] += s * v[i];
    }
}

/// `out = Sᵀ A S`, the plain definition (nnz² updates; the algorithms use an
/// equal, faster reduction by columns).
pub fn reduce_matrix(model: &Model, A: &DMatrix<f64>, out: &mut DMatrix<f64>) {
    out.fill(0.0);
    for &(i, a, s) in &model.S_entries {
        for &(j, b, t) in &model.S_entries {
            out[(a, b)] += s * t * A[(i, j)];
        }
    }
}

/// The independent coordinates of a full configuration (drops dependent joints).
pub fn independent_of(model: &Model, q_full: &[f64], out: &mut DVector<f64>) {
    for (c, &i) in model.independent.iter().enumerate() {
        out[c] = q_full[i];
    }
}

/// The structure of S, in the shapes the fast paths need: runs of the
/// identity (`independent[a + k] = i + k`), and the rows and columns of S
/// that are more than their identity entry (the coupled joints' rows; the
/// coupled columns, i.e. the sources of a coupling), each with its entries in
/// the order of `model.S_entries`. Built once by [`IndependentData::new`];
/// [`StructureOfS::fits`] checks it against the model every call, so a
/// workspace of another model of the same shape is an error, not a wrong
/// answer. (It is model structure and would live in `Model`; it is here to
/// keep `Model` unchanged.)
#[derive(Clone, Debug)]
pub(crate) struct StructureOfS {
    S_entries: Vec<(usize, usize, f64)>,
    independent: Vec<usize>,
    /// (full index i, independent index a, length).
    runs: Vec<(usize, usize, usize)>,
    /// Rows that are not `[(a, 1)]`: (full index, range in `row_entries`).
    other_rows: Vec<(usize, std::ops::Range<usize>)>,
    row_entries: Vec<(usize, f64)>,
    /// Columns that are not `[(independent[a], 1)]`: (a, range in `col_entries`).
    coupled: Vec<(usize, std::ops::Range<usize>)>,
    col_entries: Vec<(usize, f64)>,
}

impl StructureOfS {
    pub(crate) fn new(model: &Model) -> StructureOfS {
        let ind = &model.independent;
        let mut runs: Vec<(usize, usize, usize)> = Vec::new();
        for (a, &i) in ind.iter().enumerate() {
            match runs.last_mut() {
                Some((i0, a0, len)) if *i0 + *len == i && *a0 + *len == a => *len += 1,
                _ => runs.push((i, a, 1)),
            }
        }
        let (mut other_rows, mut row_entries) = (Vec::new(), Vec::new());
        for i in 0..model.nq_full() {
            let row: Vec<(usize, f64)> = model.S_entries.iter().filter(|e| e.0 == i).map(|e| (e.1, e.2)).collect();
            let pure = matches!(ind.iter().position(|&k| k == i), Some(a) if row == [(a, 1.0)]);
            if !pure {
                other_rows.push((i, row_entries.len()..row_entries.len() + row.len()));
                row_entries.extend(row);
            }
        }
        let (mut coupled, mut col_entries) = (Vec::new(), Vec::new());
        for (a, &i) in ind.iter().enumerate() {
            let col: Vec<(usize, f64)> = model.S_entries.iter().filter(|e| e.1 == a).map(|e| (e.0, e.2)).collect();
            if col != [(i, 1.0)] {
                coupled.push((a, col_entries.len()..col_entries.len() + col.len()));
                col_entries.extend(col);
            }
        }
        StructureOfS {
            S_entries: model.S_entries.clone(),
            independent: ind.clone(),
            runs,
            other_rows,
            row_entries,
            coupled,
            col_entries,
        }
    }

    /// Whether this is the structure of `model`'s S.
    pub(crate) fn fits(&self, model: &Model) -> bool {
        self.independent == model.independent && self.S_entries == model.S_entries
    }

    /// `out = S x + offset` (`offset` None: zero), bitwise the plain
    /// [`expand_position`] / [`expand_velocity`]: an identity row is
    /// `offset_i + 1·x_a`, i.e. `offset_i + x_a`.
    fn expand(&self, x: &[f64], offset: Option<&DVector<f64>>, out: &mut DVector<f64>) {
        let out = out.as_mut_slice();
        let off = |i: usize| offset.map_or(0.0, |o| o[i]);
        for &(i, a, len) in &self.runs {
            match offset {
                Some(o) => {
                    for ((y, &x), &o) in out[i..i + len].iter_mut().zip(&x[a..a + len]).zip(&o.as_slice()[i..i + len]) {
                        *y = o + x;
                    }
                }
                None => {
                    for (y, &x) in out[i..i + len].iter_mut().zip(&x[a..a + len]) {
                        *y = 0.0 + x;
                    }
                }
            }
        }
        for (i, range) in &self.other_rows {
            let mut acc = off(*i);
            for &(a, s) in &self.row_entries[range.clone()] {
                acc += s * x[a];
            }
            out[*i] = acc;
        }
    }

    /// `out = Sᵀ v`, bitwise the plain [`reduce_vector`].
    fn reduce_vector(&self, v: &DVector<f64>, out: &mut DVector<f64>) {
        let (v, out) = (v.as_slice(), out.as_mut_slice());
        for &(i, a, len) in &self.runs {
            for (y, &x) in out[a..a + len].iter_mut().zip(&v[i..i + len]) {
                *y = 0.0 + x;
            }
        }
        for (a, range) in &self.coupled {
            let mut acc = 0.0;
            for &(i, s) in &self.col_entries[range.clone()] {
                acc += s * v[i];
            }
            out[*a] = acc;
        }
    }

    /// `out = Sᵀ A S` for a symmetric A (CRBA's H, whose two triangles hold
    /// the same values), bitwise the plain [`reduce_matrix`] but for the
    /// sign of a zero: see the module doc.
    fn reduce_symmetric(&self, A: &DMatrix<f64>, out: &mut DMatrix<f64>) {
        debug_assert!(A == &A.transpose(), "reduce_symmetric needs an exactly symmetric matrix");
        let (n, m) = (A.nrows(), out.nrows());
        let (A, out) = (A.as_slice(), out.as_mut_slice());
        // Pairs of identity entries: `0 + (1·1)·A_ij` is `A_ij`, so a copy
        // (memcpy) of a contiguous segment per run of rows, column by
        // column. The one difference from the plain loop: its +0 start
        // turns a −0 entry into +0, the copy keeps −0 (an equal value).
        for &(j, b, wide) in &self.runs {
            for (src, dst) in
                A[j * n..(j + wide) * n].chunks_exact(n).zip(out[b * m..(b + wide) * m].chunks_exact_mut(m))
            {
                for &(i, a, len) in &self.runs {
                    dst[a..a + len].copy_from_slice(&src[i..i + len]);
                }
            }
        }
        // A coupled column a against an identity column b (entry (j, 1)):
        // `(Sᵀ A S)_ba = Σ_(i,s) (1·s) A_ji`, down column i of A, and
        // `(Sᵀ A S)_ab = Σ_(i,s) (s·1) A_ij`: the same terms in the same order,
        // so the same value. Column a is summed term by term over runs of
        // rows (each entry still in the definition's order), then mirrored.
        for (a, range) in &self.coupled {
            let col = &mut out[a * m..(a + 1) * m];
            col.fill(0.0);
            for &(i, s) in &self.col_entries[range.clone()] {
                let src = &A[i * n..(i + 1) * n];
                for &(j, b, len) in &self.runs {
                    for (y, &x) in col[b..b + len].iter_mut().zip(&src[j..j + len]) {
                        *y += s * x;
                    }
                }
            }
            for b in 0..m {
                out[*a + b * m] = out[b + a * m];
            }
        }
        // Coupled against coupled: the definition's double sum, both orders.
        for (a, ra) in &self.coupled {
            for (b, rb) in &self.coupled {
                let (ca, cb) = (&self.col_entries[ra.clone()], &self.col_entries[rb.clone()]);
                out[a + b * m] = sum_over(ca, cb, A, n);
            }
        }
    }
}

/// `Σ_{(i,s) ∈ ca} Σ_{(j,t) ∈ cb} s t A_ij` from 0, in the plain definition's order.
#[inline]
fn sum_over(ca: &[(usize, f64)], cb: &[(usize, f64)], A: &[f64], n: usize) -> f64 {
    let mut acc = 0.0;
    for &(i, s) in ca {
        for &(j, t) in cb {
            acc += s * t * A[i + j * n];
        }
    }
    acc
}

/// CRBA at the current transforms: H into `data.H`, `Sᵀ H S` into `ind.H`.
fn crba_reduced(model: &Model, data: &mut Data, ind: &mut IndependentData) {
    crba_at_current_transforms(model, data);
    ind.S.reduce_symmetric(&data.H, &mut ind.H);
}

/// Panics clearly when a workspace or an input does not fit the model.
fn check(model: &Model, data: &Data, ind: &IndependentData, vecs: &[(&str, usize)]) {
    let name = &model.name;
    assert!(data.fits(model), "Data does not fit model `{name}`: build it with Data::new(&model)");
    assert!(ind.fits(model), "IndependentData does not fit model `{name}`: build it with IndependentData::new(&model)");
    for &(v, len) in vecs {
        check_lengths(model, &[(v, len, model.nq())]);
    }
}

/// `ind.H = Sᵀ H S` at q (and H of the full system in `data.H`).
pub fn crba_independent(model: &Model, data: &mut Data, ind: &mut IndependentData, q: &[f64]) {
    check(model, data, ind, &[("q", q.len())]);
    ind.S.expand(q, Some(&model.q_offset), &mut ind.q_full);
    update_joint_transforms(model, data, ind.q_full.as_slice());
    crba_reduced(model, data, ind);
}

/// `ind.g = Sᵀ g` at q.
pub fn gravity_independent(model: &Model, data: &mut Data, ind: &mut IndependentData, q: &[f64]) {
    check(model, data, ind, &[("q", q.len())]);
    ind.S.expand(q, Some(&model.q_offset), &mut ind.q_full);
    gravity(model, data, ind.q_full.as_slice());
    ind.S.reduce_vector(&data.g, &mut ind.g);
}

/// Check the lengths, then `S q + q_offset`, `S q̇`, `S q̇_ref` into `ind`
/// (the start of the velocity-term call).
fn expand_state(model: &Model, data: &Data, ind: &mut IndependentData, q: &[f64], qd: &[f64], qd_ref: &[f64]) {
    check(model, data, ind, &[("q", q.len()), ("qd", qd.len()), ("qd_ref", qd_ref.len())]);
    ind.S.expand(q, Some(&model.q_offset), &mut ind.q_full);
    ind.S.expand(qd, None, &mut ind.qd_full);
    ind.S.expand(qd_ref, None, &mut ind.qdr_full);
}

/// `ind.c = C_ind(q, q̇) q̇_ref`.
pub fn velocity_term_independent(
    model: &Model,
    data: &mut Data,
    ind: &mut IndependentData,
    q: &[f64],
    qd: &[f64],
    qd_ref: &[f64],
) {
    expand_state(model, data, ind, q, qd, qd_ref);
    velocity_term(model, data, ind.q_full.as_slice(), ind.qd_full.as_slice(), ind.qdr_full.as_slice());
    ind.S.reduce_vector(&data.c, &mut ind.c);
}

/// `ind.tau = τ_ind(q, q̇, q̈) = Sᵀ τ(q_full, S q̇, S q̈)`.
pub fn rnea_independent(model: &Model, data: &mut Data, ind: &mut IndependentData, q: &[f64], qd: &[f64], qdd: &[f64]) {
    check(model, data, ind, &[("q", q.len()), ("qd", qd.len()), ("qdd", qdd.len())]);
    ind.S.expand(q, Some(&model.q_offset), &mut ind.q_full);
    ind.S.expand(qd, None, &mut ind.qd_full);
    ind.S.expand(qdd, None, &mut ind.qdd_full);
    rnea(model, data, ind.q_full.as_slice(), ind.qd_full.as_slice(), ind.qdd_full.as_slice());
    ind.S.reduce_vector(&data.tau, &mut ind.tau);
}

/// `ind.H`, `ind.c = C_ind(q, q̇) q̇_ref` and `ind.g` in one call (the control
/// tick's dynamics): `fused_dynamics`, two passes over the tree,
/// g from CRBA's composite inertias. H and c equal the separate calls bit
/// for bit, g to rounding.
pub fn dynamics_independent(
    model: &Model,
    data: &mut Data,
    ind: &mut IndependentData,
    q: &[f64],
    qd: &[f64],
    qd_ref: &[f64],
) {
    check(model, data, ind, &[("q", q.len()), ("qd", qd.len()), ("qd_ref", qd_ref.len())]);
    dynamics_independent_prechecked(model, data, ind, q, qd, qd_ref);
}

/// [`dynamics_independent`] for a caller that owns workspaces built for
/// this (immutable) model and inputs of its sizes (the controller: its
/// `Arc<Model>`, `Data` and `IndependentData` are private and built
/// together), so the checks of every call are left out. Wrong sizes still
/// panic at the slices; a workspace of another model of the same shape
/// would not be caught, which such a caller rules out by construction.
pub(crate) fn dynamics_independent_prechecked(
    model: &Model,
    data: &mut Data,
    ind: &mut IndependentData,
    q: &[f64],
    qd: &[f64],
    qd_ref: &[f64],
) {
    debug_assert!(data.fits(model) && ind.fits(model));
    ind.S.expand(q, Some(&model.q_offset), &mut ind.q_full);
    ind.S.expand(qd, None, &mut ind.qd_full);
    ind.S.expand(qd_ref, None, &mut ind.qdr_full);
    fused_dynamics::dynamics(model, data, ind.q_full.as_slice(), ind.qd_full.as_slice(), ind.qdr_full.as_slice());
    ind.S.reduce_symmetric(&data.H, &mut ind.H);
    ind.S.reduce_vector(&data.c, &mut ind.c);
    ind.S.reduce_vector(&data.g, &mut ind.g);
}

/// q̈ of the coupled system, `H_ind⁻¹ (τ − Sᵀ(C q̇ + g))`, into `ind.qdd`
/// (the full accelerations are `S q̈`, so the coupling holds exactly). Leaves
/// the bias `Sᵀ(C q̇ + g)` in `ind.tau` and `H_ind` in `ind.H`.
pub fn forward_dynamics_independent(
    model: &Model,
    data: &mut Data,
    ind: &mut IndependentData,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
) -> Result<(), NotPositiveDefinite> {
    check(model, data, ind, &[("q", q.len()), ("qd", qd.len()), ("tau", tau.len())]);
    ind.S.expand(q, Some(&model.q_offset), &mut ind.q_full);
    ind.S.expand(qd, None, &mut ind.qd_full);
    // The bias (RNEA with q̈ = 0) and H, from one transform pass.
    update_joint_transforms(model, data, ind.q_full.as_slice());
    rnea_at_current_transforms(model, data, ind.qd_full.as_slice(), |_| 0.0);
    crba_reduced(model, data, ind);
    ind.S.reduce_vector(&data.tau, &mut ind.tau);
    cholesky::factor(&ind.H, &mut ind.L).map_err(|pivot| NotPositiveDefinite { pivot })?;
    for i in 0..model.nq() {
        ind.qdd[i] = tau[i] - ind.tau[i];
    }
    cholesky::solve(&ind.L, &mut ind.qdd);
    Ok(())
}
