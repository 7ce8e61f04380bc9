//! Selecting what is shipped by its deterministic behaviour: every few iterations the policy's
//! mean action (what the robot runs) is evaluated, network alone, on a fixed selection set,
//! and the best checkpoint by that score is kept beside the latest. Training statistics come
//! from sampled actions, and a mean that stands still where the samples always moved on
//! (the failure study's "stuck in place" timeouts, `results/failure-study/`) does not show
//! in them.
//!
//! The selection set is its own: held-out seeds 8001-8002 that neither the training worlds
//! (seeds 1-6) nor the validation sets (9001 on, `navsim::maps::validation`) use, so that
//! choosing a checkpoint on it does not bias the validation figures.

use super::checkpoint::Checkpoint;
use super::export::export_checkpoint;
use navsim::pairs::{Pair, building_pairs, course_pairs, generate};
use navsim::rollout::run_policy;
use navsim::sim::env::{Env, EpisodeConfig, Outcome};
use navsim::sim::world::World;
use policy_core::Policy;
use policy_core::weights::NumericKind;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

type Error = Box<dyn std::error::Error>;

/// Pairs per selection map: 10 on each of 12 maps, 120 episodes.
pub const PAIRS_PER_MAP: usize = 10;

/// Seed of the selection pairs (each map's own seed is added).
const PAIR_SEED: u64 = 8000;

/// The selection maps: two held-out seeds of every building family (pairs by the building
/// rule), of the 10 m families maze and clutter (the episode sampler's pairs) and of the post
/// courses (the course rule).
pub const MAPS: &[&str] = &[
    "house-8001",
    "house-8002",
    "shop-8001",
    "shop-8002",
    "warehouse-8001",
    "warehouse-8002",
    "hall-8001",
    "hall-8002",
    "maze-8001",
    "clutter-8001",
    "posts-8001",
    "posts-8002",
];

/// The selection episodes: the maps and their fixed pairs.
pub struct SelectionSet {
    worlds: Arc<Vec<World>>,
    episodes: Vec<(usize, Pair)>,
}

impl SelectionSet {
    /// The fixed set of [`MAPS`], drawn the same way on every machine.
    pub fn fixed() -> Result<Self, Error> {
        let mut worlds = Vec::new();
        let mut episodes = Vec::new();
        for (index, name) in MAPS.iter().enumerate() {
            let world = navsim::maps::resolve_world(name)?;
            let seed = PAIR_SEED + index as u64;
            let pairs = match navsim::maps::generate::family_of(name) {
                "posts" => course_pairs(&world, PAIRS_PER_MAP, seed)?,
                "maze" | "clutter" => generate(&world, PAIRS_PER_MAP, seed)?,
                _ => building_pairs(&world, PAIRS_PER_MAP, seed)?,
            };
            episodes.extend(pairs.into_iter().map(|pair| (index, pair)));
            worlds.push(world);
        }
        Ok(SelectionSet { worlds: Arc::new(worlds), episodes })
    }

    /// Episodes in the set.
    pub fn len(&self) -> usize {
        self.episodes.len()
    }

    /// Whether the set has no episodes.
    pub fn is_empty(&self) -> bool {
        self.episodes.is_empty()
    }

    /// The mean action of `checkpoint`'s policy (its f32 export) on every episode, network
    /// alone, under the evaluation rules.
    pub fn score(&self, checkpoint: &Checkpoint) -> Result<Score, Error> {
        let file = export_checkpoint(checkpoint, NumericKind::F32, "selection", "unknown")?;
        let policy = Policy::from_bytes(&file).map_err(|e| format!("selection export: {e}"))?;
        let outcomes: Vec<Outcome> = self
            .episodes
            .par_iter()
            .map(|&(world, pair)| {
                let mut env = Env::new(self.worlds.clone(), EpisodeConfig::evaluation(), 0);
                env.reset_to(world, pair.start, pair.target);
                run_policy(&policy, &mut env, pair, None, None).outcome
            })
            .collect();
        let share =
            |o: Outcome| outcomes.iter().filter(|&&x| x == o).count() as f64 / outcomes.len().max(1) as f64;
        Ok(Score {
            iteration: checkpoint.iteration,
            episodes: outcomes.len(),
            success: share(Outcome::Success),
            timeout: share(Outcome::Timeout),
            crash: share(Outcome::Crash),
        })
    }
}

/// One row of `selection.csv`: the mean action's outcomes after an iteration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Score {
    /// Iterations done.
    pub iteration: usize,
    /// Episodes evaluated.
    pub episodes: usize,
    /// Share that reached the target.
    pub success: f64,
    /// Share that timed out.
    pub timeout: f64,
    /// Share that crashed.
    pub crash: f64,
}

impl Score {
    /// Whether this score beats `other`: more successes, then fewer crashes, then the earlier
    /// iteration (an equal score later is not worth the change).
    pub fn beats(&self, other: &Score) -> bool {
        (self.success, -self.crash) > (other.success, -other.crash)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn score(iteration: usize, success: f64, crash: f64) -> Score {
        Score { iteration, episodes: 100, success, timeout: 1.0 - success - crash, crash }
    }

    #[test]
    fn more_success_wins_then_fewer_crashes_and_a_tie_keeps_the_earlier() {
        assert!(score(20, 0.9, 0.05).beats(&score(10, 0.8, 0.0)));
        assert!(score(20, 0.9, 0.01).beats(&score(10, 0.9, 0.02)));
        assert!(!score(20, 0.9, 0.02).beats(&score(10, 0.9, 0.02)));
        assert!(!score(20, 0.7, 0.0).beats(&score(10, 0.8, 0.1)));
    }

    #[test]
    fn the_selection_maps_are_neither_training_nor_validation_maps() {
        for name in MAPS {
            let seed: u64 = name.rsplit_once('-').unwrap().1.parse().unwrap();
            assert!((8001..9001).contains(&seed), "{name}");
        }
        let validation = navsim::maps::validation::expand(&["validation".into(), "post-fields".into()]);
        assert!(MAPS.iter().all(|m| !validation.iter().any(|v| v == m)));
    }
}
