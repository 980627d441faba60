//! The `rigidity` command.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use rigidity_core::analysis::{AnalysisOptions, Stage};
use rigidity_core::linalg::partial::{PartialMethod, PartialOptions};
use rigidity_models::generate::Preparation;
use rigidity_models::model::voronoi::spv::SpvOptions;
use rigidity_models::work::PreparedAnalysis;
use rigidity_models::{Configuration, ModelError};

/// Large blocks on transparent huge pages: fewer page faults in the analysis of large systems
/// (see the module's docs).
#[global_allocator]
static ALLOCATOR: rigidity_models::huge_pages::HugePages = rigidity_models::huge_pages::HugePages;

#[derive(Parser)]
#[command(
    name = "rigidity",
    version,
    about = "Energetic rigidity of spring networks, vertex models, disk packings and frameworks",
    after_help = "Exit codes: 0 done; 1 an error, named in the message (nothing is written); \
                  2 a command line that cannot be parsed; 3 written, but the minimisation did \
                  not reach its force tolerance. `-o -` writes to standard output."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// A vertex or Voronoi model's energy, E = sum k_a (A - a0)^2 + k_p (P - p0)^2.
#[derive(clap::Args, Debug, Clone, Copy)]
struct CellEnergy {
    /// Preferred perimeter p0.
    #[arg(long, default_value_t = 3.8, allow_hyphen_values = true)]
    p0: f64,
    /// Preferred area a0.
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    a0: f64,
    /// Area stiffness k_a (0 drops the area constraints).
    #[arg(long = "k-a", default_value_t = 1.0, allow_hyphen_values = true)]
    k_a: f64,
    /// Perimeter stiffness k_p.
    #[arg(long = "k-p", default_value_t = 1.0, allow_hyphen_values = true)]
    k_p: f64,
}

/// How the random centres of a tessellation are made more uniform before use.
#[derive(clap::Args, Debug, Clone, Copy)]
struct PrepArgs {
    /// lloyd (each centre moved to its cell's centroid, --relax times) or spv (the paper's:
    /// self-propelled Voronoi dynamics, --spv-steps steps).
    #[arg(long, default_value = "lloyd")]
    prepare: PrepareKind,
    /// Lloyd steps [default: 5 with --prepare lloyd, 0 with --prepare spv].
    #[arg(long)]
    relax: Option<usize>,
    /// SPV time steps.
    #[arg(long, default_value_t = rigidity_models::generate::DEFAULT_SPV_STEPS)]
    spv_steps: usize,
    #[command(flatten)]
    dynamics: SpvDynamics,
}

/// The SPV dynamics' parameters, shared by `spv` and `--prepare spv` (defaults: cellGPU's, from
/// `SpvOptions::default`).
#[derive(clap::Args, Debug, Clone, Copy)]
struct SpvDynamics {
    /// SPV self-propulsion speed v0.
    #[arg(long, default_value_t = SpvOptions::default().v0, allow_hyphen_values = true)]
    v0: f64,
    /// SPV rotational diffusion D_r.
    #[arg(long, default_value_t = SpvOptions::default().dr, allow_hyphen_values = true)]
    dr: f64,
    /// SPV time step dt.
    #[arg(long, default_value_t = SpvOptions::default().dt, allow_hyphen_values = true)]
    dt: f64,
}

#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
enum PrepareKind {
    Lloyd,
    Spv,
}

impl PrepArgs {
    fn preparation(&self, cells: usize, seed: u64) -> Result<Preparation, ModelError> {
        use rigidity_models::generate::DEFAULT_LLOYD;
        let SpvDynamics { v0, dr, dt } = self.dynamics;
        Ok(match self.prepare {
            PrepareKind::Lloyd => {
                Preparation { cells, seed, lloyd: self.relax.unwrap_or(DEFAULT_LLOYD), spv: None }
            }
            PrepareKind::Spv => {
                let spv =
                    SpvOptions { steps: self.spv_steps, v0, dr, dt, seed, ..Default::default() };
                spv.check()?;
                Preparation { cells, seed, lloyd: self.relax.unwrap_or(0), spv: Some(spv) }
            }
        })
    }
}

