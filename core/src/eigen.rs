//! Dense symmetric eigendecompositions and orthonormal bases, on faer.

use faer::sparse::SparseColMat;
use faer::{Mat, MatRef, Side};

use crate::error::{RigidityError, Result};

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
    if b == 0 { a } else { gcd(b, a % b) }
}

fn eigh_once(a: MatRef<'_, f64>, vectors: bool) -> Option<Eigen> {
    if vectors {
        let evd = a.self_adjoint_eigen(Side::Lower).ok()?;
        let s = evd.S().column_vector();
        let values = (0..a.nrows()).map(|i| s[i]).collect();
        Some(Eigen { values, vectors: Some(evd.U().to_owned()) })
    } else {
        let values = a.self_adjoint_eigenvalues(Side::Lower).ok()?;
        Some(Eigen { values, vectors: None })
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
    let svd = a.thin_svd().map_err(|_| RigidityError::Numerical { what: "a singular value decomposition".into() })?;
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
    let mut rows = vec![0.0; n * p];
    for c in 0..p {
        let col = b.col(c);
        match col.try_as_col_major() {
            Some(col) => {
                for (i, &x) in col.as_slice().iter().enumerate() {
                    rows[i * p + c] = x;
                }
            }
            None => {
                for i in 0..n {
                    rows[i * p + c] = col[i];
                }
            }
        }
    }
    let (sym, vals) = a.parts();
    let (col_ptr, row_idx) = (sym.col_ptr(), sym.row_idx());
    let mut out_rows = vec![0.0; n * p];
    let gather = |t: usize, chunk: &mut [f64]| match p {
        4 => gather_rows::<4>(col_ptr, row_idx, vals, &rows, t * ROWS_PER_TASK, chunk),
        8 => gather_rows::<8>(col_ptr, row_idx, vals, &rows, t * ROWS_PER_TASK, chunk),
        _ => {
            for (r, acc) in chunk.chunks_mut(p).enumerate() {
                let j = t * ROWS_PER_TASK + r;
                for e in col_ptr[j]..col_ptr[j + 1] {
                    let (i, v) = (row_idx[e], vals[e]);
                    for (o, x) in acc.iter_mut().zip(&rows[i * p..(i + 1) * p]) {
                        *o += v * x;
                    }
                }
            }
        }
    };
    out_rows.par_chunks_mut(ROWS_PER_TASK * p).enumerate().for_each(|(t, chunk)| gather(t, chunk));
    let mut out = Mat::zeros(n, p);
    for c in 0..p {
        for (i, x) in out.col_mut(c).iter_mut().enumerate() {
            *x = out_rows[i * p + c];
        }
    }
    out
}

/// Rows `first..` of A B into `chunk` (row-major, P columns), for a fixed block width.
fn gather_rows<const P: usize>(col_ptr: &[usize], row_idx: &[usize], vals: &[f64], rows: &[f64], first: usize, chunk: &mut [f64]) {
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
