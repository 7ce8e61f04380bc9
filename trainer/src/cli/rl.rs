//! `trainer rl`: policy optimisation with CPO or TRPO, from scratch or from an IL policy.

use super::args::Architecture;
use crate::rl::config::{Algorithm, Reward, RlConfig};
use crate::rl::run::{Progress, Run};
use crate::rl::settings::{Setting, SettingError, apply};
use clap::ValueEnum;
use std::path::PathBuf;

/// `--algo`.
#[derive(Clone, Copy, ValueEnum)]
pub enum AlgoArg {
    /// Constrained Policy Optimization: collisions are a constraint (cost limit --cost-limit).
    Cpo,
    /// TRPO with a fixed collision penalty (--collision-penalty) in the reward.
    Trpo,
}

/// `--reward`.
#[derive(Clone, Copy, ValueEnum)]
pub enum RewardArg {
    /// Only +10 at the goal.
    Sparse,
    /// Progress in Euclidean distance to the target.
    Euclidean,
    /// Progress in shortest-path distance to the target (the seed's default).
    Shortest,
}

/// `trainer rl`.
/// The flags a resumed run cannot take: its settings are the checkpoint's, so giving one of
/// these with `--resume` is an error rather than silently ignored (only `--iterations` may
/// extend the run).
const RESUME_IGNORES: [&str; 15] = [
    "init",
    "algo",
    "reward",
    "maps",
    "steps_per_iteration",
    "environments",
    "cost_limit",
    "collision_penalty",
    "max_kl",
    "fisher_subsample",
    "hidden",
    "architecture",
    "seed",
    "checkpoint_every",
    "settings",
];

#[derive(clap::Args)]
pub struct RlArgs {
    /// Run folder: config.json, metrics.csv, checkpoint.bin.
    #[arg(long, short)]
    pub out: PathBuf,
    /// Continue the run in --out from its checkpoint (its settings are kept; --iterations may
    /// extend it).
    #[arg(long, conflicts_with_all = RESUME_IGNORES)]
    pub resume: bool,
    /// Start from this policy: an f32 weights file from `trainer il` or a checkpoint
    /// [default: He initialisation with v in [0, 1] m/s, omega in [-1, 1] rad/s].
    #[arg(long)]
    pub init: Option<PathBuf>,
    /// Policy update.
    #[arg(long, value_enum, default_value = "cpo")]
    pub algo: AlgoArg,
    /// Reward shaping.
    #[arg(long, value_enum, default_value = "shortest")]
    pub reward: RewardArg,
    /// Training maps, comma-separated: built-in names or map_server YAML files.
    #[arg(long, value_delimiter = ',', default_value = "tm1,tm2,tm3")]
    pub maps: Vec<String>,
    /// Iterations (seed: 1000).
    #[arg(long, default_value_t = RlConfig::default().iterations)]
    pub iterations: usize,
    /// Environment steps per iteration (seed: 60000).
    #[arg(long, default_value_t = RlConfig::default().steps_per_iteration)]
    pub steps_per_iteration: usize,
    /// Environments stepped together.
    #[arg(long, default_value_t = RlConfig::default().environments)]
    pub environments: usize,
    /// Cost limit on the mean discounted collisions per episode (seed: 0.4).
    #[arg(long, default_value_t = RlConfig::default().cost_limit)]
    pub cost_limit: f64,
    /// Reward subtracted per stalled step (TRPO_c0.1: 0.1, TRPO_c1.0: 1.0; CPO: 0).
    #[arg(long, default_value_t = RlConfig::default().collision_penalty)]
    pub collision_penalty: f64,
    /// KL limit of the policy step (seed: 0.002).
    #[arg(long, default_value_t = RlConfig::default().max_kl)]
    pub max_kl: f64,
    /// Fisher-vector products on every k-th sample (seed: 1; OpenAI baselines: 5).
    #[arg(long, default_value_t = RlConfig::default().fisher_subsample)]
    pub fisher_subsample: usize,
    /// Hidden widths of the policy and value networks.
    #[arg(long, value_delimiter = ',', default_value = "1000,300,100")]
    pub hidden: Vec<usize>,
    /// The network: the paper's, or the V2R-style variant (10 laser sectors, ReLU hidden layers;
    /// the seed's trunk is --hidden 512,512,512).
    #[arg(long, value_enum, default_value = "paper")]
    pub architecture: Architecture,
    /// Seed of the initialisation, the episodes and the action noise.
    #[arg(long, default_value_t = RlConfig::default().seed)]
    pub seed: u64,
    /// Checkpoint every N iterations (and after the last).
    #[arg(long, default_value_t = RlConfig::default().checkpoint_every)]
    pub checkpoint_every: usize,
    /// Change any other setting (a field of the run's config.json, e.g. initial_std=[0.1,0.2]),
    /// after the flags above; repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = Setting::parse)]
    pub settings: Vec<Setting>,
}

impl RlArgs {
    /// The run's settings (everything not named on the command line keeps the seed default).
    pub fn config(&self) -> Result<RlConfig, SettingError> {
        let flags = RlConfig {
            algorithm: match self.algo {
                AlgoArg::Cpo => Algorithm::Cpo,
                AlgoArg::Trpo => Algorithm::Trpo,
            },
            reward: match self.reward {
                RewardArg::Sparse => Reward::Sparse,
                RewardArg::Euclidean => Reward::Euclidean,
                RewardArg::Shortest => Reward::Shortest,
            },
            collision_penalty: self.collision_penalty,
            maps: self.maps.clone(),
            iterations: self.iterations,
            steps_per_iteration: self.steps_per_iteration,
            environments: self.environments,
            cost_limit: self.cost_limit,
            max_kl: self.max_kl,
            fisher_subsample: self.fisher_subsample,
            hidden: self.hidden.clone(),
            architecture: self.architecture,
            seed: self.seed,
            checkpoint_every: self.checkpoint_every,
            ..RlConfig::default()
        };
        apply(&flags, &self.settings)
    }
}

/// Trains.
pub fn rl(args: &RlArgs) -> Result<(), Box<dyn std::error::Error>> {
    let mut run = if args.resume {
        let mut run = Run::resume(&args.out)?;
        run.learner.config.iterations = run.learner.config.iterations.max(args.iterations);
        eprintln!("resuming {} at iteration {}", args.out.display(), run.iteration);
        run
    } else {
        Run::start(&args.out, args.config()?, args.init.as_deref())?
    };
    // Ctrl-C or SIGTERM: a checkpoint after the current iteration, then `--resume` goes on.
    let stop = crate::stop::on_signals()?;
    match run.train(&stop)? {
        Progress::Finished => {
            eprintln!("{} iterations done; checkpoint in {}", run.iteration, args.out.display())
        }
        Progress::Stopped { iteration } => {
            eprintln!("stopped at iteration {iteration}; resume with --resume --out {}", args.out.display())
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: RlArgs,
    }

    #[test]
    fn set_changes_what_no_flag_names_refuses_a_budget_field_and_is_refused_on_resume() {
        let parse = |extra: &[&str]| Cli::try_parse_from([&["rl", "--out", "x"], extra].concat());
        let config = parse(&["--max-kl", "0.01", "--set", "initial_std=[0.1, 0.2]"]).unwrap().args.config();
        let config = config.unwrap();
        assert_eq!((config.initial_std, config.max_kl), ([0.1, 0.2], 0.01));
        let budget = parse(&["--set", "iterations=5"]).unwrap().args.config();
        assert_eq!(budget.unwrap_err(), SettingError::BudgetField("iterations".into()));
        assert!(parse(&["--resume", "--set", "max_kl=0.1"]).is_err());
    }
}
