//! The analysis report: `rigidity-report/1` (docs/FORMAT.md) as a serde type, and a readable
//! summary. One report and one summary for both methods: what a method does not compute is
//! `null` (`None`).
//!
//! One file of about 650 lines: the report's types mirror docs/FORMAT.md's table key by key, and
//! the summary reads the same fields; kept together so that a key is added in one place.

use serde::{Deserialize, Deserializer, Serialize};

use rigidity_core::analysis::classify::EnergeticRigidity;
use rigidity_core::analysis::modes::ZeroCount;
use rigidity_core::analysis::{Analysis, AnalysisOptions, Spectrum};

/// The format name.
pub const REPORT_FORMAT: &str = "rigidity-report/1";

/// `rigidity-report/1`: everything `rigidity analyze --json` prints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// `"rigidity-report/1"`.
    pub format: String,
    /// `"dense"` or `"sparse"`.
    pub method: String,
    /// The configuration's kind.
    pub kind: String,
    /// N_dof as analysed.
    pub n_dof: usize,
    /// M as analysed: the active constraints.
    pub n_constraints: usize,
    /// Disks left out of the analysis.
    pub rattlers: Vec<usize>,
    /// Constraints set apart: no derivative over the dofs (every point pinned, or one-sided and
    /// slack); not in M or N_s.
    pub inactive_constraints: Vec<usize>,
    /// E.
    #[serde(deserialize_with = "nullable")]
    pub energy: f64,
    /// max |dE/dx|.
    #[serde(deserialize_with = "nullable")]
    pub max_force: f64,
    /// max |f_a|.
    #[serde(deserialize_with = "nullable")]
    pub max_residual: f64,
    /// The zero counts.
    pub zero_modes: ZeroModes,
    /// N_dof - M = N0 - N_s.
    pub maxwell_calladine: MaxwellCalladine,
    /// The thresholds, and each count's gap.
    pub tolerances: Tolerances,
    /// G.
    pub shear_modulus: Option<f64>,
    /// G's two terms.
    pub shear_modulus_parts: Option<ShearParts>,
    /// p.
    pub pressure: Option<f64>,
    /// The lowest eigenvalues of H and P.
    pub lowest_eigenvalues: LowestEigenvalues,
    /// For N_s = 1: whether the self stress has one sign.
    pub self_stress_positive: Option<bool>,
    /// The test of Eq. 5.
    pub second_order: SecondOrderReport,
    /// `"1"`, `"2A"`, `"2B"` or `"2C"`.
    pub energetic_case: String,
    /// What the case was decided from.
    pub energetic_case_inputs: CaseInputsReport,
    /// P's inertia on the nontrivial flexes.
    pub prestress_inertia_on_zero_modes: Option<InertiaReport>,
    /// The order at which the energy rises.
    pub energetic_rigidity: Option<RigidityOrder>,
    /// Rows with |f| above the unstressed tolerance when G ~ 0 but E > 0.
    pub stressed_floppy_constraints: Option<Vec<usize>>,
    /// Warnings.
    pub flags: Vec<String>,
}

/// `zero_modes`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ZeroModes {
    /// N0.
    pub rigidity: usize,
    /// N_s.
    pub self_stresses: usize,
    /// The model's trivial motions.
    pub trivial: usize,
    /// m = N0 less the trivial motions.
    pub nontrivial: usize,
    /// Zero eigenvalues of H, where every one was computed.
    pub hessian: Option<usize>,
    /// Zero eigenvalues of R^T R.
    pub gram: Option<usize>,
    /// Zero eigenvalues of P, where every one was computed.
    pub prestress: Option<usize>,
    /// Zero eigenvalues of P against its own scale.
    pub prestress_relative: Option<usize>,
}

/// `maxwell_calladine`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MaxwellCalladine {
    /// Whether the identity holds.
    pub holds: bool,
    /// N_dof - M.
    pub n_dof_minus_m: i64,
    /// N0 - N_s.
    pub n0_minus_ns: i64,
}

