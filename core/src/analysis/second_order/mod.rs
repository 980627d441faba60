//! The second-order test of the paper's Eq. 5.
//!
//! This file holds the decision, one chain of cases over the same reduced forms (the reduction,
//! the certificate search, the two-line and Calabi cases, the common-zero search); the certified
//! homotopy for three or more forms is in [`homotopy`] (path tracking), [`alpha`] (Smale's alpha
//! test) and [`common_zeros`] (the decision from the certified zeros); the largest lowest
//! eigenvalue of a combination and the dual certificate in `planes`; the common-zero search in
//! `search`; the tensegrity's proper combinations in [`proper`].
//!
//! Z: orthonormal basis of the nontrivial linear zero modes (N_dof x m). S: orthonormal basis of the
//! self stresses (M x N_s). For each self stress I the quadratic form on the zero modes is
//! Q_I = Z^T (sum_a S_aI d2f_a) Z (m x m, symmetric). A nontrivial linear zero mode z extends to
//! second order iff z^T Q_I z = 0 for every I; the system is second-order rigid iff only z = 0 does.
//!
//! The forms are first reduced to a basis of their span, dropping combinations that vanish (the
//! vertex model's area self stress gives Q = 0, since the cell areas always sum to the box area):
//! a combination vanishes when its norm is below `form_tol` times the norm it would have without
//! cancellation, sum_a |S_aI| |d2f_a|.
//!
//! Decision, in order:
//! * m = 0: first-order rigid;
//! * no form left: not second-order rigid, any column of Z is a witness;
//! * max over |c| <= 1 of lambda_min(sum_J c_J Q_J) > 0: prestress stable; the combination and its
//!   smallest eigenvalue are the certificate (verified by an eigendecomposition, so exact);
//! * one form, not definite: not second-order rigid, witness a null vector or
//!   sqrt(lambda_+) u_- + sqrt(|lambda_-|) u_+ (so z^T Q z = 0);
//! * m = 2: the zero set of one indefinite 2 x 2 form is two lines; the other forms are tested on
//!   them, deciding exactly (second-order rigid without prestress stability happens here);
//! * two forms and m >= 3: by Calabi's theorem two forms with no positive definite combination
//!   share a nontrivial zero: not second-order rigid, exactly; the zero is found numerically;
//! * three or more forms, at least m - 1 of them, m - 1 <= [`common_zeros::MAX_UNKNOWNS`]: a
//!   total-degree homotopy on m - 1 combinations finds all 2^(m-1) of their zeros, each certified
//!   by Smale's alpha test, and tests every real one against all forms ([`common_zeros`]): no real
//!   common zero is a proof of second-order rigidity, a real one the witness;
//! * otherwise (fewer forms than m - 1, so that the complex common zeros form a curve or more; or a
//!   homotopy that did not certify every zero): a search for a common zero (Levenberg-Marquardt on
//!   the unit sphere from many starts); found: not second-order rigid with the witness; not found:
//!   undetermined, with the evidence (smallest residual reached).
//!
//! Where two or more forms have no definite combination, the dual certificate says so: a density
//! matrix X on the zero modes (X >= 0, tr X = 1, from the cutting planes' minimum-norm point) with
//! |(tr Q_I X)_I| small bounds lambda_min of every unit combination, since
//! lambda_min(C) <= tr(C X). An X of rank 1 is u u^T with u a common zero: the witness.
//! [`FormDecision::method`] names the case that decided.

use faer::{Mat, MatRef};

use crate::error::Result;
use crate::linalg::eigen::{eigh, symmetrize};

pub mod alpha;
pub mod common_zeros;
pub mod homotopy;
mod planes;
pub mod proper;
mod search;

pub use common_zeros::HomotopyEvidence;
use common_zeros::{real_common_zeros, Found, MAX_UNKNOWNS};
pub use planes::DualCertificate;
use planes::{combine, dual_certificate, max_min_eigenvalue};
use search::common_zero;

