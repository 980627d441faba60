//! Eigenvalues of a dense symmetric matrix by two-stage tridiagonalisation.
//!
//! A one-stage Householder tridiagonalisation reads and rewrites the whole trailing matrix for
//! every column, so on a matrix larger than the caches it runs at the speed of memory. Two stages
//! move most of that work into matrix products:
//!
//! 1. **Dense to band.** For each panel of `b` columns, a Householder QR of the block below the
//!    band, A[j+b.., j..j+b] = Q R with Q = I - V T V^T (T upper triangular, the compact WY form),
//!    leaves R inside the band, and the trailing block becomes Q^T A22 Q. With X = A22 V T,
//!    Z = T^T V^T X (symmetric) and Y = X - V Z / 2, that is A22 - V Y^T - Y V^T: one product
//!    A22 V and one rank-2b update, both faer's matrix products.
//! 2. **Band to tridiagonal** by bulge chasing (Lang's schedule, as in LAPACK's `sb2st`): sweep
//!    k annihilates column k below its subdiagonal with a reflector on rows k+1..k+b; applied
//!    from the right to the rows below, it fills a b x b block outside the band, whose first
//!    column the next reflector (b rows further down) annihilates, and so on to the end of the
//!    matrix. The rest of each filled block is annihilated by the sweeps that follow, one column
//!    each, so the matrix never leaves a band of width 2b. Every reflector works on b x b blocks
//!    held in the band's storage, which stays in cache.
//!
//! Both stages are exact orthogonal similarities, so the tridiagonal matrix has A's eigenvalues;
//! the root-free QL iteration ([`super::pwk`]) gives them. Without eigenvectors nothing of Q is
//! kept. The second stage runs inside `pulp`'s dispatch, compiled for the processor's vector
//! instructions: faer's matrix products leave the upper halves of the vector registers in use,
//! and plain SSE code after them ran 3x slower on this project's machines (AMD EPYC) until the
//! registers were cleared.
//!
//! Measured side by side (`cargo bench -p rigidity-core --bench eigen`, the 2048-dof Hessian
//! and prestress matrix of a spring network, docs/benchmarks.md): one spectrum in 0.62 of the
//! time of faer's one-stage `self_adjoint_eigenvalues` (1.62x), two side by side, one thread
//! each ([`super::eigenvalues_of_pair`]), in 0.57 of faer's two one after the other (1.74x).
//! The crate uses it where a spectrum is computed beside other work, one thread per matrix:
//! there faer's memory-bound reduction gains nothing from the second core.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self, BlockStructure};
use faer::linalg::qr::no_pivoting::factor::{qr_in_place, qr_in_place_scratch};
use faer::linalg::triangular_solve::solve_upper_triangular_in_place;
use faer::prelude::{Reborrow, ReborrowMut};
use faer::{Accum, Mat, MatMut, MatRef, Par};

/// The band's half-width after the first stage.
pub const BANDWIDTH: usize = 32;

/// The eigenvalues of the symmetric `a` (its lower triangle is read), ascending; `None` if an
/// entry is not finite or the QL iteration did not converge. `par` is the first stage's
/// parallelism (its matrix products).
///
/// The matrix is first scaled by the power of two that brings its largest entry near 1, an exact
/// operation, so that the reflectors' sums of squares neither overflow nor underflow.
pub fn eigenvalues(a: MatRef<'_, f64>, par: Par) -> Option<Vec<f64>> {
    let n = a.nrows();
    let largest =
        (0..n).flat_map(|j| (j..n).map(move |i| (i, j))).try_fold(0.0f64, |m, (i, j)| {
            let v = a[(i, j)];
            v.is_finite().then(|| m.max(v.abs()))
        })?;
    if largest == 0.0 {
        return Some(vec![0.0; n]);
    }
    let scale = 2f64.powi(-largest.log2().round().clamp(-1000.0, 1000.0) as i32);
    let b = BANDWIDTH.min(n.saturating_sub(1)).max(1);
    let mut lower = Mat::from_fn(n, n, |i, j| if i >= j { scale * a[(i, j)] } else { 0.0 });
    reduce_to_band(lower.as_mut(), b, par);
    let mut band = Band::from_lower(lower.as_ref(), b);
    drop(lower);
    let (diag, sub) = pulp::Arch::new().dispatch(Tridiagonalise(&mut band));
    let values = super::pwk::eigenvalues(&diag, &sub)?;
    Some(values.into_iter().map(|v| v / scale).collect())
}