/// A zero count's gap.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Gap {
    /// Zero eigenvalues.
    pub count: usize,
    /// Largest |lambda| counted as zero.
    pub largest_zero: Option<f64>,
    /// Smallest |lambda| counted as nonzero.
    pub smallest_nonzero: Option<f64>,
    /// Their ratio.
    pub gap: Option<f64>,
    /// The zeros are exact.
    pub gap_infinite: bool,
    /// The gap is at least the clear ratio.
    pub clear: bool,
    /// Counted by inertia: `largest_zero` and `smallest_nonzero` are bounds, `gap` a lower bound.
    #[serde(default)]
    pub bracketed: bool,
}

impl From<&ZeroCount> for Gap {
    fn from(z: &ZeroCount) -> Self {
        Self {
            count: z.count,
            largest_zero: z.largest_zero,
            smallest_nonzero: z.smallest_nonzero,
            gap: z.gap.filter(|g| g.is_finite()),
            gap_infinite: z.gap.is_some_and(|g| g.is_infinite()),
            clear: z.clear,
            bracketed: z.bracketed,
        }
    }
}

/// `tolerances`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tolerances {
    /// The zero eigenvalue threshold.
    pub zero: f64,
    /// The relative threshold it came from (times R^T R's largest eigenvalue), if one was given.
    #[serde(default)]
    pub zero_relative: Option<f64>,
    /// The clear-gap ratio.
    pub clear_gap_ratio: f64,
    /// max |f| below which the state is unstressed.
    pub unstressed: f64,
    /// P's scale over the Gram's below which the prestress vanishes.
    pub vanishing_prestress: f64,
    /// The size below which a second-order form is dropped.
    pub second_order_form: f64,
    /// Sparse: the eigensolver.
    pub eigensolver: Option<String>,
    /// Sparse: the eigensolver's residual tolerance.
    pub eigensolver_residual: Option<f64>,
    /// N0's gap.
    pub rigidity: Gap,
    /// N_s's gap.
    pub self_stresses: Gap,
    /// H's zero count's gap, where every zero was computed.
    pub hessian: Option<Gap>,
    /// R^T R's.
    pub gram: Option<Gap>,
    /// P's, where every zero was computed.
    pub prestress: Option<Gap>,
}

/// `shear_modulus_parts`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShearParts {
    /// (1/V) d2E/dgamma2 at fixed positions (the shear enters through the periodic images only;
    /// not the affine modulus, in which every point moves with the shear).
    #[serde(deserialize_with = "nullable")]
    pub affine: f64,
    /// (1/V) b^T H^+ b.
    #[serde(deserialize_with = "nullable")]
    pub relaxation: f64,
    /// Dense: how many Hessian modes entered the sum (0: one solve).
    pub modes: Option<usize>,
    /// Sparse: H was floppy and was regularised.
    pub regularised: bool,
}

/// `lowest_eigenvalues`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LowestEigenvalues {
    /// The lowest nonzero eigenvalues of H, ascending.
    pub hessian: Vec<f64>,
    /// Sparse: every computed eigenvalue of H, zeros included.
    pub hessian_all: Option<Vec<f64>>,
    /// Sparse: their residuals |H x - lambda x|.
    pub hessian_residuals: Option<Vec<f64>>,
    /// Sparse: P's computed lowest eigenvalues.
    pub prestress: Option<Vec<f64>>,
    /// P's lowest eigenvalue.
    pub prestress_min: Option<f64>,
    /// P's eigenvalues below minus the tolerance, where every one was computed.
    pub prestress_negative: Option<usize>,
    /// Sparse: P's eigenvalues below a shift, counted exactly by an LDL^T inertia.
    pub prestress_below_shift: Option<BelowShift>,
}

/// An exact count of eigenvalues below a shift.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BelowShift {
    /// The shift.
    pub shift: f64,
    /// Eigenvalues below it.
    pub count: usize,
}

