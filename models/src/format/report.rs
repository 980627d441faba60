//! The analysis report: `rigidity-report/1` JSON (docs/FORMAT.md) and a readable summary.

use serde_json::{json, Value};

use rigidity_core::analysis::classify::EnergeticRigidity;
use rigidity_core::analysis::modes::ZeroCount;
use rigidity_core::analysis::{Analysis, AnalysisOptions};

use crate::format::config::Kind;

/// A finite number as JSON, anything else as null.
fn num(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

fn opt(x: Option<f64>) -> Value {
    x.map(num).unwrap_or(Value::Null)
}

fn gap(z: &ZeroCount) -> Value {
    json!({
        "count": z.count,
        "largest_zero": opt(z.largest_zero),
        "smallest_nonzero": opt(z.smallest_nonzero),
        "gap": opt(z.gap),
        "gap_infinite": z.gap.is_some_and(|g| g.is_infinite()),
        "clear": z.clear,
    })
}

/// Warnings a reader should see: counts without a clear gap, a broken identity, forces.
pub fn flags(a: &Analysis) -> Vec<String> {
    let mut out = Vec::new();
    for (name, z) in [
        ("N0 (R^T R)", &a.modes.rigidity),
        ("N_s (R R^T)", &a.modes.self_stress),
        ("Hessian", &a.hessian.zeros),
        ("Gram", &a.gram.zeros),
        ("prestress", &a.prestress.zeros),
    ] {
        if !z.clear {
            out.push(format!(
                "{name} zero count {} has no clear gap: largest zero {:.3e}, smallest nonzero {:.3e}",
                z.count,
                z.largest_zero.unwrap_or(0.0),
                z.smallest_nonzero.unwrap_or(0.0)
            ));
        }
    }
    if !a.modes.maxwell_calladine {
        out.push(format!(
            "Maxwell-Calladine does not hold: N_dof - M = {} but N0 - N_s = {}",
            a.modes.n_dof as i64 - a.modes.n_constraints as i64,
            a.modes.rigidity.count as i64 - a.modes.self_stress.count as i64
        ));
    }
    if a.modes.trivial_residual > 1e-8 {
        out.push(format!(
            "the model's trivial motions are not zero modes of R (|R t| = {:.3e})",
            a.modes.trivial_residual
        ));
    }
    if a.max_force > 1e-8 {
        out.push(format!("not at force balance: max force {:.3e}", a.max_force));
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
    Some(
        a.assembly
            .residuals
            .iter()
            .enumerate()
            .filter(|(_, f)| f.abs() > cut)
            .map(|(r, _)| r)
            .collect(),
    )
}

/// The `rigidity-report/1` object.
/// `rattlers`: disks left out of the analysed system (empty for other kinds).
pub fn report_json(kind: Kind, a: &Analysis, opts: &AnalysisOptions, rattlers: &[usize]) -> Value {
    let so = &a.second_order;
    let d = &so.decision;
    let lowest: Vec<Value> = a.hessian.nonzero().into_iter().take(opts.lowest).map(num).collect();
    let rigidity = match &a.energetic_rigidity {
        EnergeticRigidity::Quadratic => json!({ "order": "quadratic" }),
        EnergeticRigidity::Quartic { exponent, modes } => {
            json!({ "order": "quartic", "exponent": num(*exponent), "modes_probed": modes })
        }
        EnergeticRigidity::NotEstablished { reason } => {
            json!({ "order": "not-established", "reason": reason })
        }
    };
    json!({
        "format": "rigidity-report/1",
        "method": "dense",
        "kind": kind.as_str(),
        "n_dof": a.modes.n_dof,
        "n_constraints": a.modes.n_constraints,
        "rattlers": rattlers,
        "energy": num(a.energy),
        "max_force": num(a.max_force),
        "max_residual": num(a.max_residual),
        "zero_modes": {
            "rigidity": a.modes.rigidity.count,
            "self_stresses": a.modes.self_stress.count,
            "trivial": a.modes.trivial,
            "hessian": a.hessian.zeros.count,
            "gram": a.gram.zeros.count,
            "prestress": a.prestress.zeros.count,
            "prestress_relative": a.prestress.zeros_relative(opts.zero_tol, opts.clear_gap).count,
            "nontrivial": a.modes.nontrivial.ncols(),
        },
        "maxwell_calladine": {
            "holds": a.modes.maxwell_calladine,
            "n_dof_minus_m": a.modes.n_dof as i64 - a.modes.n_constraints as i64,
            "n0_minus_ns": a.modes.rigidity.count as i64 - a.modes.self_stress.count as i64,
        },
        "tolerances": {
            "zero": opts.zero_tol,
            "clear_gap_ratio": opts.clear_gap,
            "unstressed": opts.unstressed_tol,
            "vanishing_prestress": opts.vanishing_prestress,
            "second_order_form": opts.second_order.form_tol,
            "rigidity": gap(&a.modes.rigidity),
            "self_stresses": gap(&a.modes.self_stress),
            "hessian": gap(&a.hessian.zeros),
            "gram": gap(&a.gram.zeros),
            "prestress": gap(&a.prestress.zeros),
        },
        "shear_modulus": a.shear.map(|s| num(s.g)).unwrap_or(Value::Null),
        "shear_modulus_parts": a.shear.map(|s| json!({ "affine": num(s.affine), "relaxation": num(s.relaxation), "modes": s.modes })).unwrap_or(Value::Null),
        "pressure": opt(a.pressure),
        "lowest_eigenvalues": {
            "hessian": lowest,
            "prestress_min": opt(a.prestress.values.first().copied()),
            "prestress_negative": a.prestress.negative,
        },
        "self_stress_positive": a.self_stress_positive,
        "second_order": {
            "verdict": d.verdict.as_str(),
            "exact": d.exact,
            "zero_modes": a.modes.nontrivial.ncols(),
            "self_stresses": a.modes.self_stress.count,
            "independent_forms": d.n_forms,
            "best_min_eigenvalue": opt(d.best_min_eigenvalue),
            "certificate": so.certificate.as_ref().map(|(s, l)| json!({
                "stress": s.iter().map(|x| num(*x)).collect::<Vec<_>>(),
                "min_eigenvalue": num(*l),
            })).unwrap_or(Value::Null),
            "witness": so.witness.as_ref().map(|(z, r)| json!({
                "mode": z.iter().map(|x| num(*x)).collect::<Vec<_>>(),
                "relative_residual": num(*r),
            })).unwrap_or(Value::Null),
            "note": d.note,
        },
        "energetic_case": a.case.as_str(),
        "energetic_case_inputs": {
            "max_residual": num(a.case_inputs.max_residual),
            "prestress_ratio": num(a.case_inputs.prestress_ratio),
            "prestress_min": num(a.case_inputs.prestress_min),
        },
        "prestress_inertia_on_zero_modes": {
            "positive": a.prestress_inertia.0,
            "zero": a.prestress_inertia.1,
            "negative": a.prestress_inertia.2,
        },
        "energetic_rigidity": rigidity,
        "stressed_floppy_constraints": stressed_floppy(a),
        "flags": flags(a),
    })
}

/// A readable summary.
/// `rattlers`: as for [`report_json`].
pub fn summary(kind: Kind, a: &Analysis, rattlers: &[usize]) -> String {
    let m = &a.modes;
    let mut s = String::new();
    let gapstr = |z: &ZeroCount| match z.gap {
        Some(g) if g.is_infinite() => "gap: exact zeros".to_string(),
        Some(g) => format!("gap {:.1e}{}", g, if z.clear { "" } else { ", NOT CLEAR" }),
        None => "no gap needed".to_string(),
    };
    s += &format!("{} with {} dofs and {} constraints\n", kind.as_str(), m.n_dof, m.n_constraints);
    if !rattlers.is_empty() {
        s += &format!("{} rattlers removed (disks {:?})\n", rattlers.len(), rattlers);
    }
    s += &format!(
        "energy {:.6e}, max force {:.3e}, max |f| {:.3e}\n",
        a.energy, a.max_force, a.max_residual
    );
    s += &format!(
        "linear zero modes N0 = {} ({}), trivial {}, nontrivial {}\n",
        m.rigidity.count,
        gapstr(&m.rigidity),
        m.trivial,
        m.nontrivial.ncols()
    );
    s += &format!(
        "states of self stress N_s = {} ({})\n",
        m.self_stress.count,
        gapstr(&m.self_stress)
    );
    s += &format!(
        "Maxwell-Calladine: N_dof - M = {}, N0 - N_s = {} ({})\n",
        m.n_dof as i64 - m.n_constraints as i64,
        m.rigidity.count as i64 - m.self_stress.count as i64,
        if m.maxwell_calladine { "holds" } else { "FAILS" }
    );
    s += &format!(
        "zero eigenvalues: Hessian {}, Gram {}, prestress {} ({} below 1e-10 of its largest |eigenvalue| {:.2e}); prestress negative eigenvalues {}\n",
        a.hessian.zeros.count,
        a.gram.zeros.count,
        a.prestress.zeros.count,
        a.prestress.zeros_relative(1e-10, 1e3).count,
        a.prestress.scale(),
        a.prestress.negative
    );
    if let Some(g) = a.shear {
        s += &format!(
            "shear modulus G = {:.6e} (affine {:.6e}, relaxation {:.6e})\n",
            g.g, g.affine, g.relaxation
        );
    }
    if let Some(p) = a.pressure {
        s += &format!("pressure p = {p:.6e}\n");
    }
    let d = &a.second_order.decision;
    s += &format!(
        "second order: {} ({}) - {}\n",
        d.verdict.as_str(),
        if d.exact { "exact" } else { "numerical" },
        d.note
    );
    if let Some((_, l)) = &a.second_order.certificate {
        s += &format!("  certificate: a self-stress combination with smallest eigenvalue {l:.3e} on the zero modes\n");
    }
    if let Some((_, r)) = &a.second_order.witness {
        s += &format!("  witness: a nontrivial linear zero mode with relative residual {r:.1e}\n");
    }
    if let Some(p) = a.self_stress_positive {
        s += &format!("the self stress {} one sign\n", if p { "has" } else { "does not have" });
    }
    s += &format!(
        "energetic case {}; P on the nontrivial zero modes: {} positive, {} zero, {} negative\n",
        a.case.as_str(),
        a.prestress_inertia.0,
        a.prestress_inertia.1,
        a.prestress_inertia.2
    );
    s += &match &a.energetic_rigidity {
        EnergeticRigidity::Quadratic => "energetically rigid at quadratic order\n".to_string(),
        EnergeticRigidity::Quartic { exponent, .. } => {
            format!("energetically rigid at quartic order (fitted exponent {exponent:.3})\n")
        }
        EnergeticRigidity::NotEstablished { reason } => {
            format!("energetic rigidity not established: {reason}\n")
        }
    };
    for f in flags(a) {
        s += &format!("warning: {f}\n");
    }
    s
}

/// The `rigidity-report/1` JSON of a sparse analysis. What the sparse path does not compute is
/// `null`: the zero counts of P (and of H when every one of its lowest eigenvalues is zero), the
/// certificate, and the witness unless it came from the Hessian's zero eigenvectors. `method` is `"sparse"`; N0 is M - N_s subtracted from N_dof (rank R from the left null
/// space), so `maxwell_calladine.counted` is false.
pub fn sparse_report_json(
    kind: Kind,
    s: &rigidity_core::analysis::sparse::SparseAnalysis,
    opts: &rigidity_core::analysis::sparse::SparseAnalysisOptions,
    rattlers: &[usize],
) -> Value {
    let tol = opts.zero_tol;
    let h_known = s.hessian.values.iter().any(|v| v.abs() >= tol);
    let lowest: Vec<Value> =
        s.hessian.values.iter().filter(|v| v.abs() >= tol).map(|v| num(*v)).collect();
    let p_min = s.prestress.values.first().copied();
    json!({
        "format": "rigidity-report/1",
        "method": "sparse",
        "kind": kind.as_str(),
        "n_dof": s.n_dof,
        "n_constraints": s.n_constraints,
        "rattlers": rattlers,
        "energy": num(s.energy),
        "max_force": num(s.max_force),
        "max_residual": num(s.max_residual),
        "zero_modes": {
            "rigidity": s.n0,
            "self_stresses": s.self_stress.count,
            "trivial": s.trivial,
            "hessian": if h_known { json!(s.hessian_zeros) } else { Value::Null },
            "gram": s.n0,
            "prestress": Value::Null,
            "nontrivial": s.n0.saturating_sub(s.trivial),
        },
        "maxwell_calladine": {
            "holds": true,
            "counted": false,
            "n_dof_minus_m": s.n_dof as i64 - s.n_constraints as i64,
        },
        "tolerances": {
            "zero": tol,
            "clear_gap_ratio": opts.clear_gap,
            "unstressed": opts.unstressed_tol,
            "eigensolver_residual": opts.partial.tolerance,
            "eigensolver": opts.partial.method.as_str(),
            "self_stresses": gap(&s.self_stress),
        },
        "shear_modulus": s.shear.map(|g| num(g.g)).unwrap_or(Value::Null),
        "shear_modulus_parts": s.shear.map(|g| json!({ "affine": num(g.affine), "relaxation": num(g.relaxation), "regularised": s.shear_regularised })).unwrap_or(Value::Null),
        "pressure": opt(s.pressure),
        "lowest_eigenvalues": {
            "hessian": lowest,
            "hessian_all": s.hessian.values.iter().map(|v| num(*v)).collect::<Vec<_>>(),
            "hessian_residuals": s.hessian.residuals.iter().map(|v| num(*v)).collect::<Vec<_>>(),
            "prestress": s.prestress.values.iter().map(|v| num(*v)).collect::<Vec<_>>(),
            "prestress_min": opt(p_min),
            "prestress_below_shift": s.prestress.inertia.map(|i| json!({ "shift": num(i.shift), "count": i.below })).unwrap_or(Value::Null),
        },
        "self_stress_positive": Value::Null,
        "second_order": {
            "verdict": s.verdict.as_str(),
            "exact": s.exact,
            "zero_modes": s.n0.saturating_sub(s.trivial),
            "self_stresses": s.self_stress.count,
            "certificate": Value::Null,
            "witness": s.witness.as_ref().map(|(z, r)| json!({
                "mode": z.iter().map(|x| num(*x)).collect::<Vec<_>>(),
                "relative_residual": num(*r),
            })).unwrap_or(Value::Null),
            "note": s.note,
        },
        "energetic_case": s.case.as_str(),
    })
}

/// A readable summary of a sparse analysis.
pub fn sparse_summary(
    kind: Kind,
    s: &rigidity_core::analysis::sparse::SparseAnalysis,
    rattlers: &[usize],
) -> String {
    let mut out = String::new();
    out += &format!(
        "{} with {} dofs and {} constraints (sparse analysis)\n",
        kind.as_str(),
        s.n_dof,
        s.n_constraints
    );
    if !rattlers.is_empty() {
        out += &format!("{} rattlers removed\n", rattlers.len());
    }
    out += &format!(
        "energy {:.6e}, max force {:.3e}, max |f| {:.3e}\n",
        s.energy, s.max_force, s.max_residual
    );
    let gap = match s.self_stress.gap {
        Some(g) if g.is_infinite() => "gap: exact zeros".to_string(),
        Some(g) => format!("gap {:.1e}{}", g, if s.self_stress.clear { "" } else { ", NOT CLEAR" }),
        None => "no gap needed".to_string(),
    };
    out += &format!(
        "states of self stress N_s = {} ({gap}); N0 = N_dof - M + N_s = {}, trivial {}\n",
        s.self_stress.count, s.n0, s.trivial
    );
    let fmt = |v: &[f64]| v.iter().map(|x| format!("{x:.3e}")).collect::<Vec<_>>().join(" ");
    let solver = |p: &rigidity_core::linalg::partial::PartialSpectrum| {
        format!(
            "{} blocks, {} solves, largest residual {:.1e}{}",
            p.iterations,
            p.solves,
            p.residuals.iter().fold(0.0f64, |a, r| a.max(*r)),
            if p.converged { "" } else { ", NOT CONVERGED" }
        )
    };
    out += &format!(
        "lowest {} Hessian eigenvalues ({}): {}\n",
        s.hessian.values.len(),
        solver(&s.hessian),
        fmt(&s.hessian.values)
    );
    out += &format!(
        "lowest {} prestress eigenvalues ({}): {}\n",
        s.prestress.values.len(),
        solver(&s.prestress),
        fmt(&s.prestress.values)
    );
    if let Some(i) = s.prestress.inertia {
        let second = if i.below < s.prestress.values.len() {
            "; the lowest above it by shift-invert from there"
        } else {
            ""
        };
        out += &format!("prestress eigenvalues below {:.3e}: {} (the inertia of an LDL^T factorisation{second})\n", i.shift, i.below);
    }
    if let Some(g) = s.shear {
        out += &format!(
            "shear modulus G = {:.6e} (affine {:.6e}, relaxation {:.6e}{})\n",
            g.g,
            g.affine,
            g.relaxation,
            if s.shear_regularised { ", floppy H regularised" } else { "" }
        );
    }
    if let Some(p) = s.pressure {
        out += &format!("pressure p = {p:.6e}\n");
    }
    out += &format!(
        "second order: {}{} - {}\n",
        s.verdict.as_str(),
        if s.exact { " (exact)" } else { "" },
        s.note
    );
    out += &format!("energetic case {}\n", s.case.as_str());
    let t = &s.timings;
    out += &format!(
        "seconds: assembly {:.2}, N_s {:.2}, Hessian {:.2}, prestress {:.2}, G {:.2}, scales {:.2}\n",
        t.assembly, t.self_stress, t.hessian, t.prestress, t.shear, t.scales
    );
    out
}
