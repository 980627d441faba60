//! The whole analysis of one configuration: what the paper computes, in one call.
//!
//! The parts: [`modes`](mod@modes) (zero counts with their gaps, linear zero modes, self stresses),
//! [`shear`] (G and p), [`second_order`] (the test of Eq. 5 with its certificate or witness),
//! [`classify`] (the energetic case and energetic rigidity), [`spectrum`] (densities of states).
//! [`analyze`] runs them with dense eigendecompositions; [`sparse`] runs them with sparse
//! factorisations only, for systems too large for a dense matrix.

pub mod classify;
pub mod modes;
pub mod second_order;
pub mod shear;
pub mod sparse;
pub mod spectrum;

use faer::Mat;

use crate::analysis::classify::{
    energetic_case, log_log_slope, CaseInputs, EnergeticCase, EnergeticRigidity,
};
use crate::analysis::modes::{count_zeros, modes, Modes, ZeroCount};
use crate::analysis::second_order::{decide, FormDecision, SecondOrderOptions, Verdict};
use crate::analysis::shear::{pressure, shear_modulus, shear_modulus_by_solve, ShearModulus};
use crate::constraint::Order;
use crate::error::Result;
use crate::linalg::eigen::{column, eigh, norm_inf, sparse_times_dense, Eigen};
use crate::system::assembly::{Assembly, Evaluation};
use crate::system::System;

/// Settings of [`analyze`].
#[derive(Debug, Clone, PartialEq)]
pub struct AnalysisOptions {
    /// |lambda| below this is a zero eigenvalue (paper: 1e-10).
    pub zero_tol: f64,
    /// A zero count's gap is clear when smallest nonzero / largest zero is at least this.
    pub clear_gap: f64,
    /// max |f_a| below this: unstressed (case 1). The default, 1e-12, lies far above the rounding
    /// of a constraint value (~1e-16 times its terms) and far below any physical prestress,
    /// including a jammed packing at p ~ 1e-8, whose overlaps are ~1e-10.
    pub unstressed_tol: f64,
    /// max |lambda(P)| / max lambda(R^T R) below this: prestress vanishing (case 2A).
    pub vanishing_prestress: f64,
    /// The second-order test's settings.
    pub second_order: SecondOrderOptions,
    /// How many of the lowest nonzero Hessian eigenvalues to report.
    pub lowest: usize,
    /// Box volume V (for G and the pressure); `None` for a free boundary.
    pub volume: Option<f64>,
    /// Spatial dimension (for the pressure).
    pub dim: usize,
    /// Name of the shear parameter.
    pub shear_parameter: String,
    /// Name of the dilation parameter.
    pub dilation_parameter: String,
    /// Amplitudes eps of the quartic-order probe E(x + eps u), in units of the coordinates.
    pub quartic_steps: Vec<f64>,
    /// Keep the eigenvectors of H (for plots and modes).
    pub keep_hessian_vectors: bool,
    /// Form a basis of the self stresses even where the analysis itself does not need one.
    pub keep_self_stresses: bool,
}

impl Default for AnalysisOptions {
    fn default() -> Self {
        Self {
            zero_tol: 1e-10,
            clear_gap: 1e3,
            unstressed_tol: 1e-12,
            vanishing_prestress: 1e-10,
            second_order: SecondOrderOptions::default(),
            lowest: 10,
            volume: None,
            dim: 2,
            shear_parameter: "gamma".into(),
            dilation_parameter: "dilation".into(),
            quartic_steps: vec![4e-2, 2e-2, 1e-2, 5e-3],
            keep_hessian_vectors: false,
            keep_self_stresses: false,
        }
    }
}

/// Eigenvalues of one matrix with their zero count.
#[derive(Debug, Clone)]
pub struct Spectrum {
    /// Ascending eigenvalues.
    pub values: Vec<f64>,
    /// Zero eigenvalues and the gap.
    pub zeros: ZeroCount,
    /// Eigenvalues below -tolerance.
    pub negative: usize,
}

impl Spectrum {
    fn new(values: Vec<f64>, tol: f64, clear: f64) -> Self {
        let zeros = count_zeros(&values, tol, clear);
        let negative = values.iter().filter(|v| **v <= -tol).count();
        Self { values, zeros, negative }
    }

    /// Largest |lambda|.
    pub fn scale(&self) -> f64 {
        self.values.iter().fold(0.0f64, |a, v| a.max(v.abs()))
    }

    /// Zero eigenvalues counted against `rel` times the largest |lambda| instead of the absolute
    /// tolerance. For a matrix whose scale vanishes at a transition (the prestress of a packing
    /// at the jamming point, P ~ pressure), this is the count that does not depend on how close
    /// to the transition the sample was taken.
    pub fn zeros_relative(&self, rel: f64, clear: f64) -> ZeroCount {
        count_zeros(&self.values, rel * self.scale(), clear)
    }