/// A Householder reflector I - tau v v^T with v[0] = 1 that maps x to (beta, 0, ..., 0), as
/// LAPACK's `dlarfg`: x is overwritten by v (with x[0] = beta), and tau returned.
#[inline(always)]
fn reflector(x: &mut [f64]) -> f64 {
    let Some((alpha, rest)) = x.split_first_mut() else {
        return 0.0;
    };
    let tail = rest.iter().map(|v| v * v).sum::<f64>();
    if tail == 0.0 {
        return 0.0;
    }
    let beta = -alpha.signum() * (*alpha * *alpha + tail).sqrt();
    let tau = (beta - *alpha) / beta;
    let scale = 1.0 / (*alpha - beta);
    rest.iter_mut().for_each(|v| *v *= scale);
    *alpha = beta;
    tau
}

/// The first stage: `a` (its lower triangle; the upper is neither read nor written) becomes a
/// similar matrix of half-bandwidth `b`.
fn reduce_to_band(mut a: MatMut<'_, f64>, b: usize, par: Par) {
    let n = a.nrows();
    let mut j = 0;
    while j + b + 1 < n {
        let (i0, m) = (j + b, n - j - b);
        let (v, t) = panel_qr(a.rb_mut().submatrix_mut(i0, j, m, b));
        two_sided_update(a.rb_mut().submatrix_mut(i0, i0, m, m), v.as_ref(), t.as_ref(), par);
        j += b;
    }
}

/// Householder QR of the m x w `panel` in place by faer (R above, zeros below); returns the
/// reflectors' vectors V (m x k, unit lower trapezoidal, k = min(m, w)) and the upper triangular
/// T with Q = I - V T V^T. faer's factor F has Q = I - V F^{-1} V^T, so T = F^{-1}. The panel
/// is narrow, so its QR runs on one thread.
fn panel_qr(mut panel: MatMut<'_, f64>) -> (Mat<f64>, Mat<f64>) {
    let par = Par::Seq;
    let (m, w) = (panel.nrows(), panel.ncols());
    let k = m.min(w);
    let mut factor = Mat::<f64>::zeros(k, k);
    let mut buf = MemBuffer::new(qr_in_place_scratch::<f64>(m, w, k, par, Default::default()));
    qr_in_place(panel.rb_mut(), factor.as_mut(), par, MemStack::new(&mut buf), Default::default());
    let v = Mat::from_fn(m, k, |r, c| match r.cmp(&c) {
        std::cmp::Ordering::Less => 0.0,
        std::cmp::Ordering::Equal => 1.0,
        std::cmp::Ordering::Greater => panel[(r, c)],
    });
    for c in 0..k {
        panel.rb_mut().col_mut(c).subrows_mut(c + 1, m - c - 1).fill(0.0);
    }
    let mut t = Mat::<f64>::identity(k, k);
    solve_upper_triangular_in_place(factor.as_ref(), t.as_mut(), Par::Seq);
    (v, t)
}

