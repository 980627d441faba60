//! Parameter sweeps: every sample (seed, parameter value) generated, minimised and analysed, its
//! result written atomically as its own JSON file the moment it is done. A rerun skips finished
//! samples, so a killed sweep loses only the samples in flight; `--shard K/N` runs one of N
//! disjoint slices; [`merge`] joins folders of results.

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde_json::{json, Value};

use rigidity_core::analysis::{analyze, AnalysisOptions, Method};

use crate::error::ModelError;
use crate::format::config::Configuration;
use crate::format::report::Report;
use crate::generate::{spring_network, vertex_model, voronoi_model, Preparation, DEFAULT_LLOYD};
use crate::model::jamming::{jam, JammingOptions};
use crate::model::minimize::{minimize, minimize_vertex, MinimizeOptions};
use crate::model::voronoi::relax::minimize_voronoi;
use crate::model::voronoi::spv::SpvOptions;

/// What a sweep varies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SweepKind {
    /// Spring networks, k_l = 2, varying l0.
    Spring,
    /// Vertex model k_a = k_p = 1, a0 = 1, varying p0.
    Vertex,
    /// Vertex model k_a = 0, varying p0.
    VertexKa0,
    /// Jammed disk packings (no parameter: samples are seeds).
    Disks,
    /// Voronoi model k_a = k_p = 1, a0 = 1, varying p0.
    Voronoi,
}

impl SweepKind {
    /// Command-line name.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Spring => "spring",
            Self::Vertex => "vertex",
            Self::VertexKa0 => "vertex-ka0",
            Self::Disks => "disks",
            Self::Voronoi => "voronoi",
        }
    }

    /// Parse a command-line name.
    pub fn parse(s: &str) -> Result<Self, ModelError> {
        Ok(match s {
            "spring" => Self::Spring,
            "vertex" => Self::Vertex,
            "vertex-ka0" => Self::VertexKa0,
            "disks" => Self::Disks,
            "voronoi" => Self::Voronoi,
            _ => {
                return Err(ModelError::Invalid(format!(
                    "unknown sweep kind \"{s}\" (spring, vertex, vertex-ka0, voronoi or disks)"
                )))
            }
        })
    }

    /// The control parameter's name.
    pub fn parameter(self) -> Option<&'static str> {
        match self {
            Self::Spring => Some("l0"),
            Self::Vertex | Self::VertexKa0 | Self::Voronoi => Some("p0"),
            Self::Disks => None,
        }
    }
}

/// `name=start:stop:step`, stop included (within a hundredth of a step).
#[derive(Debug, Clone, PartialEq)]
pub struct ParamRange {
    /// Parameter name.
    pub name: String,
    /// The values.
    pub values: Vec<f64>,
}

impl ParamRange {
    /// Parse `name=start:stop:step`.
    pub fn parse(text: &str) -> Result<Self, ModelError> {
        let bad = |m: String| ModelError::Invalid(format!("--param {text}: {m}"));
        let (name, range) =
            text.split_once('=').ok_or_else(|| bad("expected name=start:stop:step".into()))?;
        let parts: Vec<&str> = range.split(':').collect();
        if parts.len() != 3 {
            return Err(bad("expected three numbers start:stop:step".into()));
        }
        let num = |s: &str| {
            s.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| bad(format!("\"{s}\" is not a finite number")))
        };
        let (a, b, h) = (num(parts[0])?, num(parts[1])?, num(parts[2])?);
        if !(h > 0.0) {
            return Err(bad(format!("the step must be positive, got {h}")));
        }
        if b < a {
            return Err(bad(format!("the range is reversed: stop {b} is below start {a}")));
        }
        if h < 1e-9 {
            return Err(bad(format!(
                "the step {h:e} is below 1e-9, the resolution to which values are recorded"
            )));
        }
        let n = ((b - a) / h + 0.01).floor() as usize + 1;
        if n > 100_000 {
            return Err(bad(format!("{n} values is more than a sweep should hold")));
        }
        // Values rounded to 1e-9 so that file names and merges agree across machines.
        let values = (0..n).map(|i| ((a + i as f64 * h) * 1e9).round() / 1e9).collect();
        Ok(Self { name: name.trim().to_string(), values })
    }
}

