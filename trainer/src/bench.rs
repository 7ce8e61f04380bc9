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

/// Measured learning speed: one CPO iteration and behaviour-cloning steps.
#[derive(Clone, Debug, Serialize)]
pub struct LearnBench {
    /// Environment steps in the measured iteration.
    pub steps: usize,
    /// Wall time of the iteration.
    pub seconds_per_iteration: f64,
    /// Its parts.
    pub parts: crate::rl::learner::Timings,
    /// The largest part.
    pub bottleneck: String,
    /// Mean wall time of one behaviour-cloning step (batch 128, forward with dropout, L1,
    /// backward, Adam) on the same network, milliseconds.
    pub bc_step_ms: f64,
    /// Threads available.
    pub threads: usize,
}

/// Runs one iteration of `config` from He initialisation, then `bc_steps` BC steps.
pub fn bench_learn(
    config: crate::rl::config::RlConfig,
    bc_steps: usize,
) -> Result<LearnBench, Box<dyn std::error::Error>> {
    use crate::demos::Demonstrations;
    use crate::il::{BcConfig, IL_ACTIONS, train_bc};
    use crate::rl::learner::{Learner, fresh_value};
    use crate::rl::run::{initial_policy, training_worlds};
    let (policy, _) = initial_policy(&config, None)?;
    let value = fresh_value(&config);
    let mut learner = Learner::new(config.clone(), policy, value, training_worlds(&config)?);
    let start = Instant::now();
    let stats = learner.iterate(0)?;
    let seconds_per_iteration = start.elapsed().as_secs_f64();
    let t = stats.timings;
    let bottleneck = t.parts().into_iter().max_by(|a, b| a.1.total_cmp(&b.1)).map_or("", |p| p.0).to_string();

    // Behaviour cloning on random data of the same shape: the step's cost does not depend on
    // the values.
    let obs_len = learner.episode_config().observation.observation_len();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let n = 4096;
    let data = Demonstrations {
        observation: learner.episode_config().observation,
        maps: vec![],
        seed: 3,
        episode_starts: vec![0],
        observations: (0..n * obs_len).map(|_| rng.random_range(-1.0..1.0)).collect(),
        actions: (0..n).flat_map(|_| [0.3, 0.0]).collect(),
    };
    let mut net = learner.policy.net.clone();
    let bc = BcConfig {
        steps: bc_steps.max(1),
        log_every: usize::MAX,
        validation_fraction: 0.0,
        ..BcConfig::default()
    };
    let start = Instant::now();
    train_bc(&mut net, &data, bc, IL_ACTIONS);
    // One validation pass over the 4096 samples is included; it is small next to the steps.
    let bc_step_ms = start.elapsed().as_secs_f64() * 1e3 / bc.steps as f64;
    Ok(LearnBench {
        steps: stats.steps,
        seconds_per_iteration,
        parts: t,
        bottleneck,
        bc_step_ms,
        threads: rayon::current_num_threads(),
    })
}
