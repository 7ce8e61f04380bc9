//! Sampling one iteration's batch: environments in lockstep groups, one network forward pass
//! per step for each group, Gaussian actions sent unclipped (the simulated base clamps them, as
//! Stage does; docs/seed-code-facts.md §2, §10.6).
//!
//! Determinism: environment k of iteration i draws its episodes and its action noise from
//! streams seeded by (iteration seed, k), and the batch is concatenated in environment order,
//! so a batch depends on neither the thread count nor scheduling. Each environment stops after
//! the episode that crosses its share of the step budget, so no episode is cut (the seed ends
//! an iteration the same way, after the episode crossing 60,000 steps;
//! docs/seed-code-facts.md §3).

use super::gaussian::GaussianPolicy;
use crate::batch::BatchError;
use nalgebra::DMatrix;
use navsim::rng::stream_seed;
use navsim::sim::env::{Env, EpisodeConfig, Outcome};
use navsim::sim::world::World;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::sync::Arc;

/// One finished episode of a batch.
#[derive(Clone, Debug, PartialEq)]
pub struct Episode {
    /// Index of its first step in the batch.
    pub start: usize,
    /// Steps.
    pub len: usize,
    /// The observation after the last step (for the value bootstrap of the last step).
    pub last_observation: Vec<f32>,
    /// Reached the target.
    pub success: bool,
    /// Stalled at least once (the seed's crash rate counts these).
    pub crashed: bool,
}

/// An iteration's samples, in environment order.
#[derive(Clone, Debug)]
pub struct Rollout {
    /// Observations, `obs_len x steps`.
    pub observations: DMatrix<f32>,
    /// Actions sent, `2 x steps`.
    pub actions: DMatrix<f64>,
    /// Rewards.
    pub rewards: Vec<f64>,
    /// Safety costs (1 on a stalled step).
    pub costs: Vec<f64>,
    /// Episodes, in order.
    pub episodes: Vec<Episode>,
}

impl Rollout {
    /// Steps in the batch.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    /// Whether the batch is empty.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }
}

/// One environment's part of the batch.
struct Worker {
    env: Env,
    rng: ChaCha8Rng,
    observation: Vec<f32>,
    observations: Vec<f32>,
    actions: Vec<f64>,
    rewards: Vec<f64>,
    costs: Vec<f64>,
    episodes: Vec<Episode>,
    episode_start: usize,
    active: bool,
}

/// Environments stepped in lockstep by one task: each group runs its own loop (one forward
/// pass for its environments, then their steps) on one thread, so the groups' passes and
/// simulator steps overlap on all cores with no barrier per step. Fixed, so that a batch does
/// not depend on the thread count; 16 keeps the forward pass's matrix products at about 70% of
/// their large-batch speed (`trainer bench learn`) with four groups for the seed's 64
/// environments.
const ENVIRONMENT_GROUP: usize = 16;

/// Steps the environments of `group` until each has done `quota` steps and finished its
/// episode.
fn act_until_done(
    policy: &GaussianPolicy,
    group: &mut [Worker],
    quota: usize,
    obs_len: usize,
) -> Result<(), BatchError> {
    loop {
        let active: Vec<usize> = (0..group.len()).filter(|&k| group[k].active).collect();
        if active.is_empty() {
            return Ok(());
        }
        let x = DMatrix::from_fn(obs_len, active.len(), |i, j| group[active[j]].observation[i]);
        let means = policy.means(policy.net.forward(&x).output());
        for (j, &k) in active.iter().enumerate() {
            let a = policy.sample([means[(0, j)], means[(1, j)]], &mut group[k].rng);
            group[k].actions.extend(a);
            group[k].step(quota)?;
        }
    }
}

/// Added to the iteration seed for the action-noise streams, so that they differ from the
/// episode streams of the same environment.
const ACTION_STREAM: u64 = 0xA5A5_5A5A_0F0F_F0F0;

/// Collects at least `steps` steps (whole episodes) from `environments` environments.
pub fn collect(
    policy: &GaussianPolicy,
    worlds: &Arc<Vec<World>>,
    config: EpisodeConfig,
    environments: usize,
    steps: usize,
    seed: u64,
) -> Result<Rollout, BatchError> {
    let obs_len = config.observation.observation_len();
    let environments = environments.max(1);
    let quota = steps.div_ceil(environments);
    let mut workers: Vec<Worker> = (0..environments)
        .map(|k| Worker {
            env: Env::new(worlds.clone(), config, stream_seed(seed, k)),
            rng: ChaCha8Rng::seed_from_u64(stream_seed(seed ^ ACTION_STREAM, k)),
            observation: vec![0.0; obs_len],
            observations: Vec::with_capacity(obs_len * (quota + 300)),
            actions: Vec::new(),
            rewards: Vec::new(),
            costs: Vec::new(),
            episodes: Vec::new(),
            episode_start: 0,
            active: quota > 0,
        })
        .collect();
    workers.par_iter_mut().try_for_each(|w| {
        w.env.reset().map_err(BatchError::Reset)?;
        w.env.observe(&mut w.observation).map(|_| ()).map_err(BatchError::Observation)
    })?;
    workers
        .par_chunks_mut(ENVIRONMENT_GROUP)
        .try_for_each(|group| act_until_done(policy, group, quota, obs_len))?;
    let total: usize = workers.iter().map(|w| w.rewards.len()).sum();
    let mut rollout = Rollout {
        observations: DMatrix::zeros(obs_len, total),
        actions: DMatrix::zeros(2, total),
        rewards: Vec::with_capacity(total),
        costs: Vec::with_capacity(total),
        episodes: Vec::new(),
    };
    let mut offset = 0;
    for w in workers {
        let n = w.rewards.len();
        rollout.observations.columns_mut(offset, n).copy_from_slice(&w.observations);
        rollout.actions.columns_mut(offset, n).copy_from_slice(&w.actions);
        rollout.rewards.extend(&w.rewards);
        rollout.costs.extend(&w.costs);
        rollout.episodes.extend(w.episodes.into_iter().map(|e| Episode { start: e.start + offset, ..e }));
        offset += n;
    }
    Ok(rollout)
}

impl Worker {
    /// Applies the action just sampled (the last two values of `actions`) and records the
    /// transition; at the end of an episode, resets, or stops once `quota` steps are done.
    fn step(&mut self, quota: usize) -> Result<(), BatchError> {
        let a = &self.actions[self.actions.len() - 2..];
        self.observations.extend_from_slice(&self.observation);
        let t = self.env.step(a[0], a[1]);
        self.rewards.push(t.reward);
        self.costs.push(t.cost);
        self.env.observe(&mut self.observation).map_err(BatchError::Observation)?;
        if t.done() {
            let len = self.rewards.len() - self.episode_start;
            self.episodes.push(Episode {
                start: self.episode_start,
                len,
                last_observation: self.observation.clone(),
                success: t.outcome == Some(Outcome::Success),
                crashed: self.env.crashed(),
            });
            self.episode_start = self.rewards.len();
            if self.rewards.len() >= quota {
                self.active = false;
            } else {
                self.env.reset().map_err(BatchError::Reset)?;
                self.env.observe(&mut self.observation).map_err(BatchError::Observation)?;
            }
        }
        Ok(())
    }
}
