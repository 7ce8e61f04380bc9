//! Evaluation of a policy on fixed start/target pairs in the simulator: each episode as a
//! [`navsim::evaluation::Episode`] (success / timeout / crash, the path length and time
//! against the expert planner's on the same pair, the layers' actions), summarised by
//! [`navsim::evaluation::Report`] as every closed-loop tool does.
//!
//! Policies are exported weights files, run through `policy-core` (f32 or int8) exactly as on
//! the robot; the episode rules are the evaluation ones (a crash ends the episode, 5 minutes
//! at most). The classical map-less baseline ([`crate::baseline`]) is scored by the same
//! loop on the same pairs, so that every table can hold its row.

use crate::baseline::{self, Checked};
use controller::layers::Layers;
use navsim::evaluation::{Episode, ExpertReference, Recoveries};
use navsim::pairs::Pair;
use navsim::rollout::{EpisodeRun, Recording, run_through_controller};
use navsim::sim::env::{Env, EpisodeConfig};
use navsim::sim::world::World;
use policy_core::Policy;
use std::sync::Arc;

/// What drives the robot in an evaluation.
#[derive(Clone, Copy, Debug)]
pub enum Driver<'a> {
    /// A weights file's policy (its mean action), through the controller's layers when
    /// given.
    Policy {
        /// The policy.
        policy: &'a Policy<'a>,
        /// The layers between it and the base.
        layers: Option<&'a Layers>,
    },
    /// The classical map-less baseline with these parameters.
    MoveBase(&'a Checked),
}

impl Driver<'_> {
    /// Runs the episode of `pair` on `env` to its end, a policy's into `recording` when given;
    /// the baseline's counts are zero for a policy.
    pub fn run(
        self,
        env: &mut Env,
        pair: Pair,
        recording: Option<&mut Recording>,
    ) -> (EpisodeRun, baseline::MoveBaseCounts) {
        match self {
            Driver::Policy { policy, layers } => {
                (run_through_controller(policy, env, pair, layers, recording), Default::default())
            }
            Driver::MoveBase(params) => {
                let episode = baseline::run_move_base(params, env, pair);
                (episode.run, episode.counts)
            }
        }
    }
}

/// Evaluates `driver` on `pairs` of `world` (with the expert on each pair for the ratios),
/// under `config` (normally [`EpisodeConfig::evaluation`]), a policy's episodes into
/// `recording` when given.
pub fn evaluate_map(
    driver: Driver<'_>,
    world: World,
    pairs: &[Pair],
    config: EpisodeConfig,
    mut recording: Option<&mut Recording>,
) -> Vec<Episode> {
    let mut expert = ExpertReference::new(world.clone(), config);
    let mut env = Env::new(Arc::new(vec![world]), config, 0);
    pairs
        .iter()
        .map(|&pair| {
            let (run, baseline) = driver.run(&mut env, pair, recording.as_deref_mut());
            let recoveries = Recoveries {
                started: baseline.recoveries,
                steps: baseline.recovery_steps,
                aborted: baseline.aborted,
            };
            Episode { expert: expert.measure(pair), recoveries, ..run.evaluated(pair, &env) }
        })
        .collect()
}