/// `second_order`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SecondOrderReport {
    /// The verdict's name.
    pub verdict: String,
    /// Established, not the outcome of a search.
    pub exact: bool,
    /// m.
    pub zero_modes: usize,
    /// N_s.
    pub self_stresses: usize,
    /// Dense: the forms left after vanishing combinations are dropped.
    pub independent_forms: Option<usize>,
    /// Dense: the largest lambda_min(sum c_I Q_I) found.
    pub best_min_eigenvalue: Option<f64>,
    /// A positive definite combination.
    pub certificate: Option<Certificate>,
    /// Dense, no positive definite combination of two or more forms: no unit combination has
    /// lambda_min above this (relative), by a density matrix X on the zero modes with
    /// |(tr Q_I X)_I| equal to it.
    #[serde(default)]
    pub dual_bound: Option<f64>,
    /// The rank of that X (1: X = u u^T, u a common zero).
    #[serde(default)]
    pub dual_rank: Option<usize>,
    /// Dense, three or more forms: the certified homotopy's counts.
    #[serde(default)]
    pub homotopy: Option<HomotopyReport>,
    /// A flex that extends to second order.
    pub witness: Option<Witness>,
    /// How the verdict was reached: one of the names of
    /// [`rigidity_core::analysis::second_order::Method`].
    #[serde(default)]
    pub method: String,
    /// Dense, with a certificate and one-sided constraints: the one-sided rows on which the
    /// certificate's stress is negative (empty: a proper tensegrity stress).
    #[serde(default)]
    pub improper_rows: Option<Vec<usize>>,
    /// Dense, two or more self stresses and the best combination improper: no proper combination
    /// has lambda_min above this (relative); a proper positive definite one is the certificate.
    #[serde(default)]
    pub proper_bound: Option<f64>,
    /// How the verdict was reached, in words.
    pub note: String,
}

/// `second_order.homotopy`: all zeros of m - 1 combinations of the forms, each certified by
/// Smale's alpha test, the real ones tested against every form.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HomotopyReport {
    /// 2^(m-1), the combinations' Bezout number.
    pub paths: usize,
    /// Distinct certified zeros found (all of them when equal to `paths`).
    pub certified: usize,
    /// Of those, the real ones.
    pub real: usize,
    /// Homotopy runs made.
    pub runs: usize,
    /// The largest alpha among the certified zeros (the test needs < 0.1577).
    pub max_alpha: f64,
}

/// Prestress stability proved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Certificate {
    /// The stress sum_I c_I S_I over the constraints.
    pub stress: Vec<f64>,
    /// lambda_min of sum c_I Q_I on the zero modes.
    pub min_eigenvalue: f64,
}

/// A nontrivial flex u with u^T Q_I u = 0 for every I.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Witness {
    /// u over the dofs.
    pub mode: Vec<f64>,
    /// max_I |u^T Q_I u| relative to the forms' scale.
    pub relative_residual: f64,
    /// How u spreads over the points: (sum_p |u_p|^2)^2 / (n sum_p |u_p|^4), 1 spread evenly,
    /// 1/n on one point.
    #[serde(default)]
    pub participation_ratio: Option<f64>,
    /// The fewest points holding half of sum_p |u_p|^2.
    #[serde(default)]
    pub points_holding_half: Option<usize>,
}

/// `energetic_case_inputs`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseInputsReport {
    /// max |f|.
    #[serde(deserialize_with = "nullable")]
    pub max_residual: f64,
    /// P's scale over the Gram's.
    #[serde(deserialize_with = "nullable")]
    pub prestress_ratio: f64,
    /// P's lowest eigenvalue.
    #[serde(deserialize_with = "nullable")]
    pub prestress_min: f64,
}

/// `prestress_inertia_on_zero_modes`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InertiaReport {
    /// Positive eigenvalues.
    pub positive: usize,
    /// Zero eigenvalues.
    pub zero: usize,
    /// Negative eigenvalues.
    pub negative: usize,
}

