//! The second-order test of the paper's Eq. 5.
//!
//! This file holds the decision, one chain of cases over the same reduced forms (the reduction,
//! the certificate search, the two-line and Calabi cases, the common-zero search); the certified
//! homotopy for three or more forms is in [`homotopy`] (path tracking), [`alpha`] (Smale's alpha
//! test) and [`common_zeros`] (the decision from the certified zeros).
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
use crate::random::SplitMix64;

pub mod alpha;
pub mod common_zeros;
pub mod homotopy;
pub mod proper;

pub use common_zeros::HomotopyEvidence;
use common_zeros::{real_common_zeros, Found, MAX_UNKNOWNS};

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

/// sum_J c_J Q_J, column by column, the forms added in order.
fn combine(forms: &[Mat<f64>], c: &[f64]) -> Mat<f64> {
    let m = forms[0].nrows();
    let mut out = Mat::<f64>::zeros(m, m);
    for (f, &w) in forms.iter().zip(c) {
        for j in 0..m {
            for (o, x) in out.col_as_slice_mut(j).iter_mut().zip(f.col_as_slice(j)) {
                *o += w * x;
            }
        }
    }
    out
}

/// The lowest eigenvalue of sum_J c_J Q_J and a unit eigenvector for it. On a large zero-mode
/// space, by the eigenvalues alone and inverse iteration ([`lowest_eigenvector`]), 1.6x faster
/// than the full decomposition at m = 1007.
fn lambda_min(forms: &[Mat<f64>], c: &[f64]) -> Result<(f64, Vec<f64>)> {
    let a = combine(forms, c);
    let what = "a combination of self-stress forms";
    if a.nrows() > LARGE_ZERO_MODE_SPACE {
        let values = eigh(a.as_ref(), false, what)?.values;
        if let Some(u) = lowest_eigenvector(&a, &values) {
            return Ok((values[0], u));
        }
    }
    let e = eigh(a.as_ref(), true, what)?;
    let u = e.vectors.unwrap();
    Ok((e.values[0], (0..u.nrows()).map(|i| u[(i, 0)]).collect()))
}

/// A unit eigenvector of the symmetric `a` for the lowest of its eigenvalues `values`
/// (ascending), by inverse iteration: Cholesky of A - sigma I at sigma = lambda_0 - delta,
/// delta = 1e-10 max |lambda| (far above the eigenvalues' rounding, so the shifted matrix is
/// positive definite), at most four solves from a fixed start, stopped when
/// |A u - lambda_0 u| <= 1e-11 max |lambda| (rounding is near 1e-16 sqrt(m) of it). Each solve shrinks the components beyond the lowest
/// eigenvalue by delta / (lambda_k - sigma); where lambda_0 is in a cluster the result lies in
/// the cluster's span, which is what the cutting planes need (any unit u gives a valid plane,
/// phi(c') <= u^T (sum c'_J Q_J) u). `None` where the shifted matrix is not positive definite
/// or the residual is not reached.
fn lowest_eigenvector(a: &Mat<f64>, values: &[f64]) -> Option<Vec<f64>> {
    use faer::linalg::solvers::Solve;
    let m = a.nrows();
    let scale = values[0].abs().max(values[m - 1].abs());
    if scale == 0.0 {
        return None;
    }
    let mut shifted = a.clone();
    for i in 0..m {
        shifted[(i, i)] -= values[0] - 1e-10 * scale;
    }
    let llt = shifted.llt(faer::Side::Lower).ok()?;
    let mut rng = SplitMix64::new(0x5EED);
    let mut u = Mat::from_fn(m, 1, |_, _| rng.normal());
    for _ in 0..4 {
        u = llt.solve(&u);
        let n = u.norm_l2();
        if !(n.is_finite() && n > 0.0) {
            return None;
        }
        u /= faer::Scale(n);
        let r = a * &u - faer::Scale(values[0]) * &u;
        if r.norm_l2() <= 1e-11 * scale {
            return Some(u.col(0).iter().copied().collect());
        }
    }
    None
}

