//! The dense analysis: every eigenvalue of H, R^T R (or R R^T) and P by dense
//! eigendecompositions, as the paper computes them.
//!
//! The three spectra need eigenvalues only; H's and P's are computed side by side
//! ([`eigenvalues_of_pair`]), and beside them R's spectrum and the null spaces. The zero modes
//! and self stresses are the null spaces those eigenvalues count, found by inverse iteration on
//! the sparse Gram matrices ([`modes`]); G by one solve when the trivial motions are H's only
//! zero modes (a sparse Cholesky one with them held where H is positive definite on the rest, a
//! dense LU one otherwise), and from H's eigenpairs where H has more zero modes; the
//! eigenvectors of H are formed only when something needs them (that G, the quartic probe, or
//! the caller). The second-order test forms one m x m matrix per self stress; above 2^27
//! entries together it is left undetermined with their size, as no estimate made before the
//! counts can foresee them.

use faer::sparse::SparseColMat;
use faer::Mat;

use crate::analysis::active::ActiveRows;
use crate::analysis::classify::{energetic_case, log_log_slope, EnergeticCase, EnergeticRigidity};
use crate::analysis::modes::{check_trivial_motions, modes, ModeBases};
use crate::analysis::second_order::proper::proper_combination;
use crate::analysis::second_order::{decide, SecondOrderOptions, Verdict};
use crate::analysis::shear::{
    pressure, shear_modulus, shear_modulus_by_solve, shear_modulus_sparse, ShearModulus,
};
use crate::analysis::sparse::ground_dofs;
use crate::analysis::{
    case_inputs, one_signed, Analysis, AnalysisOptions, Clock, Method, SecondOrder, Spectrum,
};
use crate::error::Result;
use crate::linalg::eigen::{
    column, eigenvalues_of_pair, eigh, norm_inf, symmetric_times_dense, Eigen,
};
use crate::system::assembly::{Assembly, Evaluation};
use crate::system::System;

/// Analyse `system` at its current configuration with dense decompositions. The system is left
/// as it was found.
/// `ev` is its evaluation and `asm` the assembly of it.
pub(super) fn analyze_dense(
    system: &mut System,
    ev: &Evaluation,
    asm: Assembly,
    active: &ActiveRows,
    opts: &AnalysisOptions,
    clock: &mut Clock<'_>,
) -> Result<Analysis> {
    let (tol, clear) = (opts.zero_tol, opts.clear_gap);
    // The self stresses are needed for the second-order forms (m > 0), the sign of a single
    // stress, and when asked for.
    let want = |m: usize, ns: usize| opts.keep_self_stresses || m > 0 || ns == 1;
    let undeclared = check_trivial_motions(&asm.rigidity, system)?;
    let restricted = active.restrict(&asm.rigidity);
    let r = restricted.as_ref().unwrap_or(&asm.rigidity);
    // The null spaces and R's spectrum (sparse solves and one decomposition) run beside H's and
    // P's spectra (two decompositions side by side): none needs another.
    let h_dense = asm.hessian.to_dense();
    let p_dense = asm.prestress.to_dense();
    let trivial = system.trivial_motions();
    let (found, spectra) = rayon::join(
        || modes(r, &asm.gram, trivial, tol, clear, want),
        || {
            let what = ["the Hessian", "the prestress matrix"];
            eigenvalues_of_pair(h_dense.as_ref(), p_dense.as_ref(), what)
        },
    );
    drop(p_dense);
    let (mut counts, mut bases, gram_values) = found?;
    let (h_values, p_values) = spectra?;
    counts.undeclared_rigid = undeclared;
    bases.self_stresses = active.expand(bases.self_stresses);
    let gram = Spectrum::complete(gram_values, tol, clear);
    let hessian = Spectrum::complete(h_values, tol, clear);
    let prestress = Spectrum::complete(p_values, tol, clear);
    clock.lap(
        "zero modes and spectra",
        format!(
            "N0 = {}, N_s = {}; {} zero eigenvalues of H, {} negative of P",
            counts.rigidity.count,
            counts.self_stress.count,
            hessian.zeros.count,
            prestress.negative
        ),
    );
    let mut h_vectors = HessianVectors::new(h_dense);

    let shear = match (system.shear_parameter(), system.volume()) {
        (Some(g), Some(v)) => {
            let trivial = system.trivial_motions();
            Some(shear(&asm, &hessian, &bases, trivial, &mut h_vectors, g, v, tol)?)
        }
        _ => None,
    };
    let pressure = match (system.dilation_parameter(), system.volume()) {
        (Some(d), Some(v)) => Some(pressure(&asm, d, v, system.point_dim())),
        _ => None,
    };
    clock.lap("G", "");
    let second_order = second_order(system, ev, &bases, &opts.second_order)?;
    clock.lap("second order", second_order.verdict.as_str());

    let max_residual = norm_inf(&asm.residuals);
    let gram_max = gram.values.last().copied().unwrap_or(0.0).abs();
    let p_min = prestress.values.first().copied().unwrap_or(0.0);
    let case_inputs = case_inputs(max_residual, gram_max, prestress.scale(), p_min, opts);
    let case = energetic_case(&case_inputs);
    let prestress_inertia = inertia_on(&asm.prestress, &bases.nontrivial, tol)?;
    let self_stress_positive = (bases.self_stresses.ncols() == 1)
        .then(|| one_signed(&column(bases.self_stresses.as_ref(), 0)));
    let verdict = second_order.verdict;
    let probe = Probe { hessian: &hessian, bases: &bases, case, verdict };
    let energetic_rigidity = energetic_rigidity(system, &asm, probe, &mut h_vectors, opts)?;
    clock.lap("energetic rigidity", "");
    let hessian_vectors =
        if opts.keep_hessian_vectors { Some(h_vectors.get()?.clone()) } else { None };
    Ok(Analysis {
        method: Method::Dense,
        energy: asm.energy,
        max_force: asm.max_force(),
        max_residual,
        residuals: asm.residuals,
        counts,
        bases: Some(bases),
        hessian,
        gram: Some(gram),
        prestress,
        hessian_vectors,
        shear,
        shear_regularised: false,
        pressure,
        second_order,
        case,
        case_inputs,
        prestress_inertia: Some(prestress_inertia),
        self_stress_positive,
        self_stress: None,
        energetic_rigidity: Some(energetic_rigidity),
        stages: std::mem::take(&mut clock.stages),
        inactive: active.inactive.clone(),
        zero_tol: opts.zero_tol,
    })
}

