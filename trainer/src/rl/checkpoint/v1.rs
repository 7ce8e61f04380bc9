//! The frozen configuration layout of version-1 checkpoints, kept only to read them: postcard
//! encodes fields in order without names, so that layout must be spelt out. Never change it; a new version gets a layout of its own.

use crate::architecture::Architecture;
use crate::rl::config::{Algorithm, Reward, RlConfig};
use navsim::sim::domain::Domain;
use serde::Deserialize;

/// [`RlConfig`] as version 1 stored it: every field of version 4's in the same order, up to
/// `checkpoint_every`. Its `v2r: bool` reads as [`Architecture`] (postcard's false and true
/// are the variant indices 0 and 1, `Paper` and `V2r`).
#[derive(Deserialize)]
pub(super) struct Config {
    algorithm: Algorithm,
    reward: Reward,
    collision_penalty: f64,
    maps: Vec<String>,
    iterations: usize,
    steps_per_iteration: usize,
    environments: usize,
    gamma: f64,
    lambda: f64,
    cost_gamma: f64,
    cost_lambda: f64,
    cost_limit: f64,
    max_kl: f64,
    value_max_kl: f64,
    cg_iterations: usize,
    damping: f64,
    backtracks: usize,
    backtrack_ratio: f64,
    fisher_subsample: usize,
    initial_std: [f64; 2],
    center_advantages: bool,
    hidden: Vec<usize>,
    architecture: Architecture,
    seed: u64,
    checkpoint_every: usize,
}

impl From<Config> for RlConfig {
    /// Version 1 had no domain randomisation and went on after stalls: the run goes on so.
    fn from(c: Config) -> Self {
        RlConfig {
            algorithm: c.algorithm,
            reward: c.reward,
            collision_penalty: c.collision_penalty,
            maps: c.maps,
            iterations: c.iterations,
            steps_per_iteration: c.steps_per_iteration,
            environments: c.environments,
            gamma: c.gamma,
            lambda: c.lambda,
            cost_gamma: c.cost_gamma,
            cost_lambda: c.cost_lambda,
            cost_limit: c.cost_limit,
            max_kl: c.max_kl,
            value_max_kl: c.value_max_kl,
            cg_iterations: c.cg_iterations,
            damping: c.damping,
            backtracks: c.backtracks,
            backtrack_ratio: c.backtrack_ratio,
            fisher_subsample: c.fisher_subsample,
            initial_std: c.initial_std,
            center_advantages: c.center_advantages,
            hidden: c.hidden,
            architecture: c.architecture,
            seed: c.seed,
            checkpoint_every: c.checkpoint_every,
            domain: Domain::OFF,
            end_on_crash: false,
        }
    }
}
