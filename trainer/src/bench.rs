//! `trainer bench sim`: ray-casting and environment-step throughput.

use crate::sim::batch::{BatchEnv, BatchStep};
use crate::sim::env::{Env, EpisodeConfig, RewardKind};
use crate::sim::raycast::LaserSpec;
use crate::sim::world::World;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::sync::Arc;
use std::time::Instant;

/// Measured simulator speed.
#[derive(Clone, Debug, Serialize)]
pub struct SimBench {
    /// Map measured on.
    pub map: String,
    /// Ray-casting method.
    pub method: &'static str,
    /// Rays per second on one thread (1080-beam scans from random free poses).
    pub rays_per_sec_per_core: f64,
    /// Full environment steps per second on one thread: motion with collision, 1080-beam
    /// scan, reward, observation through policy-core.
    pub steps_per_sec_per_core: f64,
    /// Environment steps per second on all threads.
    pub steps_per_sec_all_threads: f64,
    /// Threads used for the last figure.
    pub threads: usize,
}

/// Runs the benchmark for about `seconds` per figure.
pub fn bench_sim(world: World, seconds: f64) -> SimBench {
    let map = world.name().to_string();
    let worlds = Arc::new(vec![world]);
    let laser = LaserSpec::UTM30LX;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let poses: Vec<_> =
        (0..256).map(|_| worlds[0].draw_pair(&mut rng).expect("map has free space").0).collect();

    let mut ranges = vec![0.0f32; laser.beams];
    let (mut scans, start) = (0usize, Instant::now());
    while start.elapsed().as_secs_f64() < seconds {
        for pose in &poses {
            laser.scan(worlds[0].caster(), *pose, &mut ranges);
        }
        scans += poses.len();
    }
    let rays_per_sec_per_core = (scans * laser.beams) as f64 / start.elapsed().as_secs_f64();

    // One environment on this thread, random commands within the base's limits.
    let config = EpisodeConfig::training(RewardKind::ShortestPath);
    let mut env = Env::new(worlds.clone(), config, 2);
    env.reset().expect("map has free space");
    let mut obs = vec![0.0f32; config.observation.observation_len()];
    let (mut steps, start) = (0usize, Instant::now());
    while start.elapsed().as_secs_f64() < seconds {
        for _ in 0..100 {
            let t = env.step(rng.random_range(0.0..0.7), rng.random_range(-1.0..1.0));
            if t.done() {
                env.reset().expect("map has free space");
            }
            env.observe(&mut obs).expect("valid observation");
        }
        steps += 100;
    }
    let steps_per_sec_per_core = steps as f64 / start.elapsed().as_secs_f64();

    let threads = rayon::current_num_threads();
    let mut batch = BatchEnv::new(worlds, config, 16 * threads, 3);
    let mut observations = Vec::new();
    batch.reset(&mut observations).expect("map has free space");
    let actions: Vec<f32> = (0..batch.len()).flat_map(|k| [0.5, (k % 7) as f32 * 0.3 - 0.9]).collect();
    let mut out = BatchStep::default();
    let (mut steps, start) = (0usize, Instant::now());
    while start.elapsed().as_secs_f64() < seconds {
        batch.step(&actions, &mut out).expect("valid step");
        steps += batch.len();
    }
    let steps_per_sec_all_threads = steps as f64 / start.elapsed().as_secs_f64();
    SimBench {
        map,
        method: "distance-field jumps + exact cell traversal (Amanatides-Woo)",
        rays_per_sec_per_core,
        steps_per_sec_per_core,
        steps_per_sec_all_threads,
        threads,
    }
}
