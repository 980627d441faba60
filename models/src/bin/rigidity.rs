//! The `rigidity` command.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use rigidity_core::analysis::{analyze, AnalysisOptions};
use rigidity_models::report::{report_json, summary};
use rigidity_models::{build_system, Configuration, ModelError};

#[derive(Parser)]
#[command(name = "rigidity", version, about = "Energetic rigidity of spring networks, vertex models, disk packings and frameworks")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Analyse a configuration (rigidity/1): zero modes, self stresses, spectra, shear modulus,
    /// the second-order test and the energetic case.
    Analyze {
        /// The configuration file.
        config: PathBuf,
        /// Print the rigidity-report/1 JSON instead of the summary.
        #[arg(long)]
        json: bool,
        /// Zero tolerance on eigenvalues.
        #[arg(long, default_value_t = 1e-10)]
        zero_tol: f64,
    },
}

fn run(cli: Cli) -> Result<(), ModelError> {
    match cli.command {
        Command::Analyze { config, json, zero_tol } => {
            let cfg = Configuration::read(&config)?;
            let mut model = build_system(&cfg)?;
            let opts = AnalysisOptions { zero_tol, volume: model.volume, dim: model.dim, ..Default::default() };
            let a = analyze(&mut model.system, &opts)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&report_json(cfg.kind, &a, &opts)).expect("JSON value"));
            } else {
                print!("{}", summary(cfg.kind, &a));
            }
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
