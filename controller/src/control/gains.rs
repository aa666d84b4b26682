//! Configuration-dependent damping by double diagonalisation
//! (Albu-Schäffer, Ott, Frese & Hirzinger 2003; Ott 2008, §3.3), as in
//! Justin's impedance controller, recomputed every tick without allocation.
//!
//! Given the actuated inertia block M = H_aa(q) (symmetric positive definite)
//! and the diagonal stiffness Kp ⪰ 0, find a non-singular Q with
//!
//! ```text
//! M = Qᵀ Q,   Kp = Qᵀ Ω² Q   (Ω² diagonal)
//! ```
//!
//! and set `Kd = 2ζ Qᵀ Ω Q`. In modal coordinates x = Q e the linearised
//! closed loop `M ë + Kd ė + Kp e = 0` becomes n decoupled
//! `ẍᵢ + 2ζ ωᵢ ẋᵢ + ωᵢ² xᵢ = 0`: every mode has damping ratio ζ.
//!
//! **Construction.** `Kd/2ζ` is M's and Kp's matrix geometric mean,
//! `M # Kp = L (L⁻¹ Kp L⁻ᵀ)^{1/2} Lᵀ` for any `M = L Lᵀ`. The geometric mean
//! is symmetric in its arguments, so with all kp > 0 (every scenario)
//! `M # Kp = P (P⁻¹ M P⁻¹)^{1/2} P`, `P = diag(√kp)`: a diagonal scaling
//! instead of triangular solves and products. With `C = P⁻¹ M P⁻¹ = W Λ Wᵀ`,
//! `Kd = 2ζ Y Yᵀ`, `Y = P W Λ^{1/4}`, and ωᵢ² = 1/λᵢ (the stiffness form).
//! A joint with kp = 0 takes the factor form: Cholesky `M = L Lᵀ`,
//! `B = L⁻¹ Kp L⁻ᵀ = W Ω² Wᵀ`, `Y = L W Ω^{1/2}` (the form used before).
//! Either way Q = Λ^{-1/2}Wᵀ P resp. Wᵀ Lᵀ, and Kd is symmetric positive
//! semi-definite by construction. M's Cholesky factor is computed on
//! every cold call (the factor form needs it; in the stiffness form it
//! reports an M that is not positive definite): the caller may reuse it
//! (`factored`).
//!
//! **The cold path.** C (or B) is decomposed by Householder
//! tridiagonalisation and implicit QL ([`super::eigen::SymmetricEigenQl`]),
//! about 5n³ flops (~150 k instructions on Justin, mostly latency: each QL
//! sweep is a recurrence of dependent square roots and divisions). It runs
//! on the first tick, after [`DoubleDiagonalization::reset`], after a
//! change of kp, when the warm start's bound fails, and always in the
//! factor form (some kp = 0) or below 8 joints.
//!
//! **The warm start.** Kd needs C^{1/2}, not C's eigenvectors, and C moves
//! little from one 3 kHz tick to the next. The workspace keeps an
//! orthonormal basis W that follows C's eigenvectors; in it
//! `Ĉ = Wᵀ C W = Vᵀ M V`, `V = P⁻¹ W` (two products, no factor of M), is
//! diagonal up to a small relative coupling
//! δ = maxᵢⱼ |Ĉᵢⱼ| / √(ĈᵢᵢĈⱼⱼ). With D = diag(Ĉ), s = √diag(Ĉ) and
//! `X = diag(s) + F`, X² = Ĉ is the fixed point
//!
//! ```text
//! F = L_D⁻¹(Ĉ − D − F²),   L_D⁻¹(Z)ᵢⱼ = Zᵢⱼ / (sᵢ + sⱼ)
//! ```
//!
//! (L_D(E) = D^{1/2}E + E D^{1/2}, the square root's Sylvester operator at
//! the diagonal). From F₀ = 0, F₁ = L_D⁻¹(Ĉ − D) is first order in δ and
//! each step costs one symmetric product F² (n³/2) and gains a factor ρ
//! (below). The denominators are sums sᵢ + sⱼ, not differences: unlike
//! eigenvector updates, the iteration does not care about close or
//! crossing eigenvalues. Then `Kd = 2ζ P W X Wᵀ P`. Per warm tick: n³
//! (Vᵀ M) + n³/2 ((Vᵀ M) V, lower triangle) + n³/2 (F²) multiply-adds, in
//! [`dense::gemm`]'s register blocks, against QL's latency-bound 5n³. (Ĉ
//! was `Bᵀ B`, `B = Lᵀ V` with M's Cholesky factor L: a triangular product
//! instead of a full one, but the factor's chain of pivots, ~1.5 k cycles
//! on Justin, cost more than the n³/2 it saved; the two round differently,
//! by a few ε.)
//!
//! *Kd on request.* The PD step needs `Kd ė`, not Kd:
//! [`DoubleDiagonalization::damp`] applies `2ζ P W X Wᵀ P ė` (cold:
//! `2ζ Y Yᵀ ė`) as matrix-vector products, 3n² multiply-adds, where
//! forming Kd ([`DoubleDiagonalization::kd`], W X Wᵀ) costs 3n³/2; Kd is
//! formed only when a law asks for it (`Tick::gains`). The two round
//! differently, by a few ε‖Kd‖‖ė‖. To keep W and X this tick's until then,
//! the basis update for the next tick (`Tracking::advance`) runs at the
//! start of the next warm call (the same operations on the same values).
//! Transposed factors (Bᵀ's transpose, Wᵀ, the symmetric X) are read along
//! their rows, not copied; only `(P⁻¹ W)ᵀ`, a left factor, is formed. The
//! iterates F are written to both triangles as they are made.
//!
//! *Following the eigenvectors.* After each warm tick every basis pair (p,
//! q) is turned by the Jacobi rotation that zeroes Ĉ_pq, plus the rotation
//! the pair needed the tick before (a constant-rate prediction, dropped
//! for rotations above 0.05, i.e. near-degenerate pairs and jumps). On the
//! tick bench's path (all 17 joints moving, up to 0.6 rad/s) this leaves
//! δ ≈ 1e-6 at the next tick (1e-3 without the prediction, which needs four
//! products instead of one). The rotations are exact to rounding, and one
//! column per tick is re-orthogonalised against the others (modified
//! Gram–Schmidt, 2n² flops), so W's loss of orthogonality cannot
//! accumulate over a long run: every pair of columns is re-orthogonalised
//! at least every n ticks. The rotations of two pivot columns p, p + 1
//! with all q are applied in one pass
//! ([`dense::rotate_columns_from_pair`]: each column q loaded and stored
//! once for (p, q) and (p + 1, q); the same bits as pair after pair, since
//! rotations of different pivots with different q touch different
//! columns), their angles computed first as vectors (the exact Jacobi
//! tangent and 1/√(1 + τ²) only in passes for the rare pairs that need
//! them: no vectors of square roots and divisions).
//!
//! *The a-posteriori check.* In the modal norm ‖Z‖ = maxᵢⱼ |Zᵢⱼ|/√(sᵢsⱼ)
//! (relative to each mode's √λ: the relative error of a mode's damping
//! and of its coupling to another), the fixed-point map contracts by
//! ρ ≤ r(F) + r(G) between two iterates F, G, where
//! r(F) = maxᵢ Σₖ |Fᵢₖ| √sₖ / sᵢ^{3/2} (bound each term of
//! L_D⁻¹(F Z + Z G) with sᵢ + sⱼ ≥ sᵢ); it is evaluated at the latest iterate,
//! times 2 × 1.25 for the ball around it. The iterate's error is then at
//! most ρ/(1 − ρ) ‖Fₖ − Fₖ₋₁‖, and the tick is accepted when that is
//! ≤ [`WARM_TOLERANCE`] (1e-14) with ρ < 0.5, after at most
//! [`MAX_WARM_PRODUCTS`] products; otherwise it falls back to the cold
//! path, which also restarts the basis. The check costs O(n²): no X² − C
//! residual product.
//!
//! **Precision budget.** QL's eigenvalues carry an absolute error of a few
//! ε‖C‖ and its eigenvectors are orthonormal to a few ε, so Kd is exact to
//! a few ε‖Kd‖ and a mode's damping ratio ζᵢ to about ε·κ relative
//! (κ = ω²_max/ω²_min, about 10⁴ on Justin): far inside the 1e-9 the tests
//! ask for (measured 3e-13). Jacobi's better relative accuracy for the tiny
//! eigenvalues of graded matrices is not needed: the spread here is the
//! spread of the squared modal frequencies, not 10¹⁵. The warm path's
//! iteration error is bounded by 1e-14 in the modal norm (measured bounds
//! 1e-17 .. 1e-14 along the bench path, one product on all but a few ticks
//! after a cold one); what is left is the rounding of the products,
//! ε √κ relative in the modal norm: measured 1.5e-13 .. 4.4e-13 against an
//! independent construction (cold: 3e-13 .. 1.3e-12), Kd within 2e-14 of
//! max |Kd|, damping ratios 3e-13 .. 8e-13 (`tests/control_gains.rs`).
//! Kd's rounding differs from the cold path's at the 1e-14 level, so a
//! scenario's trajectory moves at that level and whatever its dynamics
//! amplify it to.
//!
//! **Instruction set.** [`DoubleDiagonalization::compute`] is compiled
//! twice and picks AVX at run time when the CPU has it
//! ([`dense::has_avx`]): the same code, four lanes instead of two, the
//! same bits (lanes are independent entries; Rust neither fuses multiplies
//! and adds nor reorders them). The kernels it calls are always inlined
//! (the products, the rotations, M's Cholesky factor, `dense::dot`), so
//! they get the four lanes too.
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector};

