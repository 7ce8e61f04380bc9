//! `trainer scan`, `trainer bench sim`, `trainer pairs`.

use crate::bench::{bench_learn, bench_sim};
use crate::rl::config::RlConfig;
use navsim::maps::resolve_world;
use navsim::numbers::parse_numbers;
use navsim::pairs::{EVALUATION_PAIRS, EVALUATION_SEED, building_pairs, generate, to_json_lines};
use navsim::sim::env::target_in_robot_frame;
use navsim::sim::raycast::LaserSpec;
use std::path::PathBuf;

/// `trainer scan`.
#[derive(clap::Args)]
pub struct ScanArgs {
    /// Map: a built-in name or a map_server YAML file.
    #[arg(long)]
    pub map: String,
    /// Robot centre pose in the map frame: X,Y,THETA (metres, metres, radians).
    #[arg(long, value_parser = parse_numbers::<3>, allow_hyphen_values = true)]
    pub pose: [f64; 3],
    /// Target in the map frame: X,Y (metres). The line printed is then a request
    /// `firmware-sim infer` reads: the target relative to the robot, x forward, y left.
    #[arg(long, value_parser = parse_numbers::<2>, allow_hyphen_values = true)]
    pub target: Option<[f64; 2]>,
}

/// Prints `{"scan": [...]}` for the UTM-30LX at the pose, with `"target": [x, y]` in the
/// robot frame when a target is given: one request line of `firmware-sim infer`.
pub fn scan(args: &ScanArgs) -> Result<(), Box<dyn std::error::Error>> {
    println!("{}", scan_request(args)?);
    Ok(())
}

/// The line [`scan`] prints.
pub fn scan_request(args: &ScanArgs) -> Result<serde_json::Value, navsim::maps::MapError> {
    let world = resolve_world(&args.map)?;
    let laser = LaserSpec::UTM30LX;
    let mut ranges = vec![0.0f32; laser.beams];
    laser.scan(world.caster(), args.pose, &mut ranges);
    Ok(match args.target {
        Some(target) => {
            let relative = target_in_robot_frame(args.pose, target);
            serde_json::json!({ "scan": ranges, "target": [relative.x, relative.y] })
        }
        None => serde_json::json!({ "scan": ranges }),
    })
}