/// `energetic_rigidity`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RigidityOrder {
    /// `"quadratic"`, `"quartic"` or `"not-established"`.
    pub order: String,
    /// Quartic: the fitted power of E(x + eps u).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exponent: Option<f64>,
    /// Quartic: the Hessian zero modes probed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub modes_probed: Option<usize>,
    /// Not established: why.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

impl From<&EnergeticRigidity> for RigidityOrder {
    fn from(e: &EnergeticRigidity) -> Self {
        let order =
            |o: &str| Self { order: o.into(), exponent: None, modes_probed: None, reason: None };
        match e {
            EnergeticRigidity::Quadratic => order("quadratic"),
            EnergeticRigidity::Quartic { exponent, modes } => {
                Self { exponent: Some(*exponent), modes_probed: Some(*modes), ..order("quartic") }
            }
            EnergeticRigidity::NotEstablished { reason } => {
                Self { reason: Some(reason.clone()), ..order("not-established") }
            }
        }
    }
}

/// A number that JSON holds as `null` when it is not finite (serde_json writes NaN and the
/// infinities as `null`): read back as NaN.
fn nullable<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

impl Report {
    /// The report of `a`, analysed with `opts`, of a configuration of `kind` (a built-in kind's
    /// name, [`crate::format::config::Kind::as_str`], or any name for a `System` built in Rust); `rattlers` are the
    /// disks left out of the analysed system (empty for other kinds), `warnings` the input's
    /// (they join the flags).
    pub fn new(
        kind: &str,
        a: &Analysis,
        opts: &AnalysisOptions,
        rattlers: &[usize],
        warnings: &[String],
    ) -> Self {
        let c = &a.counts;
        let mut flags = flags(a);
        flags.extend(warnings.iter().cloned());
        Self {
            format: REPORT_FORMAT.into(),
            method: a.method.as_str().into(),
            kind: kind.into(),
            n_dof: c.n_dof,
            n_constraints: c.n_constraints,
            rattlers: rattlers.to_vec(),
            inactive_constraints: a.inactive.clone(),
            energy: a.energy,
            max_force: a.max_force,
            max_residual: a.max_residual,
            zero_modes: ZeroModes {
                rigidity: c.rigidity.count,
                self_stresses: c.self_stress.count,
                trivial: c.trivial,
                nontrivial: c.nontrivial,
                hessian: known(&a.hessian).map(|z| z.count),
                gram: Some(c.rigidity.count),
                prestress: known(&a.prestress).map(|z| z.count),
                prestress_relative: a
                    .prestress
                    .zeros_relative(a.zero_tol, opts.clear_gap)
                    .map(|z| z.count),
            },
            maxwell_calladine: MaxwellCalladine {
                holds: c.maxwell_calladine(),
                n_dof_minus_m: c.n_dof as i64 - c.n_constraints as i64,
                n0_minus_ns: c.rigidity.count as i64 - c.self_stress.count as i64,
            },
            tolerances: tolerances(a, opts),
            shear_modulus: a.shear.and_then(|s| finite(s.g)),
            shear_modulus_parts: a.shear.map(|s| ShearParts {
                affine: s.affine,
                relaxation: s.relaxation,
                modes: a.bases.is_some().then_some(s.modes),
                regularised: a.shear_regularised,
            }),
            pressure: a.pressure.and_then(finite),
            lowest_eigenvalues: lowest(a, opts),
            self_stress_positive: a.self_stress_positive,
            second_order: second_order(a),
            energetic_case: a.case.as_str().into(),
            energetic_case_inputs: CaseInputsReport {
                max_residual: a.case_inputs.max_residual,
                prestress_ratio: a.case_inputs.prestress_ratio,
                prestress_min: a.case_inputs.prestress_min,
            },
            prestress_inertia_on_zero_modes: a.prestress_inertia.map(|(p, z, n)| InertiaReport {
                positive: p,
                zero: z,
                negative: n,
            }),
            energetic_rigidity: a.energetic_rigidity.as_ref().map(RigidityOrder::from),
            stressed_floppy_constraints: stressed_floppy(a),
            flags,
        }
    }

