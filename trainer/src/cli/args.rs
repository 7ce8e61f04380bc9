//! Argument types more than one subcommand takes, so that each concept has one name and one
//! meaning across the CLI.

use crate::nn::Activation;
use clap::ValueEnum;
use policy_core::obs::ObsConfig;
use policy_core::weights::Activation as FileActivation;

/// `--architecture`: the observation pipeline and the hidden activation of a network.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Architecture {
    /// The paper's: 36 sectors of 5 deg over the frontal 180 deg + target (38 inputs), tanh.
    Paper,
    /// The V2R-style variant of the seed's `tai` architecture: 10 sectors of 18 deg + target,
    /// ReLU (the seed's trunk is 512,512,512: give it with --hidden).
    V2r,
}

impl Architecture {
    /// The observation pipeline.
    pub fn observation(self) -> ObsConfig {
        match self {
            Architecture::Paper => ObsConfig::PAPER,
            Architecture::V2r => ObsConfig::V2R,
        }
    }

    /// The hidden layers' activation.
    pub fn hidden_activation(self) -> Activation {
        match self {
            Architecture::Paper => Activation::Tanh,
            Architecture::V2r => Activation::Relu,
        }
    }

    /// The hidden layers' activation as a weights file names it.
    pub fn file_activation(self) -> FileActivation {
        match self {
            Architecture::Paper => FileActivation::Tanh,
            Architecture::V2r => FileActivation::Relu,
        }
    }
}
