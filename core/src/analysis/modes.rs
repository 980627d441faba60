//! Linear zero modes and states of self stress, and their counts (zero eigenvalues with a
//! reported gap: [`ZeroCount`], from [`crate::linalg::zeros`]).
//!
//! N0 is the number of zero eigenvalues of the Gram term R^T R (the null space of R), N_s the
//! number of zero eigenvalues of R R^T (the left null space), with the same threshold
//! (|lambda| < 1e-10 by default, the paper's Appendix C).
//!
//! R^T R (N_dof x N_dof) and R R^T (M x M) have the same nonzero eigenvalues, and the larger has
//! |M - N_dof| more zeros, exactly. Only the smaller of the two is decomposed, for its eigenvalues
//! alone; the larger's spectrum is the smaller's with those zeros added, so Maxwell-Calladine,
//! N_dof - M = N0 - N_s, holds by construction.
//!
//! The bases follow from the counts and the gap: the zero modes are the null space of the sparse
//! R^T R and the self stresses that of the sparse R R^T, each found by inverse iteration at a
//! shift inside the gap ([`crate::linalg::partial::null_space`]: one sparse factorisation, a few
//! solves, one QR), the trivial motions held out of the zero modes' block. Where an iteration
//! cannot certify its basis (a gap too narrow, a residual above rounding), the bases come from
//! the smaller Gram matrix's eigenvectors instead: with R^T R v = lambda v, the unit vectors
//! R v / sqrt(lambda) span the range of R, and the self stresses are what is orthogonal to it
//! (likewise R^T w / sqrt(lambda) and the zero modes when M < N_dof), the complement from a
//! Householder QR of that image. No M x M dense matrix is formed when M > N_dof unless the self
//! stresses are asked for.

use std::borrow::Cow;

use faer::sparse::SparseColMat;
use faer::{Mat, MatRef};

use crate::error::{Result, RigidityError};
use crate::linalg::eigen::{
    column, eigenvalues_on_one_thread, eigh, from_columns, norm_inf, orthonormal_basis,
    orthonormal_basis_abs, sparse_times_dense,
};
use crate::linalg::ldlt::ShiftedLdlt;
use crate::linalg::partial::{null_space, NullSpectrum};
use crate::linalg::sparse::sparse_outer_gram;
pub use crate::linalg::zeros::{count_zeros, ZeroCount};
use crate::system::System;

/// Decades the bracket of [`count_zeros_by_inertia`] is widened by on each side, at most.
const BRACKET_DECADES: usize = 4;

/// The zero eigenvalues of the positive semidefinite sparse `a`, counted without eigenvectors by
/// Sylvester's law of inertia: N(t), the number of eigenvalues below t, is the number of negative
/// pivots of an LDL^T factorisation of A - t I ([`ShiftedLdlt`]). The count is c = N(tolerance).
/// The gap is bracketed by shifts a decade apart: walking down from the tolerance while N(t) = c
/// gives t_lo with every zero below it, walking up while N(t) = c gives t_hi with every other
/// eigenvalue at or above it, and t_hi / t_lo is a lower bound on the gap (clear when at least
/// `clear_ratio`).
///
/// One factorisation per shift, against a Lanczos count whose work grows as the square of the
/// number of zeros: for a Gram with thousands of zeros on each side (N0 and N_s both large) this
/// is the only count that finishes. `None` where a pivot at every shift tried for the tolerance
/// is too small to trust its sign ([`crate::linalg::ldlt::PIVOT_FLOOR`]).
pub fn count_zeros_by_inertia(
    a: &SparseColMat<usize, f64>,
    tolerance: f64,
    clear_ratio: f64,
) -> Result<Option<ZeroCount>> {
    let scale = crate::linalg::eigen::max_abs_diagonal(a).max(f64::MIN_POSITIVE);
    let mut ldlt = ShiftedLdlt::new(a, scale)?;
    // A shift where a pivot is too small is moved a little; the bracket is the shift used.
    let mut count =
        |t: f64| [1.0, 1.25, 0.8].iter().find_map(|m| ldlt.count_below(m * t).map(|c| (c, m * t)));
    let Some((c, t)) = count(tolerance) else { return Ok(None) };
    let (mut lo, mut hi) = (t, t);
    for _ in 0..BRACKET_DECADES {
        match count(lo / 10.0) {
            Some((below, t)) if below == c => lo = t,
            _ => break,
        }
    }
    for _ in 0..BRACKET_DECADES {
        match count(hi * 10.0) {
            Some((below, t)) if below == c => hi = t,
            _ => break,
        }
    }
    let zero = (c > 0).then_some(lo);
    let nonzero = (c < a.nrows()).then_some(hi);
    let gap = zero.zip(nonzero).map(|(z, nz)| nz / z);
    Ok(Some(ZeroCount {
        count: c,
        tolerance,
        largest_zero: zero,
        smallest_nonzero: nonzero,
        gap,
        clear: gap.is_none_or(|g| g >= clear_ratio),
        bracketed: true,
    }))
}

