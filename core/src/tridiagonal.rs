//! Householder reduction of a dense symmetric matrix to tridiagonal form, blocked; and the
//! eigenvalues of a symmetric tridiagonal matrix alone ([`tridiagonal_eigenvalues`]).
//!
//! A = Q T Q^T with T symmetric tridiagonal and Q = H_0 H_1 ... H_{n-2}, each reflector
//! H_j = I - tau_j v_j v_j^T acting on rows j+1..n (v_j has a unit entry at row j+1). This is the
//! first stage of a dense symmetric eigendecomposition and its largest cost.
//!
//! The reduction works on panels of [`PANEL`] columns, as LAPACK's `dsytrd` does: within a panel
//! each column costs one product of the trailing matrix (not yet updated by the panel) with the
//! new reflector, corrected by the panel's earlier reflectors, and at the end of the panel the
//! trailing matrix takes its rank-2b update A -= [V W] [W V]^T in one matrix product (faer's). So
//! the trailing matrix is read once per column and written once per panel, where an unblocked
//! reduction (faer's `tridiag_in_place`) reads and writes it once per column. The product with the
//! trailing matrix, which reads half of it per column, takes eight columns per pass over x and y,
//! runs on two threads on column ranges fixed by the size alone, and uses 256-bit registers where
//! the processor has AVX2 (checked at run time) in the portable code's order of operations. So the
//! reduction gives the same bits for any thread count.
//!
//! Measured against faer's own `self_adjoint_eigen` on a 2048-dof Hessian
//! (`core/benches/analysis.rs`): 1.03x with vectors and, with the root-free QL iteration after
//! the reduction, 1.21x for the eigenvalues alone; at parity with numpy's LAPACK
//! (`bench/python/compare.sh`). docs/benchmarks.md has the figures.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::householder::{
    apply_block_householder_sequence_on_the_left_in_place_scratch,
    apply_block_householder_sequence_on_the_left_in_place_with_conj, upgrade_householder_factor,
};
use faer::linalg::matmul::triangular;
use faer::linalg::matmul::triangular::BlockStructure;
use faer::linalg::qr::no_pivoting::factor::recommended_block_size;
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::{Accum, Conj, Mat, MatMut, MatRef, Par};

/// Columns per panel: the rank of each trailing update and the width of each block reflector.
pub const PANEL: usize = 32;

/// Trailing sizes below which the symmetric product runs on one thread.
const PARALLEL_FROM: usize = 384;

/// Columns of the trailing matrix per pass of the symmetric product.
const COLUMNS: usize = 8;

/// A = Q T Q^T: the tridiagonal T and the reflectors of Q.
#[derive(Debug, Clone)]
pub struct Tridiagonal {
    /// T's diagonal, n entries.
    pub diagonal: Vec<f64>,
    /// T's subdiagonal, n - 1 entries (n = 0 gives none).
    pub subdiagonal: Vec<f64>,
    /// Column j, rows j+1..n: the reflector v_j (unit first entry). Other entries are unused.
    reflectors: Mat<f64>,
    /// tau_j for j = 0..n-1 (0 where x needed no reflection).
    taus: Vec<f64>,
}

/// Reduce the symmetric matrix `a` (its lower triangle is read) to tridiagonal form.
pub fn tridiagonalize(a: MatRef<'_, f64>, par: Par) -> Tridiagonal {
    // On a worker thread of rayon's pool, each column's two-way split is a push and a steal;
    // from outside the pool it would be an injection and a blocking wait, n times.
    if par.degree() > 1 && a.nrows() > PARALLEL_FROM && rayon::current_thread_index().is_none() {
        return rayon::scope(|_| reduce(a, par));
    }
    reduce(a, par)
}