/// The dense Hessian, and its eigendecomposition with vectors once something needs it.
struct HessianVectors {
    dense: Mat<f64>,
    eigen: Option<Eigen>,
}

impl HessianVectors {
    fn new(dense: Mat<f64>) -> Self {
        Self { dense, eigen: None }
    }

    fn eigen(&mut self) -> Result<&Eigen> {
        if self.eigen.is_none() {
            self.eigen = Some(eigh(self.dense.as_ref(), true, "the Hessian")?);
        }
        Ok(self.eigen.as_ref().unwrap())
    }

    fn get(&mut self) -> Result<&Mat<f64>> {
        Ok(self.eigen()?.vectors.as_ref().unwrap())
    }
}

/// G by Eq. 1. When the Hessian's only zero modes are the trivial motions T (H T = 0 to the zero
/// tolerance), b^T H^+ b is one solve: by a sparse Cholesky factorisation with the trivial motions
/// held ([`shear_modulus_sparse`]: b is orthogonal to T, as E does not change under a trivial
/// motion at any shear) where H is positive definite on the rest, and by a dense LU solve of
/// H + T T^T otherwise ([`shear_modulus_by_solve`]); with more zero modes, the sum over H's
/// nonzero eigenpairs.
fn shear(
    asm: &Assembly,
    hessian: &Spectrum,
    bases: &ModeBases,
    trivial: &[Vec<f64>],
    h: &mut HessianVectors,
    gamma: usize,
    volume: f64,
    tol: f64,
) -> Result<ShearModulus> {
    let t = &bases.trivial_basis;
    let null_is_trivial = hessian.zeros.count == t.ncols() && {
        let ht = symmetric_times_dense(&asm.hessian, t.as_ref());
        (0..t.ncols()).all(|j| norm_inf(&column(ht.as_ref(), j)) < tol)
    };
    if null_is_trivial {
        if hessian.negative == 0 {
            if let Ok(g) = shear_modulus_sparse(asm, gamma, volume, &ground_dofs(trivial)) {
                return Ok(g);
            }
        }
        if let Some(g) = shear_modulus_by_solve(asm, h.dense.as_ref(), t.as_ref(), gamma, volume) {
            return Ok(g);
        }
    }
    Ok(shear_modulus(asm, h.eigen()?, gamma, volume, tol))
}

/// The most entries the N_s forms of m x m may hold together (1 GiB of f64). The test's peak is
/// about four times the forms (their reduction's matrix and its decomposition), measured by
/// `bench/memory/dense_rss.sh`.
const MAX_FORM_ENTRIES: usize = 1 << 27;