/// `K/N`: slice K (1-based) of N.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This slice, 1..=n.
    pub k: usize,
    /// Number of slices.
    pub n: usize,
}

impl Shard {
    /// Parse `K/N`.
    pub fn parse(text: &str) -> Result<Self, ModelError> {
        let bad = |m: &str| ModelError::Invalid(format!("--shard {text}: {m}"));
        let (k, n) = text.split_once('/').ok_or_else(|| bad("expected K/N, e.g. 2/8"))?;
        let k: usize = k.trim().parse().map_err(|_| bad("K is not a positive integer"))?;
        let n: usize = n.trim().parse().map_err(|_| bad("N is not a positive integer"))?;
        if n == 0 || k == 0 || k > n {
            return Err(bad("need 1 <= K <= N"));
        }
        Ok(Self { k, n })
    }
}

/// One sample of a sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Kind.
    pub kind: SweepKind,
    /// Parameter value (disks: none).
    pub value: Option<f64>,
    /// Seed.
    pub seed: u64,
    /// Size: N_cell, or the number of disks.
    pub size: usize,
    /// Lloyd steps of the Voronoi start (spring and vertex kinds).
    pub lloyd: usize,
    /// SPV steps after them (the paper's preparation), if any.
    pub spv: Option<SpvOptions>,
}

impl Sample {
    /// The result's file name: kind, value, seed, size.
    pub fn file_name(&self) -> String {
        // The preparation enters the name only when it is not the default.
        let prep = if self.kind == SweepKind::Disks {
            String::new()
        } else {
            preparation_tag(self.lloyd, self.spv)
        };
        match (self.kind.parameter(), self.value) {
            (Some(p), Some(v)) => format!(
                "{}_n{}{prep}_{p}{v:.6}_seed{}.json",
                self.kind.as_str(),
                self.size,
                self.seed
            ),
            _ => format!("{}_n{}_seed{}.json", self.kind.as_str(), self.size, self.seed),
        }
    }
}

/// The preparation in a file or folder name: empty for the default (5 Lloyd steps, or none
/// before SPV steps), else `_lloyd<k>`; then `_spv<n>` for SPV steps, with `_v0.._dr.._dt..`
/// where those are not the defaults.
pub fn preparation_tag(lloyd: usize, spv: Option<SpvOptions>) -> String {
    let usual = if spv.is_some() { 0 } else { DEFAULT_LLOYD };
    let mut tag = if lloyd == usual { String::new() } else { format!("_lloyd{lloyd}") };
    if let Some(o) = spv {
        tag.push_str(&format!("_spv{}", o.steps));
        let d = SpvOptions::default();
        if (o.v0, o.dr, o.dt) != (d.v0, d.dr, d.dt) {
            tag.push_str(&format!("_v0{}_dr{}_dt{}", o.v0, o.dr, o.dt));
        }
    }
    tag
}

/// A sweep: kind, values, seeds, size.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// Kind.
    pub kind: SweepKind,
    /// The control parameter's values (empty for disks).
    pub values: Vec<f64>,
    /// Samples per value (seeds 1..=samples).
    pub samples: usize,
    /// N_cell or number of disks.
    pub size: usize,
    /// Lloyd steps of the Voronoi start.
    pub lloyd: usize,
    /// SPV steps after them, if any (their seed is each sample's).
    pub spv: Option<SpvOptions>,
}