fn reduce(a: MatRef<'_, f64>, par: Par) -> Tridiagonal {
    let n = a.nrows();
    assert_eq!(a.ncols(), n, "tridiagonalize needs a square matrix");
    let mut m = Mat::<f64>::zeros(n, n);
    m.as_mut().copy_from_triangular_lower(a);
    let nref = n.saturating_sub(1);
    let mut diagonal = vec![0.0; n];
    let mut subdiagonal = vec![0.0; nref];
    let mut taus = vec![0.0; nref];
    let mut w = Mat::<f64>::zeros(n, PANEL);
    let mut y = vec![0.0; n];
    let mut y_hi = vec![0.0; n];
    let mut k = 0;
    while k < nref {
        let b = PANEL.min(nref - k);
        for jj in 0..b {
            let j = k + jj;
            // Column j, rows j..n, takes the panel's earlier updates:
            // a -= V[j.., ..jj] W[j, ..jj]^T + W[j.., ..jj] V[j, ..jj]^T.
            if jj > 0 {
                let (left, mut right) = m.as_mut().split_at_col_mut(j);
                let col =
                    &mut right.rb_mut().col_mut(0).try_as_col_major_mut().unwrap().as_slice_mut()
                        [j..];
                for c in 0..jj {
                    let vc = &left.rb().col(k + c).try_as_col_major().unwrap().as_slice()[j..];
                    let wc = &w.col(c).try_as_col_major().unwrap().as_slice()[j..];
                    let (s1, s2) = (wc[0], vc[0]);
                    for ((a, &vi), &wi) in col.iter_mut().zip(vc).zip(wc) {
                        *a -= vi * s1 + wi * s2;
                    }
                }
            }
            diagonal[j] = m[(j, j)];
            // The reflector that zeroes rows j+2..n of column j.
            let (tau, beta) = householder(
                m.as_mut()
                    .col_mut(j)
                    .subrows_mut(j + 1, n - j - 1)
                    .try_as_col_major_mut()
                    .unwrap()
                    .as_slice_mut(),
            );
            subdiagonal[j] = beta;
            taus[j] = tau;
            m[(j + 1, j)] = 1.0;
            if tau == 0.0 {
                for i in 0..n {
                    w[(i, jj)] = 0.0;
                }
                continue;
            }
            // w = tau (A22 v - W V^T v - V W^T v), then w -= (tau / 2) (w . v) v.
            let len = n - j - 1;
            {
                let (left, right) = m.as_ref().split_at_col(j + 1);
                let v = left.col(j).subrows(j + 1, len).try_as_col_major().unwrap().as_slice();
                let a22 = right.subrows(j + 1, len);
                symmetric_product(a22, v, &mut y[..len], &mut y_hi[..len]);
                for c in 0..jj {
                    let vc = &left.col(k + c).try_as_col_major().unwrap().as_slice()[j + 1..];
                    let wc = &w.col(c).try_as_col_major().unwrap().as_slice()[j + 1..];
                    let (t1, t2) = (dot(vc, v), dot(wc, v));
                    for ((yi, &vi), &wi) in y[..len].iter_mut().zip(vc).zip(wc) {
                        *yi -= wi * t1 + vi * t2;
                    }
                }
                for yi in &mut y[..len] {
                    *yi *= tau;
                }
                let alpha = -0.5 * tau * dot(&y[..len], v);
                let wj = w.col_mut(jj).try_as_col_major_mut().unwrap().as_slice_mut();
                wj[..=j].fill(0.0);
                for ((wi, &yi), &vi) in wj[j + 1..].iter_mut().zip(&y[..len]).zip(v) {
                    *wi = yi + alpha * vi;
                }
            }
        }
        // The trailing matrix's rank-2b update, lower triangle: A -= V W^T + W V^T.
        let start = k + b;
        if start < n {
            let len = n - start;
            // One product of rank 2b: [V W] [W V]^T.
            let mut lhs = Mat::<f64>::zeros(len, 2 * b);
            let mut rhs = Mat::<f64>::zeros(len, 2 * b);
            let vb = m.as_ref().submatrix(start, k, len, b);
            let wb = w.as_ref().submatrix(start, 0, len, b);
            lhs.as_mut().subcols_mut(0, b).copy_from(vb);
            lhs.as_mut().subcols_mut(b, b).copy_from(wb);
            rhs.as_mut().subcols_mut(0, b).copy_from(wb);
            rhs.as_mut().subcols_mut(b, b).copy_from(vb);
            let mut a22 = m.as_mut().submatrix_mut(start, start, len, len);
            let rect = BlockStructure::Rectangular;
            triangular::matmul(
                a22.rb_mut(),
                BlockStructure::TriangularLower,
                Accum::Add,
                lhs.as_ref(),
                rect,
                rhs.transpose(),
                rect,
                -1.0,
                par,
            );
        }
        k += b;
    }
    if n > 0 {
        diagonal[n - 1] = m[(n - 1, n - 1)];
    }
    Tridiagonal { diagonal, subdiagonal, reflectors: m, taus }
}

