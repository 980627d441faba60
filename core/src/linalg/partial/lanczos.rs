//! Block Lanczos on the shift-inverted operator with full reorthogonalisation, locking and
//! inertia checks (see the family's documentation).

use super::*;

/// What a Lanczos run asked to hand a cluster over returns: the solves it spent and the pairs it
/// had locked (those of its `stage.found` among them), which the next run starts from.
pub(super) struct HandOver {
    pub(super) solves: usize,
    pub(super) locked: PartialSpectrum,
}

/// Block Lanczos on T = (A - sigma I)^-1 with full reorthogonalisation, locking and restarts (see
/// the module docs).
///
/// With `hand_over`, returns `Err` (the solves so far and the pairs locked) as soon as a block's
/// Ritz pairs all converge onto one eigenvalue (a cluster at least as large as the block) that,
/// by an inertia count, holds every pair still wanted: subspace iteration settles such a cluster
/// in a few steps whatever its size.
pub(super) fn block_lanczos(
    a: &SparseColMat<usize, f64>,
    op: &ShiftInvert<'_>,
    sigma: f64,
    k: usize,
    scale: f64,
    opts: &PartialOptions,
    mut hand_over: bool,
    stage: Stage<'_>,
) -> Result<std::result::Result<PartialSpectrum, HandOver>> {
    let n = a.nrows();
    let mut p = opts.block.max(1);
    let p_max = (k + opts.extra).max(p);
    let d_max = if opts.max_basis > 0 { opts.max_basis } else { (4 * (k + opts.extra)).max(96) }
        .max(2 * p_max);
    if n <= d_max + 2 * p_max {
        // Small enough that the Krylov space would be most of the space: subspace iteration.
        return subspace(a, op, sigma, k, scale, opts, stage).map(Ok);
    }
    let tol = opts.tolerance * scale;
    let problem = Problem { a, op, sigma, scale, tol };
    let mut rng = SplitMix64::new(opts.seed);
    let mut locked = Locked::new(stage.found, n);
    let mut start = Mat::from_fn(n, p, |_, _| rng.normal());
    let (mut iterations, mut solves) = (0usize, 0usize);
    let mut verified = false;
    let mut checks = Checks { count: 0, checked_below: None, ldlt: None, missing: 1 };
    let mut idle_cycles = 0;
    for _cycle in 0..opts.max_cycles {
        // The cycle's target: the k lowest while fewer are locked; then the pairs an inertia
        // count found missing below the k-th locked one, or one, to check that none is.
        let want = if locked.len() < k { k - locked.len() } else { checks.missing.clamp(1, k) };
        let kth = locked.kth(k);
        // Basis size: whole blocks.
        let d_cap = (d_max / p) * p;
        let mut saturated;
        let mut v = first_block(&start, &locked, d_max, &mut rng);
        let mut t = Mat::<f64>::zeros(d_max, d_max);
        let mut d = p;
        let (ritz, ritz_vecs) = loop {
            iterations += 1;
            solves += p;
            let vj = v.as_ref().subcols(d - p, p).to_owned();
            let mut w = op.apply(&vj);
            let norms: Vec<f64> = (0..p).map(|j| w.col(j).norm_l2()).collect();
            project_out(&mut w, locked.vectors.as_ref());
            let c = project_out(&mut w, v.as_ref().subcols(0, d));
            t.as_mut().submatrix_mut(0, d - p, d, p).copy_from(&c);
            let basis = v.as_ref().subcols(0, d);
            let (q, r) = orthonormal_block(w, &norms, locked.vectors.as_ref(), basis, &mut rng);
            // Ritz pairs of T on the basis so far.
            let mut td = t.as_ref().submatrix(0, 0, d, d).to_owned();
            symmetrize(&mut td);
            let e = eigh(td.as_ref(), true, "the Lanczos projection")?;
            let y = e.vectors.expect("vectors were asked for");
            let top = want.min(d);
            let est = ritz_residuals(a, sigma, (&q, &r), &e.values, y.as_ref(), top.max(p));
            let done = est[..top].iter().all(|&x| x <= 0.5 * tol);
            // The block's p top Ritz pairs converged onto one eigenvalue: this cycle cannot
            // resolve more copies of it; end the cycle and double the block.
            let lambda = |i: usize| sigma + 1.0 / e.values[d - 1 - i];
            let on_one_value = |residual: f64| {
                est[..p].iter().all(|&x| x <= residual * tol)
                    && (lambda(p - 1) - lambda(0)).abs() <= tol
            };
            saturated = p < p_max && on_one_value(0.5);
            if hand_over && p < p_max && on_one_value(CLUSTER_RESIDUAL) {
                let bound = lambda(0) + INERTIA_MARGIN * tol;
                if cluster_holds_the_rest(problem, bound, want, &locked, &mut checks)? {
                    let locked = locked.all(scale, sigma, iterations, solves);
                    return Ok(Err(HandOver { solves, locked }));
                }
                hand_over = false;
            }
            if done || saturated || d + p > d_cap {
                break (e.values, y);
            }
            v.resize_with(n, d + p, |i, j| q[(i, j - d)]);
            t.as_mut().submatrix_mut(d, d - p, p, p).copy_from(&r);
            d += p;
        };
        // Ritz vectors of the top candidates, their eigenvalues of A and residuals with A.
        let cols: Vec<usize> = (0..(want + opts.extra).min(d)).map(|i| d - 1 - i).collect();
        let yc = Mat::from_fn(d, cols.len(), |i, j| ritz_vecs[(i, cols[j])]);
        let x = mul(v.as_ref().subcols(0, d), yc.as_ref());
        let ax = symmetric_times_dense(a, x.as_ref());
        let judged = Candidates::judge(&x, &ax, &ritz, &cols, tol, kth);
        if locked.len() >= k && judged.top_converged && !judged.best_converged_below {
            verified = true;
        }
        // Cycles that lock nothing: the wanted pairs lie in a cluster this shift cannot resolve
        // (eigenvalues near zero seen from a shift below a far negative one, where every
        // eigenvalue of the cluster maps to nearly the same nu). Stop, unconverged, rather than
        // spend every remaining cycle.
        idle_cycles = if judged.newly.is_empty() && !saturated { idle_cycles + 1 } else { 0 };
        if idle_cycles >= IDLE_CYCLES {
            break;
        }
        locked.lock(&x, &judged.newly);
        // Exactly k eigenvalues lie below `all_below` (an inertia count): k locked pairs below it
        // are all of them, with no cycle needed to check that nothing lies lower.
        if let Some(bound) = stage.all_below {
            if locked.below(bound) >= k {
                verified = true;
            }
        }
        if !verified && checks.count < INERTIA_CHECKS && locked.len() >= k {
            verified = none_missed(problem, k, stage, &locked, &mut checks)?;
        }
        if verified {
            break;
        }
        if saturated {
            p = (2 * p).min(p_max);
        }
        // Restart from the unconverged candidates, padded with random vectors.
        start = Mat::from_fn(n, p, |_, _| rng.normal());
        for (c, &j) in judged.unconverged.iter().take(p).enumerate() {
            start.as_mut().col_mut(c).copy_from(x.col(j));
        }
    }
    Ok(Ok(locked.lowest(k, verified, scale, sigma, iterations, solves)))
}

