//! The trailing LTL factor and solve of [`crate::ltl`] on a tree's
//! structure, known in advance: packed columns, left-looking, the right-hand
//! side as one more row, and independent branches side by side. The
//! constant-Kd tick's predicted base reaction runs on it.
//!
//! **Storage.** With the joints numbered parents first, column k of
//! `U = Lᵀ` holds the rows of k's ancestors and k itself (RBDA §6.5), and
//! for an ancestor j of k those of j are the leading part of k's (the
//! ancestors of k numbered before j are exactly j's). So column k is stored
//! packed, its rows ascending, and the first m_j entries of any
//! descendant's column line up with column j's. Position 0 of every column
//! is one more row, an ancestor of all: the right-hand side, whose entry of
//! column k comes out as the solve's `y_k` (the same formula as an
//! ancestor's `U_ik`). Columns are padded to eights; the padding takes
//! garbage and is never read into a stored entry.
//!
//! **Left-looking.** Column k takes the updates of all its descendants'
//! final columns in one pass, rows in registers, then its pivot:
//!
//! ```text
//! col_k[..m] = H[rows(k), k] − Σ_d col_d[..m] · col_d[m−1]     (d ∈ desc(k), last row first)
//! U_kk = √col_k[m−1],   col_k[..m−1] /= U_kk
//! ```
//!
//! Every stored entry sees the operations of [`crate::ltl::factor_solve_trailing`]
//! in the same order (the updates from the rows after it, last row first,
//! and the same pivot), so the values are its bit for bit; only the entries
//! that are zero in both are not computed. A row needs only its
//! descendants, so rows of different branches are factored side by side
//! (Justin's two arms: a chain of 10 pivots instead of 17).
//!
//! **Structure.** It comes from the model ([`TreeLtl::for_model`]); a
//! coupling whose sources sit on different branches makes the factor fill
//! in, and then there is no packed form (`None`: the dense [`crate::ltl`]
//! handles any pattern).
#![allow(non_snake_case)]

use nalgebra::DMatrix;

use crate::Model;

/// The packed trailing factor of one structure (built once, allocation-free
/// afterwards).
#[derive(Clone, Debug)]
pub struct TreeLtl {
    n: usize,
    nb: usize,
    /// The rows n−1 … nb in the order they are factored.
    steps: Vec<Step>,
    /// Offsets (from the end of a step's column) of the columns of its
    /// row's descendants (the rows after it whose columns hold it), last
    /// row first.
    desc: Vec<usize>,
    /// Where each stored entry comes from: its index in H (column-major;
    /// for the right-hand side's row and the padding, any entry).
    gather: Vec<usize>,
    /// By fours of positions (columns start at multiples of four): where in
    /// H they are four consecutive entries, if they are.
    fours: Vec<Option<usize>>,
    /// The solve's terms of the first nb rows: (offset in `vals` of U_bk,
    /// of y_k), by b and then k from the last; ranges by b.
    base_terms: Vec<(usize, usize)>,
    base_range: Vec<std::ops::Range<usize>>,
    vals: Vec<f64>,
}

/// One row k of the factor: its column `vals[start .. start + stride]`
/// holds `len` rows (the right-hand side's row, k's ancestors, k), the rest
/// padding; `desc` the range of its descendants in [`TreeLtl::desc`].
#[derive(Clone, Debug)]
struct Step {
    k: usize,
    start: usize,
    len: usize,
    stride: usize,
    desc: std::ops::Range<usize>,
}

