//! Counting zero eigenvalues with a reported gap; linear zero modes and states of self stress.
//!
//! N0 is the number of zero eigenvalues of the Gram term R^T R (the null space of R), N_s the
//! number of zero eigenvalues of R R^T (the left null space), each counted independently with the
//! same threshold (|lambda| < 1e-10 by default, the paper's Appendix C). Their agreement with the
//! Maxwell-Calladine identity N_dof - M = N0 - N_s is then a real check of the two spectra.

use faer::{Mat, MatRef};

use crate::assembly::Assembly;
use crate::eigen::{eigh, orthonormal_basis, orthonormal_basis_abs, Eigen};
use crate::error::Result;

/// A count of zero eigenvalues, with the values on both sides of the threshold.
#[derive(Debug, Clone, PartialEq)]
pub struct ZeroCount {
    /// Eigenvalues with |lambda| < tolerance.
    pub count: usize,
    /// The threshold used.
    pub tolerance: f64,
    /// Largest |lambda| counted as zero.
    pub largest_zero: Option<f64>,
    /// Smallest |lambda| counted as nonzero.
    pub smallest_nonzero: Option<f64>,
    /// smallest_nonzero / largest_zero (infinite if the largest zero is exactly 0; `None` if one
    /// side is empty).
    pub gap: Option<f64>,
    /// Whether the gap is at least the required ratio (a side that is empty counts as clear).
    pub clear: bool,
}

/// Count |lambda| < `tolerance` in `values`; the gap is clear when it is at least `clear_ratio`.
pub fn count_zeros(values: &[f64], tolerance: f64, clear_ratio: f64) -> ZeroCount {
    let mut largest_zero: Option<f64> = None;
    let mut smallest_nonzero: Option<f64> = None;
    let mut count = 0;
    for &v in values {
        let a = v.abs();
        if a < tolerance {
            count += 1;
            largest_zero = Some(largest_zero.map_or(a, |m| m.max(a)));
        } else {
            smallest_nonzero = Some(smallest_nonzero.map_or(a, |m| m.min(a)));
        }
    }
    let gap = match (largest_zero, smallest_nonzero) {
        (Some(z), Some(nz)) => Some(if z > 0.0 { nz / z } else { f64::INFINITY }),
        _ => None,
    };
    ZeroCount {
        count,
        tolerance,
        largest_zero,
        smallest_nonzero,
        gap,
        clear: gap.is_none_or(|g| g >= clear_ratio),
    }
}

/// Linear zero modes and states of self stress.
#[derive(Debug, Clone)]
pub struct Modes {
    /// N_dof.
    pub n_dof: usize,
    /// M.
    pub n_constraints: usize,
    /// N0, from the eigenvalues of R^T R.
    pub rigidity: ZeroCount,
    /// N_s, from the eigenvalues of R R^T.
    pub self_stress: ZeroCount,
    /// Rank of the trivial motions the model supplied.
    pub trivial: usize,
    /// Largest |R t| over the orthonormalised trivial motions t (should be ~0).
    pub trivial_residual: f64,
    /// Whether N_dof - M = N0 - N_s.
    pub maxwell_calladine: bool,
    /// Orthonormal basis of the null space of R (N_dof x N0), trivial motions included.
    pub zero_modes: Mat<f64>,
    /// Orthonormal basis of the nontrivial linear zero modes (N_dof x m), orthogonal to the
    /// trivial motions.
    pub nontrivial: Mat<f64>,
    /// Orthonormal basis of the self stresses (M x N_s).
    pub self_stresses: Mat<f64>,
    /// Orthonormal basis of the trivial motions (N_dof x trivial).
    pub trivial_basis: Mat<f64>,
}

/// Find the zero modes and self stresses of `asm`. Returns the Gram eigendecomposition too (its
/// spectrum is one of the three the paper plots).
pub fn modes(
    asm: &Assembly,
    trivial: &[Vec<f64>],
    tolerance: f64,
    clear_ratio: f64,
) -> Result<(Modes, Eigen)> {
    let r = asm.rigidity.to_dense();
    let (m, n) = (r.nrows(), r.ncols());
    let gram = eigh(asm.gram.to_dense().as_ref(), true, "the Gram term R^T R")?;
    let rrt = outer_gram(&asm.rigidity);
    let left = eigh(rrt.as_ref(), true, "R R^T")?;
    let rigidity = count_zeros(&gram.values, tolerance, clear_ratio);
    let self_stress = count_zeros(&left.values, tolerance, clear_ratio);
    let zero_cols = |e: &Eigen| -> Vec<usize> {
        (0..e.values.len()).filter(|&i| e.values[i].abs() < tolerance).collect()
    };
    let gv = gram.vectors.as_ref().unwrap();
    let zc = zero_cols(&gram);
    let zero_modes = Mat::from_fn(n, zc.len(), |i, j| gv[(i, zc[j])]);
    let lv = left.vectors.as_ref().unwrap();
    let sc = zero_cols(&left);
    let self_stresses = Mat::from_fn(m, sc.len(), |i, j| lv[(i, sc[j])]);

    let t_raw = crate::eigen::from_columns(n, trivial);
    let trivial_basis = orthonormal_basis(t_raw.as_ref(), 1e-8)?;
    let rt = &r * &trivial_basis;
    let trivial_residual = (0..rt.nrows())
        .flat_map(|i| (0..rt.ncols()).map(move |j| (i, j)))
        .fold(0.0f64, |acc, (i, j)| acc.max(rt[(i, j)].abs()));
    let nontrivial = project_out(zero_modes.as_ref(), trivial_basis.as_ref())?;
    let maxwell_calladine = n as i64 - m as i64 == rigidity.count as i64 - self_stress.count as i64;
    Ok((
        Modes {
            n_dof: n,
            n_constraints: m,
            trivial: trivial_basis.ncols(),
            trivial_residual,
            rigidity,
            self_stress,
            maxwell_calladine,
            zero_modes,
            nontrivial,
            self_stresses,
            trivial_basis,
        },
        gram,
    ))
}

/// R R^T (M x M, dense) from the sparse R: the sum over columns of their outer products.
pub fn outer_gram(r: &faer::sparse::SparseColMat<usize, f64>) -> Mat<f64> {
    let mut out = Mat::zeros(r.nrows(), r.nrows());
    let (sym, vals) = r.parts();
    for j in 0..r.ncols() {
        let range = sym.col_ptr()[j]..sym.col_ptr()[j + 1];
        for a in range.clone() {
            for b in range.clone() {
                out[(sym.row_idx()[a], sym.row_idx()[b])] += vals[a] * vals[b];
            }
        }
    }
    out
}

/// Orthonormal basis of the part of span(`a`) orthogonal to the orthonormal columns of `t`; `a`
/// has orthonormal columns too, so directions left with norm below 1e-6 lay in span(`t`).
pub fn project_out(a: MatRef<'_, f64>, t: MatRef<'_, f64>) -> Result<Mat<f64>> {
    let p = a.to_owned() - t * (t.transpose() * a);
    orthonormal_basis_abs(p.as_ref(), 1e-6)
}