/// The zero counts of R: N0, N_s, the trivial motions among the zero modes.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeCounts {
    /// N_dof.
    pub n_dof: usize,
    /// M.
    pub n_constraints: usize,
    /// N0, the zero eigenvalues of R^T R.
    pub rigidity: ZeroCount,
    /// N_s, the zero eigenvalues of R R^T.
    pub self_stress: ZeroCount,
    /// Rank of the trivial motions the model supplied.
    pub trivial: usize,
    /// m: the nontrivial linear zero modes, N0 less the trivial motions that are zero modes.
    pub nontrivial: usize,
    /// The rigid motions the boundary allows that R does not resist and that are not among the
    /// declared trivial motions (the dimension of their span): counted as nontrivial zero modes.
    pub undeclared_rigid: usize,
}

impl ModeCounts {
    /// The counts from the spectrum of the smaller Gram matrix, `smaller` (R^T R when N_dof <= M,
    /// else R R^T; ascending, and with every zero eigenvalue among them): the larger one's is the
    /// same with |M - N_dof| exact zeros added. `trivial`, `nontrivial` and `undeclared_rigid` are left for
    /// the caller.
    pub fn from_smaller_gram(
        smaller: &[f64],
        n_dof: usize,
        n_constraints: usize,
        tolerance: f64,
        clear_ratio: f64,
    ) -> Self {
        let (n, m) = (n_dof, n_constraints);
        let (gram, left) = if n <= m {
            (smaller.to_vec(), with_zeros(smaller, m - n))
        } else {
            (with_zeros(smaller, n - m), smaller.to_vec())
        };
        Self {
            n_dof,
            n_constraints,
            rigidity: count_zeros(&gram, tolerance, clear_ratio),
            self_stress: count_zeros(&left, tolerance, clear_ratio),
            trivial: 0,
            nontrivial: 0,
            undeclared_rigid: 0,
        }
    }

    /// The counts from a zero count of the smaller Gram matrix alone (R^T R when N_dof <= M, else
    /// R R^T), as [`count_zeros_by_inertia`] gives it: the larger one has |M - N_dof| more exact
    /// zeros and the same nonzero eigenvalues, so the same bracket.
    pub fn from_smaller_count(smaller: ZeroCount, n_dof: usize, n_constraints: usize) -> Self {
        let extra = n_dof.abs_diff(n_constraints);
        let mut larger = smaller.clone();
        larger.count += extra;
        if extra > 0 && larger.largest_zero.is_none() {
            // Only the exact zeros added: the gap is infinite.
            larger.largest_zero = Some(0.0);
            larger.gap = larger.smallest_nonzero.map(|_| f64::INFINITY);
            larger.clear = true;
        }
        let (rigidity, self_stress) =
            if n_dof <= n_constraints { (smaller, larger) } else { (larger, smaller) };
        Self {
            n_dof,
            n_constraints,
            rigidity,
            self_stress,
            trivial: 0,
            nontrivial: 0,
            undeclared_rigid: 0,
        }
    }

    /// (N0, N_s, trivial, nontrivial): the numbers two analyses of one system must agree on.
    pub fn numbers(&self) -> (usize, usize, usize, usize) {
        (self.rigidity.count, self.self_stress.count, self.trivial, self.nontrivial)
    }

    /// Whether N_dof - M = N0 - N_s (Maxwell-Calladine).
    pub fn maxwell_calladine(&self) -> bool {
        self.n_dof as i64 - self.n_constraints as i64
            == self.rigidity.count as i64 - self.self_stress.count as i64
    }
}

