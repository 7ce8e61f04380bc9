//! `trainer import`: the seed's released networks (ethz-asl/rl-navigation) as weights files,
//! so they run through `policy-core`, the simulator and the evaluation like our own.
//!
//! - [`actor_weights`]: an RL actor pickle (`logs/trained_models_rl_nav/*/weights/
//!   weights_actor*.p`), outputs de-normalised as the seed's RL actor does,
//!   `(hi - lo)/2 tanh + (hi + lo)/2` with v in [0, 1] m/s and omega in [-1, 1] rad/s
//!   (seed `cpo.py` l.76-80, `options.py` l.36-41).
//! - [`il_graph_weights`]: the frozen IL graph (`initial_weights/simple_model/model.pb`),
//!   whose output is `tanh * [0.55, pi/2] + [0.35, 0]`: v in [-0.2, 0.9], omega in
//!   [-pi/2, pi/2].
//!
//! Both networks are the paper's 38-1000-300-100-2 tanh MLP on the seed's observation, which
//! is ours (`ObsConfig::PAPER`). The file's provenance names the source file.

pub mod actor;
pub mod graphdef;
pub mod numpy;
pub mod pickle;

use crate::architecture::IL_ACTIONS;
use crate::export::{ExportError, ExportSpec, SEED_RL_ACTIONS, export};
use crate::params::{Dense, MlpParams};
use policy_core::obs::ObsConfig;
use policy_core::weights::{ActionRange, Activation, NumericKind, Provenance};

/// Why an import failed.
#[derive(Debug)]
#[non_exhaustive]
pub enum ImportError {
    /// The pickle could not be read.
    Pickle(pickle::PickleError),
    /// The pickle is not the seed's actor.
    Actor(actor::ActorError),
    /// The GraphDef could not be read.
    Graph(graphdef::GraphError),
    /// The GraphDef lacks a tensor of the network.
    MissingTensor(String),
    /// The network does not end in the two outputs of a policy (v, omega); a seed critic,
    /// `weights_critic*.p`, ends in one.
    NotAPolicy {
        /// Outputs found.
        outputs: usize,
    },
    /// The network does not fit a weights file.
    Export(ExportError),
}

impl std::fmt::Display for ImportError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ImportError::Pickle(e) => write!(f, "{e}"),
            ImportError::Actor(e) => write!(f, "{e}"),
            ImportError::Graph(e) => write!(f, "{e}"),
            ImportError::MissingTensor(name) => write!(f, "the graph has no float Const `{name}`"),
            ImportError::NotAPolicy { outputs } => write!(
                f,
                "the network has {outputs} output(s), a policy has 2 (v, omega): a critic (weights_critic*.p) is not a policy"
            ),
            ImportError::Export(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ImportError {}

/// What the weights file says about where it came from.
#[derive(Clone, Copy, Debug)]
pub struct Source<'a> {
    /// Model name for the file.
    pub name: &'a str,
    /// What was imported (file name and origin).
    pub recipe: &'a str,
    /// Training iterations, when the file name tells (`weights_actor1000.p`), else 0.
    pub iterations: u32,
    /// Commit of this code.
    pub git_commit: &'a str,
}

fn weights_file(
    params: &MlpParams,
    actions: [ActionRange; 2],
    source: Source<'_>,
) -> Result<Vec<u8>, ImportError> {
    let outputs = params.layers.last().map_or(0, |l| l.bias.len());
    if outputs != 2 {
        return Err(ImportError::NotAPolicy { outputs });
    }
    let spec = ExportSpec {
        numeric: NumericKind::F32,
        hidden_activation: Activation::Tanh,
        observation: ObsConfig::PAPER,
        actions,
        provenance: Provenance {
            model: source.name,
            recipe: source.recipe,
            iterations: source.iterations,
            seed: 0,
            git_commit: source.git_commit,
        },
        calibration: &[],
    };
    export(params, &spec).map_err(ImportError::Export)
}

/// The f32 weights file of a seed actor pickle.
pub fn actor_weights(pickle_bytes: &[u8], source: Source<'_>) -> Result<Vec<u8>, ImportError> {
    let value = pickle::read(pickle_bytes).map_err(ImportError::Pickle)?;
    let params = actor::actor_params(&value).map_err(ImportError::Actor)?;
    weights_file(&params, SEED_RL_ACTIONS, source)
}

/// The network of a frozen seed IL graph.
pub fn il_graph_params(graph: &[u8]) -> Result<MlpParams, ImportError> {
    let consts = graphdef::constants(graph).map_err(ImportError::Graph)?;
    let mut layers = Vec::new();
    for (w_key, b_key) in actor::LAYERS {
        let get = |kind: &str, key: &str| {
            let name = format!("Actor/{kind}/{key}");
            consts.get(&name).ok_or(ImportError::MissingTensor(name))
        };
        let (w, b) = (get("Weights", w_key)?, get("Biases", b_key)?);
        let [rows, cols] = w.shape[..] else {
            return Err(ImportError::MissingTensor(format!("Actor/Weights/{w_key} as a matrix")));
        };
        if b.shape != [cols] || layers.last().is_some_and(|l: &Dense| l.bias.len() != rows) {
            return Err(ImportError::MissingTensor(format!(
                "Actor/Biases/{b_key} of {cols} values chaining with the layer before"
            )));
        }
        layers.push(numpy::dense_from_stored(w, b.values.clone()));
    }
    Ok(MlpParams { layers })
}

/// The f32 weights file of a frozen seed IL graph.
pub fn il_graph_weights(graph: &[u8], source: Source<'_>) -> Result<Vec<u8>, ImportError> {
    weights_file(&il_graph_params(graph)?, IL_ACTIONS, source)
}

#[cfg(test)]
mod tests {
    use super::*;
    use graphdef::tests::const_node;

    #[test]
    fn a_network_without_two_outputs_is_not_a_policy() {
        // The IL graph's layout with one output, as a seed critic (weights_critic*.p) has.
        let mut graph = Vec::new();
        for (name, shape) in [
            ("Actor/Weights/h1", [38, 5].as_slice()),
            ("Actor/Weights/h2", &[5, 4]),
            ("Actor/Weights/h3", &[4, 3]),
            ("Actor/Weights/out", &[3, 1]),
            ("Actor/Biases/b1", &[5]),
            ("Actor/Biases/b2", &[4]),
            ("Actor/Biases/b3", &[3]),
            ("Actor/Biases/out", &[1]),
        ] {
            graph.extend(const_node(name, shape, &vec![0.1; shape.iter().product()]));
        }
        let source = Source { name: "critic", recipe: "test", iterations: 0, git_commit: "unknown" };
        assert!(matches!(il_graph_weights(&graph, source), Err(ImportError::NotAPolicy { outputs: 1 })));
    }
}
