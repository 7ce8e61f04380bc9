//! `trainer`: command-line front end.

use clap::{Parser, Subcommand, ValueEnum};
use policy_core::obs::ObsConfig;
use policy_core::weights::{Activation, NumericKind, Provenance};
use std::path::PathBuf;
use std::process::ExitCode;
use trainer::export::{ExportSpec, SEED_RL_ACTIONS, export};
use trainer::params::{MlpParams, PAPER_LAYER_SIZES};

/// Train map-less navigation policies (Reinforced Imitation, Pfeiffer et al. 2018) and export
/// them as policy-core weights files.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Write a weights file for the paper's 38-1000-300-100-2 tanh network.
    Export(ExportArgs),
}

#[derive(Clone, Copy, ValueEnum)]
enum Numeric {
    /// IEEE f32 weights.
    F32,
    /// Per-channel symmetric int8 weights, int32 biases.
    Int8,
}

#[derive(Clone, Copy, ValueEnum)]
enum Init {
    /// He initialisation, W ~ N(0, 2/fan_in), b = 0 (the seed's RL initialisation).
    He,
}

#[derive(clap::Args)]
struct ExportArgs {
    /// Where the parameters come from.
    #[arg(long, value_enum)]
    init: Init,
    /// Seed of the initialisation.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Numeric kind of the file.
    #[arg(long, value_enum, default_value = "f32")]
    numeric: Numeric,
    /// Model name stored in the file's provenance.
    #[arg(long, default_value = "example-random")]
    name: String,
    /// Git commit stored in the file's provenance.
    #[arg(long, default_value = "unknown")]
    git_commit: String,
    /// Output file.
    #[arg(long)]
    out: PathBuf,
}

fn run_export(args: &ExportArgs) -> Result<(), Box<dyn std::error::Error>> {
    let Init::He = args.init;
    let params = MlpParams::he_init(&PAPER_LAYER_SIZES, args.seed);
    let recipe = format!("he-init seed={}", args.seed);
    let spec = ExportSpec {
        numeric: match args.numeric {
            Numeric::F32 => NumericKind::F32,
            Numeric::Int8 => NumericKind::Int8,
        },
        hidden_activation: Activation::Tanh,
        observation: ObsConfig::PAPER,
        actions: SEED_RL_ACTIONS,
        provenance: Provenance {
            model: &args.name,
            recipe: &recipe,
            iterations: 0,
            seed: args.seed,
            git_commit: &args.git_commit,
        },
        calibration: &[],
    };
    let file = export(&params, &spec)?;
    let tmp = args.out.with_extension("tmp");
    std::fs::write(&tmp, &file)?;
    std::fs::rename(&tmp, &args.out)?;
    eprintln!("wrote {} ({} bytes)", args.out.display(), file.len());
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Export(args) => run_export(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("trainer: {e}");
            ExitCode::FAILURE
        }
    }
}