/// Orthonormal bases of the linear zero modes and the states of self stress.
#[derive(Debug, Clone)]
pub struct ModeBases {
    /// Orthonormal basis of the null space of R (N_dof x N0), trivial motions included.
    pub zero_modes: Mat<f64>,
    /// Orthonormal basis of the nontrivial linear zero modes (N_dof x m), orthogonal to the
    /// trivial motions.
    pub nontrivial: Mat<f64>,
    /// Orthonormal basis of the self stresses (M x N_s), or no columns when not asked for.
    pub self_stresses: Mat<f64>,
    /// Orthonormal basis of the trivial motions (N_dof x trivial).
    pub trivial_basis: Mat<f64>,
}

/// Largest M x M matrix the complement of the range of R may form (8 GiB of f64).
const MAX_COMPLEMENT_ENTRIES: usize = 1 << 30;

/// Seeds of the inverse iterations' random starts (zero modes, self stresses).
const SEEDS: [u64; 2] = [0x5a11_0de5, 0x057e_55e5];

/// Find the zero modes and the self stresses. The basis of the self stresses is formed when
/// `want_self_stresses(m, N_s)` says so, m the number of nontrivial zero modes; otherwise
/// `self_stresses` has no columns and only their count is known. Returns the spectrum of R^T R
/// too (one of the three the paper plots).
///
/// The counts come from the eigenvalues of the smaller Gram matrix alone; each null space from
/// inverse iteration on its sparse Gram matrix at the gap those eigenvalues show
/// ([`null_space`]), or, where that cannot certify its basis, from the smaller Gram matrix's
/// eigenvectors (see the module docs).
pub fn modes(
    rigidity: &SparseColMat<usize, f64>,
    gram: &SparseColMat<usize, f64>,
    trivial: &[Vec<f64>],
    tolerance: f64,
    clear_ratio: f64,
    want_self_stresses: impl Fn(usize, usize) -> bool,
) -> Result<(ModeCounts, ModeBases, Vec<f64>)> {
    let (m, n) = (rigidity.nrows(), rigidity.ncols());
    let smaller = if n <= m {
        eigenvalues_on_one_thread(gram.to_dense().as_ref(), "the Gram term R^T R")?
    } else {
        eigenvalues_on_one_thread(outer_gram(rigidity).as_ref(), "R R^T")?
    };
    let mut counts = ModeCounts::from_smaller_gram(&smaller, n, m, tolerance, clear_ratio);
    let (gram_values, left_values) = if n <= m {
        (smaller.clone(), with_zeros(&smaller, m - n))
    } else {
        (with_zeros(&smaller, n - m), smaller)
    };
    let trivial_basis = orthonormal_basis(from_columns(n, trivial).as_ref(), 1e-8)?;
    counts.trivial = trivial_basis.ncols();
    // The eigenvector bases, where an iteration falls back to them.
    let mut dense: Option<(Mat<f64>, Stresses)> = None;
    let zero_spectrum = null_spectrum(&gram_values, &counts.rigidity);
    let nontrivial = match basis_of_null_space(
        || Ok(Cow::Borrowed(gram)),
        &zero_spectrum,
        trivial_basis.as_ref(),
        SEEDS[0],
    )? {
        Some(z) => z,
        None => {
            let bases = eigenvector_bases(rigidity, gram, tolerance)?;
            let z = project_out(bases.0.as_ref(), trivial_basis.as_ref())?;
            dense = Some(bases);
            z
        }
    };
    counts.nontrivial = nontrivial.ncols();
    let self_stresses = if want_self_stresses(nontrivial.ncols(), counts.self_stress.count) {
        let none = Mat::zeros(m, 0);
        let stress_spectrum = null_spectrum(&left_values, &counts.self_stress);
        let outer = || sparse_outer_gram(rigidity).map(Cow::Owned);
        match basis_of_null_space(outer, &stress_spectrum, none.as_ref(), SEEDS[1])? {
            Some(s) => s,
            None => match dense.map_or_else(|| eigenvector_bases(rigidity, gram, tolerance), Ok)?.1
            {
                Stresses::Basis(s) => s,
                Stresses::ComplementOf(image) => complement_of_range(image.as_ref(), &counts)?,
            },
        }
    } else {
        Mat::zeros(m, 0)
    };
    let zero_modes = concat_columns(trivial_basis.as_ref(), nontrivial.as_ref());
    let bases = ModeBases { zero_modes, nontrivial, self_stresses, trivial_basis };
    Ok((counts, bases, gram_values))
}

/// The self stresses, from the smaller Gram matrix's eigenvectors: its null columns (R R^T), or
/// the complement of the range of R (R^T R).
enum Stresses {
    Basis(Mat<f64>),
    ComplementOf(Mat<f64>),
}