impl Tridiagonal {
    /// The dimension n.
    pub fn dim(&self) -> usize {
        self.diagonal.len()
    }

    /// u <- Q u: carries eigenvectors of T (columns of `u`, n rows) to eigenvectors of A.
    ///
    /// The reflectors go to faer's block Householder sequence: blocks of faer's recommended
    /// size, each H_j ... H_{j+b-1} = I - V F^{-1} V^T with F upper triangular, F_kk = 1 / tau_k
    /// (faer's reflector is I - v v^T / t with t = 1 / tau).
    pub fn apply_q(&self, u: MatMut<'_, f64>, par: Par) {
        let n = self.dim();
        assert_eq!(u.nrows(), n, "apply_q: u has {} rows, T has dimension {n}", u.nrows());
        if n < 2 {
            return;
        }
        let m = n - 1;
        let bs = recommended_block_size::<f64>(n, n).clamp(1, m);
        let basis = self.reflectors.as_ref().submatrix(1, 0, m, m);
        let mut factor = Mat::<f64>::zeros(bs, m);
        let mut j = 0;
        while j < m {
            let b = bs.min(m - j);
            let mut f = factor.as_mut().submatrix_mut(0, j, b, b);
            for k in 0..b {
                let tau = self.taus[j + k];
                f[(k, k)] = if tau == 0.0 { f64::INFINITY } else { 1.0 / tau };
            }
            // Fills F's strictly upper part from V (faer's hidden but public helper, as its own
            // tridiagonalisation uses it; Cargo.lock pins faer 0.24.4).
            upgrade_householder_factor(f, basis.submatrix(j, j, m - j, b), b, 1, par);
            j += b;
        }
        let ncols = u.ncols();
        let mut buf = MemBuffer::new(
            apply_block_householder_sequence_on_the_left_in_place_scratch::<f64>(m, bs, ncols),
        );
        apply_block_householder_sequence_on_the_left_in_place_with_conj(
            basis,
            factor.as_ref(),
            Conj::No,
            u.subrows_mut(1, m),
            par,
            MemStack::new(&mut buf),
        );
    }
}

