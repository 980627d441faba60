//! Dense symmetric eigendecompositions (faer's `self_adjoint_eigen` and
//! `self_adjoint_eigenvalues`, retried under a symmetric permutation when the tridiagonal
//! iteration does not converge), the spectra of two matrices side by side ([`two_stage`]),
//! orthonormal bases, and sparse-times-dense products.

use faer::sparse::SparseColMat;
use faer::{Mat, MatRef, Par, Side};

use crate::error::{Result, RigidityError};

pub mod pwk;
pub mod two_stage;

/// From this order on, [`eigenvalues_of_pair`] reduces each matrix in two stages.
pub const TWO_STAGE_MIN: usize = 512;

/// The eigenvalues of the symmetric `a` and `b` (lower triangles read), each ascending, computed
/// side by side on rayon's pool, one matrix per thread; `what` names them for the error.
///
/// faer's one-stage tridiagonalisation is bound by memory, so two of them at once take as long
/// as one after the other; the two-stage reduction ([`two_stage`]) does most of its work in
/// matrix products and runs two at once in about the time of one. From [`TWO_STAGE_MIN`] on each
/// matrix takes that path on its own thread (faer's kernels sequential inside it, so the result
/// does not depend on the number of threads); below it, and wherever the two-stage path fails,
/// each is [`eigh`]'s values-only decomposition.
pub fn eigenvalues_of_pair(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    what: [&str; 2],
) -> Result<(Vec<f64>, Vec<f64>)> {
    let (x, y) = rayon::join(
        || eigenvalues_on_one_thread(a, what[0]),
        || eigenvalues_on_one_thread(b, what[1]),
    );
    Ok((x?, y?))
}

/// The eigenvalues of the symmetric `a` (lower triangle read), ascending, for a caller that
/// runs other work beside it: from [`TWO_STAGE_MIN`] on by the two-stage reduction with faer's
/// kernels sequential (one thread, bound by arithmetic rather than memory), below it and where
/// that fails by [`eigh`]'s values-only decomposition. `what` names the matrix for the error.
pub fn eigenvalues_on_one_thread(a: MatRef<'_, f64>, what: &str) -> Result<Vec<f64>> {
    if a.nrows() >= TWO_STAGE_MIN {
        if let Some(values) = two_stage::eigenvalues(a, Par::Seq) {
            if values.iter().all(|v| v.is_finite()) {
                return Ok(values);
            }
        }
    }
    Ok(eigh(a, false, what)?.values)
}

/// Eigenvalues in ascending order, with the eigenvectors as columns if asked for.
#[derive(Debug, Clone)]
pub struct Eigen {
    /// Ascending eigenvalues.
    pub values: Vec<f64>,
    /// Orthonormal eigenvectors, column k for `values[k]`.
    pub vectors: Option<Mat<f64>>,
}