/// The verdict of the second-order test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Verdict {
    /// No nontrivial linear zero mode.
    FirstOrderRigid,
    /// A combination of self stresses is positive definite on the nontrivial zero modes.
    PrestressStable,
    /// Second-order rigid, but no combination is positive definite.
    SecondOrderRigid,
    /// A nontrivial linear zero mode extends to second order.
    NotSecondOrderRigid,
    /// The computation established neither.
    Undetermined,
}

impl Verdict {
    /// The name used in `rigidity-report/1`.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::FirstOrderRigid => "first-order-rigid",
            Verdict::PrestressStable => "prestress-stable",
            Verdict::SecondOrderRigid => "second-order-rigid",
            Verdict::NotSecondOrderRigid => "not-second-order-rigid",
            Verdict::Undetermined => "undetermined",
        }
    }

    /// Whether the verdict says the system is second-order rigid (or better).
    pub fn is_rigid(self) -> bool {
        matches!(
            self,
            Verdict::FirstOrderRigid | Verdict::PrestressStable | Verdict::SecondOrderRigid
        )
    }
}

/// Settings of the test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SecondOrderOptions {
    /// Relative size below which a form combination vanishes, and below which an eigenvalue of a
    /// form or a residual z^T Q z counts as zero (relative to the largest form).
    pub form_tol: f64,
    /// Starts of the common-zero search.
    pub starts: usize,
    /// Seed of the search's starting points.
    pub seed: u64,
}

impl Default for SecondOrderOptions {
    fn default() -> Self {
        Self { form_tol: 1e-9, starts: 64, seed: 0x5eed }
    }
}

/// The outcome on reduced forms, in the coordinates of the zero-mode basis.
#[derive(Debug, Clone, PartialEq)]
pub struct FormDecision {
    /// The verdict.
    pub verdict: Verdict,
    /// Whether the verdict is established exactly (a verified certificate, an exact case
    /// analysis, Calabi's theorem, or a verified witness) rather than left open.
    pub exact: bool,
    /// Certificate: coefficients c over the *input* forms and lambda_min(sum c_I Q_I) > 0.
    pub certificate: Option<(Vec<f64>, f64)>,
    /// Witness: a unit vector z (zero-mode coordinates) and max_I |z^T Q_I z| / scale.
    pub witness: Option<(Vec<f64>, f64)>,
    /// Number of independent nonvanishing forms.
    pub n_forms: usize,
    /// The best lambda_min(sum c_J Q_J) over |c| <= 1 found (relative to the form scale).
    pub best_min_eigenvalue: Option<f64>,
    /// Where two or more forms have no positive definite combination: the dual certificate, its
    /// bound relative to the form scale.
    pub dual: Option<DualCertificate>,
    /// Where the homotopy ran: its counts (paths, certified and real zeros).
    pub homotopy: Option<HomotopyEvidence>,
    /// How the verdict was reached ([`Method`]).
    pub method: Method,
    /// What was done, in words.
    pub note: String,
}

/// How a second-order verdict was reached, named in `rigidity-report/1` as `second_order.method`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// No nontrivial linear zero mode: first-order rigid.
    NoZeroModes,
    /// No self stress, or every form vanishes: any zero mode extends.
    NoForms,
    /// A combination of the forms positive definite on the zero modes (the certificate).
    DefiniteCombination,
    /// Sparse, one self stress: H = R^T R + c Q_S positive definite modulo the trivial motions
    /// (Finsler's lemma).
    Finsler,
    /// One form, not definite: a null direction or a mix of opposite eigenvectors.
    OneForm,
    /// Two zero modes: the first form's zero lines tested against the others.
    TwoZeroModes,
    /// Two forms on three or more zero modes with no definite combination (Calabi's theorem).
    Calabi,
    /// A dual certificate of rank 1: u u^T with u a common zero.
    DualCertificate,
    /// Three or more forms: all zeros of m - 1 combinations by a total-degree homotopy, each
    /// certified by the alpha test, the real ones tested against every form.
    Homotopy,
    /// A search for a common zero of three or more forms (found and verified, or not found).
    CommonZeroSearch,
    /// Sparse: a Hessian zero mode that the one self stress does not detect.
    HessianZeroMode,
    /// The test was not run (the sparse path's N_s >= 2, forms too large to form, ...).
    NotAttempted,
}

