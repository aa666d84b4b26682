//! Small allocation-free dense kernels on column-major slices, written so
//! the compiler vectorises them (nalgebra's `gemm` hands dynamic products to
//! matrixmultiply, which allocates packing buffers; `(i, j)` indexing is
//! bounds-checked and does not vectorise).

/// `Σ aᵢ bᵢ` with four independent accumulators.
#[inline]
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
