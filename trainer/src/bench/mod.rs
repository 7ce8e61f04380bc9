//! `trainer bench sim`: ray-casting and environment-step throughput; `trainer bench learn`:
//! the learning loop's speed; `trainer bench baseline`: the classical baseline's cost.

pub mod baseline;
pub mod gemm;

use crate::batch::{BatchEnv, BatchStep};
use navsim::sim::env::{Env, EpisodeConfig, RewardKind};
use navsim::sim::raycast::LaserSpec;
use navsim::sim::world::World;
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
pub fn bench_sim(world: World, seconds: f64) -> Result<SimBench, Box<dyn std::error::Error>> {
    let map = world.name().to_string();
    let worlds = Arc::new(vec![world]);
    let laser = LaserSpec::UTM30LX;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let poses = (0..256)
        .map(|_| Ok(worlds[0].draw_pair(&mut rng)?.0))
        .collect::<Result<Vec<_>, Box<dyn std::error::Error>>>()?;

    let mut ranges = vec![0.0f32; laser.beams];
    let (mut scans, start) = (0usize, Instant::now());
    while start.elapsed().as_secs_f64() < seconds {
        for pose in &poses {
            laser.scan(worlds[0].caster(), *pose, &mut ranges);
        }
        scans += poses.len();
    }
    let rays_per_sec_per_core = (scans * laser.beams) as f64 / start.elapsed().as_secs_f64();

    let config = EpisodeConfig::training(RewardKind::ShortestPath);
    let steps_per_sec_per_core = env_steps_per_sec(worlds.clone(), config, seconds)?;

    let threads = rayon::current_num_threads();
    let mut batch = BatchEnv::new(worlds, config, 16 * threads, 3);
    let mut observations = Vec::new();
    batch.reset(&mut observations)?;
    let actions: Vec<f32> = (0..batch.len()).flat_map(|k| [0.5, (k % 7) as f32 * 0.3 - 0.9]).collect();
    let mut out = BatchStep::default();
    let (mut steps, start) = (0usize, Instant::now());
    while start.elapsed().as_secs_f64() < seconds {
        batch.step(&actions, &mut out)?;
        steps += batch.len();
    }
    let steps_per_sec_all_threads = steps as f64 / start.elapsed().as_secs_f64();
    Ok(SimBench {
        map,
        method: "distance-field jumps + exact cell traversal (Amanatides-Woo)",
        rays_per_sec_per_core,
        steps_per_sec_per_core,
        steps_per_sec_all_threads,
        threads,
    })
}

/// Environment steps per second of one environment on this thread, under `config`, with
/// random commands within the base's limits (resets included).
pub fn env_steps_per_sec(
    worlds: Arc<Vec<World>>,
    config: EpisodeConfig,
    seconds: f64,
) -> Result<f64, Box<dyn std::error::Error>> {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut env = Env::new(worlds, config, 2);
    env.reset()?;
    let mut obs = vec![0.0f32; config.observation.observation_len()];
    let (mut steps, start) = (0usize, Instant::now());
    while start.elapsed().as_secs_f64() < seconds {
        for _ in 0..100 {
            let t = env.step(rng.random_range(0.0..0.7), rng.random_range(-1.0..1.0));
            if t.done() {
                env.reset()?;
            }
            env.observe(&mut obs).map_err(crate::batch::BatchError::Observation)?;
        }
        steps += 100;
    }
    Ok(steps as f64 / start.elapsed().as_secs_f64())
}