impl TreeLtl {
    /// The packed form for the symmetric n × n pattern `nonzero(i, j)`
    /// (asked for i < j), factored from row n−1 down to `nb`; `None` if the
    /// factor would fill in an entry outside the pattern.
    pub fn new(n: usize, nb: usize, nonzero: impl Fn(usize, usize) -> bool) -> Option<TreeLtl> {
        assert!(nb <= n, "LTL structure of another size");
        let col_rows: Vec<Vec<usize>> =
            (0..n).map(|k| (0..k).filter(|&i| nonzero(i, k)).chain([k]).collect()).collect();
        // No fill: for every factored ancestor j of k, rows(j) = rows(k) up to j.
        for k in nb..n {
            for (p, &j) in col_rows[k].iter().enumerate().take(col_rows[k].len() - 1) {
                if j >= nb && col_rows[j] != col_rows[k][..=p] {
                    return None;
                }
            }
        }
        // Position 0 of every column is the right-hand side's row: an
        // ancestor of every row, its entry of column k becomes y_k.
        let (mut start, mut stride, mut gather, mut stored) = (vec![0; n], vec![0; n], Vec::new(), 0);
        for k in nb..n {
            start[k] = stored;
            stride[k] = (col_rows[k].len() + 1).div_ceil(8) * 8;
            stored += stride[k];
            // The right-hand side's row and the padding read the entries
            // next to the stored ones where H has them, so that more
            // fours of positions are four consecutive entries of H.
            let first = k * n + col_rows[k][0];
            gather.push(first.checked_sub(1).unwrap_or(first));
            gather.extend(col_rows[k].iter().map(|&i| k * n + i));
            let last = k * n + k;
            let pad = (1..).map(|j| if last + j < n * n { last + j } else { last });
            gather.extend(pad.take(stored - gather.len()));
        }
        let rows = &col_rows;
        let descendants = |k: usize| (k + 1..n).rev().filter(move |&d| rows[d].contains(&k));
        // The order of the factor: every row after its descendants, and
        // rows of independent branches side by side (their chains of
        // pivots overlap): by height in the tree, then from the last row.
        let mut height = vec![0; n];
        for k in (nb..n).rev() {
            // Children: descendants whose parent (their row before last) is k.
            let children = descendants(k).filter(|&d| rows[d][rows[d].len() - 2] == k);
            height[k] = children.map(|d| height[d] + 1).max().unwrap_or(0);
        }
        let mut order: Vec<usize> = (nb..n).collect();
        order.sort_by_key(|&k| (height[k], std::cmp::Reverse(k)));
        let mut desc = Vec::new();
        let mut steps = Vec::new();
        for &k in &order {
            let d0 = desc.len();
            let end = start[k] + stride[k];
            desc.extend(descendants(k).map(|d| start[d] - end));
            steps.push(Step {
                k,
                start: start[k],
                len: col_rows[k].len() + 1,
                stride: stride[k],
                desc: d0..desc.len(),
            });
        }
        let (mut base_terms, mut base_range) = (Vec::new(), Vec::new());
        for b in 0..nb {
            let t0 = base_terms.len();
            for k in (nb..n).rev() {
                if let Some(p) = col_rows[k].iter().position(|&i| i == b) {
                    base_terms.push((start[k] + 1 + p, start[k]));
                }
            }
            base_range.push(t0..base_terms.len());
        }
        // Each four of positions: its first entry's index if they are four
        // consecutive entries of H, or none.
        let fours = gather
            .chunks_exact(4)
            .map(|c| (c[3] == c[0] + 3 && c[2] == c[0] + 2 && c[1] == c[0] + 1).then_some(c[0]))
            .collect();
        Some(TreeLtl { n, nb, steps, desc, gather, fours, base_terms, base_range, vals: vec![0.0; stored] })
    }

    /// The packed form for `model`'s H in independent coordinates, with the
    /// base coordinates as the first `nb` rows: H_ab ≠ 0 can hold only where
    /// a joint that a depends on and one that b depends on are one an
    /// ancestor of the other (or the same). `None` if couplings across
    /// branches make the factor fill in.
    pub fn for_model(model: &Model) -> Option<TreeLtl> {
        let nf = model.nq_full();
        // related[p][q]: p is q or an ancestor of q, or the reverse.
        let mut related = vec![vec![false; nf]; nf];
        for q in 0..nf {
            let mut p = Some(q);
            while let Some(i) = p {
                related[i][q] = true;
                related[q][i] = true;
                p = model.bodies[i].parent;
            }
        }
        let n = model.nq();
        let mut joints = vec![Vec::new(); n];
        for &(i, a, _) in &model.S_entries {
            joints[a].push(i);
        }
        TreeLtl::new(n, model.nb(), |a, b| joints[a].iter().any(|&p| joints[b].iter().any(|&q| related[p][q])))
    }