impl Method {
    /// The name used in `rigidity-report/1`.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::NoZeroModes => "no-zero-modes",
            Method::NoForms => "no-forms",
            Method::DefiniteCombination => "definite-combination",
            Method::Finsler => "finsler",
            Method::OneForm => "one-form",
            Method::TwoZeroModes => "two-zero-modes",
            Method::Calabi => "calabi",
            Method::DualCertificate => "dual-certificate",
            Method::Homotopy => "homotopy",
            Method::CommonZeroSearch => "common-zero-search",
            Method::HessianZeroMode => "hessian-zero-mode",
            Method::NotAttempted => "not-attempted",
        }
    }
}

/// Decide second-order rigidity from the forms `q` (each m x m) and their no-cancellation norms
/// `scales` (one per form; see the module documentation).
pub fn decide(
    q: &[Mat<f64>],
    scales: &[f64],
    m: usize,
    opts: &SecondOrderOptions,
) -> Result<FormDecision> {
    let mut out = FormDecision {
        verdict: Verdict::Undetermined,
        exact: false,
        certificate: None,
        witness: None,
        n_forms: 0,
        best_min_eigenvalue: None,
        dual: None,
        homotopy: None,
        method: Method::NotAttempted,
        note: String::new(),
    };
    if m == 0 {
        out.verdict = Verdict::FirstOrderRigid;
        out.method = Method::NoZeroModes;
        out.exact = true;
        out.note = "no nontrivial linear zero mode".into();
        return Ok(out);
    }
    // Reduce: K has vec(Q_I) as columns; keep the singular directions above form_tol * scale.
    let k = q.len();
    let scale = scales.iter().copied().fold(0.0f64, f64::max);
    let kmat = Mat::from_fn(m * m, k, |i, j| q[j][(i % m, i / m)]);
    let (forms, coeffs) = reduce(kmat.as_ref(), m, opts.form_tol * scale)?;
    out.n_forms = forms.len();
    if forms.is_empty() {
        out.verdict = Verdict::NotSecondOrderRigid;
        out.method = Method::NoForms;
        out.exact = true;
        let mut z = vec![0.0; m];
        z[0] = 1.0;
        out.witness = Some((z, 0.0));
        out.note = if k == 0 {
            "no state of self stress: every nontrivial linear zero mode extends to second order"
                .into()
        } else {
            format!("all {k} self-stress forms vanish on the zero modes")
        };
        return Ok(out);
    }
    let fscale = forms.iter().map(spectral_radius).fold(0.0f64, f64::max);
    let tol = opts.form_tol * fscale.max(opts.form_tol * scale);

    // Prestress stability: maximise lambda_min over the unit ball.
    let (c_best, lmin, planes_found) = max_min_eigenvalue(&forms, fscale, opts)?;
    out.best_min_eigenvalue = Some(lmin / fscale);
    if lmin > tol {
        // Map the coefficients back to the input forms (sum_J c_J Q'_J = sum_I (V c)_I Q_I).
        let ci: Vec<f64> =
            (0..k).map(|i| (0..forms.len()).map(|j| coeffs[(i, j)] * c_best[j]).sum()).collect();
        out.verdict = Verdict::PrestressStable;
        out.method = Method::DefiniteCombination;
        out.exact = true;
        out.certificate = Some((ci, lmin));
        out.note =
            format!("combination of {} forms positive definite on {m} zero modes", forms.len());
        return Ok(out);
    }
    let ctx = Indefinite { forms: &forms, fscale, tol, m };
    let residual = |z: &[f64]| ctx.residual(z);
    if forms.len() >= 2 {
        let mut d = dual_certificate(&forms, tol, planes_found)?;
        d.bound /= fscale;
        out.dual = Some(d);
    }
    // A dual certificate of rank 1 within the tolerance is u u^T with u a common zero.
    let dual_zero = out
        .dual
        .as_ref()
        .filter(|d| d.rank == 1 && d.bound * fscale <= tol)
        .map(|d| d.leading.clone())
        .filter(|u| residual(u) * fscale <= tol);

    if forms.len() == 1 {
        let z = null_direction(&forms[0], tol)?;
        out.verdict = Verdict::NotSecondOrderRigid;
        out.method = Method::OneForm;
        out.exact = true;
        out.witness = Some((z.clone(), residual(&z)));
        out.note = "the single form is not definite".into();
        return Ok(out);
    }
    if m == 2 {
        return two_zero_modes(&ctx, out);
    }
    // Three or more forms on m >= 3 zero modes: the certified homotopy, where it applies.
    let homotopy_applies =
        forms.len() >= 3 && forms.len() >= m - 1 && m - 1 <= MAX_UNKNOWNS && dual_zero.is_none();
    if homotopy_applies && by_homotopy(&ctx, opts, &mut out) {
        return Ok(out);
    }
    by_common_zero(&ctx, dual_zero, lmin, opts, out)
}