/// The second-order test on the forms Q_I = Z^T (sum_a S_aI d2f_a) Z, with their
/// no-cancellation scales, mapped back to constraints (certificate) and dofs (witness).
fn second_order(
    system: &System,
    ev: &Evaluation,
    bases: &ModeBases,
    opts: &SecondOrderOptions,
) -> Result<SecondOrder> {
    let z = &bases.nontrivial;
    let s = &bases.self_stresses;
    let m = z.ncols();
    let entries = s.ncols().saturating_mul(m.saturating_mul(m));
    if entries > MAX_FORM_ENTRIES {
        // The forms, and their reduction's copy, would not fit: say so rather than abort.
        return Ok(SecondOrder {
            verdict: Verdict::Undetermined,
            exact: false,
            note: format!(
                "{} self-stress forms on {m} nontrivial zero modes would need about {:.1} GB (four times {} x {m} x {m} numbers); not formed",
                s.ncols(),
                4.0 * 8.0 * entries as f64 / 1e9,
                s.ncols()
            ),
            n_forms: None,
            best_min_eigenvalue: None,
            certificate: None,
            witness: None,
            dual: None,
            homotopy: None,
            method: crate::analysis::second_order::Method::NotAttempted,
            improper_rows: None,
            proper_bound: None,
            witness_localisation: None,
        });
    }
    let mut forms = Vec::new();
    let mut scales = Vec::new();
    if m > 0 {
        let local_norms: Vec<f64> =
            (0..system.n_constraints()).map(|r| norm_inf(ev.local_hessian(r))).collect();
        for i in 0..s.ncols() {
            let w = column(s.as_ref(), i);
            let omega = ev.weighted_hessian(&w)?;
            forms.push(z.transpose() * symmetric_times_dense(&omega, z.as_ref()));
            scales
                .push(w.iter().zip(&local_norms).fold(0.0f64, |acc, (a, b)| acc.max(a.abs() * b)));
        }
    }
    let d = decide(&forms, &scales, m, opts)?;
    let certificate = d.certificate.as_ref().map(|(c, l)| {
        let stress: Vec<f64> =
            (0..s.nrows()).map(|a| (0..s.ncols()).map(|i| c[i] * s[(a, i)]).sum()).collect();
        (stress, *l)
    });
    let witness = d.witness.as_ref().map(|(zc, r)| {
        let mode: Vec<f64> =
            (0..z.nrows()).map(|i| (0..m).map(|j| z[(i, j)] * zc[j]).sum()).collect();
        (mode, *r)
    });
    let mut improper = certificate.as_ref().and_then(|(stress, _)| improper_rows(system, stress));
    let (mut certificate, mut note, mut proper_bound) = (certificate, d.note, None);
    if s.ncols() >= 2 && improper.as_ref().is_some_and(|r| !r.is_empty()) {
        let (proper, bound) = proper_instead(system, s, &forms, opts)?;
        proper_bound = Some(bound);
        match proper {
            Some(c) => {
                note += "; the best combination is improper, and a proper one (>= 0 on every one-sided row) is positive definite: prestress stable as a tensegrity";
                improper = improper_rows(system, &c.0);
                certificate = Some(c);
            }
            None => {
                note += &format!("; no proper combination (>= 0 on every one-sided row) has lambda_min above {bound:.3e} relative: prestress stable as a bar framework, not shown as a tensegrity");
            }
        }
    }
    Ok(SecondOrder {
        verdict: d.verdict,
        exact: d.exact,
        note,
        n_forms: Some(d.n_forms),
        best_min_eigenvalue: d.best_min_eigenvalue,
        certificate,
        witness,
        dual: d.dual.as_ref().map(|d| (d.bound, d.rank)),
        homotopy: d.homotopy.clone(),
        method: d.method,
        improper_rows: improper,
        proper_bound,
        witness_localisation: None,
    })
}

/// Where the best combination is improper on a one-sided row and there are two or more self
/// stresses: the best proper combination ([`crate::analysis::second_order::proper`]), as a
/// stress over the constraints with its lambda_min, and the bound on every proper one (relative
/// to the largest form).
fn proper_instead(
    system: &System,
    s: &Mat<f64>,
    forms: &[Mat<f64>],
    opts: &SecondOrderOptions,
) -> Result<(Option<(Vec<f64>, f64)>, f64)> {
    let k = s.ncols();
    let signs: Vec<Vec<f64>> =
        one_sided_rows(system).into_iter().map(|r| (0..k).map(|i| s[(r, i)]).collect()).collect();
    let scale = forms.iter().map(|f| f.norm_l2()).fold(0.0f64, f64::max).max(f64::MIN_POSITIVE);
    let search = proper_combination(forms, &signs, opts.form_tol * scale)?;
    let certificate = search.certificate.map(|(c, l)| {
        let stress: Vec<f64> =
            (0..s.nrows()).map(|a| (0..k).map(|i| c[i] * s[(a, i)]).sum()).collect();
        (stress, l)
    });
    Ok((certificate, search.bound / scale))
}