use super::dense::{self, rotate_columns, rotate_columns_from_pair, Factor, Part};
use super::eigen::SymmetricEigenQl;
use crate::cholesky;

/// Most F² products of a warm call before it falls back to the
/// eigen-decomposition (one is the rule along a smooth path).
pub const MAX_WARM_PRODUCTS: usize = 4;

/// The warm path's acceptance bound on the error of C^{1/2} (modal norm):
/// below the eigen-decomposition's own rounding (a few 1e-14).
pub const WARM_TOLERANCE: f64 = 1e-14;

/// Safety factor on the contraction bound, for evaluating it at the
/// iterate instead of over the ball around it.
const CONTRACTION_MARGIN: f64 = 1.25;

/// A pair rotation (tangent) larger than this is not extrapolated to the
/// next tick (near-degenerate pairs, or a jump).
const MAX_TRACKED_RATE: f64 = 0.05;

/// Workspace of the double diagonalisation for an n × n inertia block.
#[derive(Clone, Debug)]
pub struct DoubleDiagonalization {
    /// Cholesky factor of M (lower triangle), reusable by the caller: the
    /// last M's when [`DoubleDiagonalization::factored`].
    pub L: DMatrix<f64>,
    /// Modal frequencies squared, ωᵢ² (unsorted; warm: 1/Ĉᵢᵢ, exact to
    /// second order in the basis' coupling δ).
    pub omega_sq: DVector<f64>,
    /// QL iterations of the last cold call (about 1.8 per mode on Justin),
    /// or F² products of the last warm one (one along a smooth path).
    pub iterations: usize,
    /// Whether the last QL iteration converged (always observed so; if not,
    /// Kd is still symmetric positive semi-definite, from a near-diagonal
    /// similarity).
    pub converged: bool,
    /// Whether the last call took the warm path (no eigen-decomposition).
    pub warm: bool,
    /// The warm path's a-posteriori bound on the error of C^{1/2} in the
    /// modal norm (0 after a cold call).
    pub error_bound: f64,
    B: DMatrix<f64>,
    Y: DMatrix<f64>,
    /// √kp.
    p: DVector<f64>,
    eig: SymmetricEigenQl,
    track: Tracking,
}