    /// The eigenvalues with |lambda| >= the tolerance (zero modes removed), ascending.
    pub fn nonzero(&self) -> Vec<f64> {
        self.values.iter().copied().filter(|v| v.abs() >= self.zeros.tolerance).collect()
    }
}

/// Second-order test results mapped back to constraints and dofs.
#[derive(Debug, Clone)]
pub struct SecondOrder {
    /// The decision on the forms.
    pub decision: FormDecision,
    /// Certificate stress sum_I c_I S_I over the constraints, and lambda_min on the zero modes.
    pub certificate: Option<(Vec<f64>, f64)>,
    /// Witness: a unit nontrivial linear zero mode over the dofs, and its relative residual.
    pub witness: Option<(Vec<f64>, f64)>,
}

/// Everything the analysis found.
#[derive(Debug, Clone)]
pub struct Analysis {
    /// E.
    pub energy: f64,
    /// Largest |dE/dx_n|.
    pub max_force: f64,
    /// max |f_a|.
    pub max_residual: f64,
    /// Zero modes and self stresses.
    pub modes: Modes,
    /// Spectrum of H.
    pub hessian: Spectrum,
    /// Spectrum of R^T R.
    pub gram: Spectrum,
    /// Spectrum of P.
    pub prestress: Spectrum,
    /// Eigenvectors of H, if kept.
    pub hessian_vectors: Option<Mat<f64>>,
    /// Shear modulus (periodic boxes).
    pub shear: Option<ShearModulus>,
    /// Pressure (periodic boxes).
    pub pressure: Option<f64>,
    /// Second-order test.
    pub second_order: SecondOrder,
    /// Energetic case.
    pub case: EnergeticCase,
    /// Inputs of the case, with thresholds.
    pub case_inputs: CaseInputs,
    /// Inertia (positive, zero, negative) of Z^T P Z on the nontrivial linear zero modes.
    pub prestress_inertia: (usize, usize, usize),
    /// For N_s = 1: whether the self stress has one sign throughout.
    pub self_stress_positive: Option<bool>,
    /// Energetic rigidity.
    pub energetic_rigidity: EnergeticRigidity,
    /// The assembled matrices.
    pub assembly: Assembly,
}