/// The reduced forms with no definite combination, their scale and the zero tolerance, on m
/// zero modes.
struct Indefinite<'a> {
    forms: &'a [Mat<f64>],
    fscale: f64,
    tol: f64,
    m: usize,
}

impl Indefinite<'_> {
    /// max_J |z^T Q_J z| relative to the forms' scale.
    fn residual(&self, z: &[f64]) -> f64 {
        self.forms.iter().map(|f| quad(f, z).abs()).fold(0.0f64, f64::max) / self.fscale
    }
}

/// Two zero modes: the zero set of the first form is one or two lines; the others are tested
/// there.
fn two_zero_modes(ctx: &Indefinite<'_>, mut out: FormDecision) -> Result<FormDecision> {
    out.method = Method::TwoZeroModes;
    let lines = zero_lines_2x2(&ctx.forms[0], ctx.tol)?;
    for z in &lines {
        if ctx.forms.iter().all(|f| quad(f, z).abs() <= ctx.tol) {
            out.verdict = Verdict::NotSecondOrderRigid;
            out.exact = true;
            out.witness = Some((z.clone(), ctx.residual(z)));
            out.note = "two zero modes: the forms share a zero line".into();
            return Ok(out);
        }
    }
    out.verdict = Verdict::SecondOrderRigid;
    out.exact = true;
    out.note = format!(
        "two zero modes: the {} forms share no zero line, and no combination is definite",
        ctx.forms.len()
    );
    Ok(out)
}

/// The certified homotopy ([`real_common_zeros`]); `true` when it decided (`out` then holds the
/// decision), `false` when the search must decide.
fn by_homotopy(ctx: &Indefinite<'_>, opts: &SecondOrderOptions, out: &mut FormDecision) -> bool {
    let (found, evidence) = real_common_zeros(ctx.forms, ctx.tol, opts.seed);
    let of = if ctx.forms.len() == ctx.m - 1 {
        format!("the {} forms (their common zeros)", ctx.forms.len())
    } else {
        format!("{} random combinations of the {} forms", ctx.m - 1, ctx.forms.len())
    };
    let counts = format!(
        "{} of the {} zeros of {of} certified (alpha test), {} real",
        evidence.certified, evidence.paths, evidence.real
    );
    out.homotopy = Some(evidence);
    match found {
        Found::NoRealCommonZero => {
            out.verdict = Verdict::SecondOrderRigid;
            out.method = Method::Homotopy;
            out.exact = true;
            out.note = format!(
                "homotopy: {counts}, none a zero of every form; no combination is definite"
            );
            true
        }
        Found::CommonZero(z) => {
            out.verdict = Verdict::NotSecondOrderRigid;
            out.method = Method::Homotopy;
            out.exact = true;
            out.witness = Some((z.clone(), ctx.residual(&z)));
            out.note = format!("homotopy: {counts}; a real zero of every form is the witness");
            true
        }
        Found::Open => false,
    }
}