/// Measured learning speed (`trainer bench learn --json`): one CPO iteration with the
/// paper's network for policy and value, a behaviour-cloning step, the matrix kernel against
/// reference SGEMMs, and the simulator as learning uses it.
#[derive(Clone, Debug, Serialize)]
pub struct LearnBench {
    /// Wall time of the median iteration scaled to 60,000 environment steps (the seed's
    /// batch; from He initialisation every episode runs to its timeout, so the batch is
    /// larger).
    pub seconds_per_iteration: f64,
    /// Every measured iteration, scaled the same way, in order.
    pub iteration_seconds: Vec<f64>,
    /// Wall time of the median iteration as it ran.
    pub measured_seconds: f64,
    /// Environment steps in the median iteration.
    pub steps: usize,
    /// Fisher-vector products on every k-th state (policy and value fit).
    pub fisher_every: usize,
    /// CG iterations per solve.
    pub cg_iterations: usize,
    /// Damping of the Fisher-vector products.
    pub damping: f64,
    /// Hidden widths of the value network (the policy's are the same: one `hidden` setting).
    pub value_hidden: Vec<usize>,
    /// The parts of the median iteration, seconds scaled to 60,000 steps like the total.
    pub parts: crate::rl::learner::Timings,
    /// The largest part.
    pub bottleneck: String,
    /// Mean wall time of one behaviour-cloning step (batch 128, forward with dropout, L1,
    /// backward, Adam) on the same network, milliseconds.
    pub bc_step_ms: f64,
    /// The trainer's 300 x 1000 layer forward at batch 8192 as the networks run a batch (in
    /// column chunks), one thread, G multiply-adds per second.
    pub gemm_gmacs: f64,
    /// What the trainer's kernel is.
    pub gemm: String,
    /// The best reference SGEMM on the same product in the same run.
    pub reference_gemm_gmacs: f64,
    /// Which reference that was.
    pub reference_gemm: String,
    /// Every kernel timed.
    pub gemm_kernels: gemm::GemmBench,
    /// Environment steps per second of one environment on one thread, with the training
    /// episodes' rules (720 observed beams, shortest-path reward) on the training maps.
    pub sim_steps_per_sec_per_core: f64,
    /// Threads available.
    pub threads: usize,
}

/// The seed's iteration size, to which the timings are scaled.
const SEED_STEPS: f64 = 60_000.0;

/// Runs `iterations` iterations of `config` from He initialisation, `bc_steps` BC steps, the
/// GEMM comparison and the simulator measurement.
pub fn bench_learn(
    config: crate::rl::config::RlConfig,
    iterations: usize,
    bc_steps: usize,
) -> Result<LearnBench, Box<dyn std::error::Error>> {
    use crate::architecture::IL_ACTIONS;
    use crate::demos::Demonstrations;
    use crate::il::{BcConfig, train_bc};
    use crate::rl::learner::Learner;
    use crate::rl::setup::{Start, initial_networks, training_worlds};
    let Start { policy, value, .. } = initial_networks(&config, None)?;
    let worlds = training_worlds(&config)?;
    let mut learner = Learner::new(config.clone(), policy, value, worlds.clone());
    // Several iterations, and the median one reported: this machine's speed drifts by tens
    // of percent from minute to minute, and one iteration is one sample of it.
    let mut runs = Vec::new();
    for i in 0..iterations.max(1) {
        let start = Instant::now();
        let stats = learner.iterate(i)?;
        let seconds = start.elapsed().as_secs_f64();
        runs.push((seconds * SEED_STEPS / stats.steps.max(1) as f64, seconds, stats));
    }
    let iteration_seconds: Vec<f64> = runs.iter().map(|r| r.0).collect();
    runs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (seconds_per_iteration, measured_seconds, stats) = runs.swap_remove(runs.len() / 2);
    let parts = stats.timings.scaled(SEED_STEPS / stats.steps.max(1) as f64);
    let bottleneck =
        parts.parts().into_iter().max_by(|a, b| a.1.total_cmp(&b.1)).map_or("", |p| p.0).to_string();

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

    let gemm_kernels = gemm::bench_gemm(5);
    let reference = gemm_kernels
        .best_reference()
        .cloned()
        .unwrap_or(gemm::GemmFigure { name: "none".into(), gmacs: 0.0 });
    let sim_steps_per_sec_per_core = env_steps_per_sec(worlds, learner.episode_config(), 2.0)?;
    Ok(LearnBench {
        seconds_per_iteration,
        iteration_seconds,
        measured_seconds,
        steps: stats.steps,
        fisher_every: config.fisher_subsample,
        cg_iterations: config.cg_iterations,
        damping: config.damping,
        value_hidden: config.hidden.clone(),
        parts,
        bottleneck,
        bc_step_ms,
        gemm_gmacs: gemm_kernels.trainer.gmacs,
        gemm: gemm_kernels.trainer.name.clone(),
        reference_gemm_gmacs: reference.gmacs,
        reference_gemm: reference.name,
        gemm_kernels,
        sim_steps_per_sec_per_core,
        threads: rayon::current_num_threads(),
    })
}