/// A22 <- Q^T A22 Q for Q = I - V T V^T, on A22's lower triangle.
fn two_sided_update(a22: MatMut<'_, f64>, v: MatRef<'_, f64>, t: MatRef<'_, f64>, par: Par) {
    let (m, k) = (v.nrows(), v.ncols());
    // A22 V from the lower triangle: (L + strict L^T) V.
    let mut av = Mat::<f64>::zeros(m, k);
    let (rect, lower, strict_upper) = (
        BlockStructure::Rectangular,
        BlockStructure::TriangularLower,
        BlockStructure::StrictTriangularUpper,
    );
    triangular::matmul(av.as_mut(), rect, Accum::Replace, a22.rb(), lower, v, rect, 1.0, par);
    triangular::matmul(
        av.as_mut(),
        rect,
        Accum::Add,
        a22.rb().transpose(),
        strict_upper,
        v,
        rect,
        1.0,
        par,
    );
    let mut x = Mat::<f64>::zeros(m, k);
    matmul(x.as_mut(), Accum::Replace, av.as_ref(), t, 1.0, Par::Seq);
    let mut vtx = Mat::<f64>::zeros(k, k);
    matmul(vtx.as_mut(), Accum::Replace, v.transpose(), x.as_ref(), 1.0, Par::Seq);
    let mut z = Mat::<f64>::zeros(k, k);
    matmul(z.as_mut(), Accum::Replace, t.transpose(), vtx.as_ref(), 1.0, Par::Seq);
    // Y = X - V Z / 2, then A22 -= [V Y] [Y V]^T on the lower triangle.
    let mut y = x;
    matmul(y.as_mut(), Accum::Add, v, z.as_ref(), -0.5, Par::Seq);
    let vy = Mat::from_fn(m, 2 * k, |r, c| if c < k { v[(r, c)] } else { y[(r, c - k)] });
    let yv = Mat::from_fn(m, 2 * k, |r, c| if c < k { y[(r, c)] } else { v[(r, c - k)] });
    triangular::matmul(a22, lower, Accum::Add, vy.as_ref(), rect, yv.transpose(), rect, -1.0, par);
}

/// A symmetric band matrix in lower band storage: entry (i, j), 0 <= i - j < `ld`, at
/// `data[j * ld + i - j]`; `ld` = 2b + 1 holds the bulges of the second stage.
struct Band {
    n: usize,
    b: usize,
    ld: usize,
    data: Vec<f64>,
}

impl Band {
    fn from_lower(a: MatRef<'_, f64>, b: usize) -> Self {
        let n = a.nrows();
        let ld = 2 * b + 1;
        let mut data = vec![0.0; n * ld];
        for j in 0..n {
            for i in j..(j + b + 1).min(n) {
                data[j * ld + i - j] = a[(i, j)];
            }
        }
        Self { n, b, ld, data }
    }

    /// Rows `rows` of column `col` (all on or below the diagonal) as a slice.
    #[inline(always)]
    fn segment(&mut self, col: usize, rows: std::ops::Range<usize>) -> &mut [f64] {
        let start = col * self.ld + rows.start - col;
        &mut self.data[start..start + rows.len()]
    }

    /// The second stage: the diagonal and subdiagonal of the tridiagonal matrix similar to this
    /// one.
    #[inline(always)]
    fn tridiagonalise(&mut self) -> (Vec<f64>, Vec<f64>) {
        let (n, b) = (self.n, self.b);
        let v = &mut vec![0.0; b][..];
        // Work space for one reflector: its block's A v, then the rows below it times v (b each).
        let w = &mut vec![0.0; b][..];
        for k in 0..n.saturating_sub(2) {
            // The first reflector: column k, rows k+1 ..= k+b.
            let (r1, r2) = (k + 1, (k + b).min(n - 1));
            let tau = self.annihilate(k, r1, r2, v);
            self.chase(r1, r2, &v[..r2 - r1 + 1], tau, w);
            let mut c = k + 1;
            while c + b + 1 < n {
                let (r1, r2) = (c + b, (c + 2 * b - 1).min(n - 1));
                let tau = self.annihilate(c, r1, r2, v);
                let len = r2 - r1 + 1;
                for col in c + 1..r1 {
                    let x = self.segment(col, r1..r2 + 1);
                    let s = tau * dot(x, &v[..len]);
                    axpy(x, -s, &v[..len]);
                }
                self.chase(r1, r2, &v[..len], tau, w);
                c += b;
            }
        }
        let diag = (0..n).map(|j| self.data[j * self.ld]).collect();
        let sub = (0..n.saturating_sub(1)).map(|j| self.data[j * self.ld + 1]).collect();
        (diag, sub)
    }