/// The warm start's state and scratch: an orthonormal basis W that follows
/// C's eigenvectors from tick to tick, each basis pair's rotation rate, and
/// the buffers of one warm call (column-major n × n, [`dense::gemm_len`]
/// long where [`dense::gemm`] reads them as its left factor).
#[derive(Clone, Debug)]
struct Tracking {
    n: usize,
    /// Whether `W` and `rate` describe the previous call (same kp).
    valid: bool,
    /// The kp the basis was made for, and 1/√kp.
    kp: DVector<f64>,
    inv_p: Vec<f64>,
    W: Vec<f64>,
    /// Per basis pair (p < q, at `[q + p n]`): the tangent of the rotation
    /// the pair needed last tick (its rotation rate, for the prediction).
    rate: Vec<f64>,
    /// `(P⁻¹ W)ᵀ`, then `S = W X Wᵀ` (lower triangle).
    T: Vec<f64>,
    /// `Vᵀ M = (P⁻¹ W)ᵀ M`, then `G = W X`.
    G: Vec<f64>,
    /// C in the basis, `Ĉ = Wᵀ C W = Vᵀ M V` (lower triangle).
    C_hat: Vec<f64>,
    /// X = diag(s) + F ≈ Ĉ^{1/2}: the off-diagonal part F and its square.
    F: Vec<f64>,
    F2: Vec<f64>,
    /// `1/(sᵢ + sⱼ)`, the inverse of the Sylvester operator at diag(s).
    h: Vec<f64>,
    s: Vec<f64>,
    /// `diag(Ĉ)`, and the pairs' rotation tangents of one basis column.
    d: Vec<f64>,
    turn: Vec<f64>,
    /// The rotations of the pairs (p, q) of two basis columns p, at q and
    /// n + q.
    cos: Vec<f64>,
    sin: Vec<f64>,
    /// `√sᵢ`, `1/√sᵢ` and `sᵢ^{-3/2}`, for the norms and the contraction bound.
    root_s: Vec<f64>,
    inv_root_s: Vec<f64>,
    inv_s32: Vec<f64>,
    /// `Σₖ |Fᵢₖ| √sₖ`, for the contraction bound.
    abs_sums: Vec<f64>,
    /// The column re-orthogonalised next (one per tick, in turn).
    next_column: usize,
    /// Whether the last call was warm and its basis update is still to do.
    advance_pending: bool,
    /// Scratch vectors of [`DoubleDiagonalization::damp`] (warm and cold).
    y: Vec<f64>,
    z: Vec<f64>,
    u: Vec<f64>,
}

impl Tracking {
    fn new(n: usize) -> Tracking {
        let padded = || vec![0.0; dense::gemm_len(n)];
        Tracking {
            n,
            valid: false,
            kp: DVector::zeros(n),
            inv_p: vec![0.0; n],
            W: padded(),
            rate: vec![0.0; n * n],
            T: padded(),
            G: padded(),
            C_hat: padded(),
            F: padded(),
            F2: padded(),
            h: vec![0.0; n * n],
            s: vec![0.0; n],
            d: vec![0.0; n],
            turn: vec![0.0; n],
            cos: vec![0.0; 2 * n],
            sin: vec![0.0; 2 * n],
            root_s: vec![0.0; n],
            inv_root_s: vec![0.0; n],
            inv_s32: vec![0.0; n],
            abs_sums: vec![0.0; n],
            next_column: 0,
            advance_pending: false,
            y: vec![0.0; n],
            z: vec![0.0; n],
            u: vec![0.0; n],
        }
    }

    /// Start from an exact eigenbasis (after a cold call).
    fn restart(&mut self, W: &DMatrix<f64>, kp: &DVector<f64>, valid: bool) {
        let nn = self.n * self.n;
        self.W[..nn].copy_from_slice(W.as_slice());
        self.rate.fill(0.0);
        self.kp.copy_from(kp);
        for (ip, &k) in self.inv_p.iter_mut().zip(kp.iter()) {
            *ip = 1.0 / k.sqrt();
        }
        // Below 8 joints the eigen-decomposition is cheap, and [`dense::gemm`]
        // needs a row block to fit in a column: always cold.
        self.valid = valid && self.n >= 8;
        self.next_column = 0;
        self.advance_pending = false;
    }