    /// Read a report file (`rigidity analyze --json`); an error names the file and the key or
    /// position serde found wrong.
    pub fn read(path: &std::path::Path) -> Result<Self, crate::ModelError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| crate::ModelError::Io { path: name.clone(), message: e.to_string() })?;
        let r: Report = serde_json::from_str(&text).map_err(|e| {
            crate::ModelError::Invalid(format!("{name}: not a {REPORT_FORMAT} report: {e}"))
        })?;
        if r.format != REPORT_FORMAT {
            return Err(crate::ModelError::Key {
                key: "format".into(),
                message: format!("{name} is {:?}, expected {REPORT_FORMAT:?}", r.format),
            });
        }
        Ok(r)
    }

    /// The report as pretty JSON, with a final newline.
    pub fn to_json(&self) -> String {
        format!("{}\n", serde_json::to_string_pretty(self).expect("a report is JSON"))
    }
}

/// The zero count of a spectrum where every zero eigenvalue was computed.
fn known(s: &Spectrum) -> Option<&ZeroCount> {
    s.counts_known().then_some(&s.zeros)
}

fn tolerances(a: &Analysis, opts: &AnalysisOptions) -> Tolerances {
    let sparse = a.bases.is_none();
    Tolerances {
        zero: a.zero_tol,
        zero_relative: opts.relative_zero_tol,
        clear_gap_ratio: opts.clear_gap,
        unstressed: opts.unstressed_tol,
        vanishing_prestress: opts.vanishing_prestress,
        second_order_form: opts.second_order.form_tol,
        eigensolver: sparse.then(|| opts.partial.method.as_str().to_string()),
        eigensolver_residual: sparse.then_some(opts.partial.tolerance),
        rigidity: Gap::from(&a.counts.rigidity),
        self_stresses: Gap::from(&a.counts.self_stress),
        hessian: known(&a.hessian).map(Gap::from),
        gram: a.gram.as_ref().map(|g| Gap::from(&g.zeros)),
        prestress: known(&a.prestress).map(Gap::from),
    }
}

fn lowest(a: &Analysis, opts: &AnalysisOptions) -> LowestEigenvalues {
    let partial = |s: &Spectrum| (!s.complete).then(|| s.values.clone());
    let take = if a.hessian.complete { opts.lowest } else { usize::MAX };
    LowestEigenvalues {
        hessian: a.hessian.nonzero().into_iter().take(take).collect(),
        hessian_all: partial(&a.hessian),
        hessian_residuals: a.hessian.solver.as_ref().map(|s| s.residuals.clone()),
        prestress: partial(&a.prestress),
        prestress_min: a.prestress.values.first().copied(),
        prestress_negative: a.prestress.counts_known().then_some(a.prestress.negative),
        prestress_below_shift: a
            .prestress
            .solver
            .as_ref()
            .and_then(|s| s.inertia)
            .map(|i| BelowShift { shift: i.shift, count: i.below }),
    }
}

