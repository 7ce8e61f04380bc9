//! `trainer export`: write a weights file.

use super::args::Architecture;
use crate::export::{ExportSpec, current_commit, export};
use crate::params::MlpParams;
use crate::rl::checkpoint::Checkpoint;
use crate::rl::export::export_checkpoint;
use clap::ValueEnum;
use navsim::files::write_atomically;
use policy_core::weights::{ACTIONS, NumericKind, Provenance};
use std::path::PathBuf;

#[derive(Clone, Copy, ValueEnum)]
pub enum Numeric {
    /// IEEE f32 weights.
    F32,
    /// Per-channel symmetric int8 weights, int32 biases.
    Int8,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum Init {
    /// He initialisation, W ~ N(0, 2/fan_in), b = 0 (the seed's RL initialisation).
    He,
    /// The hand-made laser-blind go-to-target baseline (38-2-2; ignores --hidden, --seed).
    Homing,
}

#[derive(clap::Args)]
pub struct ExportArgs {
    /// An untrained network: He-initialised or the hand-made homing baseline (or give
    /// --checkpoint).
    #[arg(long, value_enum, required_unless_present = "checkpoint", conflicts_with = "checkpoint")]
    pub untrained: Option<Init>,
    /// Export the policy of this checkpoint (`trainer rl`'s `RUN/checkpoint.bin`); int8 is
    /// calibrated on observations the policy meets in the simulator. --hidden,
    /// --architecture and --seed then come from the checkpoint.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Hidden layer widths, comma-separated (the paper's network: 1000,300,100).
    #[arg(long, value_delimiter = ',', default_value = "1000,300,100")]
    pub hidden: Vec<usize>,
    /// The network's observation and hidden activation (--untrained he).
    #[arg(long, value_enum, default_value = "paper")]
    pub architecture: Architecture,
    /// Seed of the initialisation.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Numeric kind of the file.
    #[arg(long, value_enum, default_value = "f32")]
    pub numeric: Numeric,
    /// Model name stored in the file's provenance [default: the run's name for --checkpoint
    /// (the folder holding `checkpoint.bin`, or the zoo folder above its `rl/`),
    /// "example-random" for --untrained he, "homing-baseline" for --untrained homing].
    #[arg(long)]
    pub name: Option<String>,
    /// Git commit stored in the file's provenance [default: `git rev-parse HEAD` of the current
    /// directory, or "unknown"].
    #[arg(long)]
    pub git_commit: Option<String>,
    /// Output file.
    #[arg(long, short)]
    pub out: PathBuf,
}

/// The name of the run a checkpoint belongs to: the folder holding it, or for a zoo run
/// (`NAME/rl/checkpoint.bin`) the recipe folder above.
fn run_name(checkpoint: &std::path::Path) -> Option<String> {
    let absolute = std::path::absolute(checkpoint).ok()?;
    let folder = absolute.parent()?;
    let folder = if folder.file_name()? == "rl" { folder.parent()? } else { folder };
    Some(folder.file_name()?.to_string_lossy().into_owned())
}

pub fn run(args: &ExportArgs) -> Result<(), Box<dyn std::error::Error>> {
    let numeric = match args.numeric {
        Numeric::F32 => NumericKind::F32,
        Numeric::Int8 => NumericKind::Int8,
    };
    let git_commit = args.git_commit.clone().unwrap_or_else(current_commit);
    let Some(init) = args.untrained else {
        let path = args.checkpoint.as_ref().ok_or("give --untrained or --checkpoint")?;
        let c = Checkpoint::load(path)?;
        let name = match &args.name {
            Some(name) => name.clone(),
            None => run_name(path).ok_or_else(|| {
                format!("{}: no run folder to name the model after; give --name", path.display())
            })?,
        };
        let file = export_checkpoint(&c, numeric, &name, &git_commit)?;
        write_atomically(&args.out, &file)?;
        eprintln!("wrote {} ({} bytes, iteration {})", args.out.display(), file.len(), c.iteration);
        return Ok(());
    };
    let architecture = match init {
        Init::Homing => Architecture::Paper,
        Init::He => args.architecture,
    };
    let observation = architecture.observation();
    let name = args.name.clone().unwrap_or_else(|| match init {
        Init::He => "example-random".to_string(),
        Init::Homing => "homing-baseline".to_string(),
    });
    let (params, recipe) = match init {
        Init::He => {
            let mut sizes = vec![observation.observation_len()];
            sizes.extend(&args.hidden);
            sizes.push(ACTIONS);
            (MlpParams::he_init(&sizes, args.seed), format!("he-init seed={} sizes={sizes:?}", args.seed))
        }
        Init::Homing => (MlpParams::homing_baseline(), "homing-baseline".to_string()),
    };
    let spec = ExportSpec {
        numeric,
        hidden_activation: architecture.file_activation(),
        observation,
        actions: architecture.from_scratch_actions(),
        provenance: Provenance {
            model: &name,
            recipe: &recipe,
            iterations: 0,
            seed: args.seed,
            git_commit: &git_commit,
        },
        calibration: &[],
    };
    let file = export(&params, &spec)?;
    write_atomically(&args.out, &file)?;
    eprintln!("wrote {} ({} bytes)", args.out.display(), file.len());
    Ok(())
}
