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
/// Ritz pairs all converge onto one eigenvalue (a cluster at least as large as the block) that, by an inertia count, holds every
/// pair still wanted: subspace iteration settles such a cluster in a few steps whatever its size.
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
    let mut rng = SplitMix64::new(opts.seed);
    // Pairs found from an earlier shift start out locked: every vector is kept orthogonal to them
    // and they count among the k lowest.
    let (mut locked, mut locked_values, mut locked_residuals) = match stage.found {
        Some(f) => (f.vectors.clone(), f.values.clone(), f.residuals.clone()),
        None => (Mat::<f64>::zeros(n, 0), Vec::new(), Vec::new()),
    };
    let mut start = Mat::from_fn(n, p, |_, _| rng.normal());
    let (mut iterations, mut solves) = (0usize, 0usize);
    let mut verified = false;
    let (mut inertia_checks, mut checked_below, mut ldlt, mut missing) =
        (0, None::<f64>, None::<ShiftedLdlt>, 1usize);
    let mut idle_cycles = 0;
    for _cycle in 0..opts.max_cycles {
        // The cycle's target: the k lowest while fewer are locked; then the pairs an inertia
        // count found missing below the k-th locked one, or one, to check that none is.
        let want =
            if locked_values.len() < k { k - locked_values.len() } else { missing.clamp(1, k) };
        let kth = if locked_values.len() >= k {
            let mut v = locked_values.clone();
            v.sort_by(f64::total_cmp);
            v[k - 1]
        } else {
            f64::INFINITY
        };
        // Basis size: whole blocks.
        let d_cap = (d_max / p) * p;
        let mut saturated;
        let mut w = start.clone();
        project_out(&mut w, locked.as_ref());
        let norms: Vec<f64> = (0..p).map(|j| w.col(j).norm_l2()).collect();
        let (q0, _) = orthonormal_block(
            w,
            &norms,
            locked.as_ref(),
            Mat::<f64>::zeros(n, 0).as_ref(),
            &mut rng,
        );
        // The basis, its storage reserved for d_max columns but touched only as blocks join it
        // (at 10^6 dofs the whole reservation is 1-2 GB, of which a run often uses a fraction).
        let mut v = Mat::<f64>::with_capacity(n, d_max);
        v.resize_with(n, p, |i, j| q0[(i, j)]);
        let mut t = Mat::<f64>::zeros(d_max, d_max);
        let mut d = p;
        let (ritz, ritz_vecs) = loop {
            iterations += 1;
            solves += p;
            let vj = v.as_ref().subcols(d - p, p).to_owned();
            let mut w = op.apply(&vj);
            let norms: Vec<f64> = (0..p).map(|j| w.col(j).norm_l2()).collect();
            project_out(&mut w, locked.as_ref());
            let c = project_out(&mut w, v.as_ref().subcols(0, d));
            t.as_mut().submatrix_mut(0, d - p, d, p).copy_from(&c);
            let (q, r) =
                orthonormal_block(w, &norms, locked.as_ref(), v.as_ref().subcols(0, d), &mut rng);
            // Ritz pairs of T on the basis so far.
            let mut td = t.as_ref().submatrix(0, 0, d, d).to_owned();
            symmetrize(&mut td);
            let e = eigh(td.as_ref(), true, "the Lanczos projection")?;
            let y = e.vectors.expect("vectors were asked for");
            // Descending nu: column d - 1 - i of y is the i-th largest.
            // The block Arnoldi relation T V = V T_d + Q R E^T gives, for a Ritz pair (nu, x = V y),
            // T x - nu x = Q c with c = R y_last, and so, with lambda = sigma + 1/nu,
            // A x - lambda x = -(A - sigma I) Q c / nu: its norm is sqrt(c^T Z c) / nu with
            // Z = Q^T (A - sigma I)^2 Q (p x p), exact rather than a bound, so that a cluster of
            // nearly equal eigenvalues (a prestress's thousands of zeros) is not judged
            // unconverged for being unresolved.
            let aq = symmetric_times_dense(a, q.as_ref()) - sigma * &q;
            let z = tmul(aq.as_ref(), aq.as_ref());
            let est = |i: usize| -> f64 {
                let col = d - 1 - i;
                let nu = e.values[col];
                let c = &r * y.as_ref().submatrix(d - p, col, p, 1);
                let res2 = (c.transpose() * &z * &c)[(0, 0)].max(0.0);
                if nu > 0.0 {
                    res2.sqrt() / nu
                } else {
                    f64::INFINITY
                }
            };
            let top = want.min(d);
            let done = (0..top).all(|i| est(i) <= 0.5 * tol);
            // The block's p top Ritz pairs converged onto one eigenvalue: this cycle cannot resolve
            // more copies of it; end the cycle and double the block.
            let lambda = |i: usize| sigma + 1.0 / e.values[d - 1 - i];
            let on_one_value = |residual: f64| {
                (0..p).all(|i| est(i) <= residual * tol) && (lambda(p - 1) - lambda(0)).abs() <= tol
            };
            saturated = p < p_max && on_one_value(0.5);
            if hand_over && p < p_max && on_one_value(CLUSTER_RESIDUAL) {
                // Subspace iteration settles a cluster that holds every pair still wanted (a
                // prestress's null space); one smaller than that (the Hessian's few zero modes
                // below its positive spectrum) Lanczos resolves itself, its block doubled. The
                // inertia just above the cluster tells which. The question is asked as soon as the
                // block's values agree, before its vectors have converged: new copies of a large
                // cluster keep entering the Krylov space from rounding, each unsettling the top
                // Ritz vectors for a few blocks (a 10^6-vertex Hessian's 22 zeros took 21 blocks
                // to converge four of them, and were settled by subspace iteration in three steps).
                let bound = lambda(0) + INERTIA_MARGIN * tol;
                if ldlt.is_none() {
                    ldlt = Some(ShiftedLdlt::with_symbolic(a, scale, op.symbolic())?);
                }
                let count = ldlt.as_mut().and_then(|l| l.count_below(bound));
                let locked_below = locked_values.iter().filter(|&&l| l < bound).count();
                match count {
                    Some(c) if c.saturating_sub(locked_below) < want => hand_over = false,
                    _ => {
                        let locked = PartialSpectrum {
                            values: locked_values,
                            vectors: locked,
                            residuals: locked_residuals,
                            scale,
                            shift: sigma,
                            iterations,
                            solves,
                            converged: false,
                            inertia: None,
                        };
                        return Ok(Err(HandOver { solves, locked }));
                    }
                }
            }
            if done || saturated || d + p > d_cap {
                break (e.values, y);
            }
            v.resize_with(n, d + p, |i, j| q[(i, j - d)]);
            t.as_mut().submatrix_mut(d, d - p, p, p).copy_from(&r);
            d += p;
        };
        // Ritz vectors of the top candidates, their eigenvalues of A and residuals with A.
        let cand = (want + opts.extra).min(d);
        let cols: Vec<usize> = (0..cand).map(|i| d - 1 - i).collect();
        let yc = Mat::from_fn(d, cand, |i, j| ritz_vecs[(i, cols[j])]);
        let (x, ax) = {
            let x = mul(v.as_ref().subcols(0, d), yc.as_ref());
            let ax = symmetric_times_dense(a, x.as_ref());
            (x, ax)
        };
        let mut newly = Vec::new();
        let mut unconverged = Vec::new();
        let mut best_converged_below = false;
        let mut top_converged = false;
        for (j, &col) in cols.iter().enumerate() {
            let nu = ritz[col];
            if nu <= 0.0 {
                continue;
            }
            // The Rayleigh quotient with A (more accurate than sigma + 1/nu).
            let lambda: f64 = x.col(j).iter().zip(ax.col(j).iter()).map(|(u, v)| u * v).sum();
            let res =
                residual_norms(ax.as_ref().subcols(j, 1), x.as_ref().subcols(j, 1), &[lambda])[0];
            if res <= tol {
                if j == 0 {
                    top_converged = true;
                }
                if lambda < kth - tol {
                    best_converged_below = true;
                }
                newly.push((lambda, res, j));
            } else {
                unconverged.push(j);
            }
        }
        if locked_values.len() >= k && top_converged && !best_converged_below {
            verified = true;
        }

        // Cycles that lock nothing: the wanted pairs lie in a cluster this shift cannot resolve
        // (eigenvalues near zero seen from a shift below a far negative one, where every
        // eigenvalue of the cluster maps to nearly the same nu). Stop, unconverged, rather than
        // spend every remaining cycle.
        idle_cycles = if newly.is_empty() && !saturated { idle_cycles + 1 } else { 0 };
        if idle_cycles >= IDLE_CYCLES {
            break;
        }
        if !newly.is_empty() {
            let l = locked.ncols();
            let mut grown = Mat::<f64>::zeros(n, l + newly.len());
            grown.as_mut().subcols_mut(0, l).copy_from(&locked);
            for (c, &(lambda, res, j)) in newly.iter().enumerate() {
                grown.as_mut().col_mut(l + c).copy_from(x.col(j));
                locked_values.push(lambda);
                locked_residuals.push(res);
            }
            // No re-orthonormalisation needed: the new columns are Ritz vectors of one orthonormal
            // basis, orthonormal to rounding, and that basis is orthogonal to the earlier locked ones.
            locked = grown;
        }
        // Exactly k eigenvalues lie below `all_below` (an inertia count): k locked pairs below it
        // are all of them, with no cycle needed to check that nothing lies lower.
        if let Some(bound) = stage.all_below {
            if locked_values.iter().filter(|&&l| l < bound).count() >= k {
                verified = true;
            }
        }
        // k pairs locked: an inertia count just above the k-th checks that none was missed below
        // it, in one factorisation instead of a verification cycle.
        if !verified && inertia_checks < INERTIA_CHECKS && locked_values.len() >= k {
            let mut sorted = locked_values.clone();
            sorted.sort_by(f64::total_cmp);
            let bound = sorted[k - 1] + INERTIA_MARGIN * tol;
            // Again only once the k-th locked value has moved down (a pair found below it).
            // The lowest eigenvalue alone, from below every eigenvalue: a Cholesky factorisation
            // of A - (lambda_1 - margin) I shows that none lies below lambda_1 - margin, and the
            // Rayleigh quotient lambda_1 bounds it from above. Cheaper than the LDL^T count, and
            // enough for k = 1 (at 10^6 vertices the LDL^T count of P costs 4.5 times a
            // Cholesky factorisation).
            // The factorisation T solves with is that proof already where sigma lies within the
            // margin below lambda_1 (a shift placed by a converged estimate).
            if k == 1
                && stage.found.is_none()
                && op.deflated.ncols() == 0
                && checked_below.is_none()
            {
                let below = sorted[0] - INERTIA_MARGIN * tol;
                if matches!(op.solver, Solver::Llt(_)) && sigma >= below {
                    verified = true;
                } else {
                    let mut chol = ShiftedCholesky::with_symbolic(a, op.symbolic())?;
                    if chol.factor(below).is_some() {
                        verified = true;
                    }
                }
            }
            if !verified && checked_below.is_none_or(|b| bound < b) {
                inertia_checks += 1;
                checked_below = Some(bound);
                if ldlt.is_none() {
                    ldlt = Some(ShiftedLdlt::with_symbolic(a, scale, op.symbolic())?);
                }
                let count = ldlt.as_mut().and_then(|l| l.count_below(bound));
                let locked_below = sorted.iter().filter(|&&l| l < bound).count();
                if count == Some(locked_below) {
                    verified = true;
                }
                missing = count.map_or(1, |c| c.saturating_sub(locked_below));
            }
        }
        if verified {
            break;
        }
        if saturated {
            p = (2 * p).min(p_max);
        }
        // Restart from the unconverged candidates, padded with random vectors.
        start = Mat::from_fn(n, p, |_, _| rng.normal());
        for (c, &j) in unconverged.iter().take(p).enumerate() {
            start.as_mut().col_mut(c).copy_from(x.col(j));
        }
    }
    // The k lowest locked pairs, ascending.
    let mut order: Vec<usize> = (0..locked_values.len()).collect();
    order.sort_by(|&i, &j| locked_values[i].total_cmp(&locked_values[j]));
    order.truncate(k);
    let converged = verified && order.len() == k;
    Ok(Ok(PartialSpectrum {
        values: order.iter().map(|&i| locked_values[i]).collect(),
        vectors: Mat::from_fn(n, order.len(), |i, j| locked[(i, order[j])]),
        residuals: order.iter().map(|&i| locked_residuals[i]).collect(),
        scale,
        shift: sigma,
        iterations,
        solves,
        converged,
        inertia: None,
    }))
}