    /// The warm square root `X = diag(s) + F ≈ Ĉ^{1/2}`, `Ĉ = Wᵀ C W`, from
    /// M (column-major) and p = √kp. Returns the number of F² products and
    /// the error bound, or None when the bound fails (the caller then
    /// decomposes C).
    #[inline(always)]
    fn square_root(&mut self, M: &[f64], omega_sq: &mut [f64]) -> Option<(usize, f64)> {
        let n = self.n;
        let nn = n * n;
        // T = Vᵀ = (P⁻¹ W)ᵀ, G = T M, Ĉ = G Tᵀ = Vᵀ M V (lower triangle).
        let (t, ip) = (&mut self.T[..nn], &self.inv_p[..n]);
        for (k, wk) in self.W[..nn].chunks_exact(n).enumerate() {
            for (i, (&w, &ip)) in wk.iter().zip(ip).enumerate() {
                t[k + i * n] = w * ip;
            }
        }
        dense::gemm(&self.T, M, &mut self.G, n, Part::Full, Factor::Full);
        dense::gemm(&self.G, &self.T, &mut self.C_hat, n, Part::Lower, Factor::Transposed);
        for (i, d) in self.d.iter_mut().enumerate() {
            *d = self.C_hat[i + i * n];
        }
        // Every diagonal entry positive and finite (false for NaN), then the
        // square roots and inverses as vectors.
        if !self.d.iter().fold(true, |ok, &d| ok & (d > 0.0) & (d < f64::INFINITY)) {
            return None;
        }
        let roots = self.s.iter_mut().zip(&mut self.root_s).zip(&mut self.inv_root_s).zip(&mut self.inv_s32);
        for ((((s, rs), inv_rs), inv_s32), (&d, w2)) in roots.zip(self.d.iter().zip(omega_sq)) {
            *s = d.sqrt();
            *rs = s.sqrt();
            *inv_rs = 1.0 / *rs;
            *inv_s32 = 1.0 / (*s * *rs);
            *w2 = 1.0 / d;
        }
        // F₁ = L_D⁻¹(Ĉ − D) (zero diagonal), then F ← L_D⁻¹(Ĉ − D − F²).
        self.first_iterate();
        for k in 0..MAX_WARM_PRODUCTS {
            // F² = F F (F symmetric; lower triangle).
            dense::gemm(&self.F, &self.F[..nn], &mut self.F2, n, Part::Lower, Factor::Full);
            let delta = self.next_iterate();
            let r = self.contraction();
            let rho = 2.0 * CONTRACTION_MARGIN * r;
            if rho >= 0.5 {
                return None;
            }
            let bound = rho / (1.0 - rho) * delta;
            if bound <= WARM_TOLERANCE {
                return Some((k + 1, bound));
            }
        }
        None
    }

    /// `F₁ = L_D⁻¹(Ĉ − D)` (both triangles) and `h = 1/(sᵢ + sⱼ)` (lower).
    #[inline(always)]
    fn first_iterate(&mut self) {
        let n = self.n;
        let (c, s) = (&self.C_hat[..n * n], &self.s[..n]);
        for (j, (hj, cj)) in self.h.chunks_exact_mut(n).zip(c.chunks_exact(n)).enumerate() {
            let (fj, upper) = column_and_row(&mut self.F, n, j);
            fj[j] = 0.0;
            hj[j] = 0.5 / s[j];
            let rest = fj[j + 1..].iter_mut().zip(upper).zip(&mut hj[j + 1..]).zip(&cj[j + 1..]).zip(&s[j + 1..]);
            for ((((f, up), h), &c), &si) in rest {
                *h = 1.0 / (si + s[j]);
                *f = c * *h;
                up[0] = *f;
            }
        }
    }

    /// `F ← L_D⁻¹(Ĉ − D − F²)` (both triangles, from F²'s lower one);
    /// returns the step's modal norm ‖F_new − F‖.
    #[inline(always)]
    fn next_iterate(&mut self) -> f64 {
        let n = self.n;
        let (f2, h, c, rs) = (&self.F2[..n * n], &self.h[..n * n], &self.C_hat[..n * n], &self.inv_root_s[..n]);
        let mut delta = 0.0_f64;
        for (j, ((f2j, hj), cj)) in f2.chunks_exact(n).zip(h.chunks_exact(n)).zip(c.chunks_exact(n)).enumerate() {
            let (fj, upper) = column_and_row(&mut self.F, n, j);
            let x = -f2j[j] * hj[j];
            delta = larger(delta, (x - fj[j]).abs() * (rs[j] * rs[j]));
            fj[j] = x;
            let rsj = rs[j];
            let rest = fj[j + 1..].iter_mut().zip(upper).zip(&f2j[j + 1..]).zip(&hj[j + 1..]).zip(&cj[j + 1..]);
            for (((((f, up), &f2), &h), &c), &rsi) in rest.zip(&rs[j + 1..]) {
                let x = (c - f2) * h;
                delta = larger(delta, (x - *f).abs() * (rsi * rsj));
                *f = x;
                up[0] = x;
            }
        }
        delta
    }

    /// `maxᵢ Σₖ |Fᵢₖ| √sₖ / sᵢ^{3/2}` (the contraction bound's r, module
    /// doc): the sums as column axpys, each still in ascending k.
    #[inline(always)]
    fn contraction(&mut self) -> f64 {
        let n = self.n;
        let sums = &mut self.abs_sums[..n];
        sums.fill(0.0);
        for (fk, &q) in self.F.chunks_exact(n).zip(&self.root_s[..n]) {
            for (a, &x) in sums.iter_mut().zip(fk) {
                *a += x.abs() * q;
            }
        }
        sums.iter().zip(&self.inv_s32).fold(0.0_f64, |r, (&a, &w)| larger(r, a * w))
    }

    /// `Kd = 2ζ P W X Wᵀ P` from [`Tracking::square_root`]'s X.
    #[inline(always)]
    fn kd(&mut self, p: &[f64], zeta: f64, Kd: &mut [f64]) {
        let n = self.n;
        // G = W Xᵀ (X symmetric), S = G Wᵀ (lower triangle), Kd = 2ζ P S P
        // (lower triangle, mirrored).
        dense::gemm(&self.W, &self.F, &mut self.G, n, Part::Full, Factor::Transposed);
        dense::gemm(&self.G, &self.W, &mut self.T, n, Part::Lower, Factor::Transposed);
        for j in 0..n {
            let (left, right) = Kd[..n * n].split_at_mut((j + 1) * n);
            let kj = &mut left[j * n + j..];
            let pj = 2.0 * zeta * p[j];
            for ((x, &s), &pi) in kj.iter_mut().zip(&self.T[j * n + j..(j + 1) * n]).zip(&p[j..]) {
                *x = s * (pi * pj);
            }
            // Mirrored onto row j right of the diagonal, Kd[j, j + 1 + i].
            for (i, &x) in kj[1..].iter().enumerate() {
                right[j + i * n] = x;
            }
        }
    }