/// Eigenvalues of the symmetric tridiagonal matrix (diagonal d, subdiagonal e), ascending, by
/// the root-free QL iteration of Pal, Walker and Kahan (Parlett, *The Symmetric Eigenvalue
/// Problem*, section 8.15; LAPACK's `dsterf`): implicit Wilkinson-shifted QL sweeps on the squares
/// of the off-diagonals, with no square root per rotation. O(n^2) in all, against O(n^3) for the
/// reduction before it. An off-diagonal deflates when |e_i| <= eps sqrt(|d_i d_{i+1}|), a relative
/// test that keeps tiny eigenvalues (a Hessian's null space) to their own precision. The matrix
/// is scaled by a power of two towards unit norm first, so squares neither overflow nor underflow.
/// `None` if some eigenvalue takes more than 30 sweeps on average, or the input is not finite.
pub fn tridiagonal_eigenvalues(d: &[f64], e: &[f64]) -> Option<Vec<f64>> {
    let n = d.len();
    if n == 0 {
        return Some(Vec::new());
    }
    let norm = d.iter().chain(&e[..n - 1]).fold(0.0f64, |m, v| m.max(v.abs()));
    if !norm.is_finite() {
        return None;
    }
    if norm == 0.0 {
        return Some(vec![0.0; n]);
    }
    let scale = 2f64.powi(-(norm.log2().round() as i32));
    let mut d: Vec<f64> = d.iter().map(|v| v * scale).collect();
    let mut e2: Vec<f64> = e[..n - 1].iter().map(|v| (v * scale).powi(2)).chain([0.0]).collect();
    let eps = f64::EPSILON / 2.0;
    let tiny = f64::MIN_POSITIVE;
    let mut budget = 30 * n;
    let mut l = 0;
    while l < n {
        // The unreduced block l..=m: e_m is the first negligible off-diagonal from l on.
        let mut m = l;
        while m + 1 < n && !(e2[m] <= eps * eps * (d[m] * d[m + 1]).abs() || e2[m] <= tiny) {
            m += 1;
        }
        if m + 1 < n {
            e2[m] = 0.0;
        }
        if m == l {
            l += 1;
            continue;
        }
        if m == l + 1 {
            let (r1, r2) = symmetric_2x2_eigenvalues(d[l], e2[l].sqrt(), d[l + 1]);
            d[l] = r1;
            d[l + 1] = r2;
            e2[l] = 0.0;
            l += 2;
            continue;
        }
        if budget == 0 {
            return None;
        }
        budget -= 1;
        // One QL sweep from m up to l, with the shift of the leading 2 x 2 nearer d_l.
        let rte = e2[l].sqrt();
        let mut sigma = (d[l + 1] - d[l]) / (2.0 * rte);
        let r = sigma.hypot(1.0);
        sigma = d[l] - rte / (sigma + r.copysign(sigma));
        let (mut c, mut s) = (1.0f64, 0.0f64);
        let mut gamma = d[m] - sigma;
        let mut p = gamma * gamma;
        for i in (l..m).rev() {
            let bb = e2[i];
            let r = p + bb;
            if i + 1 != m {
                e2[i + 1] = s * r;
            }
            let oldc = c;
            c = p / r;
            s = bb / r;
            let oldgamma = gamma;
            let alpha = d[i];
            gamma = c * (alpha - sigma) - s * oldgamma;
            d[i + 1] = oldgamma + (alpha - gamma);
            p = if c != 0.0 { gamma * gamma / c } else { oldc * bb };
        }
        e2[l] = s * p;
        d[l] = sigma + gamma;
    }
    let mut values: Vec<f64> = d.iter().map(|v| v / scale).collect();
    if values.iter().any(|v| !v.is_finite()) {
        return None;
    }
    values.sort_by(f64::total_cmp);
    Some(values)
}

/// Eigenvalues (larger, smaller) of [[a, b], [b, c]], the smaller from the determinant when the
/// two would cancel.
fn symmetric_2x2_eigenvalues(a: f64, b: f64, c: f64) -> (f64, f64) {
    let sum = a + c;
    let half_gap = 0.5 * (a - c);
    let r = half_gap.hypot(b);
    let (big, small) = if a.abs() > c.abs() { (a, c) } else { (c, a) };
    if sum > 0.0 {
        let r1 = 0.5 * sum + r;
        (r1, (big / r1) * small - (b / r1) * b)
    } else if sum < 0.0 {
        let r2 = 0.5 * sum - r;
        ((big / r2) * small - (b / r2) * b, r2)
    } else {
        (r, -r)
    }
}

/// LAPACK's `dlarfg` on x = (alpha, x_rest): returns (tau, beta) with (I - tau v v^T) x =
/// beta e_1 and leaves v's entries after its unit first one in x_rest (x[0] is left alone).
fn householder(x: &mut [f64]) -> (f64, f64) {
    let alpha = x[0];
    let rest = &mut x[1..];
    let squares = dot(rest, rest);
    let xnorm = if squares.is_finite() && squares > 1e-280 {
        squares.sqrt()
    } else {
        // Rescale where the plain sum of squares overflows or loses its precision to underflow.
        let scale = rest.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if scale == 0.0 {
            return (0.0, alpha);
        }
        scale * rest.iter().map(|v| (v / scale).powi(2)).sum::<f64>().sqrt()
    };
    let beta = -alpha.signum() * alpha.hypot(xnorm);
    let tau = (beta - alpha) / beta;
    let inv = 1.0 / (alpha - beta);
    for v in rest.iter_mut() {
        *v *= inv;
    }
    (tau, beta)
}

/// Sum of a_i b_i, in eight interleaved partial sums (the same order on every instruction set).
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 8];
    let chunks = n / 8;
    for c in 0..chunks {
        let (a8, b8) = (&a[8 * c..8 * c + 8], &b[8 * c..8 * c + 8]);
        for l in 0..8 {
            acc[l] += a8[l] * b8[l];
        }
    }
    let mut tail = 0.0;
    for i in 8 * chunks..n {
        tail += a[i] * b[i];
    }
    reduce8(acc) + tail
}