/// A cycle's first block: `start` made orthogonal to the locked vectors and orthonormal, in a
/// basis whose storage is reserved for `d_max` columns but touched only as blocks join it (at
/// 10^6 dofs the whole reservation is 1-2 GB, of which a run often uses a fraction).
fn first_block(start: &Mat<f64>, locked: &Locked, d_max: usize, rng: &mut SplitMix64) -> Mat<f64> {
    let (n, p) = (start.nrows(), start.ncols());
    let mut w = start.clone();
    project_out(&mut w, locked.vectors.as_ref());
    let norms: Vec<f64> = (0..p).map(|j| w.col(j).norm_l2()).collect();
    let none = Mat::<f64>::zeros(n, 0);
    let (q0, _) = orthonormal_block(w, &norms, locked.vectors.as_ref(), none.as_ref(), rng);
    let mut v = Mat::<f64>::with_capacity(n, d_max);
    v.resize_with(n, p, |i, j| q0[(i, j)]);
    v
}

/// The residuals |A x - lambda x| of the `count` top Ritz pairs (nu, x = V y) of T, largest nu
/// first (column d - 1 - i of y is the i-th largest), from the block's new basis vectors Q and
/// their coefficients R.
///
/// The block Arnoldi relation T V = V T_d + Q R E^T gives T x - nu x = Q c with c = R y_last, and
/// so, with lambda = sigma + 1/nu, A x - lambda x = -(A - sigma I) Q c / nu: its norm is
/// sqrt(c^T Z c) / nu with Z = Q^T (A - sigma I)^2 Q (p x p), exact rather than a bound, so that
/// a cluster of nearly equal eigenvalues (a prestress's thousands of zeros) is not judged
/// unconverged for being unresolved.
fn ritz_residuals(
    a: &SparseColMat<usize, f64>,
    sigma: f64,
    (q, r): (&Mat<f64>, &Mat<f64>),
    nu: &[f64],
    y: faer::MatRef<'_, f64>,
    count: usize,
) -> Vec<f64> {
    let (d, p) = (nu.len(), q.ncols());
    let aq = symmetric_times_dense(a, q.as_ref()) - sigma * q;
    let z = tmul(aq.as_ref(), aq.as_ref());
    (0..count)
        .map(|i| {
            let col = d - 1 - i;
            let c = r * y.submatrix(d - p, col, p, 1);
            let res2 = (c.transpose() * &z * &c)[(0, 0)].max(0.0);
            if nu[col] > 0.0 {
                res2.sqrt() / nu[col]
            } else {
                f64::INFINITY
            }
        })
        .collect()
}