/// Analyse `system` at its current configuration. The system is left as it was found.
pub fn analyze(system: &mut System, opts: &AnalysisOptions) -> Result<Analysis> {
    let ev = system.evaluate(Order::Hessian)?;
    let asm = ev.assemble(system);
    let (tol, clear) = (opts.zero_tol, opts.clear_gap);
    // The self stresses are needed for the second-order forms (m > 0), the sign of a single
    // stress, and when asked for.
    let want = |m: usize, ns: usize| opts.keep_self_stresses || m > 0 || ns == 1;
    let (modes, gram_values) = modes(&asm, system.trivial_motions(), tol, clear, want)?;
    let gram = Spectrum::new(gram_values, tol, clear);

    let h_dense = asm.hessian.to_dense();
    let p_dense = asm.prestress.to_dense();
    let hessian = Spectrum::new(eigh(h_dense.as_ref(), false, "the Hessian")?.values, tol, clear);
    let p_vals = eigh(p_dense.as_ref(), false, "the prestress matrix")?.values;
    let prestress = Spectrum::new(p_vals, tol, clear);
    let mut h_vectors = HessianVectors::new(h_dense);

    let gamma = system.parameter_index(&opts.shear_parameter);
    let dilation = system.parameter_index(&opts.dilation_parameter);
    let shear = match (gamma, opts.volume) {
        (Some(g), Some(v)) => Some(shear(&asm, &hessian, &modes, &mut h_vectors, g, v, tol)?),
        _ => None,
    };
    let pressure = match (dilation, opts.volume) {
        (Some(d), Some(v)) => Some(pressure(&asm, d, v, opts.dim)),
        _ => None,
    };
    let second_order = second_order(system, &ev, &modes, &opts.second_order)?;

    // Energetic case and P on the zero modes.
    let max_residual = norm_inf(&asm.residuals);
    let gram_max = gram.values.last().copied().unwrap_or(0.0).abs();
    let p_max = prestress.scale();
    let case_inputs = CaseInputs {
        max_residual,
        unstressed_tol: opts.unstressed_tol,
        prestress_ratio: if gram_max > 0.0 { p_max / gram_max } else { 0.0 },
        vanishing_ratio: opts.vanishing_prestress,
        prestress_min: prestress.values.first().copied().unwrap_or(0.0),
        zero_tol: tol,
    };
    let case = energetic_case(&case_inputs);
    let prestress_inertia = inertia_on(&p_dense, &modes.nontrivial, tol)?;
    let self_stress_positive = (modes.self_stresses.ncols() == 1).then(|| {
        let c = column(modes.self_stresses.as_ref(), 0);
        let big = norm_inf(&c);
        let pos = c.iter().filter(|x| **x > 1e-12 * big).count();
        let neg = c.iter().filter(|x| **x < -1e-12 * big).count();
        pos == 0 || neg == 0
    });
    let verdict = second_order.decision.verdict;
    let energetic_rigidity =
        energetic_rigidity(system, &asm, &hessian, &modes, &mut h_vectors, case, verdict, opts)?;

    Ok(Analysis {
        energy: asm.energy,
        max_force: asm.max_force(),
        max_residual,
        modes,
        hessian,
        gram,
        prestress,
        hessian_vectors: if opts.keep_hessian_vectors {
            Some(h_vectors.get()?.clone())
        } else {
            None
        },
        shear,
        pressure,
        second_order,
        case,
        case_inputs,
        prestress_inertia,
        self_stress_positive,
        energetic_rigidity,
        assembly: asm,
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

/// G by Eq. 1. When the Hessian's only zero modes are the trivial motions T (orthonormal, and
/// H T = 0 to the zero tolerance), H^+ = (H + T T^T)^-1 - T T^T and b^T H^+ b is one dense
/// solve; otherwise the sum over H's nonzero eigenpairs.
fn shear(
    asm: &Assembly,
    hessian: &Spectrum,
    modes: &Modes,
    h: &mut HessianVectors,
    gamma: usize,
    volume: f64,
    tol: f64,
) -> Result<ShearModulus> {
    let t = &modes.trivial_basis;
    let null_is_trivial = hessian.zeros.count == t.ncols() && {
        let ht = &h.dense * t;
        (0..t.ncols()).all(|j| norm_inf(&column(ht.as_ref(), j)) < tol)
    };
    if null_is_trivial {
        let g = shear_modulus_by_solve(asm, h.dense.as_ref(), t.as_ref(), gamma, volume);
        if let Some(g) = g {
            return Ok(g);
        }
    }
    Ok(shear_modulus(asm, h.eigen()?, gamma, volume, tol))
}

/// The second-order test on the forms Q_I = Z^T (sum_a S_aI d2f_a) Z, with their
/// no-cancellation scales, mapped back to constraints (certificate) and dofs (witness).
fn second_order(
    system: &System,
    ev: &Evaluation,
    modes: &Modes,
    opts: &SecondOrderOptions,
) -> Result<SecondOrder> {
    let z = &modes.nontrivial;
    let s = &modes.self_stresses;
    let m = z.ncols();
    let mut forms = Vec::new();
    let mut scales = Vec::new();
    if m > 0 {
        let local_norms: Vec<f64> =
            (0..system.n_constraints()).map(|r| norm_inf(ev.local_hessian(system, r))).collect();
        for i in 0..s.ncols() {
            let w = column(s.as_ref(), i);
            let omega = ev.weighted_hessian(system, &w)?;
            forms.push(z.transpose() * sparse_times_dense(&omega, z.as_ref()));
            scales
                .push(w.iter().zip(&local_norms).fold(0.0f64, |acc, (a, b)| acc.max(a.abs() * b)));
        }
    }
    let decision = decide(&forms, &scales, m, opts)?;
    let certificate = decision.certificate.as_ref().map(|(c, l)| {
        let stress: Vec<f64> =
            (0..s.nrows()).map(|a| (0..s.ncols()).map(|i| c[i] * s[(a, i)]).sum()).collect();
        (stress, *l)
    });
    let witness = decision.witness.as_ref().map(|(zc, r)| {
        let mode: Vec<f64> =
            (0..z.nrows()).map(|d| (0..m).map(|j| z[(d, j)] * zc[j]).sum()).collect();
        (mode, *r)
    });
    Ok(SecondOrder { decision, certificate, witness })
}

/// Inertia (positive, zero, negative) of Z^T P Z.
fn inertia_on(p: &Mat<f64>, z: &Mat<f64>, tol: f64) -> Result<(usize, usize, usize)> {
    if z.ncols() == 0 {
        return Ok((0, 0, 0));
    }
    let zpz = z.transpose() * (p * z);
    let v = eigh(zpz.as_ref(), false, "P on the zero modes")?.values;
    Ok((
        v.iter().filter(|x| **x >= tol).count(),
        v.iter().filter(|x| x.abs() < tol).count(),
        v.iter().filter(|x| **x <= -tol).count(),
    ))
}

/// Energetic rigidity: quadratic when H is positive definite on the nontrivial motions;
/// quartic when the system is unstressed (case 1), rigid, and the energy along every Hessian
/// zero mode grows as eps^4 (probed at `opts.quartic_steps`).
#[allow(clippy::too_many_arguments)]
fn energetic_rigidity(
    system: &mut System,
    asm: &Assembly,
    hessian: &Spectrum,
    modes: &Modes,
    h: &mut HessianVectors,
    case: EnergeticCase,
    verdict: Verdict,
    opts: &AnalysisOptions,
) -> Result<EnergeticRigidity> {
    let tol = opts.zero_tol;
    let nontrivial_h_zeros = hessian.zeros.count.saturating_sub(modes.trivial);
    if hessian.negative == 0 && hessian.zeros.count == modes.trivial {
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
    let u = crate::analysis::modes::project_out(hz.as_ref(), modes.trivial_basis.as_ref())?;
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
