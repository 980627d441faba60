//! LDL^T factorisations of A - sigma I at a shift inside the spectrum, for solves with an
//! indefinite matrix and for counting the eigenvalues below the shift.
//!
//! For a symmetric A and a fill-reducing permutation Q, Q (A - sigma I) Q^T = L D L^T with L unit
//! lower triangular and D diagonal (no pivoting beyond the ordering). By Sylvester's law of
//! inertia, A - sigma I and D have the same numbers of negative, zero and positive eigenvalues, so
//! the number of negative pivots of D is the number of eigenvalues of A below sigma: exact where
//! the factorisation exists and its pivots are well away from zero. A pivot that is tiny compared
//! with the matrix scale makes both the solves and the count unreliable; [`ShiftedLdlt::factor`]
//! then refuses the shift, and the caller moves it.
//!
//! This is the second shift of the partial eigensolver for indefinite matrices (a prestress
//! matrix: a few negative eigenvalues below a huge null space, see `partial.rs`); the first, below
//! the lowest eigenvalue, needs only a Cholesky factorisation.

use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, supernodal, LdltRef, SymbolicCholesky, SymbolicCholeskyRaw,
};
use faer::sparse::SparseColMat;
use faer::{Conj, Mat, Par};

use crate::error::{Result, RigidityError};
use crate::linalg::cholesky::lower_with_diagonal;

/// Pivots smaller than this times the matrix scale refuse the shift (the count of negative pivots
/// is then not to be trusted, and a solve would amplify rounding by the inverse of the pivot).
pub const PIVOT_FLOOR: f64 = 1e-13;

/// The symbolic analysis of A's lower triangle, reused for every shift.
#[derive(Debug)]
pub struct ShiftedLdlt {
    lower: SparseColMat<usize, f64>,
    diagonal: Vec<(usize, f64)>,
    symbolic: Arc<SymbolicCholesky<usize>>,
    scale: f64,
    /// Storage for the next factor's values (see [`crate::linalg::cholesky::ShiftedCholesky`]).
    spare: Vec<f64>,
}

/// The numeric factorisation of A - sigma I at one shift.
#[derive(Debug, Clone)]
pub struct Ldlt {
    symbolic: Arc<SymbolicCholesky<usize>>,
    values: Vec<f64>,
    /// The shift sigma.
    pub shift: f64,
    /// Negative pivots of D: the number of eigenvalues of A below sigma (Sylvester's law of
    /// inertia).
    pub below: usize,
    /// The smallest |pivot| divided by the matrix scale.
    pub smallest_pivot: f64,
}

impl ShiftedLdlt {
    /// The symbolic analysis of the symmetric sparse `a` (both triangles stored); `scale` is the
    /// matrix scale the pivot floor is relative to.
    pub fn new(a: &SparseColMat<usize, f64>, scale: f64) -> Result<Self> {
        let (lower, diagonal) = lower_with_diagonal(a)?;
        let symbolic = factorize_symbolic_cholesky(
            lower.symbolic(),
            faer::Side::Lower,
            Default::default(),
            Default::default(),
        )
        .map_err(|_| RigidityError::Numerical { what: "the symbolic LDL^T analysis".into() })?;
        Ok(Self { lower, diagonal, symbolic: Arc::new(symbolic), scale, spare: Vec::new() })
    }

    /// As [`Self::new`], with the symbolic analysis of a Cholesky factorisation of the same `a`
    /// (LL^T and LDL^T share the ordering, elimination tree and supernodes): no second
    /// minimum-degree ordering.
    pub(crate) fn with_symbolic(
        a: &SparseColMat<usize, f64>,
        scale: f64,
        symbolic: Arc<SymbolicCholesky<usize>>,
    ) -> Result<Self> {
        let (lower, diagonal) = lower_with_diagonal(a)?;
        if symbolic.nrows() != lower.nrows() {
            return Self::new(a, scale);
        }
        Ok(Self { lower, diagonal, symbolic, scale, spare: Vec::new() })
    }

