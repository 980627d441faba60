//! Finite-difference checks of every derivative path.
//!
//! Central differences D(h) = (F(x + h) - F(x - h)) / 2h over a sweep of steps h_k = h_0 / 2^k,
//! Richardson-extrapolated, R_k = (4 D(h_{k+1}) - D(h_k)) / 3 (error O(h^4)); for every component
//! the estimate is the R_k that changed least from R_{k-1}, so each variable gets the step that
//! suits its own scale. h_0 = `step * max(1, |x|)`.
//!
//! Errors are normwise relative per object: for a constraint's gradient,
//! max_k |g_k - g~_k| / max(|g|_inf, |g~|_inf), and likewise for its Hessian, so an entry that is
//! zero by symmetry is not divided by itself. When both norms are below `absolute_floor`, the
//! absolute difference is reported instead (and [`FdWorst::absolute`] says so).
//!
//! Two checks: [`check_constraints`] compares each constraint's local gradient against differences
//! of its value and its local Hessian against differences of its gradient (cheap, any size);
//! [`check_energy`] compares the assembled dE/dx, dE/dp, H and the parameter blocks against
//! differences of the whole energy (cost O(N_dof M): small systems).

use super::System;
use crate::constraint::{LocalBuffers, Order};
use crate::error::{Result, RigidityError};

/// Settings of the finite-difference checker.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FdOptions {
    /// Largest step, relative to max(1, |x|).
    pub step: f64,
    /// Number of step halvings in the sweep.
    pub halvings: usize,
    /// Below this norm an object is compared in absolute terms.
    pub absolute_floor: f64,
    /// Check every `stride`-th constraint of each set (1: all).
    pub stride: usize,
}

impl Default for FdOptions {
    fn default() -> Self {
        Self { step: 1e-2, halvings: 8, absolute_floor: 1e-10, stride: 1 }
    }
}

/// Where the worst disagreement is.
#[derive(Debug, Clone, PartialEq)]
pub struct FdWorst {
    /// Normwise relative error (absolute when [`absolute`](Self::absolute)).
    pub error: f64,
    /// Whether the error is absolute (both norms below the floor).
    pub absolute: bool,
    /// The exact entry.
    pub exact: f64,
    /// Its finite-difference estimate.
    pub approx: f64,
    /// The object: `"spring[12] gradient"`, `"energy Hessian"`.
    pub object: String,
    /// Variables of the entry: one for a gradient, two for a Hessian (global indices).
    pub vars: Vec<usize>,
    /// Readable names of those variables.
    pub labels: Vec<String>,
}

impl std::fmt::Display for FdWorst {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} error {:.3e} in {} at ({}): exact {:.17e}, finite differences {:.17e}",
            if self.absolute { "absolute" } else { "relative" },
            self.error,
            self.object,
            self.labels.join(", "),
            self.exact,
            self.approx
        )
    }
}

/// The result of a check: the worst gradient and Hessian disagreements.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FdReport {
    /// Worst gradient entry, if any was checked.
    pub gradient: Option<FdWorst>,
    /// Worst Hessian entry, if any was checked.
    pub hessian: Option<FdWorst>,
    /// Number of objects (constraints, or 1 for the energy) checked.
    pub checked: usize,
}

impl FdReport {
    /// The largest error of either kind.
    pub fn worst_error(&self) -> f64 {
        let g = self.gradient.as_ref().map_or(0.0, |w| w.error);
        let h = self.hessian.as_ref().map_or(0.0, |w| w.error);
        g.max(h)
    }

    fn offer(slot: &mut Option<FdWorst>, w: FdWorst) {
        if slot.as_ref().is_none_or(|s| w.error > s.error) {
            *slot = Some(w);
        }
    }
}

impl std::fmt::Display for FdReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "{} objects checked", self.checked)?;
        if let Some(g) = &self.gradient {
            writeln!(f, "gradient: {g}")?;
        }
        if let Some(h) = &self.hessian {
            writeln!(f, "Hessian: {h}")?;
        }
        Ok(())
    }
}