/// The partial sums' total in the order of two 4-wide registers added, then their halves:
/// ((p0 + p2) + (p1 + p3)) with p_l = acc_l + acc_{l+4}.
#[inline(always)]
fn reduce8(acc: [f64; 8]) -> f64 {
    let p: [f64; 4] = core::array::from_fn(|l| acc[l] + acc[l + 4]);
    (p[0] + p[2]) + (p[1] + p[3])
}

/// y[r] += sum_q s_q a_q[r] (q in order) and d_q = a_q . x for Q columns over equal lengths: one
/// pass over x and y for Q columns of A. Each dot product runs in four partial sums by row.
#[inline(always)]
fn axpy_dot_columns<const Q: usize>(
    a: [&[f64]; Q],
    x: &[f64],
    y: &mut [f64],
    s: [f64; Q],
) -> [f64; Q] {
    let n = y.len().min(x.len()).min(a.iter().map(|c| c.len()).min().unwrap_or(0));
    let mut acc = [[0.0f64; 4]; Q];
    let chunks = n / 4;
    for c in 0..chunks {
        for l in 0..4 {
            let i = 4 * c + l;
            let mut yi = y[i];
            for q in 0..Q {
                yi += s[q] * a[q][i];
                acc[q][l] += a[q][i] * x[i];
            }
            y[i] = yi;
        }
    }
    let mut out: [f64; Q] =
        core::array::from_fn(|q| (acc[q][0] + acc[q][2]) + (acc[q][1] + acc[q][3]));
    for i in 4 * chunks..n {
        for q in 0..Q {
            y[i] += s[q] * a[q][i];
            out[q] += a[q][i] * x[i];
        }
    }
    out
}

/// [`axpy_dot_columns`] in AVX2 registers: the same operations in the same order, so the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn axpy_dot_columns_avx2<const Q: usize>(
    a: [&[f64]; Q],
    x: &[f64],
    y: &mut [f64],
    s: [f64; Q],
) -> [f64; Q] {
    use std::arch::x86_64::*;
    let n = y.len().min(x.len()).min(a.iter().map(|c| c.len()).min().unwrap_or(0));
    let chunks = n / 4;
    let p = a.map(|c| c.as_ptr());
    let (px, py) = (x.as_ptr(), y.as_mut_ptr());
    let sv = s.map(|v| _mm256_set1_pd(v));
    let mut acc = [_mm256_setzero_pd(); Q];
    for c in 0..chunks {
        let i = 4 * c;
        // SAFETY: i + 4 <= n, and n is at most each slice's length.
        unsafe {
            let xv = _mm256_loadu_pd(px.add(i));
            let mut yv = _mm256_loadu_pd(py.add(i));
            for q in 0..Q {
                let av = _mm256_loadu_pd(p[q].add(i));
                yv = _mm256_add_pd(yv, _mm256_mul_pd(sv[q], av));
                acc[q] = _mm256_add_pd(acc[q], _mm256_mul_pd(av, xv));
            }
            _mm256_storeu_pd(py.add(i), yv);
        }
    }
    let mut out = acc.map(|v| {
        let lo = _mm256_castpd256_pd128(v);
        let hi = _mm256_extractf128_pd::<1>(v);
        let h = _mm_add_pd(lo, hi);
        _mm_cvtsd_f64(h) + _mm_cvtsd_f64(_mm_unpackhi_pd(h, h))
    });
    for i in 4 * chunks..n {
        for q in 0..Q {
            y[i] += s[q] * a[q][i];
            out[q] += a[q][i] * x[i];
        }
    }
    out
}

