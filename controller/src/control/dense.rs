//! Small allocation-free dense kernels on column-major slices, written so
//! the compiler vectorises them (nalgebra's `gemm` hands dynamic products to
//! matrixmultiply, which allocates packing buffers; `(i, j)` indexing is
//! bounds-checked and does not vectorise).

/// `Σ aᵢ bᵢ` with four independent accumulators. Always inlined, so that
/// an AVX caller compiles it for AVX too.
#[inline(always)]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0; 4];
    let mut ca = a.chunks_exact(4);
    let mut cb = b.chunks_exact(4);
    for (x, y) in (&mut ca).zip(&mut cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ca.remainder().iter().zip(cb.remainder()) {
        s += x * y;
    }
    s
}

/// `y += α x`.
#[inline]
pub fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// Column `j` of an n-row column-major matrix.
#[inline]
pub fn col(a: &[f64], n: usize, j: usize) -> &[f64] {
    &a[j * n..(j + 1) * n]
}

#[inline]
pub fn col_mut(a: &mut [f64], n: usize, j: usize) -> &mut [f64] {
    &mut a[j * n..(j + 1) * n]
}

/// `C = A B` (all n × n, column-major), as column axpys.
pub fn mul(a: &[f64], b: &[f64], c: &mut [f64], n: usize) {
    for j in 0..n {
        let cj = col_mut(c, n, j);
        cj.fill(0.0);
        for k in 0..n {
            let bkj = b[k + j * n];
            if bkj != 0.0 {
                axpy(bkj, col(a, n, k), cj);
            }
        }
    }
}

/// `C = Aᵀ B` for a symmetric result (lower triangle computed, mirrored).
pub fn mul_tr_sym(a: &[f64], b: &[f64], c: &mut [f64], n: usize) {
    for j in 0..n {
        for i in j..n {
            let s = dot(col(a, n, i), col(b, n, j));
            c[i + j * n] = s;
            c[j + i * n] = s;
        }
    }
}

/// `C = α A Aᵀ` (A is n × n) over the lower triangle, two columns of C at a
/// time (each load of A serves both), mirrored for exact symmetry.
pub fn mul_aat(alpha: f64, a: &[f64], c: &mut [f64], n: usize) {
    // column j of A Aᵀ = Σ_k A[:, k] A[j, k]; rows j.. of it
    let mut j = 0;
    while j + 1 < n {
        let (left, right) = c.split_at_mut((j + 1) * n);
        let (c0, c1) = (&mut left[j * n + j..], &mut right[j + 1..n]);
        c0.fill(0.0);
        c1.fill(0.0);
        for k in 0..n {
            let ak = col(a, n, k);
            let (s0, s1) = (alpha * ak[j], alpha * ak[j + 1]);
            c0[0] += s0 * ak[j];
            for ((x0, x1), &x) in c0[1..].iter_mut().zip(c1.iter_mut()).zip(&ak[j + 1..]) {
                *x0 += s0 * x;
                *x1 += s1 * x;
            }
        }
        j += 2;
    }
    if j < n {
        let cj = &mut col_mut(c, n, j)[j..];
        cj.fill(0.0);
        for k in 0..n {
            let ak = col(a, n, k);
            axpy(alpha * ak[j], &ak[j..], cj);
        }
    }
    for j in 0..n {
        for i in (j + 1)..n {
            c[j + i * n] = c[i + j * n];
        }
    }
}

/// How much longer than n × n a matrix passed as `a` to [`gemm`] must be:
/// one more column (its last row block may run over; those rows are
/// computed and dropped).
pub fn gemm_len(n: usize) -> usize {
    n * n + n
}

/// Which part of a product [`gemm`] computes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// Every entry.
    Full,
    /// Rows from the column's own pair on (the lower triangle and a little
    /// of the upper: a mirrored or symmetric use reads the lower one).
    Lower,
}

/// How [`gemm`] reads its right factor from the stored n × n matrix S.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Factor {
    /// B = S.
    Full,
    /// B = S, lower triangular (S's upper part is not read).
    Lower,
    /// B = Sᵀ (read along S's rows: no transposed copy).
    Transposed,
}