/// d/dt of a vector function F at t = x, componentwise, by the Richardson step sweep.
pub fn derivative(
    mut f: impl FnMut(f64) -> Result<Vec<f64>>,
    x: f64,
    opts: &FdOptions,
) -> Result<Vec<f64>> {
    let h0 = opts.step * x.abs().max(1.0);
    let k_max = opts.halvings.max(2);
    let mut d = Vec::with_capacity(k_max + 1);
    for k in 0..=k_max {
        let h = h0 / f64::powi(2.0, k as i32);
        // Make x + h exactly representable so the step is what we divide by.
        let (xp, xm) = (x + h, x - h);
        let (fp, fm) = (f(xp)?, f(xm)?);
        d.push(fp.iter().zip(&fm).map(|(a, b)| (a - b) / (xp - xm)).collect::<Vec<_>>());
    }
    let n = d[0].len();
    let rich: Vec<Vec<f64>> =
        (0..k_max).map(|k| (0..n).map(|i| (4.0 * d[k + 1][i] - d[k][i]) / 3.0).collect()).collect();
    Ok((0..n)
        .map(|i| {
            let mut best = (f64::INFINITY, rich[0][i]);
            for k in 1..rich.len() {
                let change = (rich[k][i] - rich[k - 1][i]).abs();
                if change < best.0 {
                    best = (change, rich[k][i]);
                }
            }
            best.1
        })
        .collect())
}

/// Normwise comparison of `exact` and `approx`; returns (error, absolute?, worst index).
fn compare(exact: &[f64], approx: &[f64], floor: f64) -> (f64, bool, usize) {
    let norm = exact.iter().chain(approx).fold(0.0f64, |m, x| m.max(x.abs()));
    let (absolute, scale) = if norm < floor { (true, 1.0) } else { (false, norm) };
    let mut worst = (0.0, 0);
    for (i, (e, a)) in exact.iter().zip(approx).enumerate() {
        let err = (e - a).abs() / scale;
        if err > worst.0 || !err.is_finite() {
            worst = (if err.is_finite() { err } else { f64::INFINITY }, i);
        }
    }
    (worst.0, absolute, worst.1)
}

/// Check every constraint's local gradient and Hessian against finite differences of its value
/// and gradient, at the system's current configuration.
pub fn check_constraints(system: &System, opts: &FdOptions) -> Result<FdReport> {
    let mut report = FdReport::default();
    for (_, r) in check_sets(system, opts)? {
        report.checked += r.checked;
        if let Some(g) = r.gradient {
            FdReport::offer(&mut report.gradient, g);
        }
        if let Some(h) = r.hessian {
            FdReport::offer(&mut report.hessian, h);
        }
    }
    Ok(report)
}

/// [`check_constraints`] family by family: the name of each constraint set and its report.
pub fn check_sets(system: &System, opts: &FdOptions) -> Result<Vec<(String, FdReport)>> {
    let vars = system.variable_values()?;
    let mut reports = Vec::with_capacity(system.sets().len());
    let mut exact = LocalBuffers::default();
    let mut probe = LocalBuffers::default();
    for set in system.sets() {
        let mut report = FdReport::default();
        let name = set.name().to_string();
        let err = |a: usize, e: crate::error::LocalError| RigidityError::Singular {
            set: name.clone(),
            constraint: a,
            var: None,
            label: String::new(),
            reason: e.reason,
        };
        for a in (0..set.len()).step_by(opts.stride.max(1)) {
            let st = set.stencil(a);
            let n = st.len();
            let q: Vec<f64> = st.iter().map(|&v| vars[v]).collect();
            exact.evaluate(&**set, a, &q, Order::Hessian).map_err(|e| err(a, e))?;
            let mut fd_grad = vec![0.0; n];
            let mut fd_hess = vec![0.0; n * n];
            for k in 0..n {
                let d = derivative(
                    |t| {
                        let mut qq = q.clone();
                        qq[k] = t;
                        probe.evaluate(&**set, a, &qq, Order::Gradient).map_err(|e| err(a, e))?;
                        let mut out = Vec::with_capacity(n + 1);
                        out.push(probe.value);
                        out.extend_from_slice(&probe.gradient);
                        Ok(out)
                    },
                    q[k],
                    opts,
                )?;
                fd_grad[k] = d[0];
                for l in 0..n {
                    fd_hess[l * n + k] = d[1 + l];
                }
            }
            let (e, absolute, i) = compare(&exact.gradient, &fd_grad, opts.absolute_floor);
            FdReport::offer(
                &mut report.gradient,
                FdWorst {
                    error: e,
                    absolute,
                    exact: exact.gradient.get(i).copied().unwrap_or(0.0),
                    approx: fd_grad.get(i).copied().unwrap_or(0.0),
                    object: format!("{name}[{a}] gradient"),
                    vars: vec![st.get(i).copied().unwrap_or(0)],
                    labels: vec![st.get(i).map(|&v| system.label(v)).unwrap_or_default()],
                },
            );
            let (e, absolute, i) = compare(&exact.hessian, &fd_hess, opts.absolute_floor);
            let (k, l) = (i / n.max(1), i % n.max(1));
            FdReport::offer(
                &mut report.hessian,
                FdWorst {
                    error: e,
                    absolute,
                    exact: exact.hessian.get(i).copied().unwrap_or(0.0),
                    approx: fd_hess.get(i).copied().unwrap_or(0.0),
                    object: format!("{name}[{a}] Hessian"),
                    vars: [k, l].iter().filter_map(|&s| st.get(s).copied()).collect(),
                    labels: [k, l]
                        .iter()
                        .filter_map(|&s| st.get(s).map(|&v| system.label(v)))
                        .collect(),
                },
            );
            report.checked += 1;
        }
        reports.push((name, report));
    }
    Ok(reports)
}