/// y = A v for columns `cols` of the lower-stored symmetric A: column c adds A[c.., c] v_c to
/// y[c..] and A[c+1.., c] . v[c+1..] to y_c, four columns per pass over y. `kernel` is
/// [`axpy_dot_columns`] or its AVX2 twin.
#[inline(always)]
fn symmetric_columns<const Q: usize>(
    a: MatRef<'_, f64>,
    v: &[f64],
    cols: core::ops::Range<usize>,
    y: &mut [f64],
    kernel: impl Fn([&[f64]; Q], &[f64], &mut [f64], [f64; Q]) -> [f64; Q],
) {
    let m = a.nrows();
    let col = |c: usize| a.col(c).try_as_col_major().unwrap().as_slice();
    let mut c = cols.start;
    while c + Q <= cols.end {
        // The Q x Q diagonal block, then rows c+Q..m in one pass.
        let mut d = [0.0f64; Q];
        for q in 0..Q {
            let cq = col(c + q);
            y[c + q] += cq[c + q] * v[c + q];
            for r in c + q + 1..c + Q {
                y[r] += cq[r] * v[c + q];
                d[q] += cq[r] * v[r];
            }
        }
        let lo = (c + Q).min(m);
        let tails: [&[f64]; Q] = core::array::from_fn(|q| &col(c + q)[lo..m]);
        let s: [f64; Q] = core::array::from_fn(|q| v[c + q]);
        let t = kernel(tails, &v[lo..m], &mut y[lo..m], s);
        for q in 0..Q {
            y[c + q] += d[q] + t[q];
        }
        c += Q;
    }
    for c in c..cols.end {
        let cc = col(c);
        let mut d = 0.0;
        y[c] += cc[c] * v[c];
        for r in c + 1..m {
            y[r] += cc[r] * v[c];
            d += cc[r] * v[r];
        }
        y[c] += d;
    }
}

fn symmetric_columns_dispatch(
    a: MatRef<'_, f64>,
    v: &[f64],
    cols: core::ops::Range<usize>,
    y: &mut [f64],
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has AVX2, the one feature the kernel adds.
            return symmetric_columns::<COLUMNS>(a, v, cols, y, |a, x, y, s| unsafe {
                axpy_dot_columns_avx2::<COLUMNS>(a, x, y, s)
            });
        }
    }
    symmetric_columns::<COLUMNS>(a, v, cols, y, axpy_dot_columns::<COLUMNS>)
}