/// `C = A B` for n × n column-major matrices; `a` holds [`gemm_len`]
/// entries (the extra ones any values), B is read from `b` as `form` says
/// (for [`Factor::Transposed`] `b` is [`gemm_len`] long too).
/// Two columns of C at a time and sixteen, eight, four or two rows in
/// registers (pairs or quadruples of rows are SIMD lanes; sixteen fill
/// AVX's sixteen registers without spills): each load of A serves two
/// columns, no sum is horizontal, no row block has a scalar tail. Inlined,
/// so that a caller compiled for AVX ([`has_avx`]) gets four lanes.
/// Needs n ≥ 8 (a row block must fit in a column).
#[inline(always)]
pub fn gemm(a: &[f64], b: &[f64], c: &mut [f64], n: usize, part: Part, form: Factor) {
    let b_len = if form == Factor::Transposed { gemm_len(n) } else { n * n };
    assert!(a.len() >= gemm_len(n) && b.len() >= b_len && c.len() >= n * n && n >= 8);
    // With B read along S's rows, an odd last row is one pass of its own
    // (see [`last_row`]) instead of row blocks with one row used, and every
    // column pair's rows are even.
    let last_row_apart = form == Factor::Transposed && n % 2 == 1;
    let block_rows = if last_row_apart { n - 1 } else { n };
    let mut j = 0;
    while j < n {
        let two = j + 1 < n;
        let mut r0 = if part == Part::Lower { j } else { 0 };
        while r0 < block_rows {
            let rows = block_rows - r0;
            let r = if rows > 12 {
                store::<16>(block::<16>(a, b, n, r0, j, two, form), c, n, r0, j, rows, two)
            } else if rows > 4 {
                store::<8>(block::<8>(a, b, n, r0, j, two, form), c, n, r0, j, rows, two)
            } else if rows > 2 {
                store::<4>(block::<4>(a, b, n, r0, j, two, form), c, n, r0, j, rows, two)
            } else {
                store::<2>(block::<2>(a, b, n, r0, j, two, form), c, n, r0, j, rows, two)
            };
            r0 += r;
        }
        j += 2;
    }
    if last_row_apart {
        let mut j0 = 0;
        while j0 < n {
            j0 += match n - j0 {
                9.. => last_row::<16>(a, b, c, n, j0),
                5.. => last_row::<8>(a, b, c, n, j0),
                3.. => last_row::<4>(a, b, c, n, j0),
                _ => last_row::<2>(a, b, c, n, j0),
            };
        }
    }
}

/// Columns j0.. (at most R) of the last row r = n − 1 of `C = A Sᵀ`:
/// `C[r, j] = Σ_k A[r, k] S[j, k]` over k in ascending order (the sums of
/// [`block`], the same bits), the columns j in lanes: S's column k from
/// row j0 on (running into the next column or the padding). Returns R.
#[inline(always)]
fn last_row<const R: usize>(a: &[f64], b: &[f64], c: &mut [f64], n: usize, j0: usize) -> usize {
    let mut x = [0.0; R];
    for (k, ak) in a[n - 1..].chunks_exact(n).enumerate() {
        let (p, bk): (f64, &[f64; R]) = (ak[0], b[j0 + k * n..][..R].try_into().unwrap());
        for t in 0..R {
            x[t] += p * bk[t];
        }
    }
    for (t, &x) in x.iter().enumerate().take(n - j0) {
        c[n - 1 + (j0 + t) * n] = x;
    }
    R
}

/// `y = A x` for an n × n column-major A (y's old values dropped): every
/// entry summed over k in ascending order from 0.0, the bits of `y = 0`
/// followed by `axpy(x[k], A[.., k], y)` for each k, with sixteen, eight,
/// four, two or one rows in registers instead of y stored and reloaded
/// per column ([`add_times`] from zeros). Inlined, as [`gemm`].
#[inline(always)]
pub fn gemv(a: &[f64], x: &[f64], y: &mut [f64], n: usize) {
    assert!(a.len() >= n * n && x.len() >= n && y.len() >= n);
    y[..n].fill(0.0);
    add_times(a, n, 0, &x[..n], &mut y[..n]);
}

/// `y += A[row0 .., ..] x` for a column-major A of `lda` rows: y's rows
/// are A's rows `row0 ..`, its columns x's; every entry summed over the
/// columns in order onto its old value (the bits of one `y += A[.., k]
/// x[k]` per column), with sixteen, eight, four, two or one rows in
/// registers across all columns. Inlined.
#[inline(always)]
pub fn add_times(a: &[f64], lda: usize, row0: usize, x: &[f64], y: &mut [f64]) {
    let rows = y.len();
    let mut r0 = 0;
    while r0 < rows {
        let y = &mut y[r0..];
        r0 += match rows - r0 {
            16.. => add_rows_times::<16>(a, lda, row0 + r0, x, y),
            8.. => add_rows_times::<8>(a, lda, row0 + r0, x, y),
            4.. => add_rows_times::<4>(a, lda, row0 + r0, x, y),
            2.. => add_rows_times::<2>(a, lda, row0 + r0, x, y),
            _ => add_rows_times::<1>(a, lda, row0 + r0, x, y),
        };
    }
}