/// max over |c| = 1 of lambda_min(sum c_J Q_J) (the maximum over the ball, when positive, lies on
/// the sphere by homogeneity), for forms of largest spectral radius `fscale`. One form: c = +-1.
/// Two: a scan of the circle refined by golden sections. More: projected supergradient ascent
/// from the best of many directions, or on a large zero-mode space the cutting planes, which are
/// returned for the dual certificate to reuse.
fn max_min_eigenvalue(
    forms: &[Mat<f64>],
    fscale: f64,
    opts: &SecondOrderOptions,
) -> Result<(Vec<f64>, f64, Option<Planes>)> {
    let k = forms.len();
    if k > 1 && forms[0].nrows() > LARGE_ZERO_MODE_SPACE {
        let p = planes(forms, opts.form_tol * fscale)?;
        return Ok((p.best.0.clone(), p.best.1, Some(p)));
    }
    let (c, v) = ascent(forms, opts)?;
    Ok((c, v, None))
}

/// [`max_min_eigenvalue`] on a small zero-mode space or for fewer than two forms.
fn ascent(forms: &[Mat<f64>], opts: &SecondOrderOptions) -> Result<(Vec<f64>, f64)> {
    let k = forms.len();
    if k == 1 {
        let (a, _) = lambda_min(forms, &[1.0])?;
        let (b, _) = lambda_min(forms, &[-1.0])?;
        return Ok(if a >= b { (vec![1.0], a) } else { (vec![-1.0], b) });
    }
    let eval = |c: &[f64]| lambda_min(forms, c).map(|r| r.0);
    if k == 2 {
        let n = 720;
        let mut best = (0.0, f64::NEG_INFINITY);
        for i in 0..n {
            let t = std::f64::consts::TAU * i as f64 / n as f64;
            let v = eval(&[t.cos(), t.sin()])?;
            if v > best.1 {
                best = (t, v);
            }
        }
        // Golden-section refinement on [t - h, t + h] (lambda_min is concave along the circle near
        // its maximum when positive; elsewhere this only sharpens the estimate).
        let h = std::f64::consts::TAU / n as f64;
        let (mut a, mut b) = (best.0 - h, best.0 + h);
        let g = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..60 {
            let (x1, x2) = (b - g * (b - a), a + g * (b - a));
            if eval(&[x1.cos(), x1.sin()])? > eval(&[x2.cos(), x2.sin()])? {
                b = x2;
            } else {
                a = x1;
            }
        }
        let t = 0.5 * (a + b);
        let v = eval(&[t.cos(), t.sin()])?;
        return Ok(if v >= best.1 {
            (vec![t.cos(), t.sin()], v)
        } else {
            (vec![best.0.cos(), best.0.sin()], best.1)
        });
    }
    let mut rng = SplitMix64::new(opts.seed);
    let mut best = (vec![0.0; k], f64::NEG_INFINITY);
    let mut starts: Vec<Vec<f64>> =
        (0..k).flat_map(|j| [1.0, -1.0].map(|s| unit(k, j, s))).collect();
    starts.extend((0..opts.starts).map(|_| normalize((0..k).map(|_| rng.normal()).collect())));
    let mut ranked: Vec<(f64, Vec<f64>)> =
        starts.into_iter().map(|c| (eval(&c).unwrap_or(f64::NEG_INFINITY), c)).collect();
    ranked.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (_, c0) in ranked.into_iter().take(8) {
        let mut c = c0;
        let mut step = 0.5;
        let (mut v, mut u) = lambda_min(forms, &c)?;
        for _ in 0..300 {
            // Supergradient of lambda_min: g_J = u^T Q_J u, projected on the sphere's tangent.
            let g: Vec<f64> = forms.iter().map(|f| quad(f, &u)).collect();
            let gc: f64 = g.iter().zip(&c).map(|(a, b)| a * b).sum();
            let t: Vec<f64> = g.iter().zip(&c).map(|(a, b)| a - gc * b).collect();
            let tn = t.iter().map(|x| x * x).sum::<f64>().sqrt();
            if tn < 1e-15 {
                break;
            }
            let trial = normalize(c.iter().zip(&t).map(|(a, b)| a + step * b / tn).collect());
            let (tv, tu) = lambda_min(forms, &trial)?;
            if tv > v {
                c = trial;
                v = tv;
                u = tu;
                step *= 1.2;
            } else {
                step *= 0.5;
                if step < 1e-12 {
                    break;
                }
            }
        }
        if v > best.1 {
            best = (c, v);
        }
    }
    Ok(best)
}

