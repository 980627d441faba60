//! The reproduction's figures: G against the control parameter, densities of states in each
//! phase and across the transition, and the networks coloured by tension; each figure as SVG and
//! PNG with the CSV behind it.

use std::path::Path;

use plotters::style::RGBColor;
use serde_json::Value;

use rigidity_core::analysis::spectrum::density_of_states;

use super::observe::{mean_std, Obs};
use super::Transition;
use crate::error::ModelError;
use crate::study::plot::{save, write_csv, Network, Networks, Panel, Panels, Segment, Series};

pub(super) const BLACK: RGBColor = RGBColor(0, 0, 0);
pub(super) const YELLOW: RGBColor = RGBColor(214, 160, 0);
pub(super) const RED: RGBColor = RGBColor(200, 30, 30);
pub(super) const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// DOS curves (Appendix C: zero modes removed, 150 equiprobable bins, window 3) of pooled spectra;
/// the prestress's negative eigenvalues as |lambda| on a dotted curve, normalised together.
pub(super) fn dos_series(
    pool: &[&Obs<'_>],
    key: &str,
    label: &str,
    color: RGBColor,
    dashed: bool,
    zero: f64,
) -> Vec<Series> {
    let all: Vec<f64> =
        pool.iter().flat_map(|o| o.spectrum(key)).filter(|x| x.abs() > zero).collect();
    let pos: Vec<f64> = all.iter().copied().filter(|x| *x > 0.0).collect();
    let neg: Vec<f64> = all.iter().filter(|x| **x < 0.0).map(|x| -x).collect();
    let n = all.len().max(1) as f64;
    let mut out = Vec::new();
    for (vals, suffix, dash) in [(pos, "", dashed), (neg, " (negative, |λ|)", true)] {
        if vals.len() < 2 {
            continue;
        }
        let d = density_of_states(&vals, 150, 3, vals.len() as f64 / n);
        let mut s = Series::line(
            format!("{label}{suffix}"),
            d.centers.iter().copied().zip(d.density.iter().copied()).collect(),
            color,
        );
        s.dashed = dash;
        if !suffix.is_empty() {
            s.color = RGBColor(color.0 / 2 + 100, color.1 / 2, color.2 / 2 + 100);
        }
        out.push(s);
    }
    out
}

pub(super) fn dos_csv(path: &Path, series: &[Series]) -> Result<(), ModelError> {
    let mut rows = Vec::new();
    for (k, s) in series.iter().enumerate() {
        for &(x, y) in &s.points {
            rows.push(vec![k as f64, x, y]);
        }
    }
    let legend: Vec<String> = series
        .iter()
        .enumerate()
        .map(|(k, s)| format!("{k}={}", s.label.replace(',', ";")))
        .collect();
    let header = format!("series ({}),eigenvalue,density", legend.join(" "));
    write_csv(path, &[&header], &rows)
}

/// Segments of a sample's network coloured by tension: springs by f_a, vertex-model edges by the
/// line tension sum over the two cells of 2 k_p (P - p0) = c f (c = sqrt(2 k_p)).
pub(super) fn network(o: &Obs<'_>, title: String) -> Option<Network> {
    let cfg =
        crate::format::config::Configuration::parse(&o.v["configuration"].to_string()).ok()?;
    let b = cfg.periodic_box?;
    let res: Vec<f64> = o.v["residuals"].as_array()?.iter().filter_map(Value::as_f64).collect();
    let p = &cfg.positions;
    let at = |v: usize, s: [i32; 2]| {
        [
            p[2 * v] + s[0] as f64 * b.lx + s[1] as f64 * b.gamma * b.ly,
            p[2 * v + 1] + s[1] as f64 * b.ly,
        ]
    };
    let mut segments = Vec::new();
    if !cfg.edges.is_empty() {
        for (e, t) in cfg.edges.iter().zip(&res) {
            segments.push(Segment { a: at(e.i, [0, 0]), b: at(e.j, e.shift), tension: *t });
        }
    } else {
        let n = cfg.cells.len();
        let offset = if res.len() == 2 * n { n } else { 0 };
        let c = (2.0 * cfg.param("k_p").ok()?).sqrt();
        let mut edges: std::collections::BTreeMap<(usize, usize, [i32; 2]), (Segment, f64)> =
            Default::default();
        for (ci, cell) in cfg.cells.iter().enumerate() {
            let t = c * res.get(offset + ci).copied()?;
            for k in 0..cell.len() {
                let (u, v) = (cell[k], cell[(k + 1) % cell.len()]);
                let d = [v.shift[0] - u.shift[0], v.shift[1] - u.shift[1]];
                let key = if u.v < v.v { (u.v, v.v, d) } else { (v.v, u.v, [-d[0], -d[1]]) };
                let seg = Segment { a: at(u.v, u.shift), b: at(v.v, v.shift), tension: 0.0 };
                edges.entry(key).or_insert((seg, 0.0)).1 += t;
            }
        }
        segments = edges
            .into_values()
            .map(|(mut s, t)| {
                s.tension = t;
                s
            })
            .collect();
    }
    Some(Network { title, size: [b.lx, b.ly], segments })
}

/// G against the control parameter (mean and s.d. over seeds) with the paper's critical point
/// and the measured one, `measured`.
pub(super) fn shear_modulus(
    figs: &Path,
    t: &Transition,
    obs: &[Obs<'_>],
    cells: usize,
    measured: f64,
) -> Result<(), ModelError> {
    let Transition { name, param, paper, stem, reference, .. } = *t;
    let m = measured;
    let mut values: Vec<f64> = obs.iter().map(|o| o.value).collect();
    values.sort_by(f64::total_cmp);
    values.dedup();
    let mut rows = Vec::new();
    let mut pts = Vec::new();
    let mut errs = Vec::new();
    for &x in &values {
        let gs: Vec<f64> = obs.iter().filter(|o| o.value == x).map(|o| o.g).collect();
        let (gm, gsd) = mean_std(&gs);
        rows.push(vec![x, gm, gsd, gs.len() as f64]);
        pts.push((x, gm));
        errs.push(gsd);
    }
    write_csv(&figs.join(format!("{stem}.csv")), &[param, "G_mean", "G_std", "samples"], &rows)?;
    let mut s = Series::line("G (mean over seeds, ± s.d.)", pts, PALETTE[0]);
    s.markers = true;
    s.errors = errs;
    let mut vlines = vec![(paper, format!("{reference} {param}* = {paper}"))];
    if m.is_finite() {
        vlines.push((m, format!("measured {param}* = {m:.3}")));
    }
    let panel = Panel {
        title: format!("{name}: shear modulus, N_cell = {cells}"),
        x_label: param.into(),
        y_label: "G".into(),
        log_x: false,
        log_y: false,
        series: vec![s],
        vlines,
    };
    save(&Panels(vec![panel]), &figs.join(stem))?;
    Ok(())
}

/// The densities of states: each model's rigid (smallest parameter) and floppy (largest) phases,
/// pooled over seeds; up to five values across the transition; the disks.
pub(super) fn densities_of_states(
    figs: &Path,
    study: &super::Study<'_>,
    disks_n: usize,
) -> Result<(), ModelError> {
    let (spring, vertex, ka0, disks) = (&study.spring, &study.vertex, &study.ka0, &study.disks);
    let zero = 1e-10;
    let dos_models: [(&str, &[Obs<'_>], &str, &str); 3] = [
        ("spring network", spring, "fig3_spring_dos", "fig4bcd_spring_dos_across_l0"),
        ("vertex model k_a = 1", vertex, "fig5_vertex_dos", "fig6bcd_vertex_dos_across_p0"),
        ("vertex model k_a = 0", ka0, "figA_vertex_ka0_dos", "figA_vertex_ka0_dos_across_p0"),
    ];
    for (name, obs, stem, across) in dos_models {
        let mut values: Vec<f64> = obs.iter().map(|o| o.value).collect();
        values.sort_by(f64::total_cmp);
        values.dedup();
        let (Some(&lo), Some(&hi)) = (values.first(), values.last()) else { continue };
        let param = obs.first().and_then(|o| o.v["parameter"].as_str()).unwrap_or("x");
        let mut panels = Vec::new();
        let mut all = Vec::new();
        for (phase, x) in [("rigid", lo), ("floppy", hi)] {
            let pool: Vec<&Obs<'_>> = obs.iter().filter(|o| o.value == x).collect();
            let mut series = dos_series(&pool, "hessian", "Hessian", BLACK, false, zero);
            series.extend(dos_series(&pool, "gram", "Gram", YELLOW, true, zero));
            series.extend(dos_series(&pool, "prestress", "prestress", RED, true, zero));
            all.extend(series.clone());
            panels.push(dos_panel(format!("{name}, {phase} ({param} = {x})"), series));
        }
        dos_csv(&figs.join(format!("{stem}.csv")), &all)?;
        save(&Panels(panels), &figs.join(stem))?;
        // Across the control parameter: up to five values.
        let picks: Vec<f64> =
            (0..5).map(|k| values[(k * (values.len() - 1)) / 4]).collect::<Vec<_>>();
        let mut picks = picks;
        picks.dedup();
        let mut panels = Vec::new();
        let mut all = Vec::new();
        for (key, label) in [("hessian", "Hessian"), ("gram", "Gram"), ("prestress", "prestress")] {
            let mut series = Vec::new();
            for (k, &x) in picks.iter().enumerate() {
                let pool: Vec<&Obs<'_>> = obs.iter().filter(|o| o.value == x).collect();
                series.extend(dos_series(
                    &pool,
                    key,
                    &format!("{param} = {x}"),
                    PALETTE[k % PALETTE.len()],
                    false,
                    zero,
                ));
            }
            all.extend(series.clone());
            panels.push(dos_panel(format!("{name}: {label} DOS"), series));
        }
        dos_csv(&figs.join(format!("{across}.csv")), &all)?;
        save(&Panels(panels), &figs.join(across))?;
    }
    if !disks.is_empty() {
        let pool: Vec<&Obs<'_>> = disks.iter().collect();
        let mut series = dos_series(&pool, "hessian", "Hessian", BLACK, false, zero);
        series.extend(dos_series(&pool, "gram", "Gram", YELLOW, true, zero));
        series.extend(dos_series(&pool, "prestress", "prestress", RED, true, 0.0));
        dos_csv(&figs.join("fig8_disks_dos.csv"), &series)?;
        let panel = dos_panel(format!("jammed disks, N = {}, one self stress", disks_n), series);
        save(&Panels(vec![panel]), &figs.join("fig8_disks_dos"))?;
    }
    Ok(())
}

/// Fig. 1: a rigid and a floppy network of seed 1, edges coloured by tension.
pub(super) fn networks(figs: &Path, study: &super::Study<'_>) -> Result<(), ModelError> {
    let (spring, vertex) = (&study.spring, &study.vertex);
    for (obs, stem, name) in [
        (&spring, "fig1_spring_networks", "spring network"),
        (&vertex, "fig1_vertex_models", "vertex model"),
    ] {
        let mut values: Vec<f64> = obs.iter().map(|o| o.value).collect();
        values.sort_by(f64::total_cmp);
        let (Some(&lo), Some(&hi)) = (values.first(), values.last()) else { continue };
        let mut nets = Vec::new();
        let mut rows = Vec::new();
        for (phase, x) in [("rigid", lo), ("floppy", hi)] {
            if let Some(o) = obs.iter().find(|o| o.value == x && o.seed == 1) {
                let param = o.v["parameter"].as_str().unwrap_or("x");
                if let Some(n) =
                    network(o, format!("{name}, {phase} ({param} = {x}), edges by tension"))
                {
                    for g in &n.segments {
                        rows.push(vec![
                            if phase == "rigid" { 0.0 } else { 1.0 },
                            g.a[0],
                            g.a[1],
                            g.b[0],
                            g.b[1],
                            g.tension,
                        ]);
                    }
                    nets.push(n);
                }
            }
        }
        write_csv(
            &figs.join(format!("{stem}.csv")),
            &["phase (0 rigid 1 floppy)", "x_a", "y_a", "x_b", "y_b", "tension"],
            &rows,
        )?;
        save(&Networks(nets), &figs.join(stem))?;
    }
    Ok(())
}

/// A log-log panel of densities of states.
fn dos_panel(title: String, series: Vec<Series>) -> Panel {
    Panel {
        title,
        x_label: "eigenvalue λ".into(),
        y_label: "D(λ)".into(),
        log_x: true,
        log_y: true,
        series,
        vlines: Vec::new(),
    }
}