#[derive(Subcommand)]
enum Generate {
    /// A spring network on the edges of a periodic Voronoi tessellation (unminimised).
    Spring {
        /// Number of cells N_cell (2 N_cell vertices, 3 N_cell springs).
        #[arg(long)]
        cells: usize,
        /// Seed of the random points.
        #[arg(long)]
        seed: u64,
        /// Rest length l0.
        #[arg(long, default_value_t = 0.61, allow_hyphen_values = true)]
        l0: f64,
        /// Spring constant k_l (E = k_l sum (L - l0)^2).
        #[arg(long = "k-l", default_value_t = 2.0, allow_hyphen_values = true)]
        k_l: f64,
        /// How the centres are prepared.
        #[command(flatten)]
        prep: PrepArgs,
        /// Output file.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// A vertex model on the cells of a periodic Voronoi tessellation (unminimised).
    Vertex {
        /// Number of cells N_cell.
        #[arg(long)]
        cells: usize,
        /// Seed of the random points.
        #[arg(long)]
        seed: u64,
        /// The cells' energy.
        #[command(flatten)]
        energy: CellEnergy,
        /// How the centres are prepared.
        #[command(flatten)]
        prep: PrepArgs,
        /// Output file.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// A Voronoi (SPV) model: random cell centres, their Voronoi cells (unminimised).
    Voronoi {
        /// Number of cells N_cell.
        #[arg(long)]
        cells: usize,
        /// Seed of the random centres.
        #[arg(long)]
        seed: u64,
        /// The cells' energy.
        #[command(flatten)]
        energy: CellEnergy,
        /// How the centres are prepared.
        #[command(flatten)]
        prep: PrepArgs,
        /// Output file.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// A jammed disk packing at one state of self stress (the protocol is the generator).
    Disks {
        /// Number of disks.
        #[arg(long)]
        n: usize,
        /// Seed of positions and radii.
        #[arg(long)]
        seed: u64,
        /// Standard deviation of the radii over their mean.
        #[arg(long, default_value_t = 0.2, allow_hyphen_values = true)]
        polydispersity: f64,
        /// Print every minimisation of the protocol.
        #[arg(long)]
        verbose: bool,
        /// Output file.
        #[arg(short, long)]
        output: PathBuf,
    },
}

#[derive(Subcommand)]
enum Command {
    /// Write an unminimised starting configuration (rigidity/1).
    #[command(subcommand)]
    Generate(Generate),
    /// Run self-propelled Voronoi dynamics on a Voronoi model's centres (kind voronoi):
    /// dr/dt = mu F + v0 n, the directors diffusing at D_r; Euler-Maruyama, seeded.
    Spv {
        /// The configuration file.
        config: PathBuf,
        /// Output file.
        #[arg(short, long)]
        output: PathBuf,
        /// Time steps.
        #[arg(long, default_value_t = rigidity_models::generate::DEFAULT_SPV_STEPS)]
        steps: usize,
        #[command(flatten)]
        dynamics: SpvDynamics,
        /// Mobility mu.
        #[arg(long, default_value_t = SpvOptions::default().mu, allow_hyphen_values = true)]
        mu: f64,
        /// Seed of the directors and their noise.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Minimise a configuration's energy: FIRE, then Newton with the exact Hessian.
    Minimize {
        /// The configuration file.
        config: PathBuf,
        /// Output file.
        #[arg(short, long)]
        output: PathBuf,
        /// FIRE alone (no Newton polish).
        #[arg(long)]
        fire_only: bool,
        /// FIRE hands over to Newton once max |F| is below this [default: 1e-6, or 1e-3 above
        /// 10^5 dofs: large systems converge fastest with an early handover, and Newton's damping
        /// keeps the steps safe far from the minimum].
        #[arg(long, allow_hyphen_values = true)]
        handover: Option<f64>,
        /// FIRE's step budget per run [default: 200000].
        #[arg(long)]
        fire_steps: Option<usize>,
    },
    /// Run a parameter sweep: every sample generated, minimised, analysed and written as its own
    /// JSON file; a rerun skips finished samples.
    Sweep {
        /// spring, vertex, vertex-ka0, voronoi or disks.
        kind: String,
        /// name=start:stop:step (l0 for springs, p0 for vertex models; none for disks).
        #[arg(long)]
        param: Option<String>,
        /// Seeds per value (1..=samples).
        #[arg(long, default_value_t = 4)]
        samples: usize,
        /// N_cell (spring, vertex) or the number of disks.
        #[arg(long, default_value_t = 100)]
        cells: usize,
        /// One of N disjoint slices, K/N.
        #[arg(long)]
        shard: Option<String>,
        /// How the centres are prepared (spring, vertex and Voronoi kinds).
        #[command(flatten)]
        prep: PrepArgs,
        /// Output folder.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Join folders of sweep results into one JSON file of per-sample summaries.
    Merge {
        /// Folders of sweep results.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output file.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Reproduce the paper: sweeps, figures (SVG, PNG, CSV) and the claims table.
    Reproduce {
        /// Output folder.
        #[arg(short, long, default_value = "reproduction")]
        output: PathBuf,
        /// The paper's sizes and counts (hours) instead of the quick default (minutes).
        #[arg(long)]
        paper: bool,
    },
    /// Check every constraint family's exact gradient and Hessian against finite differences, and
    /// the assembled energy's (up to 600 dofs); exit 1 if any disagrees beyond the tolerance.
    Check {
        /// The configuration file.
        config: PathBuf,
        /// Largest normwise relative error accepted.
        #[arg(long, default_value_t = 1e-6, allow_hyphen_values = true)]
        tol: f64,
        /// Check every STRIDE-th constraint of each family (1: all).
        #[arg(long, default_value_t = 1)]
        stride: usize,
    },
    /// Analyse a configuration (rigidity/1): zero modes, self stresses, spectra, shear modulus,
    /// the second-order test and the energetic case.
    Analyze {
        /// The configuration file.
        config: PathBuf,
        /// Print the rigidity-report/1 JSON instead of the summary.
        #[arg(long)]
        json: bool,
        /// Zero tolerance on eigenvalues.
        #[arg(long, default_value_t = 1e-10, allow_hyphen_values = true)]
        zero_tol: f64,
        /// Zero tolerance relative to the largest eigenvalue of R^T R, in place of --zero-tol
        /// (for stiff or heavily duplicated constraints, whose rounding reaches 1e-10).
        #[arg(long, value_name = "REL", allow_hyphen_values = true, conflicts_with = "zero_tol")]
        zero_tol_relative: Option<f64>,
        /// Also write NPY arrays PREFIX_hessian.npy, _gram.npy, _prestress.npy (eigenvalues),
        /// _zero_modes.npy (N_dof x m) and _self_stresses.npy (M x N_s).
        #[arg(long, value_name = "PREFIX")]
        npy: Option<String>,
        /// dense: every eigenvalue of H, R^T R and P; sparse: sparse factorisations only (N_s, the
        /// lowest Hessian and prestress eigenvalues, G, the second-order test for N_s <= 1);
        /// auto: sparse above 6000 dofs or where the dense analysis would need more than half
        /// the machine's memory.
        #[arg(long, value_enum, default_value_t = Method::Auto)]
        method: Method,
        /// How many of the lowest nonzero Hessian eigenvalues the report lists [default: 10], or
        /// how many of the lowest eigenvalues the sparse analysis computes [default: 20].
        #[arg(long)]
        lowest: Option<usize>,
        /// How many of P's lowest eigenvalues the sparse analysis computes [default: --lowest]. The
        /// energetic case needs only the lowest, and the number of negative ones is counted
        /// exactly (LDL^T inertia) whatever this is; 1 saves most of a large analysis's time.
        #[arg(long)]
        lowest_prestress: Option<usize>,
        /// The sparse analysis's eigensolver (all shift-invert): lanczos (block Lanczos with
        /// locking), subspace (block subspace iteration), or auto (Lanczos, handing clusters of
        /// equal eigenvalues to subspace iteration, and falling back to it if Lanczos gives up).
        #[arg(long, value_enum, default_value_t = Eigensolver::Auto)]
        eigensolver: Eigensolver,
    },
    /// Write one self-contained HTML page that draws the configuration, colours its constraints
    /// by the residuals f_a and the self stresses, animates the zero modes, the lowest Hessian
    /// modes and the second-order witness, and shows the report beside them. Without --report it
    /// runs the analysis (as `analyze`); with one, it shows that report and its witness.
    View {
        /// The configuration file.
        config: PathBuf,
        /// A report of this configuration (`analyze --json`) to show instead of analysing.
        #[arg(long)]
        report: Option<PathBuf>,
        /// The page to write (`-`: standard output).
        #[arg(short, long)]
        output: PathBuf,
        /// How the analysis computes (see `analyze`).
        #[arg(long, value_enum, default_value_t = Method::Auto)]
        method: Method,
        /// How many nontrivial zero modes, and how many of the lowest Hessian modes, the page
        /// carries at most (each stored as float32).
        #[arg(long, default_value_t = 8)]
        modes: usize,
        /// How many self stresses the page carries at most.
        #[arg(long, default_value_t = 4)]
        stresses: usize,
    },
}

/// The sparse analysis's eigensolver.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Eigensolver {
    Auto,
    Lanczos,
    Subspace,
}

/// How `analyze` computes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Method {
    Auto,
    Dense,
    Sparse,
}

/// What `run` reports besides an error: every requested output was written; or it was, but the
/// minimisation it holds did not converge (exit code [`NOT_CONVERGED`]).
#[derive(Debug, PartialEq, Eq)]
enum Outcome {
    Done,
    NotConverged,
}

/// The exit code of a command that wrote its output but whose minimisation did not reach the
/// force tolerance. (1 is an error with nothing written, 2 a command line clap refuses.)
const NOT_CONVERGED: u8 = 3;

/// `--name` must be a finite number that is not negative (`what` it is). (The generators check
/// their parameters too, by their own names; this names the option.)
fn non_negative(name: &str, x: f64, what: &str) -> Result<f64, ModelError> {
    if !(x.is_finite() && x >= 0.0) {
        return Err(ModelError::Invalid(format!(
            "--{name} must be a finite number, not negative ({what}), got {x}"
        )));
    }
    Ok(x)
}

/// `--name` must be a finite positive number.
fn positive(name: &str, x: f64) -> Result<f64, ModelError> {
    if !(x.is_finite() && x > 0.0) {
        return Err(ModelError::Invalid(format!(
            "--{name} must be a finite positive number, got {x}"
        )));
    }
    Ok(x)
}

/// Write `text` to standard output, an error (not a panic) when that fails.
fn emit(text: &str) -> Result<(), ModelError> {
    rigidity_models::format::io::write_stdout(text.as_bytes())
}

fn run(cli: Cli) -> Result<Outcome, ModelError> {
    match cli.command {
        Command::Generate(g) => generate_command(g),
        Command::Spv { config, output, steps, dynamics: SpvDynamics { v0, dr, dt }, mu, seed } => {
            spv_command(config, output, SpvOptions { steps, v0, dr, dt, mu, seed })
        }
        Command::Minimize { config, output, fire_only, handover, fire_steps } => {
            minimize_command(config, output, fire_only, handover, fire_steps)
        }
        Command::Sweep { kind, param, samples, cells, shard, prep, output } => {
            sweep_command(kind, param, samples, cells, shard, prep, output)
        }
        Command::Merge { dirs, output } => {
            let n = rigidity_models::study::sweep::merge(&dirs, &output)?;
            eprintln!("merged {n} samples into {}", output.display());
            Ok(Outcome::Done)
        }
        Command::Reproduce { output, paper } => {
            use rigidity_models::study::reproduce::{reproduce, Preset};
            let preset = if paper { Preset::paper() } else { Preset::quick() };
            let t = std::time::Instant::now();
            let claims = reproduce(&preset, &output, true)?;
            let agree = claims.iter().filter(|c| c.agree).count();
            emit(&std::fs::read_to_string(output.join("table.md")).unwrap_or_default())?;
            eprintln!(
                "{} run in {:.1} s: {agree}/{} claims agree; figures in {}",
                preset.name,
                t.elapsed().as_secs_f64(),
                claims.len(),
                output.join("figures").display()
            );
            Ok(Outcome::Done)
        }
        Command::Check { config, tol, stride } => check_command(&config, tol, stride),
        Command::View { config, report, output, method, modes, stresses } => {
            let limits = rigidity_models::view::Limits { modes, stresses };
            view_command(&config, report.as_deref(), &output, core_method(method), limits)
        }
        Command::Analyze {
            config,
            json,
            zero_tol,
            zero_tol_relative,
            npy,
            method,
            lowest,
            lowest_prestress,
            eigensolver,
        } => {
            positive("zero-tol", zero_tol)?;
            if let Some(rel) = zero_tol_relative {
                positive("zero-tol-relative", rel)?;
            }
            let method = core_method(method);
            let method_of_partial = match eigensolver {
                Eigensolver::Auto => PartialMethod::Auto,
                Eigensolver::Lanczos => PartialMethod::Lanczos,
                Eigensolver::Subspace => PartialMethod::SubspaceIteration,
            };
            let opts = AnalysisOptions {
                method,
                memory: rigidity_core::analysis::method::machine_memory(),
                zero_tol,
                relative_zero_tol: zero_tol_relative,
                lowest: lowest.unwrap_or(AnalysisOptions::default().lowest),
                lowest_prestress,
                partial: PartialOptions { method: method_of_partial, ..Default::default() },
                keep_self_stresses: npy.is_some(),
                ..Default::default()
            };
            analyze_command(&config, &opts, lowest, json, npy.as_deref())
        }
    }
}

/// `generate`: a spring network, a vertex model or a jammed packing, written to its output.
fn generate_command(g: Generate) -> Result<Outcome, ModelError> {
    use rigidity_models::generate::{spring_network, vertex_model, voronoi_model};
    let is_voronoi = matches!(g, Generate::Voronoi { .. });
    let (cfg, out) = match g {
        Generate::Spring { cells, seed, l0, k_l, prep, output } => {
            non_negative("l0", l0, "a rest length")?;
            non_negative("k-l", k_l, "a stiffness")?;
            (spring_network(&prep.preparation(cells, seed)?, k_l, l0)?, output)
        }
        Generate::Vertex { cells, seed, energy, prep, output }
        | Generate::Voronoi { cells, seed, energy, prep, output } => {
            let CellEnergy { p0, a0, k_a, k_p } = energy;
            non_negative("p0", p0, "a perimeter")?;
            non_negative("a0", a0, "an area")?;
            non_negative("k-a", k_a, "a stiffness")?;
            non_negative("k-p", k_p, "a stiffness")?;
            let p = prep.preparation(cells, seed)?;
            let make = if is_voronoi { voronoi_model } else { vertex_model };
            (make(&p, k_a, k_p, a0, p0)?, output)
        }
        Generate::Disks { n, seed, polydispersity, verbose, output } => {
            use rigidity_models::model::jamming::{jam, JammingOptions};
            let opts = JammingOptions { n, seed, polydispersity, ..Default::default() };
            let t = std::time::Instant::now();
            let j = jam(&opts, |s| {
                if verbose {
                    eprintln!(
                        "phi {:.12}  {}{}  contacts {:5}  N_s {:3}  rattlers {:3}  pressure {:.3e}  max force {:.1e}  steps {}+{}",
                        s.phi, if s.jammed { "jammed  " } else { "unjammed" }, if s.converged { "" } else { " (unconverged)" }, s.contacts, s.self_stresses, s.rattlers.len(), s.pressure, s.max_force, s.steps.0, s.steps.1
                    );
                }
            })?;
            let s = j.last();
            eprintln!(
                "jammed in {:.1} s after {} minimisations: phi {:.9}, pressure {:.3e}, {} contacts ({} over isostatic), {} rattlers",
                t.elapsed().as_secs_f64(), j.stages.len(), s.phi, s.pressure, s.contacts, s.contacts as i64 - s.isostatic(n) as i64, s.rattlers.len()
            );
            (j.config, output)
        }
    };
    cfg.write(&out)?;
    eprintln!("wrote {} ({} points)", out.display(), cfg.n_points());
    Ok(Outcome::Done)
}

/// `spv`: SPV dynamics on a Voronoi model's centres, a line of progress every tenth of the run.
fn spv_command(config: PathBuf, output: PathBuf, opts: SpvOptions) -> Result<Outcome, ModelError> {
    use rigidity_models::model::voronoi::spv::run_spv;
    let mut cfg = Configuration::read(&config)?;
    if cfg.kind != rigidity_models::Kind::Voronoi {
        return Err(ModelError::Key {
            key: "kind".into(),
            message: format!(
                "SPV dynamics moves the centres of kind voronoi, not {}",
                cfg.kind.as_str()
            ),
        });
    }
    let t = std::time::Instant::now();
    let every = (opts.steps / 10).max(1);
    let r = run_spv(&mut cfg, &opts, &mut |step| {
        if step % every == 0 {
            eprintln!("[{:7.1} s] SPV step {step} of {}", t.elapsed().as_secs_f64(), opts.steps);
        }
        std::ops::ControlFlow::Continue(())
    })?;
    cfg.metadata.insert(
        "spv".into(),
        serde_json::json!({ "steps": r.steps, "v0": opts.v0, "dr": opts.dr, "dt": opts.dt, "mu": opts.mu, "seed": opts.seed }),
    );
    cfg.write(&output)?;
    eprintln!(
        "SPV {} steps in {:.1} s (time {:.3}): energy {:.6e}, max force {:.3e} at the last step",
        r.steps,
        t.elapsed().as_secs_f64(),
        r.steps as f64 * opts.dt,
        r.energy,
        r.max_force
    );
    Ok(Outcome::Done)
}

/// `minimize`: FIRE then Newton (vertex models with T1s, disks with a neighbour list).
fn minimize_command(
    config: PathBuf,
    output: PathBuf,
    fire_only: bool,
    handover: Option<f64>,
    fire_steps: Option<usize>,
) -> Result<Outcome, ModelError> {
    use rigidity_models::work::{minimize_configuration, MinimizeSettings};
    if let Some(h) = handover {
        positive("handover", h)?;
    }
    let mut cfg = Configuration::read(&config)?;
    if cfg.kind == rigidity_models::Kind::Disks && (fire_only || handover.is_some()) {
        return Err(ModelError::Invalid("--fire-only and --handover do not apply to disks: their relaxation alternates FIRE and Newton as the neighbour list follows the disks".into()));
    }
    let settings = MinimizeSettings { fire_only, handover, fire_steps };
    let t = std::time::Instant::now();
    let r = minimize_configuration(&mut cfg, &settings, &mut minimize_progress())?;
    cfg.write(&output)?;
    if let Some(t1) = r.t1 {
        eprintln!(
            "{} T1 transitions ({} refused as raising the energy, {} restarts at a tiling met before)",
            t1.transitions, t1.refused, t1.revisits
        );
    }
    if let Some(f) = r.flips {
        eprintln!(
            "{} rebuilds on new Delaunay neighbours{}",
            f.flips,
            if f.on_a_flip {
                "; stopped on a Voronoi edge of length zero (four centres on one circle), where the energy is not differentiable: the state before it is kept"
            } else {
                ""
            }
        );
    }
    match &r.schedule {
        Some(s) => eprintln!("{}", schedule_line(s)),
        None => eprintln!(
            "FIRE {} and Newton {} steps (neighbour list rebuilt as the disks move) in {:.1} s: energy {:.12e}, max force {:.3e}{}",
            r.fire_steps,
            r.newton_steps,
            t.elapsed().as_secs_f64(),
            r.energy,
            r.max_force,
            if r.converged { "" } else { " (NOT converged)" }
        ),
    }
    Ok(if r.converged { Outcome::Done } else { Outcome::NotConverged })
}

/// The closing line of a FIRE -> Newton minimisation.
fn schedule_line(r: &rigidity_models::model::minimize::MinimizeReport) -> String {
    format!(
        "FIRE {} steps in {:.1} s (max force {:.3e}), Newton {} steps in {:.1} s{}{}: energy {:.12e}, max force {:.3e}{}",
        r.fire_steps,
        r.fire_seconds,
        r.fire_force,
        r.newton_steps,
        r.newton_seconds,
        match r.rounds {
            0 => String::new(),
            n => format!(", {n} more round{} of FIRE and Newton", if n == 1 { "" } else { "s" }),
        },
        if r.fallback { ", then FIRE to its cutoff and a Newton polish" } else { "" },
        r.energy,
        r.max_force,
        if r.converged {
            ""
        } else if r.precision_limited {
            " (NOT converged: Newton stalled at the limit of double precision, above the cutoff)"
        } else {
            " (NOT converged)"
        }
    )
}

/// `sweep`: every argument checked before any work starts, then the samples of this shard.
fn sweep_command(
    kind: String,
    param: Option<String>,
    samples: usize,
    cells: usize,
    shard: Option<String>,
    prep: PrepArgs,
    output: PathBuf,
) -> Result<Outcome, ModelError> {
    use rigidity_models::study::sweep::{
        check_output_dir, run_sweep, ParamRange, Shard, Sweep, SweepKind,
    };
    // Every argument is checked before any work starts.
    let kind = SweepKind::parse(&kind)?;
    let param = param.as_deref().map(ParamRange::parse).transpose()?;
    let shard = shard.as_deref().map(Shard::parse).transpose()?;
    check_output_dir(&output)?;
    let mut sweep = Sweep::new(kind, param, samples, cells)?;
    let p = prep.preparation(cells, 0)?;
    (sweep.lloyd, sweep.spv) = (p.lloyd, p.spv);
    let t = std::time::Instant::now();
    let s = run_sweep(&sweep, &output, shard, true)?;
    eprintln!(
        "{} samples: {} run, {} already done, {} failed, in {:.1} s",
        s.total,
        s.ran,
        s.skipped,
        s.failed,
        t.elapsed().as_secs_f64()
    );
    if s.failed > 0 {
        return Err(ModelError::Invalid(format!(
            "{} samples failed; their error records are in {}",
            s.failed,
            output.display()
        )));
    }
    Ok(Outcome::Done)
}

/// `analyze`: the report or the summary on standard output, progress on standard error for a
/// sparse analysis; `lowest` is the command line's (the sparse default is 20).
fn analyze_command(
    config: &std::path::Path,
    opts: &AnalysisOptions,
    lowest: Option<usize>,
    json: bool,
    npy: Option<&str>,
) -> Result<Outcome, ModelError> {
    use rigidity_core::Method;
    let cfg = Configuration::read(config)?;
    let prepared = PreparedAnalysis::new(&cfg, opts, lowest)?;
    let method = prepared.method();
    if npy.is_some() && method == Method::Sparse {
        return Err(ModelError::Invalid("--npy needs the dense analysis (--method dense)".into()));
    }
    for w in prepared.warnings() {
        eprintln!("warning: {w}");
    }
    // Long work shows progress: every stage of a sparse analysis, and a dense one's slow stages.
    let mut progress = |st: &Stage| {
        if method == Method::Sparse || st.seconds >= 0.5 {
            let detail =
                if st.detail.is_empty() { String::new() } else { format!(" ({})", st.detail) };
            eprintln!("{} analysis: {}{detail} in {:.2} s", method.as_str(), st.name, st.seconds);
        }
    };
    let done = prepared.run(&mut progress)?;
    if let Some(prefix) = npy {
        rigidity_models::format::npy::write_analysis(prefix, &done.analysis)?;
    }
    emit(&if json { done.report().to_json() } else { done.summary() })?;
    Ok(Outcome::Done)
}

/// The engine's method of the command line's.
fn core_method(m: Method) -> rigidity_core::Method {
    match m {
        Method::Auto => rigidity_core::Method::Auto,
        Method::Dense => rigidity_core::Method::Dense,
        Method::Sparse => rigidity_core::Method::Sparse,
    }
}

/// `view`: the page of a configuration, from an analysis run here or from a report.
fn view_command(
    config: &std::path::Path,
    report: Option<&std::path::Path>,
    output: &std::path::Path,
    method: rigidity_core::Method,
    limits: rigidity_models::view::Limits,
) -> Result<Outcome, ModelError> {
    use rigidity_models::format::report::Report;
    let cfg = Configuration::read(config)?;
    let title = config.file_name().map_or("rigidity".into(), |n| n.to_string_lossy().into_owned());
    let page = match report {
        Some(path) => {
            let report = Report::read(path)?;
            rigidity_models::view::report_page(&cfg, &report, &title, limits)?
        }
        None => {
            let opts = AnalysisOptions {
                method,
                memory: rigidity_core::analysis::method::machine_memory(),
                ..Default::default()
            };
            let mut progress = |st: &Stage| {
                if st.seconds >= 0.5 {
                    eprintln!("analysis: {} in {:.2} s", st.name, st.seconds);
                }
            };
            rigidity_models::view::view_page(&cfg, &opts, &title, limits, &mut progress)?
        }
    };
    rigidity_models::format::io::write_atomic(output, page.as_bytes())?;
    if output.as_os_str() != "-" {
        eprintln!("wrote {} ({:.1} MB)", output.display(), page.len() as f64 / 1e6);
    }
    Ok(Outcome::Done)
}

/// `check`: the finite-difference report of every constraint family, one line each.
fn check_command(config: &std::path::Path, tol: f64, stride: usize) -> Result<Outcome, ModelError> {
    use rigidity_core::system::fd::FdReport;
    positive("tol", tol)?;
    if stride == 0 {
        return Err(ModelError::Invalid("--stride must be at least 1".into()));
    }
    let cfg = Configuration::read(config)?;
    let rows = rigidity_models::work::check_configuration(&cfg, stride)?;
    let err = |w: &Option<rigidity_core::system::fd::FdWorst>| {
        w.as_ref().map_or("-".to_string(), |w| {
            format!("{:.1e}{}", w.error, if w.absolute { " abs" } else { "" })
        })
    };
    let width = rows.iter().map(|(n, _)| n.len()).max().unwrap_or(6).max(6);
    let mut text = format!(
        "finite differences against the exact derivatives, {}: normwise relative error per object (abs: both below 1e-10, absolute)
{:width$}  {:>7}  {:>10}  {:>10}
",
        config.display(),
        "family",
        "checked",
        "gradient",
        "Hessian"
    );
    let mut worst: Option<(&str, &FdReport)> = None;
    for (name, r) in &rows {
        text += &format!(
            "{name:width$}  {:>7}  {:>10}  {:>10}
",
            r.checked,
            err(&r.gradient),
            err(&r.hessian)
        );
        if worst.is_none_or(|(_, w)| r.worst_error() > w.worst_error()) {
            worst = Some((name, r));
        }
    }
    let bad = worst.filter(|(_, r)| !(r.worst_error() <= tol));
    match bad {
        None => {
            text += &format!(
                "every derivative agrees with finite differences to {tol:.0e}
"
            )
        }
        Some((_, r)) => {
            text += &format!(
                "worst:
{r}"
            )
        }
    }
    emit(&text)?;
    match bad {
        None => Ok(Outcome::Done),
        Some((name, r)) => Err(ModelError::Invalid(format!(
            "the derivatives of `{name}` disagree with finite differences: error {:.2e} above --tol {tol:.0e}",
            r.worst_error()
        ))),
    }
}

fn main() -> ExitCode {
    // Nearly singular factorisations run several times faster without subnormal numbers.
    rigidity_core::linalg::subnormal::flush_subnormals_to_zero();
    // The same bits for any number of threads (RAYON_NUM_THREADS).
    rigidity_core::linalg::parallelism::use_deterministic_parallelism();
    let cli = Cli::parse();
    match run(cli) {
        Ok(Outcome::Done) => ExitCode::SUCCESS,
        Ok(Outcome::NotConverged) => ExitCode::from(NOT_CONVERGED),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The minimiser's progress on stderr: a spinner with the current step on a terminal, and a line
/// for every Newton step and every hand-back to FIRE (on a terminal above the spinner; otherwise,
/// with a line every 1000 FIRE steps, as a log).
fn minimize_progress(
) -> impl FnMut(rigidity_models::model::minimize::Progress) -> std::ops::ControlFlow<()> {
    use rigidity_models::model::minimize::Progress;
    use std::io::IsTerminal;
    let terminal = std::io::stderr().is_terminal();
    let bar = if terminal {
        indicatif::ProgressBar::new_spinner()
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    let start = std::time::Instant::now();
    move |p: Progress| {
        let line = |text: String| {
            let text = format!("[{:7.1} s] {text}", start.elapsed().as_secs_f64());
            if terminal {
                bar.println(text);
            } else {
                eprintln!("{text}");
            }
        };
        match p {
            Progress::Fire { steps, max_force, target } => {
                bar.set_message(format!("FIRE step {steps}: max |F| {max_force:.3e} (to {target:.1e})"));
                if !terminal && steps % 1000 == 0 {
                    line(format!("FIRE step {steps}: max |F| {max_force:.3e} (to {target:.1e})"));
                }
            }
            Progress::Newton { steps, max_force, energy, damping } => {
                bar.set_message(format!("Newton step {steps}: max |F| {max_force:.3e}"));
                line(format!("Newton step {steps}: max |F| {max_force:.3e}, E {energy:.12e}, next damping {damping:.1e}"));
            }
            Progress::HandBack { round, max_force } => line(match round {
                0 => format!("Newton stopped at max |F| {max_force:.3e}: FIRE to its cutoff, then a Newton polish"),
                r => format!("Newton stopped at max |F| {max_force:.3e}: round {r} of FIRE and Newton"),
            }),
        }
        std::ops::ControlFlow::Continue(())
    }
}