/// m >= 3 with two or more forms: a common zero (the dual certificate's, if it is one, else the
/// search's) is the witness; Calabi's theorem decides two forms without one.
fn by_common_zero(
    ctx: &Indefinite<'_>,
    dual_zero: Option<Vec<f64>>,
    lmin: f64,
    opts: &SecondOrderOptions,
    mut out: FormDecision,
) -> Result<FormDecision> {
    // m >= 3 with two or more forms: look for a common zero (the dual's, if it is one).
    out.method = match (ctx.forms.len(), dual_zero.is_some()) {
        (2, _) => Method::Calabi,
        (_, true) => Method::DualCertificate,
        _ => Method::CommonZeroSearch,
    };
    let (found, starts) = match dual_zero {
        Some(z) => (Some(z), 0),
        None => common_zero(ctx.forms, ctx.tol, opts),
    };
    match found {
        Some(z) if ctx.residual(&z) * ctx.fscale <= ctx.tol => {
            out.verdict = Verdict::NotSecondOrderRigid;
            out.exact = true;
            out.witness = Some((z.clone(), ctx.residual(&z)));
            out.note = if ctx.forms.len() == 2 {
                "two forms with no definite combination on >= 3 zero modes share a zero (Calabi); found".into()
            } else {
                format!("common zero of {} forms found and verified", ctx.forms.len())
            };
        }
        best => {
            if ctx.forms.len() == 2 {
                // Calabi's theorem guarantees the zero exists; the verdict stands, the witness is the
                // best point reached.
                out.verdict = Verdict::NotSecondOrderRigid;
                out.exact = true;
                out.witness = best.map(|z| {
                    let r = ctx.residual(&z);
                    (z, r)
                });
                out.note = "two forms with no definite combination on >= 3 zero modes share a zero (Calabi); the search did not reach it to tolerance".into();
            } else {
                out.verdict = Verdict::Undetermined;
                out.exact = false;
                let r = best.as_ref().map(|z| ctx.residual(z));
                let dual = out.dual.as_ref().map_or(String::new(), |d| {
                    format!(
                        "; no combination exceeds lambda_min {:.3e} relative (a density matrix of rank {} on the zero modes nearly annihilates every form)",
                        d.bound, d.rank
                    )
                });
                let homotopy = match &out.homotopy {
                    Some(h) => format!(
                        "; the homotopy certified {} of the {} zeros of {} combinations (the others are singular, on a curve or surface of zeros, or their paths were lost)",
                        h.certified,
                        h.paths,
                        ctx.m - 1
                    ),
                    None if ctx.forms.len() < ctx.m - 1 => format!(
                        "; fewer forms than m - 1 = {}, so their complex common zeros are not isolated and the homotopy does not apply",
                        ctx.m - 1
                    ),
                    None => String::new(),
                };
                out.note = format!(
                    "no definite combination of {} forms (best lambda_min {:.3e} relative{dual}), and no common zero found from {} starts (smallest residual {:.3e} relative){homotopy}",
                    ctx.forms.len(),
                    lmin / ctx.fscale,
                    starts,
                    r.unwrap_or(f64::NAN)
                );
                out.witness = None;
            }
        }
    }
    Ok(out)
}

/// z^T A z, as z . (A z).
fn quad(a: &Mat<f64>, z: &[f64]) -> f64 {
    dot(z, &apply(a, z))
}

