//! `trainer il`: behaviour cloning on a demonstrations file, exported as an f32 weights file.

use crate::demos::Demonstrations;
use crate::export::{ExportSpec, export};
use crate::il::{BcConfig, IL_ACTIONS, train_bc};
use crate::nn::{Activation, Mlp};
use crate::params::MlpParams;
use policy_core::weights::{ACTIONS, Activation as FileActivation, NumericKind, Provenance};
use std::path::PathBuf;

/// `trainer il`.
#[derive(clap::Args)]
pub struct IlArgs {
    /// Demonstrations file (`trainer demos`).
    #[arg(long)]
    pub demos: PathBuf,
    /// Output weights file (f32; `trainer eval`, `firmware-sim run` and the firmware read it).
    #[arg(long)]
    pub out: PathBuf,
    /// Hidden layer widths (the paper's 1000,300,100).
    #[arg(long, value_delimiter = ',', default_value = "1000,300,100")]
    pub hidden: Vec<usize>,
    /// Optimisation steps (the seed ran about 100,000).
    #[arg(long, default_value_t = BcConfig::default().steps)]
    pub steps: usize,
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
    /// Seed of the initialisation, split, batches and dropout.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// Trains and exports.
pub fn il(args: &IlArgs) -> Result<(), Box<dyn std::error::Error>> {
    let data = Demonstrations::load(&args.demos)?;
    let mut sizes = vec![data.observation.observation_len()];
    sizes.extend(&args.hidden);
    sizes.push(ACTIONS);
    let mut net =
        Mlp::from_params(&MlpParams::he_init(&sizes, args.seed), Activation::Tanh, Activation::Tanh);
    let config = BcConfig {
        learning_rate: args.learning_rate,
        batch: args.batch,
        steps: args.steps,
        keep_probability: args.keep,
        log_every: args.log_every,
        seed: args.seed,
        ..BcConfig::default()
    };
    eprintln!("{} pairs in {} trajectories from {:?}", data.len(), data.trajectories(), data.maps);
    let log = train_bc(&mut net, &data, config, IL_ACTIONS);
    for entry in &log {
        eprintln!(
            "step {:>7}: train L1 {:.4}, validation L1 {:.4}",
            entry.step, entry.train_l1, entry.validation_l1
        );
    }
    let name = args.demos.file_stem().map_or("il".to_string(), |s| format!("IL {}", s.to_string_lossy()));
    let recipe = format!(
        "il demos={} steps={} lr={} batch={} keep={}",
        args.demos.display(),
        args.steps,
        args.learning_rate,
        args.batch,
        args.keep
    );
    let spec = ExportSpec {
        numeric: NumericKind::F32,
        hidden_activation: FileActivation::Tanh,
        observation: data.observation,
        actions: IL_ACTIONS,
        provenance: Provenance {
            model: &name,
            recipe: &recipe,
            iterations: args.steps as u32,
            seed: args.seed,
            git_commit: "unknown",
        },
        calibration: &[],
    };
    let file = export(&net.to_params(), &spec)?;
    let tmp = args.out.with_extension("tmp");
    std::fs::write(&tmp, &file)?;
    std::fs::rename(&tmp, &args.out)?;
    eprintln!("wrote {} ({} bytes)", args.out.display(), file.len());
    Ok(())
}