/// `trainer bench ...`.
#[derive(clap::Subcommand)]
pub enum BenchCommand {
    /// Ray casts per second per core and environment steps per second (1080-beam scan,
    /// collision, reward, observation), on one thread and on all cores.
    Sim {
        /// Map to measure on.
        #[arg(long, default_value = "complex")]
        map: String,
        /// Seconds per measurement.
        #[arg(long, default_value_t = 2.0)]
        seconds: f64,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// CPO iterations with the paper's network from He initialisation on the training maps
    /// (the median of --iterations), split into sampling, advantages, policy gradient,
    /// CG / Fisher-vector products, line search and value fit; a behaviour-cloning step
    /// (batch 128); the matrix kernel against reference SGEMMs; the simulator's steps.
    Learn {
        /// Environment steps of the iteration (seed: 60000).
        #[arg(long, default_value_t = RlConfig::default().steps_per_iteration)]
        steps_per_iteration: usize,
        /// Fisher-vector products on every k-th sample.
        #[arg(long, default_value_t = RlConfig::default().fisher_subsample)]
        fisher_subsample: usize,
        /// CPO iterations to time (the median one is reported).
        #[arg(long, default_value_t = 3)]
        iterations: usize,
        /// Behaviour-cloning steps to time.
        #[arg(long, default_value_t = 1000)]
        il_steps: usize,
        /// Print JSON: {"seconds_per_iteration": .., "parts": {..}, "bc_step_ms": ..,
        /// "gemm_gmacs": .., "reference_gemm_gmacs": .., "sim_steps_per_sec_per_core": .., ..}.
        #[arg(long)]
        json: bool,
    },
    /// The classical map-less baseline's compute per control period on this host (with the
    /// policy's step on the same scans beside it), its work per period, and from that the
    /// estimated Cortex-M4F instructions and RAM against the firmware's budgets.
    Baseline {
        /// Maps to drive on, each on its first --episodes fixed evaluation pairs.
        #[arg(long, value_delimiter = ',', default_value = "maze,clutter")]
        maps: Vec<String>,
        /// Pairs per map.
        #[arg(long, default_value_t = 10)]
        episodes: usize,
        /// The policy timed beside it.
        #[arg(long, default_value = "weights/default-int8.postcard")]
        policy: std::path::PathBuf,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
}

/// Runs a benchmark.
pub fn bench(command: &BenchCommand) -> Result<(), Box<dyn std::error::Error>> {
    let (map, seconds, json) = match command {
        BenchCommand::Sim { map, seconds, json } => (map, seconds, json),
        BenchCommand::Baseline { maps, episodes, policy, json } => {
            return bench_baseline(maps, *episodes, policy, *json);
        }
        BenchCommand::Learn { steps_per_iteration, fisher_subsample, iterations, il_steps, json } => {
            if *steps_per_iteration == 0 || *iterations == 0 || *il_steps == 0 {
                return Err(
                    "bench learn: --steps-per-iteration, --iterations and --il-steps must be at least 1"
                        .into(),
                );
            }
            let config = RlConfig {
                steps_per_iteration: *steps_per_iteration,
                fisher_subsample: *fisher_subsample,
                ..RlConfig::default()
            };
            let r = bench_learn(config, *iterations, *il_steps)?;
            if *json {
                println!("{}", serde_json::to_string(&r)?);
            } else {
                println!(
                    "CPO iterations, paper network for policy and value, {} threads: {} s per 60,000 steps",
                    r.threads,
                    r.iteration_seconds.iter().map(|s| format!("{s:.2}")).collect::<Vec<_>>().join(", ")
                );
                println!(
                    "median: {:.2} s per 60,000 steps ({:.2} s for {} steps)",
                    r.seconds_per_iteration, r.measured_seconds, r.steps
                );
                println!(
                    "  (Fisher products on every {}th state, {} CG iterations, damping {})",
                    r.fisher_every, r.cg_iterations, r.damping
                );
                for (name, s) in r.parts.parts() {
                    println!("  {name:<12} {s:>7.2} s per 60,000 steps");
                }
                println!("  bottleneck: {}", r.bottleneck);
                println!("behaviour-cloning step, batch 128: {:.2} ms", r.bc_step_ms);
                println!("300x1000 layer forward at batch 8192, one thread:");
                let k = &r.gemm_kernels;
                for f in [&k.trainer, &k.trainer_single_call].into_iter().chain(&k.references) {
                    println!("  {:<60} {:>6.1} G multiply-adds/s", f.name, f.gmacs);
                }
                if let Some(why) = &k.openblas_missing {
                    println!("  (no OpenBLAS reference: {why})");
                }
                println!(
                    "  trainer / best reference: {:.0}%",
                    100.0 * r.gemm_gmacs / r.reference_gemm_gmacs.max(f64::MIN_POSITIVE)
                );
                println!(
                    "environment steps per second, one core, 720 beams: {:.0}",
                    r.sim_steps_per_sec_per_core
                );
            }
            return Ok(());
        }
    };
    let result = bench_sim(resolve_world(map)?, *seconds)?;
    if *json {
        println!("{}", serde_json::to_string(&result)?);
    } else {
        println!("map {} ({})", result.map, result.method);
        println!("rays per second, one core:        {:>12.0}", result.rays_per_sec_per_core);
        println!("env steps per second, one core:   {:>12.0}", result.steps_per_sec_per_core);
        println!(
            "env steps per second, {} threads: {:>12.0}",
            result.threads, result.steps_per_sec_all_threads
        );
    }
    Ok(())
}

/// `trainer pairs`.
#[derive(clap::Args)]
pub struct PairsArgs {
    /// Map: a built-in name or a map_server YAML file.
    #[arg(long)]
    pub map: String,
    /// Number of pairs.
    #[arg(long, default_value_t = EVALUATION_PAIRS)]
    pub count: usize,
    /// Seed.
    #[arg(long, default_value_t = EVALUATION_SEED)]
    pub seed: u64,
    /// How pairs are drawn: `uniform` (the seed's episode sampler: 0.3 m clearance, start and
    /// target in one region), `building` (0.35 m clearance, both in the largest region, at
    /// least 1 m apart: the building validation sets' rule) or `course` (a `posts` course's
    /// start line and the target 10 m ahead).
    #[arg(long, value_enum, default_value = "uniform")]
    pub rule: PairRule,
    /// Output file (JSON lines {"start": [x, y, theta], "target": [x, y]}).
    #[arg(long, short)]
    pub out: PathBuf,
}

/// `trainer pairs --rule`.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum PairRule {
    /// The seed's episode sampler.
    Uniform,
    /// The building validation rule.
    Building,
    /// A `posts` course: start on its start line, target 10 m ahead.
    Course,
}

/// Writes evaluation pairs.
pub fn pairs(args: &PairsArgs) -> Result<(), Box<dyn std::error::Error>> {
    let world = resolve_world(&args.map)?;
    let pairs = match args.rule {
        PairRule::Uniform => generate(&world, args.count, args.seed)?,
        PairRule::Building => building_pairs(&world, args.count, args.seed)?,
        PairRule::Course => navsim::pairs::course_pairs(&world, args.count, args.seed)?,
    };
    navsim::files::write_atomically(&args.out, to_json_lines(&pairs).as_bytes())
        .map_err(|e| format!("{}: {e}", args.out.display()))?;
    eprintln!("wrote {} pairs on {} to {}", pairs.len(), world.name(), args.out.display());
    Ok(())
}

/// `trainer bench baseline`.
fn bench_baseline(
    maps: &[String],
    pairs: usize,
    policy: &std::path::Path,
    json: bool,
) -> Result<(), Box<dyn std::error::Error>> {
    let bytes = std::fs::read(policy).map_err(|e| format!("{}: {e}", policy.display()))?;
    let policy = policy_core::Policy::from_bytes(&bytes).map_err(|e| format!("{}: {e}", policy.display()))?;
    let mut worlds = Vec::new();
    for name in maps {
        let world = navsim::maps::resolve_world(name)?;
        let mut set = navsim::pairs::evaluation_set(name, &world).map_err(|e| format!("{name}: {e}"))?;
        set.truncate(pairs);
        worlds.push((world, set));
    }
    let params = crate::baseline::MoveBaseParams::TURTLEBOT.checked()?;
    let r = crate::bench::baseline::bench_baseline(&params, &policy, worlds);
    if json {
        println!("{}", serde_json::to_string(&r)?);
        return Ok(());
    }
    let t = |t: &crate::bench::baseline::Times| {
        format!("p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms, mean {:.3} ms", t.p50, t.p99, t.max, t.mean)
    };
    println!("{} periods of {} episodes on {}", r.steps, r.episodes, r.maps.join(", "));
    println!("move_base baseline: {}", t(&r.baseline_ms));
    println!("policy step:        {}", t(&r.policy_ms));
    let w = &r.mean_work;
    println!(
        "work per period (mean): {:.0} ray cells, {:.0} transform cells, {:.0} planner cells, {:.0} roll-out points",
        w.ray_cells, w.transform_cells, w.planner_cells, w.rollout_points
    );
    println!(
        "Cortex-M4F estimate: {:.2} M instructions per mean period, {:.2} M when it replans, budget {:.2} M",
        r.m4f_mean_instructions / 1e6,
        r.m4f_replanning_instructions / 1e6,
        r.m4f_cycle_budget / 1e6
    );
    println!(
        "RAM for its grids: {} KiB at the least, budget {} KiB",
        r.ram_bytes / 1024,
        r.ram_budget / 1024
    );
    Ok(())
}