/// Eigendecomposition of the symmetric matrix `a` (its lower triangle is read).
pub fn eigh(a: MatRef<'_, f64>, vectors: bool, what: &str) -> Result<Eigen> {
    if a.nrows() == 0 {
        return Ok(Eigen { values: Vec::new(), vectors: vectors.then(|| Mat::zeros(0, 0)) });
    }
    if let Some(e) = eigh_once(a, vectors) {
        return Ok(e);
    }
    // The tridiagonal QR iteration occasionally fails to converge on strongly graded matrices
    // (a jammed packing's Hessian mixes O(1) contact stiffnesses with O(1e-9) prestress terms).
    // A symmetric permutation is an exact similarity that changes the reduction; try a few.
    let n = a.nrows();
    for k in 1..=3usize {
        let perm: Vec<usize> = (0..n).map(|i| (i * (2 * k + 1) + k) % n).collect();
        if gcd(2 * k + 1, n) != 1 {
            continue;
        }
        let b = Mat::from_fn(n, n, |i, j| a[(perm[i], perm[j])]);
        if let Some(e) = eigh_once(b.as_ref(), vectors) {
            let vectors = e.vectors.map(|u| {
                let mut out = Mat::zeros(n, n);
                for i in 0..n {
                    for j in 0..n {
                        out[(perm[i], j)] = u[(i, j)];
                    }
                }
                out
            });
            return Ok(Eigen { values: e.values, vectors });
        }
    }
    Err(RigidityError::Numerical { what: format!("the eigendecomposition of {what}") })
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// One decomposition by faer (Householder tridiagonalisation, then divide and conquer with
/// vectors or QR iteration without). `None` if it did not converge or gave a non-finite value.
fn eigh_once(a: MatRef<'_, f64>, vectors: bool) -> Option<Eigen> {
    let (values, vectors) = if vectors {
        let e = a.self_adjoint_eigen(Side::Lower).ok()?;
        let s = e.S().column_vector();
        ((0..s.nrows()).map(|i| s[i]).collect::<Vec<f64>>(), Some(e.U().to_owned()))
    } else {
        (a.self_adjoint_eigenvalues(Side::Lower).ok()?, None)
    };
    if values.iter().any(|v| !v.is_finite()) {
        return None;
    }
    Some(Eigen { values, vectors })
}

/// Replace a square matrix that is symmetric up to rounding by its symmetric part.
pub fn symmetrize(a: &mut Mat<f64>) {
    for i in 0..a.nrows() {
        for j in i + 1..a.ncols() {
            let v = 0.5 * (a[(i, j)] + a[(j, i)]);
            a[(i, j)] = v;
            a[(j, i)] = v;
        }
    }
}

/// An orthonormal basis of the column space of `a`, dropping directions whose singular value is
/// below `rel_tol` times the largest.
pub fn orthonormal_basis(a: MatRef<'_, f64>, rel_tol: f64) -> Result<Mat<f64>> {
    basis_above(a, |smax| rel_tol * smax)
}

/// An orthonormal basis of the column space of `a`, dropping directions whose singular value is
/// below the absolute threshold `tol` (for columns of unit scale).
pub fn orthonormal_basis_abs(a: MatRef<'_, f64>, tol: f64) -> Result<Mat<f64>> {
    basis_above(a, |_| tol)
}

fn basis_above(a: MatRef<'_, f64>, threshold: impl Fn(f64) -> f64) -> Result<Mat<f64>> {
    if a.ncols() == 0 || a.nrows() == 0 {
        return Ok(Mat::zeros(a.nrows(), 0));
    }
    let svd = a
        .thin_svd()
        .map_err(|_| RigidityError::Numerical { what: "a singular value decomposition".into() })?;
    let s = svd.S().column_vector();
    let smax = (0..s.nrows()).fold(0.0f64, |m, i| m.max(s[i]));
    let t = threshold(smax);
    let keep: Vec<usize> = (0..s.nrows()).filter(|&i| s[i] > t && smax > 0.0).collect();
    let u = svd.U();
    Ok(Mat::from_fn(a.nrows(), keep.len(), |i, j| u[(i, keep[j])]))
}

/// Sparse (CSC) times dense.
pub fn sparse_times_dense(a: &SparseColMat<usize, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    let mut out = Mat::zeros(a.nrows(), b.ncols());
    let (sym, vals) = a.parts();
    let col_ptr = sym.col_ptr();
    let row_idx = sym.row_idx();
    for j in 0..a.ncols() {
        for e in col_ptr[j]..col_ptr[j + 1] {
            let (i, v) = (row_idx[e], vals[e]);
            for c in 0..b.ncols() {
                out[(i, c)] += v * b[(j, c)];
            }
        }
    }
    out
}

/// Column `j` of a dense matrix as a vector.
pub fn column(a: MatRef<'_, f64>, j: usize) -> Vec<f64> {
    (0..a.nrows()).map(|i| a[(i, j)]).collect()
}

/// Dense matrix with the given vectors as columns.
pub fn from_columns(n: usize, cols: &[Vec<f64>]) -> Mat<f64> {
    Mat::from_fn(n, cols.len(), |i, j| cols[j][i])
}

/// Euclidean inner product.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Largest absolute entry.
pub fn norm_inf(a: &[f64]) -> f64 {
    a.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// Sparse matrix times vector.
pub fn sparse_times_vec(a: &SparseColMat<usize, f64>, x: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.nrows()];
    let (sym, vals) = a.parts();
    for j in 0..a.ncols() {
        for e in sym.col_ptr()[j]..sym.col_ptr()[j + 1] {
            out[sym.row_idx()[e]] += vals[e] * x[j];
        }
    }
    out
}

/// Rows per task of the symmetric products: enough work per task to pay for its scheduling.
const ROWS_PER_TASK: usize = 8192;

/// A B for a symmetric sparse A with both triangles stored (H, P, R^T R, R R^T): row j of A B is
/// column j of A against B, so every row is a gather, formed on its own, in parallel over blocks
/// of rows. Each row sums its terms in the order of column j's entries, whatever the thread
/// count; for an exactly symmetric A this is the order, and so the bits, of
/// [`sparse_times_dense`]. B's rows are copied once into a row-major buffer, so that a gather
/// reads B's p entries of one row together.
pub fn symmetric_times_dense(a: &SparseColMat<usize, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    use rayon::prelude::*;
    let (n, p) = (a.ncols(), b.ncols());
    assert_eq!(a.nrows(), n, "a symmetric matrix is square");
    assert_eq!(b.nrows(), n, "the shapes of A and B agree");
    if p == 0 || n == 0 {
        return Mat::zeros(n, p);
    }
    // B row-major, in tiles of rows: a tile's p columns are read in turn and its rows (a few
    // hundred kB) stay in cache while they are filled, rather than every cache line of the buffer
    // being written once per column.
    let mut rows = vec![0.0; n * p];
    rows.par_chunks_mut(TRANSPOSE_TILE * p).enumerate().for_each(|(t, tile)| {
        let first = t * TRANSPOSE_TILE;
        let len = tile.len() / p;
        for c in 0..p {
            let col = b.col(c).subrows(first, len);
            match col.try_as_col_major() {
                Some(col) => {
                    for (r, &x) in col.as_slice().iter().enumerate() {
                        tile[r * p + c] = x;
                    }
                }
                None => {
                    for r in 0..len {
                        tile[r * p + c] = col[r];
                    }
                }
            }
        }
    });
    let (sym, vals) = a.parts();
    let (col_ptr, row_idx) = (sym.col_ptr(), sym.row_idx());
    let mut out_rows = vec![0.0; n * p];
    let gather = |t: usize, chunk: &mut [f64]| match p {
        4 => gather_rows::<4>(col_ptr, row_idx, vals, &rows, t * ROWS_PER_TASK, chunk),
        8 => gather_rows::<8>(col_ptr, row_idx, vals, &rows, t * ROWS_PER_TASK, chunk),
        _ => gather_rows_wide(col_ptr, row_idx, vals, &rows, p, t * ROWS_PER_TASK, chunk),
    };
    out_rows.par_chunks_mut(ROWS_PER_TASK * p).enumerate().for_each(|(t, chunk)| gather(t, chunk));
    // Back to column-major, a tile of rows at a time (as the copy in).
    let mut out = Mat::zeros(n, p);
    for first in (0..n).step_by(TRANSPOSE_TILE) {
        let len = TRANSPOSE_TILE.min(n - first);
        let tile = &out_rows[first * p..(first + len) * p];
        for c in 0..p {
            for (r, x) in out.col_mut(c).subrows_mut(first, len).iter_mut().enumerate() {
                *x = tile[r * p + c];
            }
        }
    }
    out
}

/// Rows per tile of the copies between column-major and row-major in [`symmetric_times_dense`].
const TRANSPOSE_TILE: usize = 512;

/// Rows `first..` of A B into `chunk` (row-major, `p` columns), for any block width: each row's
/// columns in groups of eight accumulated in registers (as [`gather_rows`]), the rest one at a
/// time. Every entry sums its terms in the order of the column's entries, as the fixed widths do.
fn gather_rows_wide(
    col_ptr: &[usize],
    row_idx: &[usize],
    vals: &[f64],
    rows: &[f64],
    p: usize,
    first: usize,
    chunk: &mut [f64],
) {
    const G: usize = 8;
    for (r, out) in chunk.chunks_exact_mut(p).enumerate() {
        let j = first + r;
        let entries = col_ptr[j]..col_ptr[j + 1];
        let mut c0 = 0;
        while c0 + G <= p {
            let mut acc = [0.0; G];
            for e in entries.clone() {
                let (i, v) = (row_idx[e], vals[e]);
                let x: &[f64; G] =
                    rows[i * p + c0..i * p + c0 + G].try_into().expect("a group of G entries");
                for c in 0..G {
                    acc[c] += v * x[c];
                }
            }
            out[c0..c0 + G].copy_from_slice(&acc);
            c0 += G;
        }
        for c in c0..p {
            let mut acc = 0.0;
            for e in entries.clone() {
                acc += vals[e] * rows[row_idx[e] * p + c];
            }
            out[c] = acc;
        }
    }
}

/// Rows `first..` of A B into `chunk` (row-major, P columns), for a fixed block width.
fn gather_rows<const P: usize>(
    col_ptr: &[usize],
    row_idx: &[usize],
    vals: &[f64],
    rows: &[f64],
    first: usize,
    chunk: &mut [f64],
) {
    for (r, out) in chunk.chunks_exact_mut(P).enumerate() {
        let j = first + r;
        let mut acc = [0.0; P];
        for e in col_ptr[j]..col_ptr[j + 1] {
            let (i, v) = (row_idx[e], vals[e]);
            let x: &[f64; P] = rows[i * P..(i + 1) * P].try_into().expect("a row of P entries");
            for c in 0..P {
                acc[c] += v * x[c];
            }
        }
        out.copy_from_slice(&acc);
    }
}

/// A x for a symmetric sparse A with both triangles stored, in parallel over rows (as
/// [`symmetric_times_dense`]; the bits of [`sparse_times_vec`] for an exactly symmetric A).
pub fn symmetric_times_vec(a: &SparseColMat<usize, f64>, x: &[f64]) -> Vec<f64> {
    use rayon::prelude::*;
    let n = a.ncols();
    assert_eq!(a.nrows(), n, "a symmetric matrix is square");
    assert_eq!(x.len(), n, "the shapes of A and x agree");
    let (sym, vals) = a.parts();
    let (col_ptr, row_idx) = (sym.col_ptr(), sym.row_idx());
    let mut out = vec![0.0; n];
    out.par_chunks_mut(ROWS_PER_TASK).enumerate().for_each(|(t, chunk)| {
        for (r, o) in chunk.iter_mut().enumerate() {
            let j = t * ROWS_PER_TASK + r;
            *o = (col_ptr[j]..col_ptr[j + 1]).fold(0.0, |acc, e| acc + vals[e] * x[row_idx[e]]);
        }
    });
    out
}

/// max_j |A_jj| of a sparse matrix (0 for an empty one): the scale shifts and tolerances are
/// relative to.
pub fn max_abs_diagonal(a: &SparseColMat<usize, f64>) -> f64 {
    let (sym, vals) = a.parts();
    let mut m = 0.0f64;
    for j in 0..sym.ncols() {
        for e in sym.col_ptr()[j]..sym.col_ptr()[j + 1] {
            if sym.row_idx()[e] == j {
                m = m.max(vals[e].abs());
            }
        }
    }
    m
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A symmetric matrix U diag(spectrum) U^T with a random orthogonal U (Householder products).
    pub(crate) fn with_spectrum(spectrum: &[f64], seed: u64) -> Mat<f64> {
        let n = spectrum.len();
        let mut rng = crate::random::SplitMix64::new(seed);
        let mut q = Mat::<f64>::identity(n, n);
        for _ in 0..3 {
            let v: Vec<f64> = (0..n).map(|_| 2.0 * rng.uniform() - 1.0).collect();
            let vv: f64 = v.iter().map(|x| x * x).sum();
            let h = Mat::<f64>::from_fn(
                n,
                n,
                |i, j| if i == j { 1.0 } else { 0.0 } - 2.0 * v[i] * v[j] / vv,
            );
            q = &h * &q;
        }
        let d = Mat::<f64>::from_fn(n, n, |i, j| if i == j { spectrum[i] } else { 0.0 });
        let a = &q * &d * q.transpose();
        Mat::from_fn(n, n, |i, j| 0.5 * (a[(i, j)] + a[(j, i)]))
    }

    /// `got` is the spectrum `want` (in any order) to 1e-13 n of its scale.
    pub(crate) fn assert_spectrum(got: &[f64], want: &[f64], what: &str) {
        let mut want = want.to_vec();
        want.sort_by(f64::total_cmp);
        let n = want.len();
        let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
        let tol = 1e-13 * n.max(8) as f64 * scale;
        assert_eq!(got.len(), n, "{what}: {} eigenvalues, not {n}", got.len());
        for (i, (g, w)) in got.iter().zip(&want).enumerate() {
            assert!((g - w).abs() < tol, "{what}: eigenvalue {i} is {g:e}, not {w:e}");
        }
    }

    /// Spectra a Hessian has, of order n: a large null space, clusters, a graded range, a
    /// negative tail.
    pub(crate) fn hard_spectra(n: usize) -> Vec<Vec<f64>> {
        vec![
            (0..n).map(|i| if i < n / 3 { 0.0 } else { 1.0 + i as f64 / n as f64 }).collect(),
            (0..n).map(|i| if i % 2 == 0 { 1.0 } else { 1.0 + 1e-12 * i as f64 }).collect(),
            (0..n).map(|i| 10f64.powf(-9.0 + 9.0 * i as f64 / n.max(2) as f64)).collect(),
            (0..n).map(|i| -1e-3 + i as f64 * 2.0 / n as f64).collect(),
        ]
    }

    /// The [`hard_spectra`], on both sides of the sizes where the reduction goes parallel.
    #[test]
    fn eigh_recovers_hard_spectra() {
        for &n in &[1usize, 2, 5, 64, 150, 401, 600] {
            let spectra = hard_spectra(n);
            for (k, spectrum) in spectra.iter().enumerate() {
                let a = with_spectrum(spectrum, 11 + k as u64);
                let e = eigh(a.as_ref(), true, "test").unwrap();
                let u = e.vectors.as_ref().unwrap();
                let scale = spectrum.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
                let mut sorted = spectrum.clone();
                sorted.sort_by(f64::total_cmp);
                let tol = 1e-13 * n.max(8) as f64 * scale;
                for (i, (got, want)) in e.values.iter().zip(&sorted).enumerate() {
                    assert!(
                        (got - want).abs() < tol,
                        "n {n} spectrum {k}: eigenvalue {i} is {got:e}, not {want:e}"
                    );
                }
                let d = Mat::<f64>::from_fn(n, n, |i, j| if i == j { e.values[i] } else { 0.0 });
                let residual = (&a * u - u * &d).norm_max();
                let orth = (u.transpose() * u - Mat::<f64>::identity(n, n)).norm_max();
                assert!(
                    residual < tol && orth < 1e-13 * n.max(8) as f64,
                    "n {n} spectrum {k}: |A U - U L| = {residual:e}, |U^T U - I| = {orth:e}"
                );
                let values = eigh(a.as_ref(), false, "test").unwrap().values;
                for (i, (a, b)) in values.iter().zip(&e.values).enumerate() {
                    assert!((a - b).abs() < tol, "n {n} spectrum {k}: values-only eigenvalue {i} is {a:e}, with vectors {b:e}");
                }
            }
        }
    }

    /// The pair's spectra are each matrix's own, on both sides of the order where it switches
    /// to two stages, with the parallel first stage giving the same values as the sequential.
    #[test]
    fn a_pair_has_each_matrix_spectrum() {
        for &n in &[40usize, TWO_STAGE_MIN + 3] {
            let s1: Vec<f64> = (0..n).map(|i| if i < n / 4 { 0.0 } else { i as f64 }).collect();
            let s2: Vec<f64> = (0..n).map(|i| (i as f64 - 10.0) * 1e-3).collect();
            let (a, b) = (with_spectrum(&s1, 3), with_spectrum(&s2, 4));
            let (x, y) = eigenvalues_of_pair(a.as_ref(), b.as_ref(), ["a", "b"]).unwrap();
            assert_spectrum(&x, &s1, &format!("n {n}: the first"));
            assert_spectrum(&y, &s2, &format!("n {n}: the second"));
            let parallel = two_stage::eigenvalues(b.as_ref(), Par::rayon(4)).unwrap();
            assert_spectrum(&parallel, &s2, &format!("n {n}: the parallel first stage"));
        }
    }
}