    /// The reflector that annihilates column `col` on rows r1+1 ..= r2 (keeping row r1): its
    /// vector in `v[..r2 - r1 + 1]`, its tau returned, the column set to (beta, 0, ...).
    #[inline(always)]
    fn annihilate(&mut self, col: usize, r1: usize, r2: usize, v: &mut [f64]) -> f64 {
        let x = self.segment(col, r1..r2 + 1);
        let tau = reflector(x);
        let len = x.len();
        v[0] = 1.0;
        v[1..len].copy_from_slice(&x[1..]);
        x[1..].iter_mut().for_each(|e| *e = 0.0);
        tau
    }

    /// The reflector on rows (and columns) r1 ..= r2 applied on both sides of the diagonal block
    /// and from the right to the block of rows below it, which it fills.
    #[inline(always)]
    fn chase(&mut self, r1: usize, r2: usize, v: &[f64], tau: f64, w: &mut [f64]) {
        if tau == 0.0 {
            return;
        }
        let len = v.len();
        // Diagonal block: w = tau A v, w += alpha v with alpha = -tau (w . v) / 2, then
        // A -= v w^T + w v^T.
        w[..len].iter_mut().for_each(|e| *e = 0.0);
        for jj in 0..len {
            let col = self.segment(r1 + jj, r1 + jj..r2 + 1);
            w[jj] += col[0] * v[jj] + dot(&col[1..], &v[jj + 1..]);
            axpy(&mut w[jj + 1..len], v[jj], &col[1..]);
        }
        w[..len].iter_mut().for_each(|e| *e *= tau);
        let alpha = -0.5 * tau * dot(&w[..len], v);
        axpy(&mut w[..len], alpha, v);
        for jj in 0..len {
            let (vj, wj) = (v[jj], w[jj]);
            let col = self.segment(r1 + jj, r1 + jj..r2 + 1);
            for (ii, e) in col.iter_mut().enumerate() {
                *e -= v[jj + ii] * wj + w[jj + ii] * vj;
            }
        }
        // The rows below: A[J, I] -= tau (A[J, I] v) v^T.
        let below = (r2 + 1)..(r2 + self.b + 1).min(self.n);
        if below.is_empty() {
            return;
        }
        let rows = below.len();
        let y = &mut w[..rows];
        y.iter_mut().for_each(|e| *e = 0.0);
        for jj in 0..len {
            let col = self.segment(r1 + jj, below.clone());
            axpy(y, v[jj], col);
        }
        for jj in 0..len {
            let col = self.segment(r1 + jj, below.clone());
            axpy(col, -tau * v[jj], y);
        }
    }
}

/// The second stage as one function compiled for the processor's vector instructions
/// (`pulp`'s dispatch; everything it calls is inlined into it).
struct Tridiagonalise<'a>(&'a mut Band);

impl pulp::WithSimd for Tridiagonalise<'_> {
    type Output = (Vec<f64>, Vec<f64>);

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Self::Output {
        self.0.tridiagonalise()
    }
}

