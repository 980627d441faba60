//! `rigidity reproduce`: the paper's three examples end to end: sweeps of spring networks (l0),
//! vertex models with and without area terms (p0) and jammed disk packings; the figures (SVG, PNG
//! and the CSV behind each); and the table of the paper's claims against what was measured.
//!
//! Samples go to `DIR/samples/<kind>/` through [`run_sweep`], so a killed reproduction resumes
//! where it stopped. Phases: a sample is *rigid* when it is stressed (energetic case other than 1)
//! with G > 1e-8, *floppy* when unstressed (case 1); a stressed sample with G ~ 0 is a locally
//! stressed floppy state and is counted apart. A seed's critical point is the midpoint between
//! its last rigid value and the first value where it is no longer rigid; samples whose
//! minimisation did not converge are in no phase and are listed in the table.

use std::path::Path;

use plotters::style::RGBColor;
use serde_json::{json, Value};

use rigidity_core::analysis::spectrum::density_of_states;

use crate::error::ModelError;
use crate::study::plot::{save, write_csv, Network, Networks, Panel, Panels, Segment, Series};
use crate::study::sweep::{check_output_dir, collect, run_sweep, ParamRange, Sweep, SweepKind};

/// Sizes and ranges of a reproduction.
#[derive(Debug, Clone, PartialEq)]
pub struct Preset {
    /// Name ("quick" or "paper").
    pub name: &'static str,
    /// N_cell of spring networks and vertex models.
    pub cells_spring: usize,
    /// N_cell of vertex models.
    pub cells_vertex: usize,
    /// l0 values.
    pub l0: String,
    /// p0 values, k_a = 1.
    pub p0: String,
    /// p0 values, k_a = 0.
    pub p0_ka0: String,
    /// Seeds per value.
    pub samples: usize,
    /// Disks per packing.
    pub disks: usize,
    /// Packings.
    pub disk_samples: usize,
}

impl Preset {
    /// A quick size: minutes on two cores.
    pub fn quick() -> Self {
        Self {
            name: "quick",
            cells_spring: 100,
            cells_vertex: 100,
            l0: "l0=0.56:0.70:0.005".into(),
            p0: "p0=3.70:3.96:0.01".into(),
            p0_ka0: "p0=3.60:3.90:0.01".into(),
            samples: 8,
            disks: 128,
            disk_samples: 4,
        }
    }

    /// The paper's sizes and counts: N = 1000 spring-network vertices (N_cell = 500), N_cell = 500
    /// vertex models, N = 1000 disks, 10 samples.
    pub fn paper() -> Self {
        Self {
            name: "paper",
            cells_spring: 500,
            cells_vertex: 500,
            l0: "l0=0.55:0.70:0.005".into(),
            p0: "p0=3.70:3.96:0.01".into(),
            p0_ka0: "p0=3.60:3.90:0.01".into(),
            samples: 10,
            disks: 1000,
            disk_samples: 10,
        }
    }

    fn sweeps(&self) -> Result<Vec<Sweep>, ModelError> {
        Ok(vec![
            Sweep::new(
                SweepKind::Spring,
                Some(ParamRange::parse(&self.l0)?),
                self.samples,
                self.cells_spring,
            )?,
            Sweep::new(
                SweepKind::Vertex,
                Some(ParamRange::parse(&self.p0)?),
                self.samples,
                self.cells_vertex,
            )?,
            Sweep::new(SweepKind::Disks, None, self.disk_samples, self.disks)?,
            Sweep::new(
                SweepKind::VertexKa0,
                Some(ParamRange::parse(&self.p0_ka0)?),
                self.samples,
                self.cells_vertex,
            )?,
        ])
    }

    /// The preparation studies of both vertex models: the same sweeps from Voronoi starts relaxed
    /// by [`PREPARATION_LLOYD`] Lloyd steps (the main sweeps use the default, 5), at most 4 seeds.
    fn preparation_sweeps(&self) -> Result<Vec<Sweep>, ModelError> {
        let mut out = Vec::new();
        for (kind, range) in [(SweepKind::VertexKa0, &self.p0_ka0), (SweepKind::Vertex, &self.p0)] {
            for &k in &PREPARATION_LLOYD {
                let mut sw = Sweep::new(
                    kind,
                    Some(ParamRange::parse(range)?),
                    self.samples.min(4),
                    self.cells_vertex,
                )?;
                sw.lloyd = k;
                out.push(sw);
            }
        }
        Ok(out)
    }
}

