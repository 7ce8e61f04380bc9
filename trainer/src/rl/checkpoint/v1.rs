//! The frozen layout of a version-1 checkpoint body (checkpoints written until December 2026),
//! kept only to read them: postcard encodes fields in order without names, so the old layout
//! must be spelt out. Never change it; a new version gets a layout of its own.

use super::NetState;
use crate::architecture::Architecture;
use crate::rl::config::{Algorithm, Reward, RlConfig};
use navsim::sim::domain::Domain;
use policy_core::weights::ActionRange;
use serde::Deserialize;

/// [`RlConfig`] as version 1 stored it: every field of today's in the same order, without
/// `domain`.
#[derive(Deserialize)]
struct Config {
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
    v2r: bool,
    seed: u64,
    checkpoint_every: usize,
}

/// A version-1 checkpoint body.
#[derive(Deserialize)]
pub(super) struct Checkpoint {
    config: Config,
    iteration: usize,
    elapsed_seconds: f64,
    policy: NetState,
    log_std: [f64; 2],
    actions: [ActionRange; 2],
    value: NetState,
    init: String,
}

impl From<Checkpoint> for super::Checkpoint {
    /// Version 1 had no domain randomisation: the run goes on with it off.
    fn from(old: Checkpoint) -> Self {
        let c = old.config;
        super::Checkpoint {
            config: RlConfig {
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
                architecture: if c.v2r { Architecture::V2r } else { Architecture::Paper },
                seed: c.seed,
                checkpoint_every: c.checkpoint_every,
                domain: Domain::OFF,
            },
            iteration: old.iteration,
            elapsed_seconds: old.elapsed_seconds,
            policy: old.policy,
            log_std: old.log_std,
            actions: old.actions,
            value: old.value,
            init: old.init,
        }
    }
}
