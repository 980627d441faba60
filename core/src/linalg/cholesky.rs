//! Sparse Cholesky factorisations of A - sigma I at any number of shifts sigma, sharing one
//! symbolic analysis.
//!
//! For a symmetric A (both triangles stored, as the assembly produces them) and a fill-reducing
//! permutation Q (approximate minimum degree), Q (A - sigma I) Q^T = L L^T exists exactly when
//! A - sigma I is positive definite. The pattern of the lower triangle with every diagonal entry
//! present does not depend on sigma, so a shift search, a damping loop or the steps of a Newton
//! iteration pay for the ordering, elimination tree and supernodes once (15-20% of a
//! factorisation of a 2D network's Hessian).
//!
//! The numeric factorisation runs on the rayon pool (its dense supernode updates are large enough
//! to share); the solves run on the calling thread, which is faster for them: on the Hessian of a
//! 2 x 10^5-vertex network (4 x 10^5 dofs, 3.1 x 10^7 entries in L) a solve with a block of 4
//! right-hand sides is 1.7x faster sequentially than on the two-thread pool, and a factorisation
//! 1.8x faster on the pool (docs/benchmarks.md).

use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, LltRef, SymbolicCholesky};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Conj, Mat, Par};

use crate::error::{Result, RigidityError};

/// The lower triangle of A - sigma I (every diagonal entry present), for a Cholesky factorisation.
/// Columns whose row indices ascend (as assembled) are copied in one pass; otherwise the triangle
/// is built from triplets, which sorts them.
pub(crate) fn shifted_lower(
    a: &SparseColMat<usize, f64>,
    sigma: f64,
) -> Result<SparseColMat<usize, f64>> {
    let n = a.nrows();
    let (sym, vals) = a.parts();
    let (col_ptr, row_idx) = (sym.col_ptr(), sym.row_idx());
    let sorted =
        (0..a.ncols()).all(|j| row_idx[col_ptr[j]..col_ptr[j + 1]].windows(2).all(|w| w[0] < w[1]));
    if sorted && a.ncols() == n {
        let mut ptr = Vec::with_capacity(n + 1);
        let mut rows = Vec::with_capacity(vals.len() / 2 + n);
        let mut values = Vec::with_capacity(vals.len() / 2 + n);
        ptr.push(0);
        for j in 0..n {
            let range = col_ptr[j]..col_ptr[j + 1];
            let first = range.start + row_idx[range.clone()].partition_point(|&i| i < j);
            if first < range.end && row_idx[first] == j {
                rows.push(j);
                values.push(vals[first] - sigma);
                rows.extend_from_slice(&row_idx[first + 1..range.end]);
                values.extend_from_slice(&vals[first + 1..range.end]);
            } else {
                // A structural zero on the diagonal still gets the shift.
                rows.push(j);
                values.push(-sigma);
                rows.extend_from_slice(&row_idx[first..range.end]);
                values.extend_from_slice(&vals[first..range.end]);
            }
            ptr.push(rows.len());
        }
        let symbolic = faer::sparse::SymbolicSparseColMat::new_checked(n, n, ptr, None, rows);
        return Ok(SparseColMat::new(symbolic, values));
    }
    let mut t = Vec::with_capacity(vals.len() / 2 + n);
    for j in 0..n {
        for e in col_ptr[j]..col_ptr[j + 1] {
            let i = row_idx[e];
            if i > j {
                t.push(Triplet::new(i, j, vals[e]));
            } else if i == j {
                t.push(Triplet::new(i, j, vals[e] - sigma));
            }
        }
        // Structural zeros on the diagonal still get the shift.
        if !(col_ptr[j]..col_ptr[j + 1]).any(|e| row_idx[e] == j) {
            t.push(Triplet::new(j, j, -sigma));
        }
    }
    SparseColMat::try_new_from_triplets(n, n, &t)
        .map_err(|_| RigidityError::numerical("building A - sigma I"))
}

/// The lower triangle of A with every diagonal entry present, and each diagonal entry's position
/// in its values and its value: what a factorisation at any shift sigma rewrites.
pub(crate) fn lower_with_diagonal(
    a: &SparseColMat<usize, f64>,
) -> Result<(SparseColMat<usize, f64>, Vec<(usize, f64)>)> {
    let lower = shifted_lower(a, 0.0)?;
    let (sym, vals) = lower.parts();
    let diagonal = (0..lower.ncols())
        .map(|j| {
            let e = (sym.col_ptr()[j]..sym.col_ptr()[j + 1])
                .find(|&e| sym.row_idx()[e] == j)
                .expect("shifted_lower stores every diagonal entry");
            (e, vals[e])
        })
        .collect();
    Ok((lower, diagonal))
}

