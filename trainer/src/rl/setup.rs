//! What a run starts from: its initial policy and its training worlds, from its configuration.

use super::checkpoint::{Checkpoint, CheckpointError};
use super::config::RlConfig;
use super::gaussian::GaussianPolicy;
use crate::export::{SEED_RL_ACTIONS, import_f32};
use crate::nn::{Activation, Mlp};
use crate::params::MlpParams;
use navsim::sim::world::World;
use policy_core::weights::{Activation as FileActivation, Model, NumericKind};
use std::path::Path;
use std::sync::Arc;

type Error = Box<dyn std::error::Error>;

/// The initial policy: He-initialised (the seed's RL from scratch, with its RL action ranges),
/// or the network of `init`, an exported f32 weights file (`trainer il`) or a checkpoint,
/// keeping that network's action ranges. The log-std always starts at the configured initial
/// std: the seed does not save it, so a jump-start resets it (docs/seed-code-facts.md §10.10).
pub fn initial_policy(config: &RlConfig, init: Option<&Path>) -> Result<(GaussianPolicy, String), Error> {
    let (observation, hidden) = config.architecture();
    let log_std = config.initial_std.map(f64::ln);
    let Some(path) = init else {
        let mut sizes = vec![observation.observation_len()];
        sizes.extend(&config.hidden);
        sizes.push(2);
        let net = Mlp::from_params(&MlpParams::he_init(&sizes, config.seed), hidden, Activation::Tanh);
        return Ok((GaussianPolicy { net, log_std, actions: SEED_RL_ACTIONS }, "he".into()));
    };
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let (net, actions, name) = match Checkpoint::from_bytes(&bytes) {
        Ok(c) => (c.policy.to_mlp(Activation::Tanh)?, c.actions, format!("checkpoint {}", path.display())),
        Err(CheckpointError::NotACheckpoint) => {
            let model = Model::from_bytes(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
            let h = model.header();
            if h.numeric != NumericKind::F32 {
                return Err(format!("{}: --init needs an f32 weights file", path.display()).into());
            }
            if h.observation != observation {
                return Err(
                    format!("{}: its observation pipeline differs from this run's", path.display()).into()
                );
            }
            let file_hidden = match h.hidden_activation {
                FileActivation::Tanh => Activation::Tanh,
                FileActivation::Relu => Activation::Relu,
            };
            if file_hidden != hidden {
                return Err(
                    format!("{}: its hidden activation differs from this run's", path.display()).into()
                );
            }
            let net = Mlp::from_params(
                &import_f32(&model).map_err(|e| format!("{}: {e}", path.display()))?,
                hidden,
                Activation::Tanh,
            );
            (net, h.actions, format!("{} ({})", path.display(), h.provenance.model))
        }
        Err(e) => return Err(format!("{}: {e}", path.display()).into()),
    };
    let widths: Vec<usize> = net.weights.iter().map(|w| w.nrows()).collect();
    if widths[..widths.len() - 1] != config.hidden[..] {
        return Err(format!(
            "{}: hidden widths {:?}, this run has {:?}",
            path.display(),
            &widths[..widths.len() - 1],
            config.hidden
        )
        .into());
    }
    Ok((GaussianPolicy { net, log_std, actions }, name))
}

/// The training worlds of a configuration.
pub fn training_worlds(config: &RlConfig) -> Result<Arc<Vec<World>>, Error> {
    Ok(Arc::new(config.maps.iter().map(|m| navsim::maps::resolve_world(m)).collect::<Result<Vec<_>, _>>()?))
}
