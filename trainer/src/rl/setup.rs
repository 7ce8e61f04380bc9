//! What a run starts from: its initial policy and its training worlds, from its configuration.

use super::checkpoint::{Checkpoint, CheckpointError, NetState};
use super::config::RlConfig;
use super::gaussian::GaussianPolicy;
use crate::export::import_f32;
use crate::nn::{Activation, Mlp};
use crate::params::MlpParams;
use navsim::sim::world::World;
use policy_core::weights::{Activation as FileActivation, Model, NumericKind};
use std::path::Path;
use std::sync::Arc;

type Error = Box<dyn std::error::Error>;

/// A run's starting point: its policy, its value network and where they came from.
pub struct Start {
    /// The policy.
    pub policy: GaussianPolicy,
    /// The value network.
    pub value: Mlp,
    /// "he", or the `init` file and its model name.
    pub init: String,
}

/// A fresh value network (the seed never jump-starts it: `Critic(..., filename=None)`).
pub fn fresh_value(config: &RlConfig) -> Mlp {
    let (observation, hidden) = config.network();
    let mut sizes = vec![observation.observation_len()];
    sizes.extend(&config.hidden);
    sizes.push(1);
    // A seed of its own, so the value net does not mirror the policy's first layers.
    Mlp::from_params(&MlpParams::he_init(&sizes, config.seed ^ 0x005E_ED0F_C417), hidden, Activation::Linear)
}

/// The starting point: a He-initialised policy (the seed's RL from scratch, with its RL action
/// ranges), or the network of `init`, an exported f32 weights file (`trainer il`) or a
/// checkpoint, keeping that network's action ranges. The log-std always starts at the
/// configured initial std: the seed does not save it, so a jump-start resets it
/// (docs/seed-code-facts.md §10.10). The value network is fresh ([`fresh_value`]) unless
/// `init` is a checkpoint whose value network has this run's shape: then it is that one,
/// which already predicts the returns of that policy, so a run that continues another (with
/// `trainer rl --init CHECKPOINT --set initial_std=...`, say) does not start its critic from
/// nothing.
pub fn initial_networks(config: &RlConfig, init: Option<&Path>) -> Result<Start, Error> {
    let (observation, hidden) = config.network();
    let log_std = config.initial_std.map(f64::ln);
    let Some(path) = init else {
        let mut sizes = vec![observation.observation_len()];
        sizes.extend(&config.hidden);
        sizes.push(2);
        let net = Mlp::from_params(&MlpParams::he_init(&sizes, config.seed), hidden, Activation::Tanh);
        let policy = GaussianPolicy { net, log_std, actions: config.architecture.from_scratch_actions() };
        return Ok(Start { policy, value: fresh_value(config), init: "he".into() });
    };
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut value = fresh_value(config);
    let (net, actions, name) = match Checkpoint::from_bytes(&bytes) {
        Ok(c) => {
            let fresh = NetState::of(&value);
            if (&c.value.sizes, c.value.relu) == (&fresh.sizes, fresh.relu) {
                value = c.value.to_mlp(Activation::Linear)?;
            }
            (c.policy.to_mlp(Activation::Tanh)?, c.actions, format!("checkpoint {}", path.display()))
        }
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
    Ok(Start { policy: GaussianPolicy { net, log_std, actions }, value, init: name })
}

/// The training worlds of a configuration.
pub fn training_worlds(config: &RlConfig) -> Result<Arc<Vec<World>>, Error> {
    Ok(Arc::new(config.maps.iter().map(|m| navsim::maps::resolve_world(m)).collect::<Result<Vec<_>, _>>()?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::SEED_RL_ACTIONS;
    use crate::params::MlpParams;

    fn config() -> RlConfig {
        RlConfig { hidden: vec![5, 3], initial_std: [0.1, 0.2], ..RlConfig::default() }
    }

    #[test]
    fn a_checkpoint_start_keeps_its_policy_and_value_network_and_restarts_the_std() {
        let c = config();
        let sizes = |out: usize| vec![38, 5, 3, out];
        let policy = Mlp::from_params(&MlpParams::he_init(&sizes(2), 11), Activation::Tanh, Activation::Tanh);
        let value =
            Mlp::from_params(&MlpParams::he_init(&sizes(1), 12), Activation::Tanh, Activation::Linear);
        let checkpoint = Checkpoint {
            config: RlConfig { initial_std: [0.5, 0.75], ..c.clone() },
            iteration: 1000,
            elapsed_seconds: 1.0,
            policy: NetState::of(&policy),
            log_std: [-0.7, -0.3],
            actions: SEED_RL_ACTIONS,
            value: NetState::of(&value),
            init: "he".into(),
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("checkpoint.bin");
        checkpoint.save(&path).unwrap();
        let start = initial_networks(&c, Some(&path)).unwrap();
        // The checkpoint stores f32 parameters: compare with what it holds.
        let stored = |n: &Mlp| n.flat().iter().map(|&v| v as f32).collect::<Vec<_>>();
        assert_eq!(stored(&start.policy.net), stored(&policy));
        assert_eq!(stored(&start.value), stored(&value));
        assert_eq!(start.policy.log_std, [0.1f64.ln(), 0.2f64.ln()]);
        assert!(start.init.contains("checkpoint.bin"), "{}", start.init);
        // From scratch, the value network is the fresh one, not the checkpoint's.
        let fresh = initial_networks(&c, None).unwrap();
        assert_eq!(fresh.value, fresh_value(&c));
        assert_ne!(stored(&fresh.value), stored(&value));
    }
}