/// a . b in eight partial sums, so that it vectorises inside the dispatch (the crate's
/// [`super::dot`] sums in order, and its results elsewhere keep their bits).
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 8];
    let (ac, bc) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f64 = ac.remainder().iter().zip(bc.remainder()).map(|(x, y)| x * y).sum();
    for (x, y) in ac.zip(bc) {
        for l in 0..8 {
            acc[l] += x[l] * y[l];
        }
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

/// a += s b
#[inline(always)]
fn axpy(a: &mut [f64], s: f64, b: &[f64]) {
    a.iter_mut().zip(b).for_each(|(x, y)| *x += s * y);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::eigen::tests::{assert_spectrum, hard_spectra, with_spectrum};

    /// The hard spectra (a large null space, clusters, a graded range, a negative tail), on
    /// orders around the band's width and its multiples, where the panels and the sweeps end.
    #[test]
    fn two_stage_recovers_hard_spectra() {
        for &n in &[1usize, 2, 3, 5, 31, 32, 33, 34, 64, 65, 66, 97, 130, 301] {
            let spectra = hard_spectra(n);
            for (k, spectrum) in spectra.iter().enumerate() {
                let a = with_spectrum(spectrum, 7 + k as u64);
                let values = eigenvalues(a.as_ref(), Par::Seq).unwrap();
                assert_spectrum(&values, spectrum, &format!("n {n} spectrum {k}"));
            }
        }
    }

    /// Matrices whose columns are already reduced: diagonal, block diagonal with blocks smaller
    /// than the band (every reflector the identity), zero, and a sparse spring-network-like
    /// Laplacian with exact zeros inside the band.
    #[test]
    fn two_stage_handles_reduced_and_sparse_matrices() {
        let n = 150;
        let diagonal =
            Mat::from_fn(n, n, |i, j| if i == j { (i as f64 - 40.0) / 7.0 } else { 0.0 });
        let want: Vec<f64> = (0..n).map(|i| (i as f64 - 40.0) / 7.0).collect();
        assert_spectrum(&eigenvalues(diagonal.as_ref(), Par::Seq).unwrap(), &want, "diagonal");
        let zero = Mat::<f64>::zeros(n, n);
        assert_spectrum(&eigenvalues(zero.as_ref(), Par::Seq).unwrap(), &vec![0.0; n], "zero");
        // 2 x 2 blocks [[2, 1], [1, 2]]: eigenvalues 1 and 3 each n / 2 times.
        let blocks = Mat::from_fn(n, n, |i, j| match (i == j, i / 2 == j / 2) {
            (true, _) => 2.0,
            (false, true) => 1.0,
            _ => 0.0,
        });
        let want: Vec<f64> = (0..n).map(|i| if i % 2 == 0 { 1.0 } else { 3.0 }).collect();
        assert_spectrum(&eigenvalues(blocks.as_ref(), Par::Seq).unwrap(), &want, "blocks");
        // The Laplacian of a ring of n points with a chord every 7: its spectrum from faer's
        // one-stage reduction.
        let mut lap = Mat::<f64>::zeros(n, n);
        let mut edge = |i: usize, j: usize| {
            lap[(i, i)] += 1.0;
            lap[(j, j)] += 1.0;
            lap[(i, j)] -= 1.0;
            lap[(j, i)] -= 1.0;
        };
        for i in 0..n {
            edge(i, (i + 1) % n);
            if i % 7 == 0 {
                edge(i, (i + n / 2) % n);
            }
        }
        let want = lap.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
        assert_spectrum(&eigenvalues(lap.as_ref(), Par::Seq).unwrap(), &want, "Laplacian");
    }

    /// Matrices of entries near 1e-200 and 1e200, whose squares leave the range of f64, have the
    /// spectrum scaled; a non-finite entry gives `None`.
    #[test]
    fn two_stage_scales_tiny_and_huge_matrices() {
        let n = 90;
        let spectrum: Vec<f64> =
            (0..n).map(|i| if i < 20 { 0.0 } else { i as f64 - 30.0 }).collect();
        let a = with_spectrum(&spectrum, 9);
        for scale in [1e-200, 1e200, 3e-310] {
            let scaled = Mat::from_fn(n, n, |i, j| scale * a[(i, j)]);
            let mut want: Vec<f64> = spectrum.iter().map(|v| scale * v).collect();
            want.sort_by(f64::total_cmp);
            let got = eigenvalues(scaled.as_ref(), Par::Seq).unwrap();
            if scale > 1e-300 {
                assert_spectrum(&got, &want, &format!("scaled by {scale:e}"));
            } else {
                // Subnormal entries carry few digits; the spectrum is right to their precision.
                let top = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                assert!(got.iter().zip(&want).all(|(g, w)| (g - w).abs() <= 1e-3 * top), "{got:?}");
            }
        }
        let mut bad = a.clone();
        bad[(5, 3)] = f64::NAN;
        assert!(eigenvalues(bad.as_ref(), Par::Seq).is_none());
        assert_eq!(eigenvalues(Mat::<f64>::zeros(4, 4).as_ref(), Par::Seq).unwrap(), vec![0.0; 4]);
    }
}