/// The rows of the one-sided sets ([`crate::ConstraintSet::one_sided`]).
fn one_sided_rows(system: &System) -> Vec<usize> {
    (0..system.sets().len())
        .filter(|&s| system.sets()[s].one_sided())
        .flat_map(|s| (0..system.sets()[s].len()).map(move |a| (s, a)))
        .map(|(s, a)| system.row(s, a))
        .collect()
}

/// The one-sided rows (a set whose [`crate::ConstraintSet::one_sided`] holds) on which `stress`
/// is negative beyond 1e-9 of its largest entry; `None` where the system has no one-sided row.
fn improper_rows(system: &System, stress: &[f64]) -> Option<Vec<usize>> {
    let rows = one_sided_rows(system);
    if rows.is_empty() {
        return None;
    }
    let big = norm_inf(stress);
    Some(rows.into_iter().filter(|&r| stress[r] < -1e-9 * big).collect())
}

/// Inertia (positive, zero, negative) of Z^T P Z.
fn inertia_on(
    p: &SparseColMat<usize, f64>,
    z: &Mat<f64>,
    tol: f64,
) -> Result<(usize, usize, usize)> {
    if z.ncols() == 0 {
        return Ok((0, 0, 0));
    }
    let zpz = z.transpose() * symmetric_times_dense(p, z.as_ref());
    let v = eigh(zpz.as_ref(), false, "P on the zero modes")?.values;
    Ok((
        v.iter().filter(|x| **x >= tol).count(),
        v.iter().filter(|x| x.abs() < tol).count(),
        v.iter().filter(|x| **x <= -tol).count(),
    ))
}

/// What the energetic-rigidity decision reads of the rest of the analysis.
struct Probe<'a> {
    hessian: &'a Spectrum,
    bases: &'a ModeBases,
    case: EnergeticCase,
    verdict: Verdict,
}

/// Energetic rigidity: quadratic when H is positive definite on the nontrivial motions;
/// quartic when the system is unstressed (case 1), rigid, and the energy along every Hessian
/// zero mode grows as eps^4 (probed at `opts.quartic_steps`).
fn energetic_rigidity(
    system: &mut System,
    asm: &Assembly,
    probe: Probe<'_>,
    h: &mut HessianVectors,
    opts: &AnalysisOptions,
) -> Result<EnergeticRigidity> {
    let Probe { hessian, bases, case, verdict } = probe;
    let tol = opts.zero_tol;
    let trivial = bases.trivial_basis.ncols();
    let nontrivial_h_zeros = hessian.zeros.count.saturating_sub(trivial);
    if hessian.negative == 0 && hessian.zeros.count == trivial {
        return Ok(EnergeticRigidity::Quadratic);
    }
    if hessian.negative > 0 {
        let reason = format!("the Hessian has {} negative eigenvalues", hessian.negative);
        return Ok(EnergeticRigidity::NotEstablished { reason });
    }
    if !(case == EnergeticCase::One && verdict.is_rigid()) {
        let reason = if verdict == Verdict::NotSecondOrderRigid {
            format!("{nontrivial_h_zeros} nontrivial Hessian zero modes and not second-order rigid")
        } else {
            format!("{nontrivial_h_zeros} nontrivial Hessian zero modes in a prestressed system")
        };
        return Ok(EnergeticRigidity::NotEstablished { reason });
    }
    // Hessian zero modes orthogonal to the trivial motions.
    let e = h.eigen()?;
    let hv = e.vectors.as_ref().unwrap();
    let zc: Vec<usize> = (0..e.values.len()).filter(|&i| e.values[i].abs() < tol).collect();
    let hz = Mat::from_fn(hv.nrows(), zc.len(), |i, j| hv[(i, zc[j])]);
    let u = crate::analysis::modes::project_out(hz.as_ref(), bases.trivial_basis.as_ref())?;
    let probe = u.ncols().min(8);
    let (e0, x0) = (asm.energy, system.dofs());
    let mut exponent = f64::INFINITY;
    for j in 0..probe {
        let dir = column(u.as_ref(), j);
        let mut de = Vec::new();
        for &eps in &opts.quartic_steps {
            system.set_dofs(&x0)?;
            system.displace(&dir, eps);
            de.push(system.energy()? - e0);
        }
        exponent = exponent.min(log_log_slope(&opts.quartic_steps, &de));
    }
    system.set_dofs(&x0)?;
    if exponent >= 3.5 {
        return Ok(EnergeticRigidity::Quartic { exponent, modes: probe });
    }
    let reason =
        format!("energy along a Hessian zero mode grows with exponent {exponent:.2}, not 4");
    Ok(EnergeticRigidity::NotEstablished { reason })
}