/// A z by faer's matrix-vector product, which reads A's columns in storage order. The forms'
/// products are most of a common-zero search on a large zero-mode space, where reading A across
/// its columns element by element makes the whole second-order test of a floppy 500-cell vertex
/// model (1007 zero modes, 8 forms) 4x slower.
fn apply(a: &Mat<f64>, z: &[f64]) -> Vec<f64> {
    let y = a * faer::ColRef::from_slice(z);
    y.iter().copied().collect()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn spectral_radius(a: &Mat<f64>) -> f64 {
    eigh(a.as_ref(), false, "a form")
        .map(|e| e.values.iter().fold(0.0f64, |m, v| m.max(v.abs())))
        .unwrap_or(0.0)
}

/// A basis of span{Q_I} (as matrices) and the coefficients V (k x k') with Q'_J = sum_I V_IJ Q_I.
fn reduce(kmat: MatRef<'_, f64>, m: usize, abs_tol: f64) -> Result<(Vec<Mat<f64>>, Mat<f64>)> {
    let k = kmat.ncols();
    if k == 0 {
        return Ok((Vec::new(), Mat::zeros(0, 0)));
    }
    let svd = kmat.thin_svd().map_err(|_| crate::RigidityError::Numerical {
        what: "the reduction of the self-stress forms".into(),
    })?;
    let s = svd.S().column_vector();
    let v = svd.V();
    let keep: Vec<usize> = (0..s.nrows().min(k)).filter(|&i| s[i] > abs_tol).collect();
    let coeffs = Mat::from_fn(k, keep.len(), |i, j| v[(i, keep[j])]);
    let forms = keep
        .iter()
        .map(|&j| {
            let col: Vec<f64> =
                (0..m * m).map(|r| (0..k).map(|i| kmat[(r, i)] * v[(i, j)]).sum()).collect();
            let mut f = Mat::from_fn(m, m, |a, b| col[b * m + a]);
            symmetrize(&mut f);
            f
        })
        .collect();
    Ok((forms, coeffs))
}

/// A unit z with z^T A z = 0: a null vector if A has one, else a mix of eigenvectors of opposite
/// sign (A is not definite here).
fn null_direction(a: &Mat<f64>, tol: f64) -> Result<Vec<f64>> {
    let e = eigh(a.as_ref(), true, "a self-stress form")?;
    let u = e.vectors.unwrap();
    let m = a.nrows();
    let col = |j: usize| (0..m).map(|i| u[(i, j)]).collect::<Vec<f64>>();
    if let Some(j) = (0..m).min_by(|&x, &y| e.values[x].abs().total_cmp(&e.values[y].abs())) {
        if e.values[j].abs() <= tol {
            return Ok(col(j));
        }
    }
    let (lm, lp) = (e.values[0], e.values[m - 1]);
    let (um, up) = (col(0), col(m - 1));
    // z = sqrt(lp) u- + sqrt(|lm|) u+: z^T A z = lp lm + |lm| lp = 0.
    Ok(normalize(um.iter().zip(&up).map(|(a, b)| lp.sqrt() * a + (-lm).sqrt() * b).collect()))
}

/// The zero set of a nonzero, non-definite 2 x 2 form: one or two unit vectors.
fn zero_lines_2x2(a: &Mat<f64>, tol: f64) -> Result<Vec<Vec<f64>>> {
    let e = eigh(a.as_ref(), true, "a self-stress form")?;
    let u = e.vectors.unwrap();
    let (l1, l2) = (e.values[0], e.values[1]);
    let (u1, u2) = ([u[(0, 0)], u[(1, 0)]], [u[(0, 1)], u[(1, 1)]]);
    let mut out = Vec::new();
    if l1.abs() <= tol {
        out.push(u1.to_vec());
    }
    if l2.abs() <= tol {
        out.push(u2.to_vec());
    }
    if out.is_empty() && l1 < 0.0 && l2 > 0.0 {
        for s in [1.0, -1.0] {
            out.push(normalize(
                (0..2).map(|i| l2.sqrt() * u1[i] + s * (-l1).sqrt() * u2[i]).collect(),
            ));
        }
    }
    Ok(out)
}

fn unit(k: usize, j: usize, s: f64) -> Vec<f64> {
    let mut v = vec![0.0; k];
    v[j] = s;
    v
}

fn normalize(v: Vec<f64>) -> Vec<f64> {
    let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    if n == 0.0 {
        return v;
    }
    v.into_iter().map(|x| x / n).collect()
}
