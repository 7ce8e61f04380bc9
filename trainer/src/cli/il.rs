//! `trainer il`: behaviour cloning on a demonstrations file, exported as an f32 weights file.

use super::args::Architecture;
use crate::demos::Demonstrations;
use crate::il::{BcConfig, clone_to_weights};
use navsim::files::write_atomically;
use std::path::PathBuf;

/// `trainer il`.
#[derive(clap::Args)]
pub struct IlArgs {
    /// Demonstrations file (`trainer demos`).
    #[arg(long)]
    pub demos: PathBuf,
    /// Output weights file (f32; `trainer eval`, `firmware-sim run` and the firmware read it).
    #[arg(long, short)]
    pub out: PathBuf,
    /// Hidden layer widths (the paper's 1000,300,100).
    #[arg(long, value_delimiter = ',', default_value = "1000,300,100")]
    pub hidden: Vec<usize>,
    /// Gradient steps (the seed ran about 100,000).
    #[arg(long, default_value_t = BcConfig::default().steps)]
    pub il_steps: usize,
    /// Adam learning rate (seed: 1e-4).
    #[arg(long, default_value_t = BcConfig::default().learning_rate)]
    pub learning_rate: f32,
    /// Batch size (seed: 128).
    #[arg(long, default_value_t = BcConfig::default().batch)]
    pub batch: usize,
    /// Keep probability of the dropout after the first hidden layer.
    #[arg(long, default_value_t = BcConfig::default().keep_probability)]
    pub keep: f32,
    /// Validation every N steps.
    #[arg(long, default_value_t = BcConfig::default().log_every)]
    pub log_every: usize,
    /// The network: the paper's (tanh) or the V2R-style variant (ReLU; the seed's trunk is
    /// --hidden 512,512,512). Its observation must be the demonstrations'.
    #[arg(long, value_enum, default_value = "paper")]
    pub architecture: Architecture,
    /// Seed of the initialisation, split, batches and dropout.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// Trains and exports.
pub fn il(args: &IlArgs) -> Result<(), Box<dyn std::error::Error>> {
    let data = Demonstrations::load(&args.demos)?;
    if !(args.keep > 0.0 && args.keep <= 1.0) {
        return Err(format!("--keep {} is not a probability in (0, 1]", args.keep).into());
    }
    if args.batch == 0 || data.is_empty() {
        return Err(format!(
            "nothing to train on: batch {}, {} pairs in {}",
            args.batch,
            data.len(),
            args.demos.display()
        )
        .into());
    }
    let config = BcConfig {
        learning_rate: args.learning_rate,
        batch: args.batch,
        steps: args.il_steps,
        keep_probability: args.keep,
        log_every: args.log_every,
        seed: args.seed,
        progress: true,
        ..BcConfig::default()
    };
    eprintln!("{} pairs in {} trajectories from {:?}", data.len(), data.trajectories(), data.maps);
    let name = args.demos.file_stem().map_or("il".to_string(), |s| format!("IL {}", s.to_string_lossy()));
    let recipe = format!(
        "il demos={} steps={} lr={} batch={} keep={}",
        args.demos.display(),
        args.il_steps,
        args.learning_rate,
        args.batch,
        args.keep
    );
    if data.observation != args.architecture.observation() {
        return Err(format!(
            "{} holds observations of {} sectors, the {:?} architecture takes {}: record them with \
             `trainer demos --architecture` of the same name",
            args.demos.display(),
            data.observation.sectors,
            args.architecture,
            args.architecture.observation().sectors
        )
        .into());
    }
    let (file, log) = clone_to_weights(&data, args.architecture, &args.hidden, config, &name, &recipe)?;
    if let Some(last) = log.last() {
        eprintln!(
            "after {} steps: train L1 {:.4}, validation L1 {:.4}",
            last.step, last.train_l1, last.validation_l1
        );
    }
    write_atomically(&args.out, &file)?;
    eprintln!("wrote {} ({} bytes)", args.out.display(), file.len());
    Ok(())
}