/// The zero modes (trivial motions included) and the self stresses from the eigenvectors of the
/// smaller Gram matrix (see the module docs).
fn eigenvector_bases(
    rigidity: &SparseColMat<usize, f64>,
    gram: &SparseColMat<usize, f64>,
    tolerance: f64,
) -> Result<(Mat<f64>, Stresses)> {
    let r = rigidity.to_dense();
    let zero = |l: f64| l.abs() < tolerance;
    if r.ncols() <= r.nrows() {
        let e = eigh(gram.to_dense().as_ref(), true, "the Gram term R^T R")?;
        let v = e.vectors.as_ref().expect("asked for vectors");
        let image = normalised_image(r.as_ref(), v.as_ref(), &e.values, tolerance);
        Ok((columns_where(v.as_ref(), &e.values, zero), Stresses::ComplementOf(image)))
    } else {
        let e = eigh(outer_gram(rigidity).as_ref(), true, "R R^T")?;
        let w = e.vectors.as_ref().expect("asked for vectors");
        let image = normalised_image(r.transpose(), w.as_ref(), &e.values, tolerance);
        let stresses = Stresses::Basis(columns_where(w.as_ref(), &e.values, zero));
        Ok((complement(image.as_ref())?, stresses))
    }
}

/// The complement of the range of R (M x N_s), refused above [`MAX_COMPLEMENT_ENTRIES`].
fn complement_of_range(image: MatRef<'_, f64>, counts: &ModeCounts) -> Result<Mat<f64>> {
    let m = image.nrows();
    if m.saturating_mul(m) > MAX_COMPLEMENT_ENTRIES {
        return Err(RigidityError::Invalid(format!(
            "a basis of the {} self stresses needs an {m} x {m} dense matrix ({:.1} GiB); \
             the sparse analysis (--method sparse) finds them without it",
            counts.self_stress.count,
            (m * m * 8) as f64 / (1u64 << 30) as f64
        )));
    }
    complement(image)
}

/// What a Gram matrix's eigenvalues (ascending) and their zero count say about its null space.
fn null_spectrum(values: &[f64], count: &ZeroCount) -> NullSpectrum {
    NullSpectrum {
        dim: count.count,
        tolerance: count.tolerance,
        largest_zero: count.largest_zero.unwrap_or(0.0),
        smallest_nonzero: count.smallest_nonzero.unwrap_or(0.0),
        largest: values.iter().fold(0.0f64, |a, v| a.max(v.abs())),
    }
}

/// The null space of the Gram matrix `gram()` orthogonal to `known` by [`null_space`], the two
/// ends (no zero eigenvalue, nothing but zeros) directly and without the matrix; `None` where
/// the iteration cannot certify it, or where it would hold more than the eigenvector route: its
/// two blocks of dim x (dim - known) numbers stay below that route's dim x dim only when at most
/// half the directions are sought (a framework with every bar many times over has almost only
/// self stresses, and its R R^T is dense).
fn basis_of_null_space<'a>(
    gram: impl FnOnce() -> Result<Cow<'a, SparseColMat<usize, f64>>>,
    spec: &NullSpectrum,
    known: MatRef<'_, f64>,
    seed: u64,
) -> Result<Option<Mat<f64>>> {
    let n = known.nrows();
    if spec.dim == 0 || spec.dim < known.ncols() {
        return Ok((spec.dim == known.ncols()).then(|| Mat::zeros(n, 0)));
    }
    if spec.dim == n {
        return Ok(Some(complement(known)?));
    }
    if 2 * (spec.dim - known.ncols()) > n {
        return Ok(None);
    }
    let gram = gram()?;
    Ok(null_space(&gram, spec, known, seed))
}

/// [a | b], the columns of `a` then those of `b`.
fn concat_columns(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    let k = a.ncols();
    Mat::from_fn(a.nrows(), k + b.ncols(), |i, j| if j < k { a[(i, j)] } else { b[(i, j - k)] })
}

/// The columns of `v` whose eigenvalue satisfies `keep`.
fn columns_where(v: MatRef<'_, f64>, values: &[f64], keep: impl Fn(f64) -> bool) -> Mat<f64> {
    let cols: Vec<usize> = (0..values.len()).filter(|&i| keep(values[i])).collect();
    Mat::from_fn(v.nrows(), cols.len(), |i, j| v[(i, cols[j])])
}