/// Lloyd steps of the preparation studies.
pub const PREPARATION_LLOYD: [usize; 2] = [0, 20];

/// One row of the claims table.
#[derive(Debug, Clone, PartialEq)]
pub struct Claim {
    /// The claim.
    pub claim: String,
    /// The paper's value.
    pub paper: String,
    /// The measured value.
    pub measured: String,
    /// Spread (standard deviation over samples, or the range).
    pub spread: String,
    /// Whether they agree.
    pub agree: bool,
    /// Evidence, especially where they differ.
    pub note: String,
}

impl Claim {
    fn to_value(&self) -> Value {
        json!({ "claim": self.claim, "paper": self.paper, "measured": self.measured, "spread": self.spread, "agree": self.agree, "note": self.note })
    }
}

/// What a sample says, read off its result file.
#[derive(Debug, Clone)]
struct Obs<'a> {
    v: &'a Value,
    value: f64,
    seed: u64,
    g: f64,
    stressed: bool,
    converged: bool,
}

impl Obs<'_> {
    fn rigid(&self) -> bool {
        self.converged && self.stressed && self.g > 1e-8
    }
    fn floppy(&self) -> bool {
        self.converged && !self.stressed
    }
    fn count(&self, key: &str) -> i64 {
        self.v["report"]["zero_modes"][key].as_i64().unwrap_or(-1)
    }
    fn case(&self) -> &str {
        self.v["report"]["energetic_case"].as_str().unwrap_or("?")
    }
    fn verdict(&self) -> &str {
        self.v["report"]["second_order"]["verdict"].as_str().unwrap_or("?")
    }
    fn spectrum(&self, key: &str) -> Vec<f64> {
        self.v["spectra"][key]
            .as_array()
            .map(|a| a.iter().filter_map(Value::as_f64).collect())
            .unwrap_or_default()
    }
}

fn observe(v: &Value) -> Obs<'_> {
    Obs {
        v,
        value: v["value"].as_f64().unwrap_or(f64::NAN),
        seed: v["seed"].as_u64().unwrap_or(0),
        g: v["report"]["shear_modulus"].as_f64().unwrap_or(f64::NAN),
        stressed: v["report"]["energetic_case"].as_str().is_some_and(|c| c != "1"),
        converged: v["minimization"]["converged"].as_bool() == Some(true),
    }
}

fn size_of(vs: &[Value], n: usize) -> Vec<&Value> {
    vs.iter().filter(|v| v["size"].as_u64() == Some(n as u64)).collect()
}

fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    if x.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = x.iter().sum::<f64>() / n;
    let v = if x.len() > 1 {
        x.iter().map(|a| (a - m) * (a - m)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (m, v.sqrt())
}

/// Per seed, from sample results (rigidity-sample/1): the midpoint between the last value at
/// which the seed is rigid and the next converged value (the rules of this module's header).
pub fn critical_points_of(results: &[Value]) -> Vec<f64> {
    critical_points(&results.iter().map(observe).collect::<Vec<_>>())
}

/// Per seed: the midpoint between the last value at which the seed is rigid and the next value.
fn critical_points(obs: &[Obs<'_>]) -> Vec<f64> {
    let mut seeds: Vec<u64> = obs.iter().map(|o| o.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    let mut out = Vec::new();
    for s in seeds {
        // Unconverged samples are in no phase: left out.
        let mut mine: Vec<&Obs<'_>> = obs.iter().filter(|o| o.seed == s && o.converged).collect();
        mine.sort_by(|a, b| a.value.total_cmp(&b.value));
        if let Some(k) = mine.iter().position(|o| !o.rigid()) {
            if k > 0 {
                out.push(0.5 * (mine[k - 1].value + mine[k].value));
            }
        }
    }
    out
}

const BLACK: RGBColor = RGBColor(0, 0, 0);
const YELLOW: RGBColor = RGBColor(214, 160, 0);
const RED: RGBColor = RGBColor(200, 30, 30);
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// DOS curves (Appendix C: zero modes removed, 150 equiprobable bins, window 3) of pooled spectra;
/// the prestress's negative eigenvalues as |lambda| on a dotted curve, normalised together.
fn dos_series(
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

fn dos_csv(path: &Path, series: &[Series]) -> Result<(), ModelError> {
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
fn network(o: &Obs<'_>, title: String) -> Option<Network> {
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

/// The reproduction: run (or resume) the sweeps, then write figures, CSVs, `table.md`,
/// `table.json` and `summary.json` into `out`. Returns the claims.
pub fn reproduce(preset: &Preset, out: &Path, progress: bool) -> Result<Vec<Claim>, ModelError> {
    check_output_dir(out)?;
    let sweeps = preset.sweeps()?;
    let t0 = std::time::Instant::now();
    let mut timings = Vec::new();
    let prep_sweeps = preset.preparation_sweeps()?;
    let sample_dir = |sw: &Sweep| {
        if sw.lloyd == crate::generate::DEFAULT_LLOYD {
            out.join("samples").join(sw.kind.as_str())
        } else {
            out.join("samples").join(format!("{}-lloyd{}", sw.kind.as_str(), sw.lloyd))
        }
    };
    for sw in sweeps.iter().chain(&prep_sweeps) {
        let dir = sample_dir(sw);
        let t = std::time::Instant::now();
        let s = run_sweep(sw, &dir, None, progress)?;
        let secs = t.elapsed().as_secs_f64();
        if progress {
            eprintln!(
                "{}: {} samples ({} run now, {} already done, {} failed) in {:.1} s",
                sw.kind.as_str(),
                s.total,
                s.ran,
                s.skipped,
                s.failed,
                secs
            );
        }
        timings.push(json!({ "sweep": sw.kind.as_str(), "lloyd_steps": sw.lloyd, "samples": s.total, "ran": s.ran, "skipped": s.skipped, "failed": s.failed, "seconds": secs }));
    }
    let figs = out.join("figures");
    std::fs::create_dir_all(&figs)
        .map_err(|e| ModelError::Io { path: figs.display().to_string(), message: e.to_string() })?;
    let mut claims = Vec::new();
    let load = |k: SweepKind| collect(&[out.join("samples").join(k.as_str())]);
    let spring = load(SweepKind::Spring)?;
    let vertex = load(SweepKind::Vertex)?;
    let ka0 = load(SweepKind::VertexKa0)?;
    let disks = load(SweepKind::Disks)?;
    let spring: Vec<Obs<'_>> =
        size_of(&spring, preset.cells_spring).into_iter().map(observe).collect();
    let vertex: Vec<Obs<'_>> =
        size_of(&vertex, preset.cells_vertex).into_iter().map(observe).collect();
    let ka0: Vec<Obs<'_>> = size_of(&ka0, preset.cells_vertex).into_iter().map(observe).collect();
    let disks: Vec<Obs<'_>> = size_of(&disks, preset.disks).into_iter().map(observe).collect();

    // Critical points.
    let models: [(&str, &str, &[Obs<'_>], f64, f64, usize, &str); 3] = [
        ("spring", "l0", &spring, 0.63, 0.03, preset.cells_spring, "fig4a_spring_shear_modulus"),
        (
            "vertex k_a = 1",
            "p0",
            &vertex,
            3.84,
            0.03,
            preset.cells_vertex,
            "fig6a_vertex_shear_modulus",
        ),
        (
            "vertex k_a = 0",
            "p0",
            &ka0,
            3.78,
            0.03,
            preset.cells_vertex,
            "figA_vertex_ka0_shear_modulus",
        ),
    ];
    for (name, param, obs, paper, tol, cells, stem) in models {
        let xs = critical_points(obs);
        let (m, sd) = mean_std(&xs);
        let agree = xs.len() >= 2 && (m - paper).abs() <= tol;
        let kind = match name {
            "vertex k_a = 0" => Some(SweepKind::VertexKa0),
            "vertex k_a = 1" => Some(SweepKind::Vertex),
            _ => None,
        };
        let note = if let Some(kind) = kind {
            let mut moves = Vec::new();
            for sw in prep_sweeps.iter().filter(|sw| sw.kind == kind) {
                let vs = collect(&[sample_dir(sw)])?;
                let ys = critical_points_of(&vs);
                let (pm, ps) = mean_std(&ys);
                moves.push(format!(
                    "{} Lloyd steps: {pm:.4} +- {ps:.4} ({} seeds)",
                    sw.lloyd,
                    ys.len()
                ));
            }
            format!(
                "N_cell = {cells}, {} seeds, {} Lloyd steps of the Voronoi start (the paper: N_cell = 500). The critical point moves with the preparation: {}",
                xs.len(),
                crate::generate::DEFAULT_LLOYD,
                moves.join("; ")
            )
        } else {
            format!("N_cell = {cells}; {} seeds with a transition in the swept range; per seed the midpoint between the last rigid value and the next", xs.len())
        };
        claims.push(Claim {
            claim: format!("{name}: critical {param}*"),
            paper: format!("{paper}"),
            measured: format!("{m:.4}"),
            spread: format!("{sd:.4}"),
            agree,
            note: if agree {
                note
            } else {
                format!("differs by {:.3} (tolerance {tol}); {note}", m - paper)
            },
        });
        // G against the parameter.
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
        write_csv(
            &figs.join(format!("{stem}.csv")),
            &[param, "G_mean", "G_std", "samples"],
            &rows,
        )?;
        let mut s = Series::line("G (mean over seeds, ± s.d.)", pts, PALETTE[0]);
        s.markers = true;
        s.errors = errs;
        let mut vlines = vec![(paper, format!("paper {param}* = {paper}"))];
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
    }

    // Counts on each side of each transition.
    let count_claim = |claims: &mut Vec<Claim>,
                       claim: String,
                       paper: String,
                       pool: Vec<&Obs<'_>>,
                       ok: &dyn Fn(&Obs<'_>) -> bool,
                       what: &str| {
        let good = pool.iter().filter(|o| ok(o)).count();
        let agree = !pool.is_empty() && good == pool.len();
        let bad: Vec<String> = pool
            .iter()
            .filter(|o| !ok(o))
            .take(4)
            .map(|o| {
                let r = &o.v["report"];
                let sign = match r["self_stress_positive"].as_bool() {
                    Some(true) => ", self stress of one sign",
                    Some(false) => ", self stress of both signs",
                    None => "",
                };
                format!(
                    "{what}={} seed {} (N0 = {}, N_s = {}, Hessian zeros {}, case {}, {}{sign}, max force {:.1e}, minimisation {})",
                    o.value,
                    o.seed,
                    o.count("rigidity"),
                    o.count("self_stresses"),
                    o.count("hessian"),
                    o.case(),
                    o.verdict(),
                    r["max_force"].as_f64().unwrap_or(f64::NAN),
                    if o.v["minimization"]["converged"].as_bool() == Some(true) { "converged" } else { "not converged" }
                )
            })
            .collect();
        claims.push(Claim {
            claim,
            paper,
            measured: format!("{good}/{} samples", pool.len()),
            spread: String::new(),
            agree,
            note: if pool.is_empty() {
                "no sample in this phase in the swept range".into()
            } else if agree {
                String::new()
            } else {
                format!("exceptions: {}", bad.join(", "))
            },
        });
    };
    let (cs, cv) = (preset.cells_spring as i64, preset.cells_vertex as i64);
    count_claim(
        &mut claims,
        "spring rigid: N0 = N/2 + 1, N_s = 1".into(),
        format!("N0 = {}, N_s = 1", cs + 1),
        spring.iter().filter(|o| o.rigid()).collect(),
        &|o| o.count("rigidity") == cs + 1 && o.count("self_stresses") == 1,
        "l0",
    );
    count_claim(
        &mut claims,
        "spring floppy: N0 = N/2, N_s = 0".into(),
        format!("N0 = {cs}, N_s = 0"),
        spring.iter().filter(|o| o.floppy()).collect(),
        &|o| o.count("rigidity") == cs && o.count("self_stresses") == 0,
        "l0",
    );
    count_claim(
        &mut claims,
        "vertex k_a = 1 rigid: N0 = 2 N_cell + 2, N_s = 2".into(),
        format!("N0 = {}, N_s = 2", 2 * cv + 2),
        vertex.iter().filter(|o| o.rigid()).collect(),
        &|o| o.count("rigidity") == 2 * cv + 2 && o.count("self_stresses") == 2,
        "p0",
    );
    count_claim(
        &mut claims,
        "vertex k_a = 1 floppy: N0 = 2 N_cell + 1, N_s = 1".into(),
        format!("N0 = {}, N_s = 1", 2 * cv + 1),
        vertex.iter().filter(|o| o.floppy()).collect(),
        &|o| o.count("rigidity") == 2 * cv + 1 && o.count("self_stresses") == 1,
        "p0",
    );
    count_claim(
        &mut claims,
        "vertex k_a = 0 rigid: N_s = 1".into(),
        "N_s = 1".into(),
        ka0.iter().filter(|o| o.rigid()).collect(),
        &|o| o.count("self_stresses") == 1 && o.count("rigidity") == 3 * cv + 1,
        "p0",
    );
    count_claim(
        &mut claims,
        "vertex k_a = 0 floppy: N0 = 3 N_cell".into(),
        format!("N0 = {}", 3 * cv),
        ka0.iter().filter(|o| o.floppy()).collect(),
        &|o| o.count("rigidity") == 3 * cv && o.count("self_stresses") == 0,
        "p0",
    );
    let rigid_all: Vec<&Obs<'_>> =
        spring.iter().chain(&vertex).chain(&ka0).filter(|o| o.rigid()).collect();
    count_claim(
        &mut claims,
        "two Hessian zero modes in every rigid phase (springs, both vertex models)".into(),
        "2".into(),
        rigid_all,
        &|o| o.count("hessian") == 2,
        "value",
    );
    count_claim(
        &mut claims,
        "spring rigid: energetic case 2B, prestress stable".into(),
        "2B".into(),
        spring.iter().filter(|o| o.rigid()).collect(),
        &|o| o.case() == "2B" && o.verdict() == "prestress-stable",
        "l0",
    );
    count_claim(
        &mut claims,
        "vertex k_a = 1 rigid: case 2C, second-order rigid".into(),
        "2C".into(),
        vertex.iter().filter(|o| o.rigid()).collect(),
        &|o| o.case() == "2C" && matches!(o.verdict(), "second-order-rigid" | "prestress-stable"),
        "p0",
    );
    count_claim(
        &mut claims,
        "vertex k_a = 0 rigid: case 2B (P positive semi-definite)".into(),
        "2B".into(),
        ka0.iter().filter(|o| o.rigid()).collect(),
        &|o| o.case() == "2B",
        "p0",
    );
    count_claim(
        &mut claims,
        "G = 0 in every floppy phase (|G| < 1e-10)".into(),
        "0".into(),
        spring.iter().chain(&vertex).chain(&ka0).filter(|o| o.floppy()).collect(),
        &|o| o.g.abs() < 1e-10,
        "value",
    );
    count_claim(
        &mut claims,
        "disks: N_s = 1 after rattler removal".into(),
        "1".into(),
        disks.iter().collect(),
        &|o| o.count("self_stresses") == 1,
        "seed",
    );
    count_claim(
        &mut claims,
        "disks: two zero modes each in H and Gram".into(),
        "2, 2".into(),
        disks.iter().collect(),
        &|o| o.count("hessian") == 2 && o.count("gram") == 2,
        "seed",
    );
    count_claim(
        &mut claims,
        "disks: two zero modes in P (counted against P's own scale, P ~ pressure)".into(),
        "2".into(),
        disks.iter().collect(),
        &|o| o.count("prestress_relative") == 2,
        "seed",
    );
    count_claim(
        &mut claims,
        "disks: energetic case 2C (compressive prestress)".into(),
        "2C".into(),
        disks.iter().collect(),
        &|o| o.case() == "2C",
        "seed",
    );
    let unconverged: Vec<String> = spring
        .iter()
        .chain(&vertex)
        .chain(&ka0)
        .chain(&disks)
        .filter(|o| !o.converged)
        .map(|o| {
            format!(
                "{} {}={} seed {} (max force {:.1e})",
                o.v["sweep"].as_str().unwrap_or(""),
                o.v["parameter"].as_str().unwrap_or(""),
                o.value,
                o.seed,
                o.v["minimization"]["max_force"].as_f64().unwrap_or(f64::NAN)
            )
        })
        .collect();
    let n_all = spring.len() + vertex.len() + ka0.len() + disks.len();
    claims.push(Claim {
        claim: "samples minimised to the force tolerance (the others are in no phase)".into(),
        paper: "FIRE to 1e-12".into(),
        measured: format!("{}/{n_all} samples", n_all - unconverged.len()),
        spread: String::new(),
        agree: unconverged.is_empty(),
        note: if unconverged.is_empty() {
            String::new()
        } else {
            format!(
                "not converged (FIRE budget or Newton stalled near the transition): {}",
                unconverged.iter().take(8).cloned().collect::<Vec<_>>().join("; ")
            )
        },
    });
    let stressed_floppy: Vec<String> = spring
        .iter()
        .chain(&vertex)
        .chain(&ka0)
        .filter(|o| o.converged && o.stressed && !o.rigid())
        .map(|o| {
            format!(
                "{} {}={} seed {}",
                o.v["sweep"].as_str().unwrap_or(""),
                o.v["parameter"].as_str().unwrap_or(""),
                o.value,
                o.seed
            )
        })
        .collect();
    if let Some(c) = claims.iter_mut().find(|c| c.claim.starts_with("G = 0")) {
        if !stressed_floppy.is_empty() {
            let shown: Vec<&str> = stressed_floppy.iter().take(6).map(String::as_str).collect();
            c.note = format!(
                "{} stressed samples with G ~ 0 (locally stressed floppy states: a cell that cannot reach its perimeter) are in neither phase, e.g. {}",
                stressed_floppy.len(),
                shown.join("; ")
            );
        }
    }
    // A k_a = 1 cell with four sides cannot reach P = p0 < 4 at A = 1 (the unit square's perimeter,
    // 4, is the quadrilaterals' bound), so it stays stressed and adds a state of self stress of its
    // own: past the transition N_s = 1 + (four-sided cells).
    let quads = |o: &Obs<'_>| {
        o.v["configuration"]["cells"].as_array().map_or(0, |cs| {
            cs.iter().filter(|c| c.as_array().is_some_and(|c| c.len() == 4)).count()
        }) as i64
    };
    let vertex_stressed: Vec<&Obs<'_>> =
        vertex.iter().filter(|o| o.converged && o.stressed && !o.rigid()).collect();
    if !vertex_stressed.is_empty() {
        if let Some(c) = claims.iter_mut().find(|c| c.claim.starts_with("vertex k_a = 1 floppy")) {
            let explained = vertex_stressed
                .iter()
                .filter(|o| quads(o) > 0 && o.count("self_stresses") == 1 + quads(o))
                .count();
            let extra = format!(
                "{} samples are stressed with G ~ 0 instead (in neither phase); in {explained} of them N_s = 1 + the number of four-sided cells, which cannot reach P = p0 < 4 at A = 1 (a unit square's perimeter is 4)",
                vertex_stressed.len()
            );
            c.note = if c.note.is_empty() { extra } else { format!("{}; {extra}", c.note) };
        }
    }
    // Disks: phi_J, pressure, Gram against prestress.
    let phis: Vec<f64> = disks.iter().filter_map(|o| o.v["minimization"]["phi"].as_f64()).collect();
    let (pm, psd) = mean_std(&phis);
    claims.push(Claim {
        claim: "disks: packing fraction at jamming phi_J".into(),
        paper: "~0.84".into(),
        measured: format!("{pm:.4}"),
        spread: format!("{psd:.4}"),
        agree: (pm - 0.84).abs() < 0.02,
        note: format!("N = {}, 20% polydispersity (uniform radii)", preset.disks),
    });
    let ps: Vec<f64> = disks.iter().filter_map(|o| o.v["report"]["pressure"].as_f64()).collect();
    let pmax = ps.iter().fold(0.0f64, |a, &b| a.max(b));
    let pmin = ps.iter().fold(f64::INFINITY, |a, &b| a.min(b));
    claims.push(Claim {
        claim: "disks: pressure at one self stress".into(),
        paper: "~1e-8 (quad precision)".into(),
        measured: format!("{pmin:.2e} to {pmax:.2e}"),
        spread: String::new(),
        agree: !ps.is_empty() && pmax <= 1e-6,
        note: format!(
            "double precision, contact network exact, target p <= 5e-7; per packing: {}",
            disks
                .iter()
                .map(|o| format!(
                    "seed {} p = {:.2e} ({} minimisations)",
                    o.seed,
                    o.v["report"]["pressure"].as_f64().unwrap_or(f64::NAN),
                    o.v["minimization"]["minimisations"]
                ))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    });
    let ratios: Vec<f64> = disks
        .iter()
        .map(|o| {
            let med = |mut v: Vec<f64>| {
                v.sort_by(f64::total_cmp);
                v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
            };
            med(o.spectrum("prestress").iter().map(|x| x.abs()).collect())
                / med(o.spectrum("gram").into_iter().filter(|x| *x > 1e-10).collect())
        })
        .collect();
    let (rm, _) = mean_std(&ratios);
    claims.push(Claim {
        claim: "disks: prestress eigenvalues orders of magnitude below the Gram's (median |P| / median Gram)".into(),
        paper: "several orders of magnitude".into(),
        measured: format!("{rm:.2e}"),
        spread: String::new(),
        agree: rm < 1e-3,
        note: String::new(),
    });

    // DOS figures: floppy (largest parameter) and rigid (smallest) phases, pooled over seeds.
    let zero = 1e-10;
    let dos_models: [(&str, &[Obs<'_>], &str, &str); 3] = [
        ("spring network", &spring, "fig3_spring_dos", "fig4bcd_spring_dos_across_l0"),
        ("vertex model k_a = 1", &vertex, "fig5_vertex_dos", "fig6bcd_vertex_dos_across_p0"),
        ("vertex model k_a = 0", &ka0, "figA_vertex_ka0_dos", "figA_vertex_ka0_dos_across_p0"),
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
            panels.push(Panel {
                title: format!("{name}, {phase} ({param} = {x})"),
                x_label: "eigenvalue λ".into(),
                y_label: "D(λ)".into(),
                log_x: true,
                log_y: true,
                series,
                vlines: Vec::new(),
            });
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
            panels.push(Panel {
                title: format!("{name}: {label} DOS"),
                x_label: "eigenvalue λ".into(),
                y_label: "D(λ)".into(),
                log_x: true,
                log_y: true,
                series,
                vlines: Vec::new(),
            });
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
        let panel = Panel {
            title: format!("jammed disks, N = {}, one self stress", preset.disks),
            x_label: "eigenvalue λ".into(),
            y_label: "D(λ)".into(),
            log_x: true,
            log_y: true,
            series,
            vlines: Vec::new(),
        };
        save(&Panels(vec![panel]), &figs.join("fig8_disks_dos"))?;
    }
    // Fig. 1: rigid and floppy networks, seed 1.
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

    // The table.
    let mut md = format!("# Energetic rigidity II: paper against measurement ({} run)\n\n| claim | paper | measured | spread | agree | note |\n|---|---|---|---|---|---|\n", preset.name);
    for c in &claims {
        md += &format!(
            "| {} | {} | {} | {} | {} | {} |\n",
            c.claim,
            c.paper,
            c.measured,
            c.spread,
            if c.agree { "yes" } else { "**no**" },
            c.note.replace('|', "/")
        );
    }
    crate::format::io::write_atomic(&out.join("table.md"), md.as_bytes())?;
    let table: Vec<Value> = claims.iter().map(Claim::to_value).collect();
    crate::format::io::write_atomic(
        &out.join("table.json"),
        serde_json::to_string_pretty(&table).expect("JSON").as_bytes(),
    )?;
    let summary = json!({ "preset": preset.name, "seconds": t0.elapsed().as_secs_f64(), "sweeps": timings, "threads": rayon::current_num_threads() });
    crate::format::io::write_atomic(
        &out.join("summary.json"),
        serde_json::to_string_pretty(&summary).expect("JSON").as_bytes(),
    )?;
    Ok(claims)
}