/// Above this many zero modes each eigendecomposition of a combination costs enough that the
/// circle scan and the ascent (hundreds of them) give way to the cutting-plane method.
const LARGE_ZERO_MODE_SPACE: usize = 48;

/// The cutting planes of [`planes`]: each probe's lowest eigenvector u_i (whose point
/// s_i = (u_i^T Q_J u_i)_J of the joint numerical range gives the plane), the best probe, the
/// weights alpha of the point of conv{s_i} nearest the origin, and the tolerance they ran to.
struct Planes {
    tol: f64,
    vectors: Vec<Vec<f64>>,
    best: (Vec<f64>, f64),
    alpha: Vec<f64>,
}

/// max over |c| <= 1 of phi(c) = lambda_min(sum c_J Q_J) by cutting planes (Kelley's method, the
/// dual of Wolfe's minimum-norm point): phi is concave, and each evaluation at c, with lowest
/// eigenvector u, gives the plane phi(c') <= c' . s with s_J = u^T Q_J u. Over the planes found,
/// max_{|c'| <= 1} min_i c' . s_i = |w| with w the point of conv{s_i} nearest the origin, reached
/// at c' = w / |w| (when w != 0), where phi is evaluated next. |w| bounds the maximum from above and
/// each phi(c) from below, so the loop stops when they meet, or when |w| <= `tol` (no combination
/// exceeds tol: the origin is in the convex hull of the joint numerical range, up to tol). Each
/// step is one eigendecomposition; a few dozen suffice where the scan needs hundreds.
fn planes(forms: &[Mat<f64>], tol: f64) -> Result<Planes> {
    let k = forms.len();
    let mut atoms: Vec<Vec<f64>> = Vec::new();
    let mut vectors: Vec<Vec<f64>> = Vec::new();
    let mut best = (unit(k, 0, 1.0), f64::NEG_INFINITY);
    let mut probe = |c: Vec<f64>, atoms: &mut Vec<Vec<f64>>, best: &mut (Vec<f64>, f64)| {
        let (v, u) = lambda_min(forms, &c)?;
        atoms.push(forms.iter().map(|f| quad(f, &u)).collect());
        vectors.push(u);
        if v > best.1 {
            *best = (c, v);
        }
        Ok::<f64, crate::error::RigidityError>(v)
    };
    for j in 0..k {
        for sgn in [1.0, -1.0] {
            probe(unit(k, j, sgn), &mut atoms, &mut best)?;
        }
    }
    let (mut w, mut alpha) = min_norm_point(&atoms);
    for _ in 0..120 {
        let wn = w.iter().map(|x| x * x).sum::<f64>().sqrt();
        if wn <= tol || best.1 >= wn * (1.0 - 1e-9) {
            break;
        }
        probe(w.iter().map(|x| x / wn).collect(), &mut atoms, &mut best)?;
        (w, alpha) = min_norm_point(&atoms);
    }
    Ok(Planes { tol, vectors, best, alpha })
}