/// Whether a cluster at the block's top, below `bound`, holds every pair still wanted, by the
/// inertia just above it: subspace iteration settles such a cluster (a prestress's null space);
/// one smaller than that (the Hessian's few zero modes below its positive spectrum) Lanczos
/// resolves itself, its block doubled. The question is asked as soon as the block's values agree,
/// before its vectors have converged: new copies of a large cluster keep entering the Krylov
/// space from rounding, each unsettling the top Ritz vectors for a few blocks (a 10^6-vertex
/// Hessian's 22 zeros took 21 blocks to converge four of them, and were settled by subspace
/// iteration in three steps). Without a count, it is taken to hold them.
fn cluster_holds_the_rest(
    problem: Problem<'_, '_>,
    bound: f64,
    want: usize,
    locked: &Locked,
    checks: &mut Checks,
) -> Result<bool> {
    let count = checks.count_below(problem, bound)?;
    Ok(!matches!(count, Some(c) if c.saturating_sub(locked.below(bound)) < want))
}

/// The matrix A, the operator T = (A - sigma I)^-1 and the run's scales.
#[derive(Clone, Copy)]
struct Problem<'a, 'b> {
    a: &'a SparseColMat<usize, f64>,
    op: &'a ShiftInvert<'b>,
    sigma: f64,
    scale: f64,
    /// The residual tolerance, in A's units.
    tol: f64,
}

/// The inertia checks of one Lanczos run.
struct Checks {
    /// Checks made (each one LDL^T factorisation).
    count: usize,
    /// The bound of the last check.
    checked_below: Option<f64>,
    /// The LDL^T factorisations, made at the first count.
    ldlt: Option<ShiftedLdlt>,
    /// Eigenvalues the last check found below the k-th locked one beyond those locked.
    missing: usize,
}

impl Checks {
    /// The number of eigenvalues of `a` below `bound` (`None` where the LDL^T factorisation
    /// there fails).
    fn count_below(&mut self, problem: Problem<'_, '_>, bound: f64) -> Result<Option<usize>> {
        if self.ldlt.is_none() {
            let Problem { a, op, scale, .. } = problem;
            self.ldlt = Some(ShiftedLdlt::with_symbolic(a, scale, op.symbolic())?);
        }
        Ok(self.ldlt.as_mut().and_then(|l| l.count_below(bound)))
    }
}

/// With k pairs locked, whether none was missed below the k-th: an inertia count just above it,
/// in one factorisation instead of a verification cycle, asked again only once the k-th locked
/// value has moved down (a pair found below it). For k = 1 from below every eigenvalue, a
/// Cholesky factorisation of A - (lambda_1 - margin) I shows that none lies below
/// lambda_1 - margin, and the Rayleigh quotient lambda_1 bounds it from above: cheaper than the
/// LDL^T count (at 10^6 vertices the LDL^T count of P costs 4.5 times a Cholesky factorisation);
/// the factorisation T solves with is that proof already where sigma lies within the margin below
/// lambda_1 (a shift placed by a converged estimate).
fn none_missed(
    problem: Problem<'_, '_>,
    k: usize,
    stage: Stage<'_>,
    locked: &Locked,
    checks: &mut Checks,
) -> Result<bool> {
    let Problem { a, op, sigma, tol, .. } = problem;
    let bound = locked.kth(k) + INERTIA_MARGIN * tol;
    if k == 1 && stage.found.is_none() && op.deflated.ncols() == 0 && checks.checked_below.is_none()
    {
        let below = locked.kth(1) - INERTIA_MARGIN * tol;
        if matches!(op.solver, Solver::Llt(_)) && sigma >= below {
            return Ok(true);
        }
        let mut chol = ShiftedCholesky::with_symbolic(a, op.symbolic())?;
        if chol.factor(below).is_some() {
            return Ok(true);
        }
    }
    if !checks.checked_below.is_none_or(|b| bound < b) {
        return Ok(false);
    }
    checks.count += 1;
    checks.checked_below = Some(bound);
    let count = checks.count_below(problem, bound)?;
    let locked_below = locked.below(bound);
    checks.missing = count.map_or(1, |c| c.saturating_sub(locked_below));
    Ok(count == Some(locked_below))
}

