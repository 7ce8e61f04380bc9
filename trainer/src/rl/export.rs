//! Export of a checkpoint's policy (its mean network) to a `policy-core` weights file, with
//! int8 activation scales calibrated on observations the policy itself meets in the
//! simulator.

use super::checkpoint::Checkpoint;
use super::rollout::collect;
use super::setup::training_worlds;
use crate::export::{ExportSpec, export};
use navsim::sim::env::EpisodeConfig;
use policy_core::weights::{Activation, NumericKind, Provenance};

/// Calibration observations recorded per export (int8).
pub const CALIBRATION_STEPS: usize = 4000;

/// Observations met by the checkpoint's policy on its training maps: [`CALIBRATION_STEPS`]
/// steps of its own (stochastic) behaviour, so the int8 scales cover the states it visits.
pub fn calibration_observations(c: &Checkpoint) -> Result<Vec<Vec<f32>>, Box<dyn std::error::Error>> {
    let policy = c.gaussian_policy()?;
    let (observation, _) = c.config.network();
    let config = EpisodeConfig {
        observation,
        clip_commands: c.config.architecture.clips_commands(),
        ..EpisodeConfig::training(c.config.reward.into())
    };
    let batch = collect(
        &policy,
        &training_worlds(&c.config)?,
        config,
        16,
        CALIBRATION_STEPS,
        c.config.seed ^ 0xCA11,
    )?;
    Ok(batch.observations.column_iter().map(|col| col.iter().copied().collect()).collect())
}

/// The weights file of `c`'s policy.
pub fn export_checkpoint(
    c: &Checkpoint,
    numeric: NumericKind,
    name: &str,
    git_commit: &str,
) -> Result<Vec<u8>, Box<dyn std::error::Error>> {
    let calibration = match numeric {
        NumericKind::Int8 => calibration_observations(c)?,
        NumericKind::F32 => Vec::new(),
    };
    let (observation, _) = c.config.network();
    let recipe = format!(
        "rl {:?} reward={:?} maps={} penalty={} init={}",
        c.config.algorithm,
        c.config.reward,
        c.config.maps.join(","),
        c.config.collision_penalty,
        c.init
    );
    let spec = ExportSpec {
        numeric,
        hidden_activation: if c.policy.relu { Activation::Relu } else { Activation::Tanh },
        observation,
        actions: c.actions,
        provenance: Provenance {
            model: name,
            recipe: &recipe,
            iterations: c.iteration as u32,
            seed: c.config.seed,
            git_commit,
        },
        calibration: &calibration,
    };
    let params = c.policy.to_mlp(crate::nn::Activation::Tanh)?.to_params();
    Ok(export(&params, &spec)?)
}