/// Evidence that no combination of the forms is positive definite: a density matrix
/// X = sum_i alpha_i u_i u_i^T on the zero modes (alpha on the simplex, each u_i a unit vector)
/// with q_J = tr(Q_J X) small. For every unit c, lambda_min(sum c_J Q_J) <= tr((sum c_J Q_J) X)
/// = c . q <= |q|: no combination has its smallest eigenvalue above `bound` = |q| (the dual of
/// the semidefinite programme max lambda_min over the unit ball). X of rank 1 is u u^T with
/// every u^T Q_J u within the bound of zero: a common zero.
#[derive(Debug, Clone, PartialEq)]
pub struct DualCertificate {
    /// |q|, recomputed from X: an upper bound on lambda_min of every unit combination.
    pub bound: f64,
    /// The rank of X (eigenvalues above 1e-9 of its largest).
    pub rank: usize,
    /// X's leading eigenvector (zero-mode coordinates): the common zero when the rank is 1.
    pub leading: Vec<f64>,
}

/// The dual certificate from the cutting planes' minimum-norm point, run until |q| <= `tol` or
/// their budget ends (the bound is then what was reached): `found`, the planes of the maximum's
/// search, where they ran to the same tolerance (they are the same planes), else planes run now.
fn dual_certificate(
    forms: &[Mat<f64>],
    tol: f64,
    found: Option<Planes>,
) -> Result<DualCertificate> {
    let p = match found {
        Some(p) if p.tol == tol => p,
        _ => planes(forms, tol)?,
    };
    let m = forms[0].nrows();
    let x = Mat::from_fn(m, m, |i, j| {
        p.vectors.iter().zip(&p.alpha).map(|(u, a)| a * u[i] * u[j]).sum::<f64>()
    });
    // q from X itself, not from the planes' points, so that the bound is of the matrix reported.
    let q: Vec<f64> = forms
        .iter()
        .map(|f| {
            (0..m)
                .flat_map(|i| (0..m).map(move |j| (i, j)))
                .map(|(i, j)| f[(i, j)] * x[(j, i)])
                .sum()
        })
        .collect();
    let e = eigh(x.as_ref(), true, "the dual certificate")?;
    let top = e.values[m - 1];
    let rank = e.values.iter().filter(|v| **v > 1e-9 * top).count();
    let u = e.vectors.unwrap();
    Ok(DualCertificate {
        bound: q.iter().map(|v| v * v).sum::<f64>().sqrt(),
        rank,
        leading: (0..m).map(|i| u[(i, m - 1)]).collect(),
    })
}