fn second_order(a: &Analysis) -> SecondOrderReport {
    let so = &a.second_order;
    SecondOrderReport {
        verdict: so.verdict.as_str().into(),
        exact: so.exact,
        zero_modes: a.counts.nontrivial,
        self_stresses: a.counts.self_stress.count,
        independent_forms: so.n_forms,
        best_min_eigenvalue: so.best_min_eigenvalue.and_then(finite),
        certificate: so
            .certificate
            .as_ref()
            .map(|(s, l)| Certificate { stress: s.clone(), min_eigenvalue: *l }),
        dual_bound: so.dual.and_then(|(b, _)| finite(b)),
        dual_rank: so.dual.map(|(_, r)| r),
        homotopy: so.homotopy.as_ref().map(|h| HomotopyReport {
            paths: h.paths,
            certified: h.certified,
            real: h.real,
            runs: h.runs,
            max_alpha: h.max_alpha,
        }),
        method: so.method.as_str().into(),
        improper_rows: so.improper_rows.clone(),
        proper_bound: so.proper_bound.and_then(finite),
        witness: so.witness.as_ref().map(|(z, r)| Witness {
            mode: z.clone(),
            relative_residual: *r,
            participation_ratio: so.witness_localisation.map(|l| l.participation_ratio),
            points_holding_half: so.witness_localisation.map(|l| l.points_holding_half),
        }),
        note: so.note.clone(),
    }
}

/// Warnings a reader should see: counts without a clear gap, a broken identity, forces.
pub fn flags(a: &Analysis) -> Vec<String> {
    let c = &a.counts;
    let mut out = Vec::new();
    let mut counts = vec![("N0 (R^T R)", &c.rigidity), ("N_s (R R^T)", &c.self_stress)];
    counts.extend(known(&a.hessian).map(|z| ("Hessian", z)));
    counts.extend(a.gram.as_ref().map(|g| ("Gram", &g.zeros)));
    counts.extend(known(&a.prestress).map(|z| ("prestress", z)));
    for (name, z) in counts {
        if !z.clear {
            out.push(format!(
                "{name} zero count {} has no clear gap: largest zero {:.3e}, smallest nonzero {:.3e}",
                z.count,
                z.largest_zero.unwrap_or(0.0),
                z.smallest_nonzero.unwrap_or(0.0)
            ));
        }
    }
    if !c.maxwell_calladine() {
        out.push(format!(
            "Maxwell-Calladine does not hold: N_dof - M = {} but N0 - N_s = {}",
            c.n_dof as i64 - c.n_constraints as i64,
            c.rigidity.count as i64 - c.self_stress.count as i64
        ));
    }
    if c.rigidity.count < c.trivial {
        // Each trivial motion is checked to be a zero mode of R relative to R's scale, so a
        // count below them is the tolerance falling under the rounding of R^T R.
        out.push(format!(
            "N0 = {} is below the {} trivial motions, which R annihilates to rounding: the zero tolerance {:.1e} is under the rounding of R^T R (smallest nonzero eigenvalue counted {:.3e}); give --zero-tol-relative 1e-12 (Python: zero_tol_relative=1e-12)",
            c.rigidity.count,
            c.trivial,
            a.zero_tol,
            c.rigidity.smallest_nonzero.unwrap_or(0.0)
        ));
    }
    if c.undeclared_rigid > 0 {
        out.push(format!(
            "{} rigid motion{} of the boundary that R does not resist {} not among the declared trivial motions: counted as nontrivial zero modes",
            c.undeclared_rigid,
            if c.undeclared_rigid == 1 { "" } else { "s" },
            if c.undeclared_rigid == 1 { "is" } else { "are" }
        ));
    }
    if a.max_force > 1e-8 {
        out.push(format!("not at force balance: max force {:.3e}", a.max_force));
    }
    for s in a.hessian.solver.iter().chain(&a.prestress.solver) {
        if !s.converged {
            let worst = s.residuals.iter().fold(0.0f64, |m, r| m.max(*r));
            out.push(format!("an eigensolver did not converge (largest residual {worst:.1e})"));
        }
    }
    if let Some(s) = stressed_floppy(a) {
        out.push(format!(
            "floppy (G = {:.3e}) but stressed: {} constraints carry |f| > {:.1e} (a locally stressed floppy state; the paper excludes such samples)",
            a.shear.map(|g| g.g).unwrap_or(0.0),
            s.len(),
            a.case_inputs.unstressed_tol
        ));
    }
    out
}