impl Sweep {
    /// Check the parameter name against the kind; build the sweep.
    pub fn new(
        kind: SweepKind,
        param: Option<ParamRange>,
        samples: usize,
        size: usize,
    ) -> Result<Self, ModelError> {
        if samples == 0 {
            return Err(ModelError::Invalid("--samples must be at least 1".into()));
        }
        if size < 4 {
            return Err(ModelError::Invalid(format!(
                "--cells must be at least 4 (the number of cells, or of disks), got {size}"
            )));
        }
        use crate::memory::{check_memory, PIPELINE_BYTES_PER_CELL};
        check_memory(size, PIPELINE_BYTES_PER_CELL, "generate, minimise and analyse")?;
        let values = match (kind.parameter(), param) {
            (Some(p), Some(r)) if r.name == p => r.values,
            (Some(p), Some(r)) => {
                return Err(ModelError::Invalid(format!(
                    "a {} sweep varies {p}, not {}",
                    kind.as_str(),
                    r.name
                )))
            }
            (Some(p), None) => {
                return Err(ModelError::Invalid(format!(
                    "a {} sweep needs --param {p}=start:stop:step",
                    kind.as_str()
                )))
            }
            (None, Some(_)) => {
                return Err(ModelError::Invalid(
                    "a disks sweep has no parameter; its samples are seeds".into(),
                ))
            }
            (None, None) => Vec::new(),
        };
        Ok(Self { kind, values, samples, size, lloyd: DEFAULT_LLOYD, spv: None })
    }

    /// Every sample, in a fixed order (value-major).
    pub fn samples(&self) -> Vec<Sample> {
        let seeds = 1..=self.samples as u64;
        if self.values.is_empty() {
            seeds
                .map(|seed| Sample {
                    kind: self.kind,
                    value: None,
                    seed,
                    size: self.size,
                    lloyd: self.lloyd,
                    spv: self.spv,
                })
                .collect()
        } else {
            self.values
                .iter()
                .flat_map(|&v| {
                    seeds.clone().map(move |seed| Sample {
                        kind: self.kind,
                        value: Some(v),
                        seed,
                        size: self.size,
                        lloyd: self.lloyd,
                        spv: self.spv,
                    })
                })
                .collect()
        }
    }
}

/// Generate, minimise and analyse one sample. The result holds the rigidity-report/1 of the
/// minimised configuration, its full spectra, the minimisation and the configuration itself.
pub fn run_sample(s: &Sample) -> Result<Value, ModelError> {
    let t = std::time::Instant::now();
    let spv = s.spv.map(|o| SpvOptions { seed: s.seed, ..o });
    let prep = Preparation { cells: s.size, seed: s.seed, lloyd: s.lloyd, spv };
    let opts = MinimizeOptions::default();
    let (cfg, minimization) = match s.kind {
        SweepKind::Spring => {
            let mut cfg = spring_network(&prep, 2.0, s.value.unwrap_or(0.6))?;
            let mut model = crate::build_system(&cfg)?;
            let r = minimize(&mut model.system, &opts)?;
            model.write_positions(&mut cfg);
            (
                cfg,
                json!({ "fire_steps": r.fire_steps, "newton_steps": r.newton_steps, "energy": r.energy, "max_force": r.max_force, "converged": r.converged }),
            )
        }
        SweepKind::Vertex | SweepKind::VertexKa0 => {
            let k_a = if s.kind == SweepKind::Vertex { 1.0 } else { 0.0 };
            let mut cfg = vertex_model(&prep, k_a, 1.0, 1.0, s.value.unwrap_or(3.8))?;
            let r = minimize_vertex(&mut cfg, &opts, &Default::default())?;
            let m = r.minimize;
            (
                cfg,
                json!({ "fire_steps": m.fire_steps, "newton_steps": m.newton_steps, "energy": m.energy, "max_force": m.max_force, "converged": m.converged, "t1_transitions": r.transitions }),
            )
        }
        SweepKind::Voronoi => {
            let mut cfg = voronoi_model(&prep, 1.0, 1.0, 1.0, s.value.unwrap_or(3.8))?;
            let r = minimize_voronoi(&mut cfg, &opts)?;
            let m = r.minimize;
            (
                cfg,
                json!({ "fire_steps": m.fire_steps, "newton_steps": m.newton_steps, "energy": m.energy, "max_force": m.max_force, "converged": m.converged, "flips": r.flips, "on_a_flip": r.on_a_flip }),
            )
        }
        SweepKind::Disks => {
            let j = jam(&JammingOptions { n: s.size, seed: s.seed, ..Default::default() }, |_| {})?;
            let st = j.last();
            let info = json!({
                "minimisations": j.stages.len(), "phi": st.phi, "pressure": st.pressure, "energy": st.energy,
                "max_force": st.max_force, "contacts": st.contacts, "isostatic": st.isostatic(s.size), "converged": st.converged,
            });
            (j.config, info)
        }
    };
    analyse_into(s, &cfg, minimization, t)
}

