//! Products of sparse matrices the analysis needs beyond faer's: R R^T from R, and the spectral
//! scale of a symmetric matrix by power iteration.

use faer::sparse::linalg::matmul::sparse_sparse_matmul;
use faer::sparse::SparseColMat;

use crate::error::{Result, RigidityError};
use crate::linalg::eigen::symmetric_times_vec;
use crate::random::SplitMix64;

/// R R^T (M x M, both triangles) from the sparse R, by faer's sparse product with R^T.
pub fn sparse_outer_gram(r: &SparseColMat<usize, f64>) -> Result<SparseColMat<usize, f64>> {
    let rt = r.as_ref().transpose().to_col_major().map_err(|_| out_of_memory())?;
    sparse_sparse_matmul(r.as_ref(), rt.as_ref(), 1.0, faer::get_global_parallelism())
        .map_err(|_| out_of_memory())
}

fn out_of_memory() -> RigidityError {
    RigidityError::Numerical { what: "building R R^T (out of memory)".into() }
}

/// The largest |eigenvalue| of the symmetric sparse matrix `a`, estimated by `iterations` steps of
/// power iteration from a seeded random start (a lower bound that converges to it; a few dozen
/// steps give it to a few digits, enough for ratios of spectral scales).
pub fn largest_magnitude(a: &SparseColMat<usize, f64>, iterations: usize, seed: u64) -> f64 {
    let n = a.nrows();
    if n == 0 {
        return 0.0;
    }
    let mut rng = SplitMix64::new(seed);
    let mut x: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
    let mut estimate = 0.0;
    for _ in 0..iterations {
        let norm = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm == 0.0 {
            return 0.0;
        }
        x.iter_mut().for_each(|v| *v /= norm);
        let y = symmetric_times_vec(a, &x);
        estimate = y.iter().map(|v| v * v).sum::<f64>().sqrt();
        x = y;
    }
    estimate
}
