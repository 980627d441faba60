//! `rigidity reproduce`: the paper's three examples end to end: sweeps of spring networks (l0),
//! vertex models with and without area terms (p0) and jammed disk packings; the figures (SVG, PNG
//! and the CSV behind each); a page (`rigidity view`) of each model's rigid and floppy ends; and
//! the table of the paper's claims against what was measured.
//!
//! Samples go to `DIR/samples/<kind>/` through [`run_sweep`], so a killed reproduction resumes
//! where it stopped. Phases: a sample is *rigid* when it is stressed (energetic case other than 1)
//! with G > 1e-8, *floppy* when unstressed (case 1); a stressed sample with G ~ 0 is a locally
//! stressed floppy state and is counted apart. A seed's critical point is the midpoint between
//! its last rigid value and the first value where it is no longer rigid; samples whose
//! minimisation did not converge are in no phase and are listed in the table.
//!
//! The parts: `observe` (phases and critical points from the sample files), `claims` (the
//! table), `figures`, `pages`.

mod claims;
mod figures;
mod observe;
mod pages;

use std::path::Path;

use serde_json::{json, Value};

use crate::error::ModelError;
use crate::study::sweep::{check_output_dir, collect, run_sweep, ParamRange, Sweep, SweepKind};
pub use claims::Claim;
pub use observe::critical_points_of;
use observe::{mean_std, observe, size_of, Obs};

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
    /// N_cell of Voronoi models.
    pub cells_voronoi: usize,
    /// p0 values of the Voronoi model.
    pub p0_voronoi: String,
    /// Seeds per value of the Voronoi model.
    pub voronoi_samples: usize,
    /// Seeds per value of the Lloyd preparation studies.
    pub lloyd_samples: usize,
    /// Seeds per value of the SPV preparation studies (the paper's protocol).
    pub spv_samples: usize,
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
            cells_voronoi: 100,
            p0_voronoi: "p0=3.70:4.00:0.02".into(),
            voronoi_samples: 8,
            lloyd_samples: 4,
            spv_samples: 8,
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
            cells_voronoi: 100,
            p0_voronoi: "p0=3.70:4.00:0.02".into(),
            voronoi_samples: 16,
            lloyd_samples: 4,
            spv_samples: 4,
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
            Sweep::new(
                SweepKind::Voronoi,
                Some(ParamRange::parse(&self.p0_voronoi)?),
                self.voronoi_samples,
                self.cells_voronoi,
            )?,
        ])
    }

    /// The preparation studies of both vertex models: the same sweeps from Voronoi starts relaxed
    /// by [`PREPARATION_LLOYD`] Lloyd steps (the main sweeps use the default, 5), and prepared the
    /// paper's way, by [`PREPARATION_SPV`] steps of SPV dynamics from the random centres;
    /// [`Preset::lloyd_samples`] and [`Preset::spv_samples`] seeds.
    fn preparation_sweeps(&self) -> Result<Vec<Sweep>, ModelError> {
        use crate::model::voronoi::spv::SpvOptions;
        let mut out = Vec::new();
        for (kind, range) in [(SweepKind::VertexKa0, &self.p0_ka0), (SweepKind::Vertex, &self.p0)] {
            let preps = PREPARATION_LLOYD.iter().map(|&k| (k, None)).chain(
                PREPARATION_SPV
                    .iter()
                    .map(|&n| (0, Some(SpvOptions { steps: n, ..Default::default() }))),
            );
            for (lloyd, spv) in preps {
                let seeds = if spv.is_some() { self.spv_samples } else { self.lloyd_samples };
                let mut sw =
                    Sweep::new(kind, Some(ParamRange::parse(range)?), seeds, self.cells_vertex)?;
                (sw.lloyd, sw.spv) = (lloyd, spv);
                out.push(sw);
            }
        }
        Ok(out)
    }
}

/// Lloyd steps of the preparation studies.
pub const PREPARATION_LLOYD: [usize; 2] = [0, 20];

/// SPV steps of the preparation studies (dt = 0.01: times 0.1 and 1).
pub const PREPARATION_SPV: [usize; 2] = [10, 100];

/// A transition the paper locates: its model, control parameter, the paper's critical value
/// with the tolerance of agreement, and the stem of its G figure.
#[derive(Debug, Clone, Copy)]
struct Transition {
    name: &'static str,
    param: &'static str,
    paper: f64,
    tol: f64,
    stem: &'static str,
    /// Whose value `paper` is, for the figure.
    reference: &'static str,
}

const TRANSITIONS: [Transition; 3] = [
    Transition {
        name: "spring",
        param: "l0",
        paper: 0.63,
        tol: 0.03,
        stem: "fig4a_spring_shear_modulus",
        reference: "paper",
    },
    Transition {
        name: "vertex k_a = 1",
        param: "p0",
        paper: 3.84,
        tol: 0.03,
        stem: "fig6a_vertex_shear_modulus",
        reference: "paper",
    },
    Transition {
        name: "vertex k_a = 0",
        param: "p0",
        paper: 3.78,
        tol: 0.03,
        stem: "figA_vertex_ka0_shear_modulus",
        reference: "paper",
    },
];

/// The Voronoi model's G figure, against the dynamical SPV transition (Bi et al., PRX 2016).
const VORONOI: Transition = Transition {
    name: "Voronoi model",
    param: "p0",
    paper: 3.81,
    tol: 0.0,
    stem: "figV_voronoi_shear_modulus",
    reference: "SPV glass transition (Bi 2016)",
};

/// The samples of the four main sweeps at the preset's sizes.
struct Study<'a> {
    spring: Vec<Obs<'a>>,
    vertex: Vec<Obs<'a>>,
    ka0: Vec<Obs<'a>>,
    disks: Vec<Obs<'a>>,
}