    /// [`crate::ltl::factor_solve_trailing`] of `H` (its upper triangle
    /// read) and `x`: factors rows `n−1 … nb` and leaves `x[nb..] ← U_aa⁻¹
    /// x[nb..]`, `x[..nb] ← x[..nb] − U_ba U_aa⁻¹ x[nb..]`, the same bits.
    /// Errors with the first non-positive pivot counted in `H_aa` (from its
    /// last row).
    pub fn factor_solve_trailing(&mut self, H: &DMatrix<f64>, x: &mut [f64]) -> Result<(), usize> {
        #[cfg(target_arch = "x86_64")]
        if crate::control::dense::has_avx() {
            // SAFETY: the CPU has AVX, the only requirement of `factor_solve_avx`.
            return unsafe { self.factor_solve_avx(H, x) };
        }
        self.factor_solve_lanes(H, x)
    }

    /// The AVX build (the same code and bits, four lanes instead of two).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    fn factor_solve_avx(&mut self, H: &DMatrix<f64>, x: &mut [f64]) -> Result<(), usize> {
        self.factor_solve_lanes(H, x)
    }

    #[inline(always)]
    fn factor_solve_lanes(&mut self, H: &DMatrix<f64>, x: &mut [f64]) -> Result<(), usize> {
        let (n, nb) = (self.n, self.nb);
        assert!(H.nrows() == n && H.ncols() == n && x.len() == n, "LTL factor of another size");
        let h = H.as_slice();
        let mut failed = None;
        for step in &self.steps {
            let (head, tail) = self.vals.split_at_mut(step.start + step.stride);
            let col = &mut head[step.start..];
            let from = Source {
                h,
                at: &self.gather[step.start..step.start + step.stride],
                fours: &self.fours[step.start / 4..(step.start + step.stride) / 4],
                x: x[step.k],
            };
            // Left-looking: column k takes the updates of all its
            // descendants' (final) columns at once, the last row's first,
            // then its pivot; its row 0 the solve's, y_k = (x_k − Σ_d U_kd
            // y_d) / U_kk.
            if !column(col, &from, tail, &self.desc[step.desc.clone()], step.len - 1) {
                // The rows after a failure go on (its garbage reaches only
                // its ancestors, of lower index), so that the error is the
                // dense factor's: the last row that fails, where that one,
                // going up, stops (rows are factored by height here).
                failed = failed.max(Some(step.k));
            }
            x[step.k] = col[0];
        }
        if let Some(k) = failed {
            return Err(k - nb);
        }
        for (x, r) in x.iter_mut().zip(&self.base_range) {
            let mut s = *x;
            for &(u, y) in &self.base_terms[r.clone()] {
                s -= self.vals[u] * self.vals[y];
            }
            *x = s;
        }
        Ok(())
    }
}