    /// One warm tick: the basis the last warm tick left for this one
    /// ([`Tracking::advance`], deferred so that W and X stay this tick's
    /// until the next call), then [`Tracking::square_root`]; when it holds,
    /// X = diag(s) + F in `F`.
    #[inline(always)]
    fn step(&mut self, M: &[f64], omega_sq: &mut [f64]) -> Option<(usize, f64)> {
        if self.advance_pending {
            self.advance();
        }
        self.advance_pending = false;
        let r = self.square_root(M, omega_sq)?;
        let n = self.n;
        for i in 0..n {
            self.F[i + i * n] += self.s[i];
        }
        self.advance_pending = true;
        Some(r)
    }

    /// `out −= 2ζ P W X Wᵀ P e` from [`Tracking::step`]'s W and X, as
    /// matrix-vector products (no Kd formed).
    #[inline(always)]
    fn damp(&mut self, p: &[f64], zeta: f64, e: &[f64], out: &mut [f64]) {
        let n = self.n;
        let (y, z, u) = (&mut self.y[..n], &mut self.z[..n], &mut self.u[..n]);
        for ((y, &e), &p) in y.iter_mut().zip(e).zip(p) {
            *y = p * e;
        }
        for (z, wk) in z.iter_mut().zip(self.W.chunks_exact(n)) {
            *z = dense::dot(wk, y);
        }
        dense::gemv(&self.F, z, u, n);
        dense::gemv(&self.W, u, y, n);
        for ((o, &y), &p) in out.iter_mut().zip(y.iter()).zip(p) {
            *o -= (2.0 * zeta * p) * y;
        }
    }

    /// Move the basis towards the next tick's eigenvectors: for every pair
    /// the Jacobi rotation that zeroes this tick's `Ĉ_pq`, plus the rotation
    /// the pair needed last tick (constant rate); then re-orthogonalise one
    /// column against the others (each column in turn).
    #[inline(always)]
    fn advance(&mut self) {
        let n = self.n;
        // Two pivot columns at a time (the same bits as one after the other).
        let mut p = 0;
        while p + 2 < n {
            self.pair_rotations(p, 0);
            self.pair_rotations(p + 1, 1);
            let (c, s) = (self.cos.split_at(n), self.sin.split_at(n));
            let within = [c.0[p + 1], s.0[p + 1]];
            let (first, second) = ([&c.0[p + 2..], &s.0[p + 2..]], [&c.1[p + 2..], &s.1[p + 2..]]);
            rotate_columns_from_pair(&mut self.W, n, p, within, first, second);
            p += 2;
        }
        if p + 1 < n {
            self.pair_rotations(p, 0);
            rotate_columns(&mut self.W, n, p, p + 1, self.cos[p + 1], self.sin[p + 1]);
        }
        let w = &mut self.W[..n * n];
        let j = self.next_column;
        self.next_column = (j + 1) % n;
        let (left, rest) = w.split_at_mut(j * n);
        let (wj, right) = rest.split_at_mut(n);
        for k in left.chunks_exact(n).chain(right.chunks_exact(n)) {
            let d = dense::dot(k, wj);
            dense::axpy(-d, k, wj);
        }
        let inv_norm = 1.0 / dense::dot(wj, wj).sqrt();
        wj.iter_mut().for_each(|x| *x *= inv_norm);
    }

    /// The rotations of the pairs (p, q > p), as cosines and sines in
    /// `cos[q + slot n]`, `sin[q + slot n]`: the tangent t of the Jacobi
    /// rotation that zeroes
    /// `Ĉ_pq` plus the pair's rate, which becomes t (or 0 above
    /// [`MAX_TRACKED_RATE`]).
    #[inline(always)]
    fn pair_rotations(&mut self, p: usize, slot: usize) {
        let n = self.n;
        let (c_p, d_q, dp) = (&self.C_hat[p * n + p + 1..(p + 1) * n], &self.d[p + 1..n], self.d[p]);
        // First order, t = Ĉ_pq / (Ĉ_qq − Ĉ_pp) (a vector of divisions);
        // the exact Jacobi tangent where that is not small (rare: a branch,
        // not a vector of square roots and divisions; `small` is false for
        // 0/0 too). Whether any is large is or-ed up in the vector loop.
        let small = |t: f64| t.abs() <= 1e-3;
        let (turn, mut any_large) = (&mut self.turn[p + 1..n], false);
        for ((t, &f), &dq) in turn.iter_mut().zip(c_p).zip(d_q) {
            *t = f / (dq - dp);
            any_large |= !small(*t);
        }
        if any_large {
            for ((t, &f), &dq) in turn.iter_mut().zip(c_p).zip(d_q) {
                if !small(*t) {
                    let theta = (dq - dp) / (2.0 * f);
                    *t = if f == 0.0 { 0.0 } else { theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt()) };
                }
            }
        }
        let rate = &mut self.rate[p * n + p + 1..(p + 1) * n];
        let (cos, sin) = (&mut self.cos[slot * n..][p + 1..n], &mut self.sin[slot * n..][p + 1..n]);
        // τ = t + the rate (into `turn`), and cos and sin of atan τ by the
        // series, exact to rounding for |τ| < 1e-3 (on smooth paths all but
        // ~0.5 % of the pairs): a vector loop without square roots or
        // divisions; then exactly where τ is larger (a rare pass).
        let series = |tau: f64| tau.abs() < 1e-3;
        let mut any_large = false;
        for (((r, t), c), s) in rate.iter_mut().zip(turn.iter_mut()).zip(cos.iter_mut()).zip(sin.iter_mut()) {
            *r = if t.abs() > MAX_TRACKED_RATE { 0.0 } else { *r + *t };
            let tau = *t + *r;
            let tau2 = tau * tau;
            (*t, *c) = (tau, 1.0 - tau2 * (0.5 - 0.375 * tau2));
            *s = tau * *c;
            any_large |= !series(tau);
        }
        if any_large {
            for ((&tau, c), s) in turn.iter().zip(cos.iter_mut()).zip(sin.iter_mut()) {
                if !series(tau) {
                    *c = 1.0 / (1.0 + tau * tau).sqrt();
                    *s = tau * *c;
                }
            }
        }
    }
}