/// Where a sweep's samples go: `samples/<kind>`, or `samples/<kind>-lloyd<k>` (`-spv<n>`) for a
/// preparation study.
fn sample_dir(out: &Path, sw: &Sweep) -> std::path::PathBuf {
    let tag = crate::study::sweep::preparation_tag(sw.lloyd, sw.spv);
    match tag.strip_prefix('_') {
        None => out.join("samples").join(sw.kind.as_str()),
        Some(t) => out.join("samples").join(format!("{}-{t}", sw.kind.as_str())),
    }
}

/// The samples of `vs` at size `n`.
fn at(vs: &[Value], n: usize) -> Vec<Obs<'_>> {
    size_of(vs, n).into_iter().map(observe).collect()
}

/// Run (or resume) every sweep; one timing record per sweep.
fn run_sweeps(sweeps: &[Sweep], out: &Path, progress: bool) -> Result<Vec<Value>, ModelError> {
    let mut timings = Vec::new();
    for sw in sweeps {
        let t = std::time::Instant::now();
        let s = run_sweep(sw, &sample_dir(out, sw), None, progress)?;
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
        timings.push(json!({ "sweep": sw.kind.as_str(), "lloyd_steps": sw.lloyd, "spv_steps": sw.spv.map(|o| o.steps), "samples": s.total, "ran": s.ran, "skipped": s.skipped, "failed": s.failed, "seconds": secs }));
    }
    Ok(timings)
}

/// How a vertex model's critical point moves with the preparation: one entry per preparation
/// study of `kind`, joined.
fn preparation_moves(prep: &[Sweep], kind: SweepKind, out: &Path) -> Result<String, ModelError> {
    let mut moves = Vec::new();
    for sw in prep.iter().filter(|sw| sw.kind == kind) {
        let ys = critical_points_of(&collect(&[sample_dir(out, sw)])?);
        let (pm, ps) = mean_std(&ys);
        let how = match sw.spv {
            Some(o) => format!("{} SPV steps", o.steps),
            None => format!("{} Lloyd steps", sw.lloyd),
        };
        moves.push(format!("{how}: {pm:.4} +- {ps:.4} ({} seeds)", ys.len()));
    }
    Ok(moves.join("; "))
}

/// The reproduction: run (or resume) the sweeps, then write figures, CSVs, `table.md`,
/// `table.json` and `summary.json` into `out`. Returns the claims.
pub fn reproduce(preset: &Preset, out: &Path, progress: bool) -> Result<Vec<Claim>, ModelError> {
    check_output_dir(out)?;
    let t0 = std::time::Instant::now();
    let prep_sweeps = preset.preparation_sweeps()?;
    let mut all = preset.sweeps()?;
    all.extend(prep_sweeps.iter().cloned());
    let timings = run_sweeps(&all, out, progress)?;
    let figs = out.join("figures");
    std::fs::create_dir_all(&figs)
        .map_err(|e| ModelError::Io { path: figs.display().to_string(), message: e.to_string() })?;
    let load = |k: SweepKind| collect(&[out.join("samples").join(k.as_str())]);
    let (spring, vertex) = (load(SweepKind::Spring)?, load(SweepKind::Vertex)?);
    let (ka0, disks) = (load(SweepKind::VertexKa0)?, load(SweepKind::Disks)?);
    let study = Study {
        spring: at(&spring, preset.cells_spring),
        vertex: at(&vertex, preset.cells_vertex),
        ka0: at(&ka0, preset.cells_vertex),
        disks: at(&disks, preset.disks),
    };

    let mut claims = Vec::new();
    let sides = [
        (&study.spring, preset.cells_spring, None),
        (&study.vertex, preset.cells_vertex, Some(SweepKind::Vertex)),
        (&study.ka0, preset.cells_vertex, Some(SweepKind::VertexKa0)),
    ];
    for (t, (obs, cells, kind)) in TRANSITIONS.iter().zip(sides) {
        let moves = kind.map(|k| preparation_moves(&prep_sweeps, k, out)).transpose()?;
        let (claim, measured) = claims::critical_point(t, obs, cells, moves.as_deref());
        claims.push(claim);
        figures::shear_modulus(&figs, t, obs, cells, measured)?;
    }
    claims.extend(claims::phase_counts(&study, preset));
    claims::exceptions(&study, &mut claims);
    claims.extend(claims::disks(&study, preset));
    let voronoi = load(SweepKind::Voronoi)?;
    let voronoi = at(&voronoi, preset.cells_voronoi);
    claims.push(claims::voronoi(&voronoi, preset.cells_voronoi));
    let smooth: Vec<Obs<'_>> = voronoi.iter().filter(|o| o.converged).cloned().collect();
    figures::shear_modulus(&figs, &VORONOI, &smooth, preset.cells_voronoi, f64::NAN)?;
    figures::densities_of_states(&figs, &study, preset.disks)?;
    figures::networks(&figs, &study)?;
    pages::pages(&figs, &study)?;
    write_table(preset, out, &claims, timings, t0)?;
    Ok(claims)
}

/// `table.md`, `table.json` and `summary.json`.
fn write_table(
    preset: &Preset,
    out: &Path,
    claims: &[Claim],
    timings: Vec<Value>,
    t0: std::time::Instant,
) -> Result<(), ModelError> {
    let mut md = format!("# Energetic rigidity II: paper against measurement ({} run)\n\n| claim | paper | measured | spread | agree | note |\n|---|---|---|---|---|---|\n", preset.name);
    for c in claims {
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
    Ok(())
}