/// Check the assembled gradient (dofs and parameters), Hessian and parameter blocks against finite
/// differences of the energy and its gradient. Leaves the system as it found it.
pub fn check_energy(system: &mut System, opts: &FdOptions) -> Result<FdReport> {
    let asm = system.assemble()?;
    let n = system.n_dof();
    let np = system.parameters().len();
    let pb = &asm.parameters;
    // Exact: gradient over (dofs, params); Hessian columns over the same.
    let mut exact_grad = asm.gradient.clone();
    exact_grad.extend_from_slice(&pb.de_dp);
    let h = asm.hessian.to_dense();
    let column = |c: usize| -> Vec<f64> {
        if c < n {
            let mut col: Vec<f64> = (0..n).map(|i| h[(i, c)]).collect();
            col.extend((0..np).map(|p| pb.d2e_dp_dx[p][c]));
            col
        } else {
            let p = c - n;
            let mut col = pb.d2e_dp_dx[p].clone();
            col.extend((0..np).map(|q| pb.second(q, p)));
            col
        }
    };
    let global_var =
        |c: usize, sys: &System| if c < n { sys.var_of_dof(c) } else { sys.n_coords() + (c - n) };

    let x0 = system.dofs();
    let p0: Vec<f64> = system.parameters().iter().map(|p| p.value).collect();
    let mut fd_grad = vec![0.0; n + np];
    let mut fd_hess = vec![0.0; (n + np) * (n + np)];
    let mut result = Ok(());
    for c in 0..n + np {
        let start = if c < n { x0[c] } else { p0[c - n] };
        let d = derivative(
            |t| {
                if c < n {
                    let mut x = x0.clone();
                    x[c] = t;
                    system.set_dofs(&x)?;
                } else {
                    system.set_parameter(c - n, t);
                }
                let ev = system.evaluate(Order::Gradient)?;
                let mut out = vec![ev.energy()];
                out.extend(ev.energy_gradient());
                out.extend(ev.parameter_gradient());
                Ok(out)
            },
            start,
            opts,
        );
        system.set_dofs(&x0)?;
        for (k, &v) in p0.iter().enumerate() {
            system.set_parameter(k, v);
        }
        match d {
            Ok(d) => {
                fd_grad[c] = d[0];
                for r in 0..n + np {
                    fd_hess[r * (n + np) + c] = d[1 + r];
                }
            }
            Err(e) => {
                result = Err(e);
                break;
            }
        }
    }
    result?;
    let mut report = FdReport { checked: 1, ..Default::default() };
    let (e, absolute, i) = compare(&exact_grad, &fd_grad, opts.absolute_floor);
    let gv = global_var(i, system);
    report.gradient = Some(FdWorst {
        error: e,
        absolute,
        exact: exact_grad[i],
        approx: fd_grad[i],
        object: "energy gradient".into(),
        vars: vec![gv],
        labels: vec![system.label(gv)],
    });
    let mut exact_h = vec![0.0; (n + np) * (n + np)];
    for c in 0..n + np {
        for (r, v) in column(c).into_iter().enumerate() {
            exact_h[r * (n + np) + c] = v;
        }
    }
    let (e, absolute, i) = compare(&exact_h, &fd_hess, opts.absolute_floor);
    let (r, c) = (i / (n + np), i % (n + np));
    let (vr, vc) = (global_var(r, system), global_var(c, system));
    report.hessian = Some(FdWorst {
        error: e,
        absolute,
        exact: exact_h[i],
        approx: fd_hess[i],
        object: "energy Hessian".into(),
        vars: vec![vr, vc],
        labels: vec![system.label(vr), system.label(vc)],
    });
    Ok(report)
}