    /// The number of eigenvalues of A below `sigma` (the negative pivots of A - sigma I = L D L^T),
    /// keeping no factor; None where [`Self::factor`] refuses the shift.
    pub fn count_below(&mut self, sigma: f64) -> Option<usize> {
        let f = self.factor(sigma)?;
        let below = f.below;
        self.recycle(f);
        Some(below)
    }

    /// Hand a factor back whose values are no longer needed: the next factorisation writes into
    /// its storage.
    pub fn recycle(&mut self, factor: Ldlt) {
        if factor.values.capacity() > self.spare.capacity() {
            self.spare = factor.values;
        }
    }

    /// The factorisation of A - sigma I; `None` if a pivot is zero, not finite, or smaller than
    /// [`PIVOT_FLOOR`] times the scale.
    pub fn factor(&mut self, sigma: f64) -> Option<Ldlt> {
        let vals = self.lower.val_mut();
        for &(e, d) in &self.diagonal {
            vals[e] = d - sigma;
        }
        let symbolic = &*self.symbolic;
        let mut values = crate::linalg::cholesky::factor_storage(
            std::mem::take(&mut self.spare),
            symbolic.len_val(),
        )?;
        let par = faer::get_global_parallelism();
        let mut mem = MemBuffer::try_new(
            symbolic.factorize_numeric_ldlt_scratch::<f64>(par, Default::default()),
        )
        .ok()?;
        let factored = symbolic.factorize_numeric_ldlt(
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
        let pivots = pivots(symbolic, &values);
        let mut below = 0;
        let mut smallest = f64::INFINITY;
        for d in pivots {
            if !d.is_finite() {
                self.spare = values;
                return None;
            }
            if d < 0.0 {
                below += 1;
            }
            smallest = smallest.min(d.abs());
        }
        let smallest_pivot = smallest / self.scale;
        if !(smallest_pivot >= PIVOT_FLOOR) {
            self.spare = values;
            return None;
        }
        Some(Ldlt { symbolic: self.symbolic.clone(), values, shift: sigma, below, smallest_pivot })
    }
}

/// The diagonal D of an LDL^T factor, in the factor's (permuted) order.
fn pivots(symbolic: &SymbolicCholesky<usize>, values: &[f64]) -> Vec<f64> {
    match symbolic.raw() {
        SymbolicCholeskyRaw::Simplicial(s) => {
            // Column j of L holds D_j on its diagonal entry.
            let f = s.factor();
            (0..f.ncols())
                .map(|j| {
                    let range = f.col_ptr()[j]..f.col_ptr()[j + 1];
                    range.clone().find(|&e| f.row_idx()[e] == j).map_or(f64::NAN, |e| values[e])
                })
                .collect()
        }
        SymbolicCholeskyRaw::Supernodal(s) => {
            // Supernode s stores its columns as one dense block whose leading square holds D on
            // its diagonal.
            let ldlt = supernodal::SupernodalLdltRef::new(s, values);
            let mut d = Vec::with_capacity(s.nrows());
            for k in 0..s.n_supernodes() {
                let m = ldlt.supernode(k).val();
                for j in 0..m.ncols() {
                    d.push(m[(j, j)]);
                }
            }
            d
        }
    }
}

impl Ldlt {
    /// The symbolic analysis the factor was computed with.
    pub(crate) fn symbolic(&self) -> &Arc<SymbolicCholesky<usize>> {
        &self.symbolic
    }

    /// (A - sigma I)^-1 x.
    pub fn solve(&self, x: &Mat<f64>) -> Mat<f64> {
        let mut out = x.clone();
        let symbolic = &*self.symbolic;
        crate::linalg::cholesky::solve_split(out.as_mut(), |b| {
            let mut mem =
                MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(b.ncols(), Par::Seq));
            LdltRef::new(symbolic, &self.values).solve_in_place_with_conj(
                Conj::No,
                b,
                Par::Seq,
                MemStack::new(&mut mem),
            );
        });
        out
    }
}