/// `a v_k / sqrt(lambda_k)` for every eigenpair of `a^T a` with lambda_k >= `tolerance`: an
/// orthonormal basis of the range of `a` (up to rounding; [`complement`] reorthogonalises).
fn normalised_image(a: MatRef<'_, f64>, v: MatRef<'_, f64>, values: &[f64], tol: f64) -> Mat<f64> {
    let vk = columns_where(v, values, |l| l >= tol);
    let mut image = a * &vk;
    let kept: Vec<f64> = values.iter().copied().filter(|&l| l >= tol).collect();
    for (j, l) in kept.iter().enumerate() {
        let s = l.sqrt().recip();
        image.col_mut(j).iter_mut().for_each(|x| *x *= s);
    }
    image
}

/// An orthonormal basis of the orthogonal complement of span(`q`) (`q` k x r, full column
/// rank): the last k - r columns of the Q of q's Householder QR.
fn complement(q: MatRef<'_, f64>) -> Result<Mat<f64>> {
    let (k, r) = (q.nrows(), q.ncols());
    if r == 0 {
        return Ok(Mat::identity(k, k));
    }
    let full = q.qr().compute_Q();
    Ok(full.subcols(r, k - r).to_owned())
}

/// `values` (ascending) with `extra` exact zeros added in order.
pub(crate) fn with_zeros(values: &[f64], extra: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(values.len() + extra);
    out.extend_from_slice(values);
    out.extend(std::iter::repeat_n(0.0, extra));
    out.sort_by(f64::total_cmp);
    out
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

/// Largest |R t| / (max |R_ij| max |t_i|) above which a trivial motion t is not a zero mode of R:
/// a motion R annihilates gives rounding, some 1e-16 per stencil entry.
pub const TRIVIAL_TOLERANCE: f64 = 1e-8;

/// |R t| relative to the scales of R and t (see [`TRIVIAL_TOLERANCE`]).
fn relative_residual(r: &SparseColMat<usize, f64>, scale: f64, t: &[f64]) -> f64 {
    let rt = sparse_times_dense(r, Mat::from_fn(t.len(), 1, |i, _| t[i]).as_ref());
    let size = norm_inf(t);
    if scale == 0.0 || size == 0.0 {
        return 0.0;
    }
    norm_inf(&column(rt.as_ref(), 0)) / (scale * size)
}

/// Check the system's trivial motions against R and count the undeclared rigid motions:
/// a trivial motion that R does not annihilate (relative |R t| above [`TRIVIAL_TOLERANCE`]) is
/// an error naming it; a rigid motion of the boundary ([`System::rigid_motions`]) that R
/// annihilates but the declared trivial motions do not span is counted, for the report's warning.
pub fn check_trivial_motions(r: &SparseColMat<usize, f64>, system: &System) -> Result<usize> {
    let scale = r.val().iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let trivial = system.trivial_motions();
    for (k, t) in trivial.iter().enumerate() {
        let res = relative_residual(r, scale, t);
        if !(res <= TRIVIAL_TOLERANCE) {
            let how = if system.trivial_motions_declared() {
                "declared by SystemBuilder::trivial_motions"
            } else {
                "inferred from the boundary; declare the model's own with \
                 SystemBuilder::trivial_motions, or the configuration's \"trivial\""
            };
            return Err(RigidityError::Invalid(format!(
                "trivial motion {k} of {} is not a zero mode of R: |R t| is {res:.1e} of |R| |t| \
                 ({how})",
                trivial.len()
            )));
        }
    }
    if !system.trivial_motions_declared() {
        return Ok(0);
    }
    // The rigid motions R does not resist: the null space of R C over the span of C's columns.
    let n = system.n_dof();
    let c = orthonormal_basis(from_columns(n, system.rigid_motions()).as_ref(), 1e-8)?;
    if c.ncols() == 0 || scale == 0.0 {
        return Ok(0);
    }
    let rc = sparse_times_dense(r, c.as_ref());
    let e = eigh((rc.transpose() * &rc).as_ref(), true, "the rigid motions' Gram")?;
    let v = e.vectors.as_ref().expect("asked for vectors");
    let limit = (TRIVIAL_TOLERANCE * scale).powi(2);
    let unresisted = &c * columns_where(v.as_ref(), &e.values, |l| l <= limit);
    let t = orthonormal_basis(from_columns(n, trivial).as_ref(), 1e-8)?;
    let free = project_out(unresisted.as_ref(), t.as_ref())?;
    Ok(free.ncols())
}