/// R rows of [`add_times`]: `y[..R] += A[r0 .. r0 + R, ..] x`. Returns R.
#[inline(always)]
fn add_rows_times<const R: usize>(a: &[f64], lda: usize, r0: usize, x: &[f64], y: &mut [f64]) -> usize {
    let mut acc: [f64; R] = y[..R].try_into().unwrap();
    for (k, &xk) in x.iter().enumerate() {
        let ak: &[f64; R] = a[r0 + k * lda..][..R].try_into().unwrap();
        for t in 0..R {
            acc[t] += ak[t] * xk;
        }
    }
    y[..R].copy_from_slice(&acc);
    R
}

/// Whether this CPU runs the AVX version of code compiled twice (the
/// double diagonalisation's): the same code for four lanes instead of
/// SSE2's two. Lanes are independent entries, each its own chain of
/// multiplies and adds (Rust neither fuses nor reorders them), so both
/// versions give the same bits.
#[inline]
pub fn has_avx() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::arch::is_x86_feature_detected!("avx");
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Rows r0.. (at most `rows`) of columns j and (if `two`) j + 1 of C; returns R.
#[inline(always)]
fn store<const R: usize>(
    (x, y): ([f64; R], [f64; R]),
    c: &mut [f64],
    n: usize,
    r0: usize,
    j: usize,
    rows: usize,
    two: bool,
) -> usize {
    let mut put = |col: usize, v: &[f64; R]| {
        let dst = &mut c[col * n + r0..(col + 1) * n];
        if rows >= R {
            dst[..R].copy_from_slice(v);
        } else {
            dst[..rows].iter_mut().zip(v).for_each(|(d, &x)| *d = x);
        }
    };
    put(j, &x);
    if two {
        put(j + 1, &y);
    }
    R
}

/// Rows r0..r0+R of columns j and j+1 (j again unless `two`) of `A B` (see [`gemm`]).
#[inline(always)]
fn block<const R: usize>(
    a: &[f64],
    b: &[f64],
    n: usize,
    r0: usize,
    j: usize,
    two: bool,
    form: Factor,
) -> ([f64; R], [f64; R]) {
    let (mut x, mut y) = ([0.0; R], [0.0; R]);
    let j1 = if two { j + 1 } else { j };
    let mut k0 = 0;
    if form == Factor::Lower {
        // Column j + 1 starts one row lower.
        let ak: &[f64; R] = a[j * n + r0..][..R].try_into().unwrap();
        for t in 0..R {
            x[t] += ak[t] * b[j + j * n];
        }
        k0 = j + 1;
    }
    // Column k of A from row r0 on (running into column k + 1 or the padding).
    let a_k = a.get(k0 * n + r0..).unwrap_or(&[]).chunks_exact(n);
    if form == Factor::Transposed {
        // B's columns j, j1 are S's rows: S[j, k] and S[j1, k] at j + k n and
        // j1 + k n, the first two of the k-th n-long run from j (S padded:
        // [`gemm_len`]).
        let o = j1 - j;
        for (ak, sk) in a_k.zip(b[j..].chunks_exact(n)) {
            mac(&mut x, &mut y, ak, sk[0], sk[o]);
        }
    } else {
        for ((ak, &p), &q) in a_k.zip(&col(b, n, j)[k0..]).zip(&col(b, n, j1)[k0..]) {
            mac(&mut x, &mut y, ak, p, q);
        }
    }
    (x, y)
}

/// `x += a p`, `y += a q` on the first R entries of `a`.
#[inline(always)]
fn mac<const R: usize>(x: &mut [f64; R], y: &mut [f64; R], a: &[f64], p: f64, q: f64) {
    let a: &[f64; R] = a[..R].try_into().unwrap();
    for t in 0..R {
        x[t] += a[t] * p;
        y[t] += a[t] * q;
    }
}

/// Columns p < q of an n-row column-major matrix: (x_p, x_q) ← (c x_p − s x_q, s x_p + c x_q).
/// Always inlined, so that an AVX caller compiles it for AVX too.
#[inline(always)]
pub fn rotate_columns(m: &mut [f64], n: usize, p: usize, q: usize, c: f64, s: f64) {
    let (left, right) = m.split_at_mut(q * n);
    let xp = &mut left[p * n..(p + 1) * n];
    let xq = &mut right[..n];
    for (u, w) in xp.iter_mut().zip(xq.iter_mut()) {
        (*u, *w) = rotate(c, s, *u, *w);
    }
}