/// The rows with |f| above the unstressed tolerance when the shear modulus vanishes (|G| below
/// 1e-10) but the energy does not: a locally stressed floppy state, such as a four-sided cell that
/// cannot reach its perimeter at its area.
pub fn stressed_floppy(a: &Analysis) -> Option<Vec<usize>> {
    let g = a.shear?.g;
    if g.abs() >= 1e-10 || a.max_residual <= a.case_inputs.unstressed_tol {
        return None;
    }
    // Stressed rows: above the unstressed tolerance and above 1e-6 of the largest residual (a
    // minimiser stopped at a force cutoff leaves the other constraints at ~ cutoff, not zero).
    let cut = a.case_inputs.unstressed_tol.max(1e-6 * a.max_residual);
    let rows = a.residuals.iter().enumerate().filter(|(_, f)| f.abs() > cut);
    Some(rows.map(|(r, _)| r).collect())
}

/// A readable summary; `kind` and `rattlers` as for [`Report::new`].
pub fn summary(kind: &str, a: &Analysis, rattlers: &[usize]) -> String {
    let c = &a.counts;
    let mut s = format!(
        "{} with {} dofs and {} constraints ({} analysis)\n",
        kind,
        c.n_dof,
        c.n_constraints,
        a.method.as_str()
    );
    if !rattlers.is_empty() {
        s += &format!("{} rattlers removed (disks {:?})\n", rattlers.len(), rattlers);
    }
    if !a.inactive.is_empty() {
        let k = a.inactive.len();
        let list: Vec<String> = a.inactive.iter().take(20).map(|r| r.to_string()).collect();
        let more = if k > 20 { ", ..." } else { "" };
        s += &format!(
            "{k} inactive constraint{} set apart, not counted in M or N_s (no derivative: every point pinned, or slack): rows {}{more}\n",
            if k == 1 { "" } else { "s" },
            list.join(", ")
        );
    }
    s += &format!(
        "energy {:.6e}, max force {:.3e}, max |f| {:.3e}\n",
        a.energy, a.max_force, a.max_residual
    );
    if a.zero_tol != AnalysisOptions::default().zero_tol {
        s += &format!("zero eigenvalues: |lambda| below {:.3e}\n", a.zero_tol);
    }
    s += &format!(
        "linear zero modes N0 = {} ({}), trivial {}, nontrivial {}\n",
        c.rigidity.count,
        gap_words(&c.rigidity),
        c.trivial,
        c.nontrivial
    );
    s += &format!(
        "states of self stress N_s = {} ({})\n",
        c.self_stress.count,
        gap_words(&c.self_stress)
    );
    s += &format!(
        "Maxwell-Calladine: N_dof - M = {}, N0 - N_s = {} ({})\n",
        c.n_dof as i64 - c.n_constraints as i64,
        c.rigidity.count as i64 - c.self_stress.count as i64,
        if c.maxwell_calladine() { "holds" } else { "FAILS" }
    );
    s += &spectra_lines(a);
    if let Some(g) = a.shear {
        let reg = if a.shear_regularised { ", floppy H regularised" } else { "" };
        s += &format!(
            "shear modulus G = {:.6e} (at fixed positions {:.6e}, relaxation {:.6e}{reg})\n",
            g.g, g.affine, g.relaxation
        );
    }
    if let Some(p) = a.pressure {
        s += &format!("pressure p = {p:.6e}\n");
    }
    s += &second_order_lines(a);
    s += &format!("energetic case {}", a.case.as_str());
    if let Some((p, z, n)) = a.prestress_inertia {
        s += &format!("; P on the nontrivial zero modes: {p} positive, {z} zero, {n} negative");
    }
    s += "\n";
    s += &match &a.energetic_rigidity {
        Some(EnergeticRigidity::Quadratic) => "energetically rigid at quadratic order\n".into(),
        Some(EnergeticRigidity::Quartic { exponent, .. }) => {
            format!("energetically rigid at quartic order (fitted exponent {exponent:.3})\n")
        }
        Some(EnergeticRigidity::NotEstablished { reason }) => {
            format!("energetic rigidity not established: {reason}\n")
        }
        None => String::new(),
    };
    for f in flags(a) {
        s += &format!("warning: {f}\n");
    }
    s
}