/// A cycle's Ritz candidates judged with A.
struct Candidates {
    /// The converged ones: (lambda, residual, column of x).
    newly: Vec<(f64, f64, usize)>,
    /// The columns of the unconverged ones.
    unconverged: Vec<usize>,
    /// Whether the top candidate converged.
    top_converged: bool,
    /// Whether a converged one lies below the k-th locked value.
    best_converged_below: bool,
}

impl Candidates {
    /// The candidates x (A x in `ax`) of Ritz values `ritz[cols[j]]`, each converged when its
    /// residual with its Rayleigh quotient (more accurate than sigma + 1/nu) is within `tol`.
    fn judge(
        x: &Mat<f64>,
        ax: &Mat<f64>,
        ritz: &[f64],
        cols: &[usize],
        tol: f64,
        kth: f64,
    ) -> Self {
        let mut judged = Self {
            newly: Vec::new(),
            unconverged: Vec::new(),
            top_converged: false,
            best_converged_below: false,
        };
        for (j, &col) in cols.iter().enumerate() {
            if ritz[col] <= 0.0 {
                continue;
            }
            let lambda: f64 = x.col(j).iter().zip(ax.col(j).iter()).map(|(u, v)| u * v).sum();
            let res =
                residual_norms(ax.as_ref().subcols(j, 1), x.as_ref().subcols(j, 1), &[lambda])[0];
            if res <= tol {
                judged.top_converged |= j == 0;
                judged.best_converged_below |= lambda < kth - tol;
                judged.newly.push((lambda, res, j));
            } else {
                judged.unconverged.push(j);
            }
        }
        judged
    }
}

/// The locked pairs: every new vector is kept orthogonal to them and they count among the k
/// lowest. Pairs found from an earlier shift start out locked.
struct Locked {
    vectors: Mat<f64>,
    values: Vec<f64>,
    residuals: Vec<f64>,
}

impl Locked {
    fn new(found: Option<&PartialSpectrum>, n: usize) -> Self {
        match found {
            Some(f) => Self {
                vectors: f.vectors.clone(),
                values: f.values.clone(),
                residuals: f.residuals.clone(),
            },
            None => Self { vectors: Mat::zeros(n, 0), values: Vec::new(), residuals: Vec::new() },
        }
    }

    fn len(&self) -> usize {
        self.values.len()
    }

    /// The k-th lowest locked value; infinite while fewer than k are locked.
    fn kth(&self, k: usize) -> f64 {
        if self.len() < k {
            return f64::INFINITY;
        }
        let mut v = self.values.clone();
        v.sort_by(f64::total_cmp);
        v[k - 1]
    }

    /// How many locked values lie below `bound`.
    fn below(&self, bound: f64) -> usize {
        self.values.iter().filter(|&&l| l < bound).count()
    }

    /// Lock the converged candidates `newly` (lambda, residual, column of x). No
    /// re-orthonormalisation is needed: they are Ritz vectors of one orthonormal basis,
    /// orthonormal to rounding, and that basis is orthogonal to the earlier locked ones.
    fn lock(&mut self, x: &Mat<f64>, newly: &[(f64, f64, usize)]) {
        if newly.is_empty() {
            return;
        }
        let (n, l) = (self.vectors.nrows(), self.vectors.ncols());
        let mut grown = Mat::<f64>::zeros(n, l + newly.len());
        grown.as_mut().subcols_mut(0, l).copy_from(&self.vectors);
        for (c, &(lambda, res, j)) in newly.iter().enumerate() {
            grown.as_mut().col_mut(l + c).copy_from(x.col(j));
            self.values.push(lambda);
            self.residuals.push(res);
        }
        self.vectors = grown;
    }

    /// Every locked pair, unconverged (for a hand-over).
    fn all(self, scale: f64, shift: f64, iterations: usize, solves: usize) -> PartialSpectrum {
        PartialSpectrum {
            values: self.values,
            vectors: self.vectors,
            residuals: self.residuals,
            scale,
            shift,
            iterations,
            solves,
            converged: false,
            inertia: None,
        }
    }

    /// The k lowest locked pairs, ascending; converged when `verified` and k are locked.
    fn lowest(
        self,
        k: usize,
        verified: bool,
        scale: f64,
        shift: f64,
        iterations: usize,
        solves: usize,
    ) -> PartialSpectrum {
        let mut order: Vec<usize> = (0..self.len()).collect();
        order.sort_by(|&i, &j| self.values[i].total_cmp(&self.values[j]));
        order.truncate(k);
        let n = self.vectors.nrows();
        PartialSpectrum {
            values: order.iter().map(|&i| self.values[i]).collect(),
            vectors: Mat::from_fn(n, order.len(), |i, j| self.vectors[(i, order[j])]),
            residuals: order.iter().map(|&i| self.residuals[i]).collect(),
            scale,
            shift,
            iterations,
            solves,
            converged: verified && order.len() == k,
            inertia: None,
        }
    }
}