fn analyse_into(
    s: &Sample,
    cfg: &Configuration,
    minimization: Value,
    t: std::time::Instant,
) -> Result<Value, ModelError> {
    let mut model = crate::build_system(cfg)?;
    // The densities of states need every eigenvalue.
    let opts = AnalysisOptions { method: Method::Dense, ..Default::default() };
    let a = analyze(&mut model.system, &opts)?;
    let report = Report::new(cfg.kind.as_str(), &a, &opts, &model.rattlers, &model.warnings);
    let gram = a.gram.as_ref().map(|g| g.values.clone());
    Ok(json!({
        "format": "rigidity-sample/1",
        "sweep": s.kind.as_str(),
        "parameter": s.kind.parameter(),
        "value": s.value,
        "seed": s.seed,
        "size": s.size,
        "lloyd_steps": s.lloyd,
        "spv_steps": s.spv.map(|o| o.steps),
        "minimization": minimization,
        "report": report,
        "spectra": {
            "hessian": a.hessian.values,
            "gram": gram,
            "prestress": a.prestress.values,
        },
        "residuals": a.residuals,
        "configuration": cfg.to_value(),
        "seconds": t.elapsed().as_secs_f64(),
    }))
}

/// Check that `dir` can hold results: a folder, or a path that does not exist yet.
pub fn check_output_dir(dir: &Path) -> Result<(), ModelError> {
    if dir.exists() && !dir.is_dir() {
        return Err(ModelError::Io {
            path: dir.display().to_string(),
            message: "the output folder is a file".into(),
        });
    }
    Ok(())
}

/// Whether a finished result for `s` is in `dir`.
fn finished(dir: &Path, s: &Sample) -> bool {
    let p = dir.join(s.file_name());
    std::fs::read_to_string(&p)
        .ok()
        .and_then(|t| serde_json::from_str::<Value>(&t).ok())
        .is_some_and(|v| v["format"] == "rigidity-sample/1")
}

/// What a sweep run did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SweepSummary {
    /// Samples in this shard.
    pub total: usize,
    /// Skipped because already finished.
    pub skipped: usize,
    /// Run now.
    pub ran: usize,
    /// Failed (an error record was written).
    pub failed: usize,
}