fn gap_words(z: &ZeroCount) -> String {
    match z.gap {
        Some(g) if g.is_infinite() => "gap: exact zeros".to_string(),
        Some(g) if z.bracketed => {
            format!("gap at least {:.1e} by inertia{}", g, if z.clear { "" } else { ", NOT CLEAR" })
        }
        Some(g) => format!("gap {:.1e}{}", g, if z.clear { "" } else { ", NOT CLEAR" }),
        None => "no gap needed".to_string(),
    }
}

/// The spectra: zero counts of complete ones, the computed lowest values of partial ones.
fn spectra_lines(a: &Analysis) -> String {
    let mut s = String::new();
    if let Some(g) = &a.gram {
        s += &format!(
            "zero eigenvalues: Hessian {}, Gram {}, prestress {} ({} below 1e-10 of its largest |eigenvalue| {:.2e}); prestress negative eigenvalues {}\n",
            a.hessian.zeros.count,
            g.zeros.count,
            a.prestress.zeros.count,
            a.prestress.zeros_relative(1e-10, 1e3).map_or(0, |z| z.count),
            a.prestress.scale(),
            a.prestress.negative
        );
    }
    for (name, sp) in [("Hessian", &a.hessian), ("prestress", &a.prestress)] {
        let Some(solver) = &sp.solver else { continue };
        let values: Vec<String> = sp.values.iter().map(|x| format!("{x:.3e}")).collect();
        s += &format!(
            "lowest {} {name} eigenvalues ({} blocks, {} solves, largest residual {:.1e}{}): {}\n",
            sp.values.len(),
            solver.iterations,
            solver.solves,
            solver.residuals.iter().fold(0.0f64, |m, r| m.max(*r)),
            if solver.converged { "" } else { ", NOT CONVERGED" },
            values.join(" ")
        );
        if let Some(i) = solver.inertia {
            let rest = if i.below < sp.values.len() {
                "; the lowest above it by shift-invert from there"
            } else {
                ""
            };
            s += &format!("{name} eigenvalues below {:.3e}: {} (the inertia of an LDL^T factorisation{rest})\n", i.shift, i.below);
        }
    }
    s
}

fn second_order_lines(a: &Analysis) -> String {
    let so = &a.second_order;
    let how = if so.exact { "exact" } else { "numerical" };
    let mut s = format!("second order: {} ({how}) - {}\n", so.verdict.as_str(), so.note);
    if let Some((_, l)) = &so.certificate {
        s += &format!("  certificate: a self-stress combination with smallest eigenvalue {l:.3e} on the zero modes\n");
    }
    match so.improper_rows.as_deref() {
        Some([]) => s += "  its stress is proper: >= 0 on every one-sided constraint\n",
        Some(rows) => {
            let list: Vec<String> = rows.iter().take(20).map(|r| r.to_string()).collect();
            s += &format!(
                "  its stress is negative on {} one-sided constraint{} (rows {}{}): prestress stable as a bar framework, not with those constraints one-sided\n",
                rows.len(),
                if rows.len() == 1 { "" } else { "s" },
                list.join(", "),
                if rows.len() > 20 { ", ..." } else { "" }
            );
        }
        None => {}
    }
    if let Some((_, r)) = &so.witness {
        s += &format!("  witness: a nontrivial linear zero mode with relative residual {r:.1e}\n");
        if let Some(l) = so.witness_localisation {
            s += &format!(
                "  it spreads over {} points holding half its weight (participation ratio {:.2e})\n",
                l.points_holding_half, l.participation_ratio
            );
        }
    }
    if let Some(p) = a.self_stress_positive {
        s += &format!("the self stress {} one sign\n", if p { "has" } else { "does not have" });
    }
    s
}