/// The point of conv{atoms} nearest the origin and its weights: min |S a|^2 over the simplex, by
/// Frank-Wolfe with away steps (exact line searches), run to a duality gap of 1e-15 of the
/// largest |atom|^2.
fn min_norm_point(atoms: &[Vec<f64>]) -> (Vec<f64>, Vec<f64>) {
    let n = atoms.len();
    let k = atoms[0].len();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let scale = atoms.iter().map(|a| dot(a, a)).fold(0.0f64, f64::max).max(f64::MIN_POSITIVE);
    let mut alpha = vec![0.0; n];
    let first = (0..n)
        .min_by(|&i, &j| dot(&atoms[i], &atoms[i]).total_cmp(&dot(&atoms[j], &atoms[j])))
        .unwrap_or(0);
    alpha[first] = 1.0;
    let mut w = atoms[first].clone();
    for _ in 0..20_000 {
        let scores: Vec<f64> = atoms.iter().map(|a| dot(a, &w)).collect();
        let toward = (0..n).min_by(|&i, &j| scores[i].total_cmp(&scores[j])).unwrap_or(0);
        let away = (0..n)
            .filter(|&i| alpha[i] > 0.0)
            .max_by(|&i, &j| scores[i].total_cmp(&scores[j]))
            .unwrap_or(toward);
        let ww = dot(&w, &w);
        let gap_fw = ww - scores[toward];
        let gap_away = scores[away] - ww;
        if gap_fw.max(gap_away) <= 1e-15 * scale {
            break;
        }
        // Direction d in weight space; in point space w + t e with e = atom - w or w - atom.
        let (e, tmax, idx, fw): (Vec<f64>, f64, usize, bool) = if gap_fw >= gap_away {
            ((0..k).map(|i| atoms[toward][i] - w[i]).collect(), 1.0, toward, true)
        } else {
            let a = alpha[away];
            (
                (0..k).map(|i| w[i] - atoms[away][i]).collect(),
                if a < 1.0 { a / (1.0 - a) } else { f64::INFINITY },
                away,
                false,
            )
        };
        let ee = dot(&e, &e);
        if ee <= 0.0 {
            break;
        }
        let t = (-dot(&w, &e) / ee).clamp(0.0, tmax);
        if t <= 0.0 {
            break;
        }
        for i in 0..k {
            w[i] += t * e[i];
        }
        if fw {
            for a in alpha.iter_mut() {
                *a *= 1.0 - t;
            }
            alpha[idx] += t;
        } else {
            for a in alpha.iter_mut() {
                *a *= 1.0 + t;
            }
            alpha[idx] -= t;
            if alpha[idx] < 1e-15 {
                alpha[idx] = 0.0;
            }
        }
    }
    (w, alpha)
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

/// Search for a unit z with z^T Q_J z = 0 for all J: Levenberg-Marquardt on the residuals
/// r_J = z^T Q_J z in the tangent space of the sphere, from the eigenvectors of the forms and
/// seeded random starts. Returns the point of smallest residual and the number of starts run.
fn common_zero(
    forms: &[Mat<f64>],
    tol: f64,
    opts: &SecondOrderOptions,
) -> (Option<Vec<f64>>, usize) {
    let m = forms[0].nrows();
    let norm2 = |r: &[f64]| r.iter().map(|x| x * x).sum::<f64>();
    let mut rng = SplitMix64::new(opts.seed ^ 0xC0FFEE);
    let mut starts: Vec<Vec<f64>> = Vec::new();
    for f in forms {
        if let Ok(z) = null_direction(f, tol) {
            starts.push(z);
        }
    }
    // Each start costs hundreds of O(k m^2) iterations: fewer random starts on a large space.
    let random = if m > LARGE_ZERO_MODE_SPACE { opts.starts.min(8) } else { opts.starts };
    starts.extend((0..random).map(|_| normalize((0..m).map(|_| rng.normal()).collect())));
    let mut best: Option<(f64, Vec<f64>)> = None;
    let mut run = 0;
    for z0 in starts {
        run += 1;
        let (z, r) = levenberg_marquardt(forms, z0, tol);
        let n = norm2(&r).sqrt();
        if best.as_ref().is_none_or(|b| n < b.0) {
            best = Some((n, z));
        }
        if n <= 1e-8 * tol {
            break;
        }
    }
    (best.map(|b| b.1), run)
}

/// One start of [`common_zero`]'s search: the point reached from `z` and its residuals. Each
/// step needs the products Q_J z, which give both the residuals z^T Q_J z and the tangent
/// Jacobian (rows 2 Q_J z projected orthogonal to z); an accepted trial's products are the next
/// step's.
fn levenberg_marquardt(forms: &[Mat<f64>], mut z: Vec<f64>, tol: f64) -> (Vec<f64>, Vec<f64>) {
    let (m, k) = (z.len(), forms.len());
    let products = |z: &[f64]| -> Vec<Vec<f64>> { forms.iter().map(|f| apply(f, z)).collect() };
    let residuals =
        |z: &[f64], q: &[Vec<f64>]| -> Vec<f64> { q.iter().map(|g| dot(z, g)).collect() };
    let norm2 = |r: &[f64]| r.iter().map(|x| x * x).sum::<f64>();
    let mut q = products(&z);
    let mut r = residuals(&z, &q);
    let mut mu = 1e-3;
    // Near a degenerate common zero (where the Jacobian vanishes, as for semi-definite forms)
    // the iteration converges linearly, so run well past the acceptance tolerance.
    for _ in 0..500 {
        if norm2(&r).sqrt() <= 1e-8 * tol {
            break;
        }
        let jrows: Vec<Vec<f64>> = q
            .iter()
            .map(|qz| {
                let gz = 2.0 * dot(qz, &z);
                qz.iter().zip(&z).map(|(a, b)| 2.0 * a - gz * b).collect()
            })
            .collect();
        // Minimum-norm step: dz = -J^T (J J^T + mu I)^{-1} r.
        let jjt =
            Mat::from_fn(k, k, |a, b| dot(&jrows[a], &jrows[b]) + if a == b { mu } else { 0.0 });
        let Some(y) = solve_spd(&jjt, &r) else { break };
        let dz: Vec<f64> =
            (0..m).map(|i| -(0..k).map(|a| jrows[a][i] * y[a]).sum::<f64>()).collect();
        let trial = normalize(z.iter().zip(&dz).map(|(a, b)| a + b).collect());
        let qt = products(&trial);
        let rt = residuals(&trial, &qt);
        if norm2(&rt) < norm2(&r) {
            (z, q, r) = (trial, qt, rt);
            mu = (mu * 0.3).max(1e-15);
        } else {
            mu *= 10.0;
            if mu > 1e12 {
                break;
            }
        }
    }
    (z, r)
}

/// Solve A y = b for a small symmetric positive definite A by faer's dense Cholesky; `None`
/// where A is not positive definite.
fn solve_spd(a: &Mat<f64>, b: &[f64]) -> Option<Vec<f64>> {
    use faer::linalg::solvers::Solve;
    let llt = a.as_ref().llt(faer::Side::Lower).ok()?;
    let y = llt.solve(Mat::from_fn(b.len(), 1, |i, _| b[i]));
    Some((0..b.len()).map(|i| y[(i, 0)]).collect())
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_iteration_finds_the_lowest_eigenspace() {
        // A = O diag(d) O^T on 80 modes, O a product of three reflections, the lowest eigenvalue
        // -2 simple, then of multiplicity 3, with the next at -1.9: u is a unit vector of the
        // lowest eigenspace (its projection on the first columns of O has length 1).
        let m = 80;
        let mut rng = SplitMix64::new(3);
        let mut o = Mat::<f64>::identity(m, m);
        for _ in 0..3 {
            let v: Vec<f64> = normalize((0..m).map(|_| rng.normal()).collect());
            o = Mat::from_fn(m, m, |i, j| {
                o[(i, j)] - 2.0 * v[i] * (0..m).map(|k| v[k] * o[(k, j)]).sum::<f64>()
            });
        }
        for multiplicity in [1, 3] {
            let d: Vec<f64> = (0..m)
                .map(|i| if i < multiplicity { -2.0 } else { -1.9 + 0.08 * i as f64 })
                .collect();
            let a = Mat::from_fn(m, m, |i, j| (0..m).map(|k| o[(i, k)] * d[k] * o[(j, k)]).sum());
            let values = eigh(a.as_ref(), false, "test").unwrap().values;
            assert!((values[0] + 2.0).abs() < 1e-13);
            let u = lowest_eigenvector(&a, &values).expect("converged");
            assert!((dot(&u, &u) - 1.0).abs() < 1e-13);
            let inside: f64 = (0..multiplicity)
                .map(|k| (0..m).map(|i| o[(i, k)] * u[i]).sum::<f64>().powi(2))
                .sum();
            assert!((inside - 1.0).abs() < 1e-12, "multiplicity {multiplicity}: {inside}");
            let au = apply(&a, &u);
            let r = au.iter().zip(&u).map(|(x, y)| (x + 2.0 * y).powi(2)).sum::<f64>().sqrt();
            assert!(r <= 1e-11 * values[m - 1], "multiplicity {multiplicity}: residual {r:e}");
        }
    }
}
