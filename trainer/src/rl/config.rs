//! Every hyper-parameter of a reinforcement-learning run, with its default and the source of
//! that default (seed = ethz-asl/rl-navigation, `scripts/options.py` unless noted; see
//! `docs/seed-code-facts.md` §3-4).

use crate::architecture::Architecture;
use crate::nn::Activation;
use navsim::sim::domain::Domain;
use navsim::sim::env::RewardKind;
use policy_core::obs::ObsConfig;
use serde::{Deserialize, Serialize};

/// The policy update.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Algorithm {
    /// Constrained Policy Optimization (Achiam et al. 2017): the expected discounted number of
    /// collisions per episode is a constraint, not a reward term.
    Cpo,
    /// TRPO (Schulman et al. 2015) with a fixed collision penalty in the reward: CPO with the
    /// constraint gradient set to 0, as the seed gets its TRPO baselines
    /// (docs/seed-code-facts.md §4).
    Trpo,
}

/// The reward shaping, as stored in a checkpoint (mirrors [`RewardKind`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Reward {
    /// Only +10 at the goal.
    Sparse,
    /// Progress in Euclidean distance.
    Euclidean,
    /// Progress in shortest-path distance (the seed's default).
    Shortest,
}

impl From<Reward> for RewardKind {
    fn from(r: Reward) -> Self {
        match r {
            Reward::Sparse => RewardKind::Sparse,
            Reward::Euclidean => RewardKind::Euclidean,
            Reward::Shortest => RewardKind::ShortestPath,
        }
    }
}

/// A run's settings. Changing any of them changes the run, so all are in the checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RlConfig {
    /// CPO or TRPO.
    pub algorithm: Algorithm,
    /// Reward shaping: seed default shortest path (`--use_path_distance_reward True`).
    pub reward: Reward,
    /// Subtracted from the reward on every stalled step: 0 for CPO (seed `--crash_reward 0`),
    /// 0.1 or 1.0 for the TRPO baselines TRPO_c0.1 and TRPO_c1.0 (`--crash_reward -0.1, -1`).
    pub collision_penalty: f64,
    /// Training maps (built-in names or YAML paths); the seed trains on its three rooms.
    pub maps: Vec<String>,
    /// Iterations to run: seed `--n_epochs 1000`.
    pub iterations: usize,
    /// Environment steps per iteration: seed `--timesteps_per_epoch 60000`. Episodes are
    /// never cut: each environment finishes the episode that crosses its share.
    pub steps_per_iteration: usize,
    /// Environments stepped in lockstep (their observations form one batch for the network).
    /// Not in the seed, which ran one Stage robot.
    pub environments: usize,
    /// Reward discount: seed `--gamma 0.99`.
    pub gamma: f64,
    /// Reward GAE lambda: seed `--lambda 0.96`.
    pub lambda: f64,
    /// Cost discount: seed `--gamma_c 0.99`.
    pub cost_gamma: f64,
    /// Cost GAE lambda: seed `--lambda_c 0.75` (no cost baseline, so the cost advantage is the
    /// (gamma_c lambda_c)-discounted cost-to-go).
    pub cost_lambda: f64,
    /// Cost limit d on the mean discounted collisions per episode: seed
    /// `--safety_desired_threshold 0.4`.
    pub cost_limit: f64,
    /// Policy KL limit for the line search: seed `--actor_desired_kl 0.002`; the quadratic
    /// model uses delta = 2 x this for x^T F x.
    pub max_kl: f64,
    /// Value-function KL limit: seed `--critic_desired_kl 0.002`.
    pub value_max_kl: f64,
    /// Conjugate-gradient iterations: 20 (seed `utils/common.py` l.18).
    pub cg_iterations: usize,
    /// Damping added to every Fisher-vector product: 1e-3 (seed `cpo.py` l.16-18).
    pub damping: f64,
    /// Backtracking steps of the line search: 15 (seed `utils/common.py` l.37).
    pub backtracks: usize,
    /// Backtracking ratio: 0.8 (seed `utils/common.py` l.37).
    pub backtrack_ratio: f64,
    /// Fisher-vector products use every k-th sample of the batch. The seed uses all (k = 1) on
    /// a GPU; OpenAI baselines' TRPO uses k = 5 (`fvpargs = [arr[::5] ...]`). Here k = 20:
    /// 3,000 states of a 60,000-step batch, which keeps the 40 products of an update to a
    /// few seconds on two cores (`trainer bench learn`). The gradients, the KL and the line
    /// search always use the whole batch.
    pub fisher_subsample: usize,
    /// Initial standard deviations of (v, omega): seed `--std_trans_init 0.5`,
    /// `--std_rot_init 0.75`.
    pub initial_std: [f64; 2],
    /// Subtract the mean from the reward and cost advantages (no std normalisation): seed
    /// `--center_advantages True`.
    pub center_advantages: bool,
    /// Hidden widths of the policy and value networks: the paper's 1000, 300, 100 (tanh);
    /// V2R: 512, 512, 512 (ReLU).
    pub hidden: Vec<usize>,
    /// The observation pipeline, the hidden activation and whether commands are clipped to
    /// the policy's ranges ([`Architecture`]; version 3 checkpoints' `v2r` flag).
    pub architecture: Architecture,
    /// Seed of the initialisation, the episodes and the action noise.
    pub seed: u64,
    /// Write a checkpoint every this many iterations (and after the last).
    pub checkpoint_every: usize,
    /// Domain randomisation of the training episodes (`sim::domain`): off in the seed, whose
    /// Stage world is noiseless. Added in checkpoint version 2; older runs have it off.
    #[serde(default)]
    pub domain: Domain,
    /// End a training episode at its first stall, as evaluation episodes end: seed false, its
    /// Stage episodes go on after a stall and every stalled step costs 1. A forward-only
    /// policy ([`Architecture::Command`]) cannot back out of a contact, so its stalled steps
    /// pile up cost until the timeout (J_C 16-20 against the limit 0.4) and CPO spends every
    /// update on its infeasible recovery, which ignores the reward
    /// (`results/c1000+CPO_decisive-stalls/`). Added in checkpoint version 4; older runs
    /// have it off.
    #[serde(default)]
    pub end_on_crash: bool,
}

impl RlConfig {
    /// The observation pipeline and hidden activation of this configuration.
    pub fn network(&self) -> (ObsConfig, Activation) {
        (self.architecture.observation(), self.architecture.hidden_activation())
    }
}

impl Default for RlConfig {
    fn default() -> Self {
        RlConfig {
            algorithm: Algorithm::Cpo,
            reward: Reward::Shortest,
            collision_penalty: 0.0,
            maps: vec!["tm1".into(), "tm2".into(), "tm3".into()],
            iterations: 1000,
            steps_per_iteration: 60_000,
            environments: 64,
            gamma: 0.99,
            lambda: 0.96,
            cost_gamma: 0.99,
            cost_lambda: 0.75,
            cost_limit: 0.4,
            max_kl: 0.002,
            value_max_kl: 0.002,
            cg_iterations: 20,
            damping: 1e-3,
            backtracks: 15,
            backtrack_ratio: 0.8,
            fisher_subsample: 20,
            initial_std: [0.5, 0.75],
            center_advantages: true,
            hidden: vec![1000, 300, 100],
            architecture: Architecture::Paper,
            seed: 1,
            checkpoint_every: 5,
            domain: Domain::OFF,
            end_on_crash: false,
        }
    }
}