/// y = A v for the lower-stored symmetric A (m x m). Above [`PARALLEL_FROM`] the columns split
/// at m (1 - 1/sqrt 2), which halves the work, and the two halves' sums are added: a split that
/// depends on m only, so the bits do not depend on the thread count.
fn symmetric_product(a: MatRef<'_, f64>, v: &[f64], y: &mut [f64], y_hi: &mut [f64]) {
    let m = a.nrows();
    y.fill(0.0);
    if m < PARALLEL_FROM {
        symmetric_columns_dispatch(a, v, 0..m, y);
        return;
    }
    let split = ((m as f64) * (1.0 - std::f64::consts::FRAC_1_SQRT_2)) as usize;
    y_hi.fill(0.0);
    rayon::join(
        || symmetric_columns_dispatch(a, v, 0..split, y),
        || symmetric_columns_dispatch(a, v, split..m, y_hi),
    );
    for i in split..m {
        y[i] += y_hi[i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_symmetric(n: usize, seed: u64) -> Mat<f64> {
        let mut rng = crate::random::SplitMix64::new(seed);
        let mut a = Mat::<f64>::zeros(n, n);
        for j in 0..n {
            for i in j..n {
                let x = 2.0 * rng.uniform() - 1.0;
                a[(i, j)] = x;
                a[(j, i)] = x;
            }
        }
        a
    }

    /// Q T Q^T rebuilds A, and Q is orthogonal, to rounding, across panel and thread boundaries.
    #[test]
    fn q_t_qt_is_a() {
        for &n in &[1usize, 2, 3, 31, 32, 33, 65, 100, 400, 450] {
            let a = random_symmetric(n, n as u64);
            let t = tridiagonalize(a.as_ref(), Par::rayon(2));
            let mut q = Mat::<f64>::identity(n, n);
            t.apply_q(q.as_mut(), Par::rayon(2));
            let mut tm = Mat::<f64>::zeros(n, n);
            for i in 0..n {
                tm[(i, i)] = t.diagonal[i];
                if i + 1 < n {
                    tm[(i + 1, i)] = t.subdiagonal[i];
                    tm[(i, i + 1)] = t.subdiagonal[i];
                }
            }
            let rebuilt = &q * &tm * q.transpose();
            let err = (&rebuilt - &a).norm_max();
            let orth = (q.transpose() * &q - Mat::<f64>::identity(n, n)).norm_max();
            let tol = 1e-14 * n as f64;
            assert!(
                err < tol && orth < tol,
                "n = {n}: |Q T Q^T - A| = {err:.2e}, |Q^T Q - I| = {orth:.2e}"
            );
        }
    }

    /// The AVX2 kernel gives the same bits as the portable one (where the processor has AVX2).
    #[test]
    fn wide_kernel_is_the_portable_kernel() {
        let a = random_symmetric(203, 3);
        let v: Vec<f64> = (0..203).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut y = vec![0.0; 203];
        symmetric_columns(a.as_ref(), &v, 0..203, &mut y, axpy_dot_columns::<COLUMNS>);
        // y against a plain A v.
        for i in 0..203 {
            let plain: f64 = (0..203).map(|j| a[(i, j)] * v[j]).sum();
            assert!((y[i] - plain).abs() < 1e-13 * 203.0, "row {i}: {} against {plain}", y[i]);
        }
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            let mut wide = vec![0.0; 203];
            symmetric_columns(a.as_ref(), &v, 0..203, &mut wide, |a, x, y, s| unsafe {
                axpy_dot_columns_avx2::<COLUMNS>(a, x, y, s)
            });
            assert_eq!(y, wide);
        }
    }

    /// The root-free QL eigenvalues equal faer's QR iteration's on tridiagonals that deflate
    /// early, late, and never: random, graded over 12 decades, a null space, repeated values.
    #[test]
    fn root_free_ql_matches_the_qr_iteration() {
        let mut rng = crate::random::SplitMix64::new(5);
        for &n in &[1usize, 2, 3, 4, 10, 100, 700] {
            let cases: Vec<(Vec<f64>, Vec<f64>)> = vec![
                (
                    (0..n).map(|_| 2.0 * rng.uniform() - 1.0).collect(),
                    (0..n).map(|_| 2.0 * rng.uniform() - 1.0).collect(),
                ),
                (
                    (0..n).map(|i| 10f64.powf(-12.0 * i as f64 / n as f64)).collect(),
                    (0..n).map(|i| 0.3 * 10f64.powf(-12.0 * (i as f64 + 0.5) / n as f64)).collect(),
                ),
                (
                    (0..n).map(|i| if i % 3 == 0 { 0.0 } else { 1.0 }).collect(),
                    (0..n).map(|i| if i % 3 == 1 { 0.0 } else { 1e-3 }).collect(),
                ),
                (vec![2.0; n], vec![1.0; n]),
                (vec![1e150; n], vec![3e149; n]),
            ];
            for (k, (d, e)) in cases.iter().enumerate() {
                let got = tridiagonal_eigenvalues(d, e).unwrap();
                let t = Mat::<f64>::from_fn(n, n, |i, j| {
                    if i == j {
                        d[i]
                    } else if i == j + 1 {
                        e[j]
                    } else if j == i + 1 {
                        e[i]
                    } else {
                        0.0
                    }
                });
                let want = t.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
                let scale = d.iter().chain(e).fold(0.0f64, |m, v| m.max(v.abs()));
                for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                    assert!(
                        (g - w).abs() <= 1e-14 * n.max(4) as f64 * scale,
                        "n {n} case {k}: eigenvalue {i} {g:e} against {w:e}"
                    );
                }
            }
        }
        assert_eq!(symmetric_2x2_eigenvalues(1.0, 0.0, -1.0), (1.0, -1.0));
        assert!(tridiagonal_eigenvalues(&[1.0, f64::NAN], &[0.5, 0.0]).is_none());
    }

    /// The two-thread product gives the same bits as one thread.
    #[test]
    fn thread_count_does_not_change_the_bits() {
        let a = random_symmetric(500, 7);
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let t1 = one.install(|| tridiagonalize(a.as_ref(), Par::Seq));
        let t2 = tridiagonalize(a.as_ref(), Par::rayon(2));
        assert_eq!(t1.diagonal, t2.diagonal);
        assert_eq!(t1.subdiagonal, t2.subdiagonal);
    }
}
