//! `trainer expert-eval` and `trainer demos`.

use super::args::Architecture;
use crate::demos::record;
use navsim::expert::Expert;
use navsim::maps::resolve_world;
use navsim::sim::env::{Env, EpisodeConfig, Outcome};
use navsim::sim::world::World;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;
use std::sync::Arc;

/// `trainer expert-eval`.
#[derive(clap::Args)]
pub struct ExpertEvalArgs {
    /// Map: a built-in name or a map_server YAML file.
    #[arg(long)]
    pub map: String,
    /// Number of random start/target pairs.
    #[arg(long, default_value_t = 200)]
    pub episodes: usize,
    /// Seed of the pairs.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Success, timeout and crash counts of the expert, with its path length and time.
pub fn expert_eval(args: &ExpertEvalArgs) -> Result<(), Box<dyn std::error::Error>> {
    let world = resolve_world(&args.map)?;
    let name = world.name().to_string();
    let mut env = Env::new(Arc::new(vec![world]), EpisodeConfig::evaluation(), args.seed);
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let expert = Expert::default();
    let (mut success, mut timeout, mut crash) = (0usize, 0usize, 0usize);
    let (mut length, mut time) = (0.0, 0.0);
    for _ in 0..args.episodes {
        let (start, target) = env.world().draw_pair(&mut rng)?;
        env.reset_to(0, start, target);
        let episode = expert.run(&mut env, |_, _| {});
        match episode.outcome {
            Outcome::Success => {
                success += 1;
                length += episode.path_length;
                time += episode.steps as f64 * navsim::sim::robot::PERIOD;
            }
            Outcome::Timeout => timeout += 1,
            Outcome::Crash => crash += 1,
        }
    }
    let n = args.episodes.max(1) as f64;
    let per = |x: f64| if success > 0 { x / success as f64 } else { f64::NAN };
    let report = serde_json::json!({
        "map": name,
        "episodes": args.episodes,
        "success": success as f64 / n,
        "timeout": timeout as f64 / n,
        "crash": crash as f64 / n,
        "mean_path_length_m": per(length),
        "mean_time_s": per(time),
    });
    if args.json {
        println!("{report}");
    } else {
        println!(
            "{name}: {} episodes, success {:.1}%, timeout {:.1}%, crash {:.1}%; successful episodes: {:.2} m in {:.1} s on average",
            args.episodes,
            100.0 * success as f64 / n,
            100.0 * timeout as f64 / n,
            100.0 * crash as f64 / n,
            per(length),
            per(time)
        );
    }
    Ok(())
}

/// `trainer demos`.
#[derive(clap::Args)]
pub struct DemosArgs {
    /// A demonstration set of the paper: s10, s1000 (on simple), c1000 (on complex),
    /// 123_1500 (on tm1, tm2, tm3). Sets --maps and --count.
    #[arg(long, conflicts_with_all = ["maps", "count"])]
    pub demo_set: Option<String>,
    /// Maps (built-in names or YAML files), comma-separated; each episode picks one uniformly.
    #[arg(long, value_delimiter = ',')]
    pub maps: Vec<String>,
    /// Successful expert trajectories to record.
    #[arg(long)]
    pub count: Option<usize>,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The observation to record: the paper's 36 sectors or the V2R-style 10.
    #[arg(long, value_enum, default_value = "paper")]
    pub architecture: Architecture,
    /// Output dataset file.
    #[arg(long, short)]
    pub out: PathBuf,
}

/// Records demonstrations.
pub fn demos(args: &DemosArgs) -> Result<(), Box<dyn std::error::Error>> {
    let (maps, trajectories): (Vec<String>, usize) = match &args.demo_set {
        Some(name) => {
            let (_, maps, n) =
                crate::demos::DEMO_RECIPES.iter().find(|(r, _, _)| r == name).ok_or_else(|| {
                    format!("unknown demonstration set {name}: one of s10, s1000, c1000, 123_1500")
                })?;
            (maps.iter().map(|m| m.to_string()).collect(), *n)
        }
        None => {
            let n = args.count.ok_or("give --demo-set, or --maps and --count")?;
            if args.maps.is_empty() {
                return Err("give --demo-set, or --maps and --count".into());
            }
            (args.maps.clone(), n)
        }
    };
    let worlds: Vec<World> = maps.iter().map(|m| resolve_world(m)).collect::<Result<_, _>>()?;
    let observation = args.architecture.observation();
    let (data, failed) = record(Arc::new(worlds), observation, trajectories, args.seed, false)?;
    data.save(&args.out)?;
    eprintln!(
        "wrote {} trajectories ({} steps) to {}; {failed} expert attempts failed and were dropped",
        data.trajectories(),
        data.len(),
        args.out.display()
    );
    if data.trajectories() < trajectories {
        return Err(format!("only {} of {trajectories} trajectories succeeded", data.trajectories()).into());
    }
    Ok(())
}
