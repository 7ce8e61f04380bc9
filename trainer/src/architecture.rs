//! The network architectures a run can train: the observation pipeline, the hidden layers and
//! the ranges the output maps to, named once so that every stage derives them from one value.

use crate::nn::Activation;
use policy_core::obs::ObsConfig;
use policy_core::weights::{ActionRange, Activation as FileActivation};
use serde::{Deserialize, Serialize};

/// The IL graph's output ranges: v = 0.55 tanh + 0.35 in [-0.2, 0.9] m/s and omega =
/// (pi/2) tanh (seed IL graph `prediction = tanh(o) * [0.55, pi/2] + [0.35, 0]`,
/// docs/seed-code-facts.md §1). They also hold the expert's back-off (-0.15 m/s); RL
/// fine-tuning keeps the same ranges.
pub const IL_ACTIONS: [ActionRange; 2] = [
    ActionRange { lo: -0.2, hi: 0.9 },
    ActionRange { lo: -core::f32::consts::FRAC_PI_2, hi: core::f32::consts::FRAC_PI_2 },
];

/// Forward-only ranges: v in [0, 0.7] m/s, the Kobuki's rated speed
/// (`policy_core::robot::MAX_LINEAR`), so that the network can neither reverse into the 90 deg
/// its laser does not see nor ask for more than the base does (the seed's RL range is
/// [0, 1] x v_max, `cpo.py`); omega as the IL graph's.
pub const FORWARD_ACTIONS: [ActionRange; 2] =
    [ActionRange { lo: 0.0, hi: policy_core::robot::MAX_LINEAR as f32 }, IL_ACTIONS[1]];

/// `--architecture`. Stored in a run's configuration, where its index takes the place of
/// checkpoint version 3's `v2r` flag (postcard writes `false`/`true` as the bytes 0/1, the
/// indices of [`Architecture::Paper`] and [`Architecture::V2r`]), so keep the order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
pub enum Architecture {
    /// The paper's: 36 sectors of 5 deg over the frontal 180 deg + target (38 inputs), tanh,
    /// the IL graph's output ranges.
    Paper,
    /// The V2R-style variant of the seed's `tai` architecture: 10 sectors of 18 deg + target,
    /// ReLU (the seed's trunk is 512,512,512), the IL graph's output ranges.
    V2r,
    /// The paper's, reading its previous command as two more inputs (40), forward-only (v in
    /// [0, 0.7] m/s); its training drives only commands within its ranges. Not in the paper.
    Command,
}

impl Architecture {
    /// The observation pipeline.
    pub fn observation(self) -> ObsConfig {
        match self {
            Architecture::Paper => ObsConfig::PAPER,
            Architecture::V2r => ObsConfig::V2R,
            Architecture::Command => ObsConfig::PAPER.with_previous_command(FORWARD_ACTIONS),
        }
    }

    /// The hidden layers' activation.
    pub fn hidden_activation(self) -> Activation {
        match self {
            Architecture::Paper | Architecture::Command => Activation::Tanh,
            Architecture::V2r => Activation::Relu,
        }
    }

    /// The hidden layers' activation as a weights file names it.
    pub fn file_activation(self) -> FileActivation {
        match self.hidden_activation() {
            Activation::Relu => FileActivation::Relu,
            _ => FileActivation::Tanh,
        }
    }

    /// The hidden widths of its recipes: the paper's 1000-300-100, V2R's 3 x 512.
    pub fn hidden(self) -> Vec<usize> {
        match self {
            Architecture::Paper | Architecture::Command => vec![1000, 300, 100],
            Architecture::V2r => vec![512, 512, 512],
        }
    }

    /// The ranges behaviour cloning maps the output onto (and RL from it keeps).
    pub fn actions(self) -> [ActionRange; 2] {
        match self {
            Architecture::Paper | Architecture::V2r => IL_ACTIONS,
            Architecture::Command => FORWARD_ACTIONS,
        }
    }

    /// The ranges RL from scratch maps the output onto: the seed's RL ranges
    /// ([`crate::export::SEED_RL_ACTIONS`]) for the paper's networks, [`FORWARD_ACTIONS`] for
    /// the one that reads its command.
    pub fn from_scratch_actions(self) -> [ActionRange; 2] {
        match self {
            Architecture::Paper | Architecture::V2r => crate::export::SEED_RL_ACTIONS,
            Architecture::Command => FORWARD_ACTIONS,
        }
    }

    /// Whether training drives only commands within [`Architecture::actions`].
    pub fn clips_commands(self) -> bool {
        self == Architecture::Command
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_architecture_index_reads_checkpoint_version_3s_v2r_flag() {
        // Version 3 stored `v2r: bool`: postcard's bytes for false and true.
        assert_eq!(postcard::from_bytes::<Architecture>(&[0]).unwrap(), Architecture::Paper);
        assert_eq!(postcard::from_bytes::<Architecture>(&[1]).unwrap(), Architecture::V2r);
        assert_eq!(postcard::to_allocvec(&Architecture::Command).unwrap(), [2]);
    }

    #[test]
    fn the_command_architecture_reads_40_inputs_and_never_reverses() {
        let o = Architecture::Command.observation();
        assert_eq!((o.observation_len(), o.plan().is_ok()), (40, true));
        assert_eq!(Architecture::Command.actions()[0].denormalise(-1.0), 0.0);
        assert_eq!(Architecture::Paper.observation().observation_len(), 38);
        assert_eq!(Architecture::V2r.observation().observation_len(), 12);
    }
}