/// `max(m, v)` for a running maximum m that is never NaN: a NaN v is
/// skipped as by `f64::max`, in one compare-and-select (`f64::max` adds
/// NaN tests to the chain of dependent maxima).
#[inline(always)]
fn larger(m: f64, v: f64) -> f64 {
    if v > m {
        v
    } else {
        m
    }
}

/// Column j of the n × n `a` (padded, [`dense::gemm_len`]) and, beside it,
/// row j right of the diagonal: entry i of the row iterator's item 0 is
/// `a[j, j + 1 + i]`, the first of each n-long run from j + (j + 1) n.
#[inline(always)]
fn column_and_row(a: &mut [f64], n: usize, j: usize) -> (&mut [f64], std::slice::ChunksExactMut<'_, f64>) {
    let (left, right) = a[..dense::gemm_len(n)].split_at_mut((j + 1) * n);
    (&mut left[j * n..], right[j..].chunks_exact_mut(n))
}

impl DoubleDiagonalization {
    pub fn new(n: usize) -> DoubleDiagonalization {
        DoubleDiagonalization {
            L: DMatrix::zeros(n, n),
            omega_sq: DVector::zeros(n),
            iterations: 0,
            converged: true,
            B: DMatrix::zeros(n, n),
            Y: DMatrix::zeros(n, n),
            p: DVector::zeros(n),
            eig: SymmetricEigenQl::new(n),
            warm: false,
            error_bound: 0.0,
            track: Tracking::new(n),
        }
    }

    /// Forget the tracked basis: the next call is cold (an eigen-decomposition).
    pub fn reset(&mut self) {
        self.track.valid = false;
        self.track.advance_pending = false;
    }

    /// `Kd = 2ζ Qᵀ Ω Q` for inertia `M` and stiffness `diag(kp)`:
    /// [`DoubleDiagonalization::factor`], then [`DoubleDiagonalization::kd`].
    /// Errors with the Cholesky pivot when M is not positive definite.
    pub fn compute(
        &mut self,
        M: &DMatrix<f64>,
        kp: &DVector<f64>,
        zeta: f64,
        Kd: &mut DMatrix<f64>,
    ) -> Result<(), usize> {
        self.factor(M, kp)?;
        self.kd(zeta, Kd);
        Ok(())
    }

    /// Kd's factors for this M (warm: the basis W and X ≈ Ĉ^{1/2}; cold: Y
    /// and M's Cholesky factor `L`), without forming Kd. M is symmetric and
    /// both its triangles are read. Errors with the Cholesky pivot when M
    /// is not positive definite.
    pub fn factor(&mut self, M: &DMatrix<f64>, kp: &DVector<f64>) -> Result<(), usize> {
        #[cfg(target_arch = "x86_64")]
        if dense::has_avx() {
            // SAFETY: the CPU has AVX, the only requirement of `factor_avx`.
            return unsafe { self.factor_avx(M, kp) };
        }
        self.factor_lanes(M, kp)
    }

    /// Whether `L` holds M's Cholesky factor after a successful
    /// [`DoubleDiagonalization::factor`]: after a cold call (a warm one makes
    /// no factor of M).
    pub fn factored(&self) -> bool {
        !self.warm
    }

    /// `Kd = 2ζ Qᵀ Ω Q` from the last [`DoubleDiagonalization::factor`].
    pub fn kd(&mut self, zeta: f64, Kd: &mut DMatrix<f64>) {
        #[cfg(target_arch = "x86_64")]
        if dense::has_avx() {
            // SAFETY: as in `factor`.
            return unsafe { self.kd_avx(zeta, Kd) };
        }
        self.kd_lanes(zeta, Kd)
    }

    /// `out −= Kd e` from the last [`DoubleDiagonalization::factor`], as
    /// matrix-vector products with Kd's factors (O(n²), Kd not formed; its
    /// rounding differs from `Kd e` with Kd formed by a few ε‖Kd‖‖e‖).
    pub fn damp(&mut self, zeta: f64, e: &[f64], out: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        if dense::has_avx() {
            // SAFETY: as in `factor`.
            return unsafe { self.damp_avx(zeta, e, out) };
        }
        self.damp_lanes(zeta, e, out)
    }