/// Run `solve` on the columns of `out` in place: its columns' solves are independent, so a block of
/// two or more runs as two halves on two threads, each solved sequentially (faer's own parallel
/// solve was slower than one sequential solve); the bits do not depend on the split.
pub(crate) fn solve_split(
    out: faer::MatMut<'_, f64>,
    solve: impl Fn(faer::MatMut<'_, f64>) + Sync,
) {
    if out.ncols() >= 2 && rayon::current_num_threads() > 1 {
        let half = out.ncols() / 2;
        let (left, right) = out.split_at_col_mut(half);
        rayon::join(|| solve(left), || solve(right));
    } else {
        solve(out);
    }
}

/// The symbolic analysis of A's lower triangle, reused for every shift.
#[derive(Debug, Clone)]
pub struct ShiftedCholesky {
    lower: SparseColMat<usize, f64>,
    diagonal: Vec<(usize, f64)>,
    symbolic: Arc<SymbolicCholesky<usize>>,
    /// Storage for the next factor's values: a failed factorisation's, or a factor handed back
    /// by [`Self::recycle`]. A fresh one costs a page fault per 4 KiB as the factorisation first
    /// writes it (250 MB at 4 x 10^5 dofs; the kernel's page zeroing was 15% of a large
    /// analysis's time).
    spare: Vec<f64>,
}

/// `spare` resized to `len` entries, reusing its storage when it has the room; None if memory
/// cannot be had. The values are left as they are: the numeric factorisations zero them first.
pub(crate) fn factor_storage(mut spare: Vec<f64>, len: usize) -> Option<Vec<f64>> {
    if spare.capacity() < len {
        spare = Vec::new();
        spare.try_reserve_exact(len).ok()?;
    }
    spare.resize(len, 0.0);
    Some(spare)
}

/// The factor L of A - sigma I = L L^T (in the analysis's permuted order) at one shift.
#[derive(Debug, Clone)]
pub struct Cholesky {
    symbolic: Arc<SymbolicCholesky<usize>>,
    values: Vec<f64>,
}

impl ShiftedCholesky {
    /// The symbolic analysis of the symmetric sparse `a` (both triangles stored); `reuse` is taken
    /// when it was made for the same pattern (a previous factorisation of a matrix with the same
    /// sparsity, such as the Hessian of the previous Newton step).
    pub fn new(a: &SparseColMat<usize, f64>, reuse: Option<ShiftedCholesky>) -> Result<Self> {
        let (lower, diagonal) = lower_with_diagonal(a)?;
        let sym = lower.symbolic();
        let (symbolic, spare) = match reuse {
            Some(r)
                if r.lower.symbolic().col_ptr() == sym.col_ptr()
                    && r.lower.symbolic().row_idx() == sym.row_idx() =>
            {
                (r.symbolic, r.spare)
            }
            r => (
                Arc::new(
                    factorize_symbolic_cholesky(
                        sym,
                        faer::Side::Lower,
                        Default::default(),
                        Default::default(),
                    )
                    .map_err(|_| RigidityError::numerical("the symbolic Cholesky analysis"))?,
                ),
                r.map(|r| r.spare).unwrap_or_default(),
            ),
        };
        Ok(Self { lower, diagonal, symbolic, spare })
    }

    /// A factorisation of `a` that shares this one's symbolic analysis where `a` has the same
    /// pattern (and makes its own otherwise); this one keeps its factor storage.
    pub fn sharing(&self, a: &SparseColMat<usize, f64>) -> Result<Self> {
        let (lower, diagonal) = lower_with_diagonal(a)?;
        let (mine, sym) = (self.lower.symbolic(), lower.symbolic());
        if mine.col_ptr() == sym.col_ptr() && mine.row_idx() == sym.row_idx() {
            return Ok(Self {
                lower,
                diagonal,
                symbolic: self.symbolic.clone(),
                spare: Vec::new(),
            });
        }
        Self::new(a, None)
    }

    /// The number of values a factor holds.
    pub fn factor_len(&self) -> usize {
        self.symbolic.len_val()
    }

    /// As [`Self::new`], with the symbolic analysis made for `a` by another factorisation of it
    /// (an LDL^T or Cholesky of the same matrix at another shift): no second ordering.
    pub(crate) fn with_symbolic(
        a: &SparseColMat<usize, f64>,
        symbolic: Arc<SymbolicCholesky<usize>>,
    ) -> Result<Self> {
        let (lower, diagonal) = lower_with_diagonal(a)?;
        if symbolic.nrows() != lower.nrows() {
            return Self::new(a, None);
        }
        Ok(Self { lower, diagonal, symbolic, spare: Vec::new() })
    }

    /// Hand a factor back whose values are no longer needed: the next factorisation writes into
    /// its storage.
    pub fn recycle(&mut self, factor: Cholesky) {
        if factor.values.capacity() > self.spare.capacity() {
            self.spare = factor.values;
        }
    }

    /// The symbolic analysis (ordering, elimination tree, supernodes) every shift shares.
    pub(crate) fn symbolic(&self) -> &Arc<SymbolicCholesky<usize>> {
        &self.symbolic
    }

    /// The factorisation of A - sigma I; `None` if it is not positive definite (or memory for the
    /// factor cannot be had).
    pub fn factor(&mut self, sigma: f64) -> Option<Cholesky> {
        let vals = self.lower.val_mut();
        for &(e, d) in &self.diagonal {
            vals[e] = d - sigma;
        }
        let symbolic = &*self.symbolic;
        let mut values = factor_storage(std::mem::take(&mut self.spare), symbolic.len_val())?;
        let par = faer::get_global_parallelism();
        let mut mem = MemBuffer::try_new(
            symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
        )
        .ok()?;
        let factored = symbolic.factorize_numeric_llt(
            &mut values,
            self.lower.as_ref(),
            faer::Side::Lower,
            Default::default(),
            par,
            MemStack::new(&mut mem),
            Default::default(),
        );
        if factored.is_err() {
            self.spare = values;
            return None;
        }
        Some(Cholesky { symbolic: self.symbolic.clone(), values })
    }
}

impl Cholesky {
    /// (A - sigma I)^-1 x, for every column of x at once (a block of right-hand sides streams the
    /// factor once, so its cost per column falls with the block's width).
    pub fn solve(&self, x: &Mat<f64>) -> Mat<f64> {
        let mut out = x.clone();
        let symbolic = &*self.symbolic;
        crate::linalg::cholesky::solve_split(out.as_mut(), |b| {
            let mut mem =
                MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(b.ncols(), Par::Seq));
            LltRef::new(symbolic, &self.values).solve_in_place_with_conj(
                Conj::No,
                b,
                Par::Seq,
                MemStack::new(&mut mem),
            );
        });
        out
    }

    /// Entries stored in L.
    pub fn factor_entries(&self) -> usize {
        self.values.len()
    }

    /// The symbolic analysis the factor was computed with.
    pub(crate) fn symbolic(&self) -> &Arc<SymbolicCholesky<usize>> {
        &self.symbolic
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shifted_lower_triangle_is_the_dense_one_on_both_paths() {
        // A symmetric 7 x 7 pattern with a structural zero on the diagonal (column 3), once with
        // ascending rows (the one-pass copy) and once with a column's rows reversed (triplets).
        let entries = [
            (0, 0, 4.0),
            (1, 0, -1.0),
            (5, 0, 0.5),
            (1, 1, 3.0),
            (3, 1, 2.0),
            (2, 2, 1.0),
            (6, 2, -0.25),
            (4, 4, 2.5),
            (5, 5, 1.5),
            (6, 5, 0.75),
            (6, 6, 5.0),
        ];
        let mut t = Vec::new();
        for &(i, j, v) in &entries {
            t.push(Triplet::new(i, j, v));
            if i != j {
                t.push(Triplet::new(j, i, v));
            }
        }
        let a = SparseColMat::<usize, f64>::try_new_from_triplets(7, 7, &t).unwrap();
        let (sym, vals) = a.parts();
        let (mut ptr, mut rows, mut values) =
            (sym.col_ptr().to_vec(), sym.row_idx().to_vec(), vals.to_vec());
        let (s, e) = (ptr[0], ptr[1]);
        rows[s..e].reverse();
        values[s..e].reverse();
        let unsorted = SparseColMat::new(
            faer::sparse::SymbolicSparseColMat::new_unsorted_checked(
                7,
                7,
                std::mem::take(&mut ptr),
                None,
                rows,
            ),
            values,
        );
        let sigma = 0.125;
        for m in [&a, &unsorted] {
            let lower = shifted_lower(m, sigma).unwrap().to_dense();
            let dense = a.to_dense();
            for i in 0..7 {
                for j in 0..7 {
                    let want = if i < j {
                        0.0
                    } else if i == j {
                        dense[(i, j)] - sigma
                    } else {
                        dense[(i, j)]
                    };
                    assert_eq!(lower[(i, j)], want, "({i}, {j})");
                }
            }
            let structure = shifted_lower(m, sigma).unwrap();
            let col3 = structure.symbolic().row_idx_of_col_raw(3);
            assert_eq!(col3[0], 3, "the diagonal entry is stored first in its column");
        }
    }
}