/// Column k's step: `col = H[rows(k), k] − Σ_d col_d · col_d[p]` (its
/// entries read from `from`) over the descendants' columns (offsets `d` in
/// `tail`), each entry's terms in the order of `desc`, then its pivot:
/// `col[p] = √d`, the rest times `1/√d`. Sixteen rows at a time in
/// registers, and the last block, of 8 or 16 rows (it holds p: the
/// columns' storage is padded to eights, the padding takes garbage),
/// scaled before it is stored. Two sizes of the last block (not four) and
/// the pivot read back from memory (not picked by its lane) leave fewer
/// branches on the column's shape: the constant-Kd tick measured 0.025 of
/// the dynamics-only call faster with them (`cargo bench --bench tick`),
/// the factor alone the same (`--bench dynamics -- ltl`). False if the
/// pivot d is not positive and finite.
#[inline(always)]
fn column(col: &mut [f64], from: &Source, tail: &[f64], desc: &[usize], p: usize) -> bool {
    let m = col.len();
    assert!(m.is_multiple_of(8) && m >= 8 && p < m);
    let last = if m.is_multiple_of(16) { m - 16 } else { m - 8 };
    assert!(p >= last);
    for off in (0..last).step_by(16) {
        rows_from::<4>(col, from, off, tail, desc, p);
    }
    let inv = if m - last == 16 {
        last_rows::<4>(col, from, last, tail, desc, p)
    } else {
        last_rows::<2>(col, from, last, tail, desc, p)
    };
    let Some(inv) = inv else { return false };
    for v in &mut col[..last] {
        *v *= inv;
    }
    true
}

/// Where a column's entries start from: H's entries (`at`, by position;
/// `fours`, by four positions, the first of four consecutive ones) and the
/// right-hand side `x` (position 0).
struct Source<'a> {
    h: &'a [f64],
    at: &'a [usize],
    fours: &'a [Option<usize>],
    x: f64,
}

impl Source<'_> {
    /// Positions `off .. off + 4C`, read straight into registers (not
    /// gathered into the column first: its four-wide loads would wait for
    /// the gather's one-wide stores).
    #[inline(always)]
    fn load<const C: usize>(&self, off: usize) -> [[f64; 4]; C] {
        let mut acc = [[0.0; 4]; C];
        let fours = &self.fours[off / 4..off / 4 + C];
        for ((a, at), four) in acc.iter_mut().zip(self.at[off..off + 4 * C].chunks_exact(4)).zip(fours) {
            match *four {
                Some(i) => a.copy_from_slice(&self.h[i..i + 4]),
                None => {
                    for i in 0..4 {
                        a[i] = self.h[at[i]];
                    }
                }
            }
        }
        if off == 0 {
            acc[0][0] = self.x;
        }
        acc
    }
}

/// The descendants' updates of rows `off .. off + 4C` into `acc`.
#[inline(always)]
fn accumulate<const C: usize>(acc: &mut [[f64; 4]; C], m: usize, off: usize, tail: &[f64], desc: &[usize], p: usize) {
    for &d in desc {
        let y = &tail[d..d + m];
        let a = y[p];
        for (acc, y) in acc.iter_mut().zip(y[off..off + 4 * C].chunks_exact(4)) {
            for i in 0..4 {
                acc[i] -= y[i] * a;
            }
        }
    }
}

/// Rows `off .. off + 4C` of [`column`], before its pivot: stored, and
/// returned (in registers).
#[inline(always)]
fn rows_from<const C: usize>(
    col: &mut [f64],
    from: &Source,
    off: usize,
    tail: &[f64],
    desc: &[usize],
    p: usize,
) -> [[f64; 4]; C] {
    let m = col.len();
    let mut acc = from.load::<C>(off);
    accumulate(&mut acc, m, off, tail, desc, p);
    for (a, c) in acc.iter().zip(col[off..off + 4 * C].chunks_exact_mut(4)) {
        c.copy_from_slice(a);
    }
    acc
}