    // The AVX builds (the same code and bits, four lanes instead of SSE2's
    // two; the kernels they call are inlined into them).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    fn factor_avx(&mut self, M: &DMatrix<f64>, kp: &DVector<f64>) -> Result<(), usize> {
        self.factor_lanes(M, kp)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    fn kd_avx(&mut self, zeta: f64, Kd: &mut DMatrix<f64>) {
        self.kd_lanes(zeta, Kd)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    fn damp_avx(&mut self, zeta: f64, e: &[f64], out: &mut [f64]) {
        self.damp_lanes(zeta, e, out)
    }

    #[inline(always)]
    fn factor_lanes(&mut self, M: &DMatrix<f64>, kp: &DVector<f64>) -> Result<(), usize> {
        self.error_bound = 0.0;
        self.warm = false;
        if !kp.iter().all(|&k| k > 0.0) {
            // The factor form needs M's Cholesky factor.
            cholesky::factor(M, &mut self.L)?;
            self.track.valid = false;
            self.factor_form(kp);
            return Ok(());
        }
        // The warm path needs no factor of M. It holds only where Ĉ = X²
        // to its bound, X real symmetric, and Ĉ is congruent to M: an M
        // that is not positive definite (beyond rounding) fails it and
        // takes the cold path, whose factor reports it.
        let warm = if self.track.valid && self.track.kp == *kp {
            self.track.step(M.as_slice(), self.omega_sq.as_mut_slice())
        } else {
            None
        };
        if let Some((products, bound)) = warm {
            self.warm = true;
            self.iterations = products;
            self.error_bound = bound;
        } else {
            // The cold path: M's factor first, for its error on an M that
            // is not positive definite (the stiffness form reads M itself).
            cholesky::factor(M, &mut self.L)?;
            self.stiffness_form(M, kp);
            self.track.restart(&self.eig.vectors, kp, self.converged);
        }
        Ok(())
    }

    #[inline(always)]
    fn kd_lanes(&mut self, zeta: f64, Kd: &mut DMatrix<f64>) {
        if self.warm {
            self.track.kd(self.p.as_slice(), zeta, Kd.as_mut_slice());
        } else {
            dense::mul_aat(2.0 * zeta, self.Y.as_slice(), Kd.as_mut_slice(), self.L.nrows());
        }
    }

    #[inline(always)]
    fn damp_lanes(&mut self, zeta: f64, e: &[f64], out: &mut [f64]) {
        if self.warm {
            return self.track.damp(self.p.as_slice(), zeta, e, out);
        }
        // Kd = 2ζ Y Yᵀ: out −= 2ζ Y (Yᵀ e).
        let n = self.L.nrows();
        let (z, v) = (&mut self.track.z[..n], &mut self.track.y[..n]);
        for (z, yk) in z.iter_mut().zip(self.Y.as_slice().chunks_exact(n)) {
            *z = dense::dot(yk, e);
        }
        dense::gemv(self.Y.as_slice(), z, v, n);
        for (o, &v) in out.iter_mut().zip(v.iter()) {
            *o -= (2.0 * zeta) * v;
        }
    }

    /// `Y = P W Λ^{1/4}` from the eigen-decomposition `W Λ Wᵀ` of
    /// `C = P⁻¹ M P⁻¹`, `P = diag(√kp)` (all kp > 0): the geometric mean is
    /// symmetric in its arguments, `M # Kp = Kp # M = P C^{1/2} P`, so no
    /// triangular solves or products are needed. ωᵢ² = 1/λᵢ.
    fn stiffness_form(&mut self, M: &DMatrix<f64>, kp: &DVector<f64>) {
        let n = M.nrows();
        for (p, &k) in self.p.iter_mut().zip(kp.iter()) {
            *p = k.sqrt();
        }
        let (m, c, p) = (M.as_slice(), self.B.as_mut_slice(), self.p.as_slice());
        for j in 0..n {
            for i in j..n {
                c[i + j * n] = m[i + j * n] / (p[i] * p[j]);
            }
        }
        self.decompose();
        let (w, y, p) = (self.eig.vectors.as_slice(), self.Y.as_mut_slice(), self.p.as_slice());
        for k in 0..n {
            let lambda = self.eig.values[k].max(f64::MIN_POSITIVE);
            self.omega_sq[k] = 1.0 / lambda;
            let f = lambda.sqrt().sqrt();
            for ((y, &w), &p) in y[k * n..(k + 1) * n].iter_mut().zip(&w[k * n..(k + 1) * n]).zip(p) {
                *y = p * w * f;
            }
        }
    }

    /// `Y = L W Ω^{1/2}` from the eigen-decomposition `W Ω² Wᵀ` of
    /// `B = L⁻¹ Kp L⁻ᵀ` (any kp ⪰ 0: a joint without stiffness has a
    /// zero-frequency mode and no damping).
    fn factor_form(&mut self, kp: &DVector<f64>) {
        let n = self.L.nrows();
        inverse_factor_times_sqrt_kp(self.L.as_slice(), kp, self.Y.as_mut_slice(), n);
        lower_times_transpose(self.Y.as_slice(), self.B.as_mut_slice(), n);
        self.decompose();
        let y = self.Y.as_mut_slice();
        lower_times(self.L.as_slice(), self.eig.vectors.as_slice(), y, n);
        for j in 0..n {
            let w2 = self.eig.values[j].max(0.0);
            self.omega_sq[j] = w2;
            let f = w2.sqrt().sqrt();
            for x in dense::col_mut(y, n, j) {
                *x *= f;
            }
        }
    }

    /// Eigen-decomposition of `self.B` (lower triangle).
    fn decompose(&mut self) {
        let r = self.eig.compute(&mut self.B);
        self.converged = r.is_ok();
        self.iterations = self.eig.iterations;
    }
}

/// `y = L⁻¹ diag(√kp)` (lower triangular): column-oriented forward substitution.
fn inverse_factor_times_sqrt_kp(L: &[f64], kp: &DVector<f64>, y: &mut [f64], n: usize) {
    y.fill(0.0);
    for j in 0..n {
        let yj = dense::col_mut(y, n, j);
        yj[j] = kp[j].max(0.0).sqrt();
        for k in j..n {
            let yk = yj[k] / L[k + k * n];
            yj[k] = yk;
            if yk != 0.0 {
                dense::axpy(-yk, &dense::col(L, n, k)[k + 1..], &mut yj[k + 1..]);
            }
        }
    }
}

/// The lower triangle of `b = y yᵀ` for a lower-triangular y (the upper
/// triangle of b is not written: the eigen-solver reads the lower one).
fn lower_times_transpose(y: &[f64], b: &mut [f64], n: usize) {
    for j in 0..n {
        let bj = &mut dense::col_mut(b, n, j)[j..];
        bj.fill(0.0);
        // b[j.., j] = Σ_{k ≤ j} y[j, k] y[j.., k]
        for k in 0..=j {
            let yjk = y[j + k * n];
            if yjk != 0.0 {
                dense::axpy(yjk, &dense::col(y, n, k)[j..], bj);
            }
        }
    }
}

/// `c = L a` for a lower-triangular L and a full a (n × n).
fn lower_times(L: &[f64], a: &[f64], c: &mut [f64], n: usize) {
    for j in 0..n {
        let cj = dense::col_mut(c, n, j);
        cj.fill(0.0);
        for k in 0..n {
            let akj = a[k + j * n];
            if akj != 0.0 {
                dense::axpy(akj, &dense::col(L, n, k)[k..], &mut cj[k..]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The stiffness form and the factor form are two constructions of the
    /// same Kd: they agree on a random positive definite M.
    #[test]
    fn the_two_forms_agree() {
        let n = 9;
        let X = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 11) as f64 / 11.0 - 0.4);
        let M = &X * X.transpose() + DMatrix::identity(n, n) * 0.05;
        let kp = DVector::from_fn(n, |i, _| 10.0 + 90.0 * (i % 4) as f64);
        let (mut a, mut b) = (DoubleDiagonalization::new(n), DoubleDiagonalization::new(n));
        let (mut Kd_a, mut Kd_b) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
        a.compute(&M, &kp, 0.7, &mut Kd_a).unwrap();
        cholesky::factor(&M, &mut b.L).unwrap();
        b.factor_form(&kp);
        dense::mul_aat(1.4, b.Y.as_slice(), Kd_b.as_mut_slice(), n);
        let err = (&Kd_a - &Kd_b).amax() / Kd_b.amax();
        let mut w_a: Vec<f64> = a.omega_sq.iter().copied().collect();
        let mut w_b: Vec<f64> = b.omega_sq.iter().copied().collect();
        w_a.sort_by(f64::total_cmp);
        w_b.sort_by(f64::total_cmp);
        let err_w = w_a.iter().zip(&w_b).map(|(x, y)| (x - y).abs() / y).fold(0.0, f64::max);
        println!("stiffness vs factor form: Kd {err:.1e}, omega^2 {err_w:.1e} (relative)");
        // Measured 4.9e-15 and 2.4e-14: bounds 20-40× above.
        assert!(err < 1e-13 && err_w < 1e-12, "{err:e} {err_w:e}");
    }

    /// The AVX build of `compute` and the plain one give the same bits, tick
    /// for tick along a smooth path (warm ticks) with a jump (a cold one):
    /// no fused multiply-add, and every lane is an independent entry.
    #[test]
    fn the_avx_build_gives_the_same_bits() {
        if !dense::has_avx() {
            println!("no AVX on this CPU: nothing to compare");
            return;
        }
        let n = 17;
        let X = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 11) as f64 / 11.0 - 0.4);
        let kp = DVector::from_fn(n, |i, _| 10.0 + 90.0 * (i % 4) as f64);
        let (mut avx, mut plain) = (DoubleDiagonalization::new(n), DoubleDiagonalization::new(n));
        let (mut Kd_avx, mut Kd_plain) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
        let mut warm = 0;
        for k in 0..200 {
            let t = if k < 100 { k as f64 * 1e-4 } else { 0.5 + k as f64 * 1e-4 };
            let Y = DMatrix::from_fn(n, n, |i, j| X[(i, j)] * (1.0 + 0.3 * (t * (1 + i + j) as f64).sin()));
            let M = &Y * Y.transpose() + DMatrix::identity(n, n) * 0.05;
            avx.compute(&M, &kp, 0.7, &mut Kd_avx).unwrap();
            plain.factor_lanes(&M, &kp).unwrap();
            plain.kd_lanes(0.7, &mut Kd_plain);
            warm += usize::from(avx.warm);
            let same = Kd_avx.iter().zip(Kd_plain.iter()).all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "tick {k}: AVX and plain Kd differ by {:e}", (&Kd_avx - &Kd_plain).amax());
            // And Kd e from the factors (the PD step's).
            let e: Vec<f64> = (0..n).map(|i| (0.3 * (i + k) as f64).sin()).collect();
            let (mut out_avx, mut out_plain) = (vec![0.0; n], vec![0.0; n]);
            avx.damp(0.7, &e, &mut out_avx);
            plain.damp_lanes(0.7, &e, &mut out_plain);
            let same = out_avx.iter().zip(&out_plain).all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "tick {k}: AVX and plain Kd e differ");
        }
        println!("{warm} of 200 ticks warm");
        assert!(warm > 150, "the warm path ran on only {warm} of 200 ticks");
    }

    /// The warm path makes no factor of M, yet an M that is not positive
    /// definite in the middle of warm ticks is still an error (the warm
    /// square root fails on it and the cold path's factor reports it), and
    /// the ticks after it go on; `factored()` says when `L` is M's factor.
    #[test]
    fn an_indefinite_m_between_warm_ticks_is_an_error() {
        let n = 17;
        let X = DMatrix::from_fn(n, n, |i, j| ((i * 5 + j * 3) % 13) as f64 / 13.0 - 0.4);
        let kp = DVector::from_fn(n, |i, _| 20.0 + 80.0 * (i % 3) as f64);
        let mut dd = DoubleDiagonalization::new(n);
        let M_at = |t: f64| {
            let Y = DMatrix::from_fn(n, n, |i, j| X[(i, j)] * (1.0 + 0.3 * (t * (1 + i + j) as f64).sin()));
            &Y * Y.transpose() + DMatrix::identity(n, n) * 0.05
        };
        for k in 0..20 {
            dd.factor(&M_at(k as f64 * 1e-4), &kp).unwrap();
            assert!(k > 0 || dd.factored(), "the first call is cold and factors M");
            if dd.factored() {
                let M = M_at(k as f64 * 1e-4);
                assert!((&dd.L * dd.L.transpose() - &M).amax() < 1e-12 * M.amax());
            }
        }
        assert!(dd.warm, "the path's ticks should be warm");
        let mut bad = M_at(20e-4);
        bad[(n - 1, n - 1)] = -1.0;
        assert_eq!(dd.factor(&bad, &kp), Err(n - 1));
        dd.factor(&M_at(21e-4), &kp).unwrap();
    }
}