/// Run the samples of `sweep` in shard `shard` into `dir`, in parallel, with a progress bar
/// (on a terminal) and ETA. A failing sample leaves an error record `<name>.error.json` and the
/// sweep goes on; a rerun retries it.
pub fn run_sweep(
    sweep: &Sweep,
    dir: &Path,
    shard: Option<Shard>,
    progress: bool,
) -> Result<SweepSummary, ModelError> {
    check_output_dir(dir)?;
    std::fs::create_dir_all(dir)
        .map_err(|e| ModelError::Io { path: dir.display().to_string(), message: e.to_string() })?;
    let all = sweep.samples();
    let mine: Vec<Sample> = match shard {
        Some(sh) => all
            .into_iter()
            .enumerate()
            .filter(|(i, _)| i % sh.n == sh.k - 1)
            .map(|(_, s)| s)
            .collect(),
        None => all,
    };
    let todo: Vec<Sample> = mine.iter().copied().filter(|s| !finished(dir, s)).collect();
    let bar = if progress {
        indicatif::ProgressBar::new(todo.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix} [{bar:30}] {pos}/{len} samples, {elapsed} elapsed, ETA {eta}",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar.set_prefix(format!("{} n={}", sweep.kind.as_str(), sweep.size));
    let failed = std::sync::atomic::AtomicUsize::new(0);
    let result: Result<(), ModelError> = todo.par_iter().with_max_len(1).try_for_each(|s| {
        let path = dir.join(s.file_name());
        match run_sample(s) {
            Ok(v) => crate::format::io::write_atomic(&path, serde_json::to_string(&v).expect("JSON").as_bytes())?,
            Err(e) => {
                failed.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let rec = json!({ "format": "rigidity-sample-error/1", "sweep": s.kind.as_str(), "value": s.value, "seed": s.seed, "size": s.size, "error": e.to_string() });
                let ep = dir.join(format!("{}.error.json", s.file_name().trim_end_matches(".json")));
                crate::format::io::write_atomic(&ep, serde_json::to_string_pretty(&rec).expect("JSON").as_bytes())?;
                bar.println(format!("sample {} failed: {e}", s.file_name()));
            }
        }
        bar.inc(1);
        Ok(())
    });
    bar.finish_and_clear();
    result?;
    let failed = failed.into_inner();
    Ok(SweepSummary {
        total: mine.len(),
        skipped: mine.len() - todo.len(),
        ran: todo.len() - failed,
        failed,
    })
}

/// Every sample result in `dirs` (files `*.json` of format rigidity-sample/1), one per sample
/// (the first found wins), sorted by kind, size, value and seed.
pub fn collect(dirs: &[PathBuf]) -> Result<Vec<Value>, ModelError> {
    let mut out: Vec<Value> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for d in dirs {
        let rd = std::fs::read_dir(d).map_err(|e| ModelError::Io {
            path: d.display().to_string(),
            message: e.to_string(),
        })?;
        let mut names: Vec<PathBuf> = rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        names.sort();
        for p in names {
            let bad = |m: String| ModelError::Io { path: p.display().to_string(), message: m };
            let text = std::fs::read_to_string(&p).map_err(|e| bad(e.to_string()))?;
            let v = serde_json::from_str::<Value>(&text).map_err(|e| {
                bad(format!(
                    "not a readable sweep result ({e}); remove it, or rerun the sweep to write it"
                ))
            })?;
            if v["format"] != "rigidity-sample/1" {
                continue;
            }
            let key = (
                v["sweep"].to_string(),
                v["size"].to_string(),
                v["value"].to_string(),
                v["seed"].to_string(),
                v["lloyd_steps"].to_string(),
            );
            if seen.insert(key) {
                out.push(v);
            }
        }
    }
    out.sort_by(|a, b| {
        let k = |v: &Value| {
            (
                v["sweep"].as_str().unwrap_or("").to_string(),
                v["size"].as_u64().unwrap_or(0),
                v["value"].as_f64().unwrap_or(0.0),
                v["seed"].as_u64().unwrap_or(0),
            )
        };
        let (ka, kb) = (k(a), k(b));
        ka.0.cmp(&kb.0).then(ka.1.cmp(&kb.1)).then(ka.2.total_cmp(&kb.2)).then(ka.3.cmp(&kb.3))
    });
    Ok(out)
}

/// One summary row per sample: the numbers a reader compares.
pub fn summary_row(v: &Value) -> Value {
    let r = &v["report"];
    json!({
        "sweep": v["sweep"], "size": v["size"], "value": v["value"], "seed": v["seed"],
        "energy": r["energy"], "max_force": r["max_force"],
        "n0": r["zero_modes"]["rigidity"], "ns": r["zero_modes"]["self_stresses"],
        "hessian_zeros": r["zero_modes"]["hessian"], "gram_zeros": r["zero_modes"]["gram"], "prestress_zeros": r["zero_modes"]["prestress"],
        "shear_modulus": r["shear_modulus"], "pressure": r["pressure"], "case": r["energetic_case"],
        "verdict": r["second_order"]["verdict"], "self_stress_positive": r["self_stress_positive"],
        "n_dof": r["n_dof"], "n_constraints": r["n_constraints"],
    })
}

/// Join the results of `dirs` into `out` (a JSON file: the list of per-sample summaries, with
/// the sample files they came from counted). Returns the number of samples.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<usize, ModelError> {
    for d in dirs {
        if !d.is_dir() {
            return Err(ModelError::Io {
                path: d.display().to_string(),
                message: "not a folder of sweep results".into(),
            });
        }
    }
    let all = collect(dirs)?;
    let rows: Vec<Value> = all.iter().map(summary_row).collect();
    let doc = json!({ "format": "rigidity-merge/1", "sources": dirs.iter().map(|d| d.display().to_string()).collect::<Vec<_>>(), "samples": rows });
    crate::format::io::write_atomic(
        out,
        serde_json::to_string_pretty(&doc).expect("JSON").as_bytes(),
    )?;
    Ok(all.len())
}