/// The rotations of columns (p, q) of an n-row column-major matrix for
/// the two pivots p = p₀, p₀ + 1 and q = p + 1, p + 2, … in turn, given as
/// (cos, sin): `within` for (p₀, p₀ + 1), `first[·][q − p₀ − 2]` for
/// (p₀, q) and `second[·][q − p₀ − 2]` for (p₀ + 1, q). The same bits as
/// [`rotate_columns`] one pair after the other, pivot after pivot (every
/// entry sees the same operations in the same order: rotations of
/// different pivots with different q touch different columns), with a
/// block of the pivots' rows kept in registers across all q, so that each
/// column q is loaded and stored once for two rotations. Always inlined.
#[inline(always)]
pub fn rotate_columns_from_pair(
    m: &mut [f64],
    n: usize,
    p0: usize,
    within: [f64; 2],
    first: [&[f64]; 2],
    second: [&[f64]; 2],
) {
    let (pivots, right) = m[..n * n].split_at_mut((p0 + 2) * n);
    let (x0, x1) = pivots[p0 * n..].split_at_mut(n);
    let mut r0 = 0;
    while r0 < n {
        r0 += match n - r0 {
            8.. => rotate_rows::<8>([x0, x1], right, n, r0, within, first, second),
            4.. => rotate_rows::<4>([x0, x1], right, n, r0, within, first, second),
            2.. => rotate_rows::<2>([x0, x1], right, n, r0, within, first, second),
            _ => rotate_rows::<1>([x0, x1], right, n, r0, within, first, second),
        };
    }
}

/// Rows r0..r0+R of [`rotate_columns_from_pair`] (x0, x1: the two pivot
/// columns, `right`: the columns after them).
#[inline(always)]
fn rotate_rows<const R: usize>(
    [x0, x1]: [&mut [f64]; 2],
    right: &mut [f64],
    n: usize,
    r0: usize,
    [c, s]: [f64; 2],
    [c0, s0]: [&[f64]; 2],
    [c1, s1]: [&[f64]; 2],
) -> usize {
    let x0: &mut [f64; R] = (&mut x0[r0..r0 + R]).try_into().unwrap();
    let x1: &mut [f64; R] = (&mut x1[r0..r0 + R]).try_into().unwrap();
    let (mut u0, mut u1) = (*x0, *x1);
    rotate_block(c, s, &mut u0, &mut u1);
    let angles = c0.iter().zip(s0).zip(c1.iter().zip(s1));
    for (xq, ((&c0, &s0), (&c1, &s1))) in right.chunks_exact_mut(n).zip(angles) {
        let xq: &mut [f64; R] = (&mut xq[r0..r0 + R]).try_into().unwrap();
        let mut v = *xq;
        rotate_block(c0, s0, &mut u0, &mut v);
        rotate_block(c1, s1, &mut u1, &mut v);
        *xq = v;
    }
    (*x0, *x1) = (u0, u1);
    R
}

/// (u, v) ← (c u − s v, s u + c v) entry by entry.
#[inline(always)]
fn rotate_block<const R: usize>(c: f64, s: f64, u: &mut [f64; R], v: &mut [f64; R]) {
    for (a, b) in u.iter_mut().zip(v.iter_mut()) {
        (*a, *b) = rotate(c, s, *a, *b);
    }
}

/// (c a − s b, s a + c b).
#[inline(always)]
pub(crate) fn rotate(c: f64, s: f64, a: f64, b: f64) -> (f64, f64) {
    (c * a - s * b, s * a + c * b)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [`gemv`] gives the bits of `y = 0` and one [`axpy`] per column, for
    /// every n up to 20 (each row-block size and tail), zeros of both signs
    /// in A and x included.
    #[test]
    fn gemv_equals_the_axpys_bit_for_bit() {
        for n in 1..=20 {
            let a: Vec<f64> = (0..n * n)
                .map(|i| match i % 7 {
                    0 => 0.0,
                    3 => -0.0,
                    _ => ((i * 37 % 101) as f64 / 101.0 - 0.45) * 1e3_f64.powi((i % 5) as i32 - 2),
                })
                .collect();
            let x: Vec<f64> = (0..n).map(|k| if k % 4 == 1 { -0.0 } else { (0.7 * k as f64 + 0.2).sin() }).collect();
            let mut expected = vec![0.0; n];
            for (k, &xk) in x.iter().enumerate() {
                axpy(xk, &a[k * n..(k + 1) * n], &mut expected);
            }
            let mut y = vec![f64::NAN; n];
            gemv(&a, &x, &mut y, n);
            let same = y.iter().zip(&expected).all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "n = {n}: {y:?} vs {expected:?}");
        }
    }
}