/// The last rows `off .. off + 4C` of [`column`], with row p: updated,
/// pivoted and scaled in registers (the pivot, whose place varies by column,
/// read back from the unscaled rows stored). Returns `1/√d`, or None if the
/// pivot d is not positive and finite.
#[inline(always)]
fn last_rows<const C: usize>(
    col: &mut [f64],
    from: &Source,
    off: usize,
    tail: &[f64],
    desc: &[usize],
    p: usize,
) -> Option<f64> {
    let mut acc = rows_from::<C>(col, from, off, tail, desc, p);
    let dst = &mut col[off..off + 4 * C];
    let q = p - off;
    let d = dst[q];
    // Positive and finite (false for NaN; two compares, where the same
    // test with `is_finite` compiles to a dozen integer instructions).
    if !(d > 0.0 && d <= f64::MAX) {
        return None;
    }
    let root = d.sqrt();
    let inv = root * (1.0 / d);
    for a in acc.iter_mut() {
        for v in a.iter_mut() {
            *v *= inv;
        }
    }
    for (a, c) in acc.iter().zip(dst.chunks_exact_mut(4)) {
        c.copy_from_slice(a);
    }
    dst[q] = root;
    Some(inv)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ltl::tests::{justin_parents, tree_spd, NONE};
    use nalgebra::DVector;

    fn related(parent: &[usize], i: usize, j: usize) -> bool {
        let up = |mut a: usize, b: usize| {
            while a != NONE {
                if a == b {
                    return true;
                }
                a = parent[a];
            }
            false
        };
        up(i, j) || up(j, i)
    }

    /// The packed factor and the dense one: the same bits of x, and the
    /// same error.
    fn assert_same(t: &mut TreeLtl, A: &DMatrix<f64>, x0: &DVector<f64>, nb: usize) {
        let n = A.nrows();
        let (mut U, mut inv, mut x) = (A.clone(), DVector::zeros(n), x0.clone());
        let dense = crate::ltl::factor_solve_trailing(&mut U, &mut inv, nb, &mut x);
        let mut y = x0.as_slice().to_vec();
        assert_eq!(t.factor_solve_trailing(A, &mut y), dense);
        if dense.is_ok() {
            for i in 0..n {
                assert_eq!(x[i].to_bits(), y[i].to_bits(), "x[{i}]: {} against {}", x[i], y[i]);
            }
        }
    }

    /// Every model in models/: its H in independent coordinates holds no
    /// entry outside the structure, and the packed factor gives the dense
    /// one's bits, at random states.
    #[test]
    fn every_model_gives_the_dense_ltl_bits() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../models");
        let mut models = 0;
        for path in ["justin.toml", "ets7.toml", "ets7-redundant.toml", "planar2.toml"]
            .iter()
            .map(|f| format!("{dir}/{f}"))
            .chain(["floating", "spring", "standing"].iter().map(|v| format!("{dir}/testbot/testbot_{v}.toml")))
        {
            let m = Model::load(&path).unwrap();
            let mut t = TreeLtl::for_model(&m).unwrap_or_else(|| panic!("{path}: no packed form"));
            let (n, nb) = (m.nq(), m.nb());
            let mut d = crate::Data::new(&m);
            let mut ind = crate::IndependentData::new(&m);
            let mut rand = crate::test_rand::uniform(3);
            for _ in 0..20 {
                let q: Vec<f64> = (0..n).map(|_| 3.0 * rand()).collect();
                crate::coupling::crba_independent(&m, &mut d, &mut ind, &q);
                let stored = |i: usize, k: usize| {
                    t.steps.iter().any(|s| s.k == k && t.gather[s.start..s.start + s.len].contains(&(k * n + i)))
                };
                for k in nb..n {
                    for i in 0..=k {
                        assert!(ind.H[(i, k)] == 0.0 || stored(i, k), "{path}: H[({i}, {k})] is not in the structure");
                    }
                }
                let x0 = DVector::from_fn(n, |i, _| if i < nb { rand() } else { 10.0 * rand() });
                assert_same(&mut t, &ind.H, &x0, nb);
            }
            models += 1;
        }
        assert_eq!(models, 7);
    }

    /// Generated trees (Justin's shape, a chain, a star, a binary tree)
    /// with 0 to 3 leading rows not factored; a matrix that is not
    /// positive definite fails at the dense factor's pivot.
    #[test]
    fn trees_give_the_dense_ltl_bits_and_errors() {
        let mut rand = crate::test_rand::uniform(11);
        let justin = justin_parents(5);
        let chain = |n: usize| (0..n).map(|i| if i == 0 { NONE } else { i - 1 }).collect::<Vec<usize>>();
        let star: Vec<usize> = (0..9).map(|i| if i == 0 { NONE } else { 0 }).collect();
        let binary: Vec<usize> = (0..23).map(|i| if i == 0 { NONE } else { (i - 1) / 2 }).collect();
        // Long chains: columns of more than 16 rows (blocks before the
        // pivot's), 16 exactly, and one over.
        for parent in [justin, chain(9), star, binary, chain(15), chain(16), chain(40)] {
            let n = parent.len();
            for nb in 0..4 {
                let mut t = TreeLtl::new(n, nb, |i, j| related(&parent, i, j)).expect("a tree does not fill in");
                for _ in 0..5 {
                    let A = tree_spd(&parent, &mut rand);
                    let x0 = DVector::from_fn(n, |_, _| rand());
                    assert_same(&mut t, &A, &x0, nb);
                    // Not positive definite at a leaf, at an inner row, and at
                    // two rows of different branches (the error is the
                    // dense factor's: the last row that fails; on Justin's
                    // shape rows 11 and 15, and the first arm's leaf 11 is
                    // factored before the other arm's row 15).
                    for rows in [vec![n - 1], vec![nb.max(1)], vec![n / 2, n - 2], vec![n - 8, n - 4]] {
                        let mut B = A.clone();
                        for k in rows {
                            B[(k, k)] = -1.0;
                        }
                        assert_same(&mut t, &B, &x0, nb);
                    }
                }
            }
        }
    }

    /// A coupling across branches fills in: no packed form. (A star's leaf
    /// 4 related to leaves 2 and 3 fills in (2, 3); related to 2 alone, it
    /// is 2's child, a tree again.)
    #[test]
    fn a_pattern_that_fills_in_has_no_packed_form() {
        let star: Vec<usize> = (0..5).map(|i| if i == 0 { NONE } else { 0 }).collect();
        let star = &star;
        let with =
            |extra: &'static [(usize, usize)]| move |i: usize, j: usize| related(star, i, j) || extra.contains(&(i, j));
        assert!(TreeLtl::new(5, 0, with(&[])).is_some());
        assert!(TreeLtl::new(5, 0, with(&[(2, 4)])).is_some());
        assert!(TreeLtl::new(5, 0, with(&[(2, 4), (3, 4)])).is_none());
        // Filling in between the first rows only (not factored) is no fill.
        assert!(TreeLtl::new(5, 4, with(&[(2, 4), (3, 4)])).is_some());
    }

    /// The AVX build gives the plain build's bits.
    #[test]
    fn the_avx_build_gives_the_same_bits() {
        if !crate::control::dense::has_avx() {
            println!("no AVX on this CPU: nothing to compare");
            return;
        }
        let m = Model::load(concat!(env!("CARGO_MANIFEST_DIR"), "/../models/justin.toml")).unwrap();
        let mut t = TreeLtl::for_model(&m).unwrap();
        let n = m.nq();
        let (mut d, mut ind) = (crate::Data::new(&m), crate::IndependentData::new(&m));
        let mut rand = crate::test_rand::uniform(5);
        for _ in 0..20 {
            let q: Vec<f64> = (0..n).map(|_| 3.0 * rand()).collect();
            crate::coupling::crba_independent(&m, &mut d, &mut ind, &q);
            let x0: Vec<f64> = (0..n).map(|_| rand()).collect();
            let (mut a, mut b) = (x0.clone(), x0.clone());
            t.factor_solve_trailing(&ind.H, &mut a).unwrap();
            t.factor_solve_lanes(&ind.H, &mut b).unwrap();
            assert!(a.iter().zip(&b).all(|(a, b)| a.to_bits() == b.to_bits()));
        }
    }
}
