//! N environments stepped in parallel (rayon), returning observations made by `policy-core`,
//! rewards, costs and done flags.
//!
//! Determinism: environment k owns its own random stream, seeded from (seed, k), and writes
//! only its own slots of the output, so the results do not depend on the thread count or on
//! how rayon schedules the work. A finished episode is reset at once (the new episode's first
//! observation is returned, with `done` set and the finished episode's outcome).

use navsim::rng::stream_seed;
use navsim::sim::env::{Env, EpisodeConfig, Outcome, ResetError, Transition};
use navsim::sim::world::World;
use policy_core::obs::ObsError;
use rayon::prelude::*;
use std::sync::Arc;

/// Why a batch could not step.
#[derive(Debug)]
pub enum BatchError {
    /// An environment could not draw a new episode.
    Reset(ResetError),
    /// An observation could not be built.
    Observation(ObsError),
    /// `actions` does not hold 2 values per environment.
    ActionCount {
        /// 2 x environments.
        expected: usize,
        /// Values given.
        found: usize,
    },
}

impl std::fmt::Display for BatchError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BatchError::Reset(e) => write!(f, "reset failed: {e}"),
            BatchError::Observation(e) => write!(f, "observation failed: {e}"),
            BatchError::ActionCount { expected, found } => {
                write!(f, "{found} action values, expected {expected}")
            }
        }
    }
}

impl std::error::Error for BatchError {}

/// The result of one batch step, one entry per environment.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BatchStep {
    /// Observations after the step (of the new episode where one ended), `envs x obs_len`.
    pub observations: Vec<f32>,
    /// Rewards.
    pub rewards: Vec<f64>,
    /// Safety costs (1 on a stall).
    pub costs: Vec<f64>,
    /// Outcomes: `Some` where the episode ended at this step.
    pub outcomes: Vec<Option<Outcome>>,
}

/// Parallel environments.
#[derive(Clone, Debug)]
pub struct BatchEnv {
    envs: Vec<Env>,
    obs_len: usize,
}

impl BatchEnv {
    /// `count` environments over `worlds`.
    pub fn new(worlds: Arc<Vec<World>>, config: EpisodeConfig, count: usize, seed: u64) -> Self {
        let envs = (0..count).map(|k| Env::new(worlds.clone(), config, stream_seed(seed, k))).collect();
        BatchEnv { envs, obs_len: config.observation.observation_len() }
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Whether there are no environments.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// Observation length.
    pub fn obs_len(&self) -> usize {
        self.obs_len
    }

    /// The environments (for their poses, targets and maps).
    pub fn envs(&self) -> &[Env] {
        &self.envs
    }

    /// Starts a new episode everywhere and writes the first observations (`len() x obs_len`).
    pub fn reset(&mut self, observations: &mut Vec<f32>) -> Result<(), BatchError> {
        observations.resize(self.envs.len() * self.obs_len, 0.0);
        self.envs.par_iter_mut().zip(observations.par_chunks_mut(self.obs_len)).try_for_each(|(env, obs)| {
            env.reset().map_err(BatchError::Reset)?;
            env.observe(obs).map(|_| ()).map_err(BatchError::Observation)
        })
    }

    /// Steps every environment with its (v, omega) from `actions` (2 values per environment).
    pub fn step(&mut self, actions: &[f32], out: &mut BatchStep) -> Result<(), BatchError> {
        let n = self.envs.len();
        if actions.len() != 2 * n {
            return Err(BatchError::ActionCount { expected: 2 * n, found: actions.len() });
        }
        out.observations.resize(n * self.obs_len, 0.0);
        out.rewards.resize(n, 0.0);
        out.costs.resize(n, 0.0);
        out.outcomes.resize(n, None);
        self.envs
            .par_iter_mut()
            .zip(actions.par_chunks(2))
            .zip(out.observations.par_chunks_mut(self.obs_len))
            .zip(out.rewards.par_iter_mut().zip(out.costs.par_iter_mut()).zip(out.outcomes.par_iter_mut()))
            .try_for_each(|(((env, action), obs), ((reward, cost), outcome))| {
                let t: Transition = env.step(f64::from(action[0]), f64::from(action[1]));
                (*reward, *cost, *outcome) = (t.reward, t.cost, t.outcome);
                if t.done() {
                    env.reset().map_err(BatchError::Reset)?;
                }
                env.observe(obs).map(|_| ()).map_err(BatchError::Observation)
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use navsim::sim::env::RewardKind;
    use navsim::sim::grid::{Cell, Grid};

    fn worlds() -> Arc<Vec<World>> {
        let mut grid = Grid::free(100, 100, 0.05, [0.0, 0.0]);
        for k in 20..80 {
            grid.set(k, 50, Cell::Occupied);
            grid.set(50, k, Cell::Occupied);
        }
        Arc::new(vec![World::new("cross", grid)])
    }

    fn run(threads: usize) -> (Vec<f32>, Vec<f64>, Vec<Option<Outcome>>) {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let config = EpisodeConfig { timeout: 20, ..EpisodeConfig::training(RewardKind::ShortestPath) };
            let mut batch = BatchEnv::new(worlds(), config, 6, 42);
            let mut obs = Vec::new();
            batch.reset(&mut obs).unwrap();
            let mut out = BatchStep::default();
            let (mut rewards, mut outcomes) = (Vec::new(), Vec::new());
            for t in 0..50 {
                let actions: Vec<f32> =
                    (0..6).flat_map(|k| [0.4, ((t + k) % 5) as f32 * 0.5 - 1.0]).collect();
                batch.step(&actions, &mut out).unwrap();
                rewards.extend(&out.rewards);
                outcomes.extend(&out.outcomes);
            }
            (out.observations.clone(), rewards, outcomes)
        })
    }

    #[test]
    fn results_do_not_depend_on_the_thread_count() {
        let one = run(1);
        assert_eq!(one, run(2));
        assert_eq!(one, run(5));
        assert!(one.2.contains(&Some(Outcome::Timeout)), "episodes end and reset");
        assert_eq!(one.0.len(), 6 * 38);
    }

    #[test]
    fn wrong_action_count_is_an_error() {
        let mut batch = BatchEnv::new(worlds(), EpisodeConfig::evaluation(), 2, 1);
        let mut obs = Vec::new();
        batch.reset(&mut obs).unwrap();
        assert!(matches!(
            batch.step(&[0.0; 3], &mut BatchStep::default()),
            Err(BatchError::ActionCount { expected: 4, found: 3 })
        ));
    }
}
