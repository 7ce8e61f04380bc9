//! `trainer eval`.

use crate::baseline::MoveBaseParams;
use crate::eval::{Driver, evaluate_map};
use crate::rl::checkpoint::{Checkpoint, CheckpointError};
use crate::rl::export::export_checkpoint;
use controller::layers::{LayerConfig, LayerSelection};
use navsim::evaluation::{Episode, Report};
use navsim::maps::episodes::to_json_lines;
use navsim::maps::resolve_world;
use navsim::pairs::{self, EVALUATION_PAIRS};
use navsim::rollout::Recording;
use navsim::sim::LaserSpec;
use navsim::sim::env::EpisodeConfig;
use navsim::sim::robot::Integrator;
use policy_core::Policy;
use policy_core::weights::NumericKind;
use std::path::{Path, PathBuf};

/// What drives the robot in `trainer eval` and `trainer study`: a policy, through the
/// controller's layers when asked, or the classical baseline.
#[derive(clap::Args)]
pub struct DriverArgs {
    /// Policy: an exported weights file (f32 or int8), run through policy-core, or a
    /// `trainer rl` checkpoint (its mean action, through its f32 export).
    #[arg(long, required_unless_present = "planner", conflicts_with = "planner")]
    pub policy: Option<PathBuf>,
    /// Drive with a classical planner instead of a policy: `move-base` is ROS move_base with
    /// no map (a rolling costmap from the laser, navfn, DWA and move_base's recoveries) with
    /// the TurtleBot's parameters (`docs/baseline.md`). It sees what the policy sees.
    #[arg(long, value_enum)]
    pub planner: Option<PlannerArg>,
    /// The firmware controller's layers the policy runs through, with the Kobuki's parameters.
    #[arg(long, default_value = "all", value_name = "LAYERS", help = controller::layers::selection::HELP, conflicts_with = "planner")]
    pub layers: LayerSelection,
    /// The escape's noise stds of v (m/s) and omega (rad/s), instead of the Kobuki's 0.1,0.2
    /// (with the escape among the layers).
    #[arg(long, value_parser = parse_std_pair, value_name = "V,OMEGA", conflicts_with = "planner")]
    pub escape_std: Option<[f32; 2]>,
}

/// `--planner`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PlannerArg {
    /// move_base with a rolling costmap, navfn and dwa_local_planner (`crate::baseline`).
    MoveBase,
}

impl DriverArgs {
    /// The controller's layers these flags ask for; `--escape-std` without the escape is
    /// refused.
    pub fn layer_config(&self) -> Result<LayerConfig, String> {
        let mut config = self.layers.config();
        if let Some(noise_std) = self.escape_std {
            let escape = config.escape.as_mut().ok_or_else(|| {
                format!("--escape-std sets the escape's noise, and --layers {} has no escape", self.layers)
            })?;
            escape.noise_std = noise_std;
        }
        Ok(config)
    }

    /// What the run is called in reports: the policy's path or the planner's name.
    pub fn name(&self) -> String {
        match (&self.policy, self.planner) {
            (Some(path), _) => path.display().to_string(),
            (None, _) => "move_base (TurtleBot parameters, no map)".to_string(),
        }
    }

    /// Loads what these flags name and calls `run` with it; `laser` is the simulated laser
    /// the safety field is set up for.
    pub fn with_driver<R>(
        &self,
        laser: &LaserSpec,
        run: impl FnOnce(Driver<'_>) -> R,
    ) -> Result<R, Box<dyn std::error::Error>> {
        let Some(path) = &self.policy else {
            return match self.planner {
                Some(PlannerArg::MoveBase) => {
                    Ok(run(Driver::MoveBase(&MoveBaseParams::TURTLEBOT.checked()?)))
                }
                None => Err("give --policy FILE or --planner move-base".into()),
            };
        };
        let bytes = policy_bytes(path)?;
        let policy = Policy::from_bytes(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
        let layers = navsim::rollout::layers_for(laser, self.layer_config()?)?;
        Ok(run(Driver::Policy { policy: &policy, layers: layers.as_ref() }))
    }
}

/// `trainer eval`.
#[derive(clap::Args)]
pub struct EvalArgs {
    /// The policy or planner.
    #[command(flatten)]
    pub driver: DriverArgs,
    /// Maps: built-in names, generated maps (`FAMILY-SEED`), map_server YAML files, or
    /// `validation` for the 20 building validation maps; comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "maze,clutter")]
    pub maps: Vec<String>,
    /// Episodes per map: the first N of the map's fixed evaluation pairs.
    #[arg(long, default_value_t = EVALUATION_PAIRS)]
    pub episodes: usize,
    /// Evaluate on these pairs instead (JSON lines {"start": [x, y, theta], "target": [x, y]},
    /// map frame), with a single map in --maps.
    #[arg(long)]
    pub pairs: Option<PathBuf>,
    /// Write every trajectory (JSON lines, for `trainer maps render --trajectories`).
    #[arg(long)]
    pub trajectories: Option<PathBuf>,
    /// Record every episode of a policy as MCAP (map, scan, pose, target, the command before
    /// and after the layers, the controller's state; JSON in Foxglove's schemas), one after
    /// the other on a simulated clock. About 10 KB per period: a few episodes, not 600.
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// Print JSON: {"overall": R, "maps": {"NAME": R}}.
    #[arg(long)]
    pub json: bool,
    /// How commands move the robot: exact arcs, or Stage 4.1.1's forward Euler in 0.1 s
    /// updates (the simulator the paper trained in).
    #[arg(long, value_enum, default_value = "arc")]
    pub integrator: IntegratorArg,
    /// The laser: the UTM-30LX (0.25 deg between beams, 30 m), or the seed's Stage ranger
    /// (270/1079 deg, 60 m).
    #[arg(long, value_enum, default_value = "utm30lx")]
    pub laser: LaserArg,
}

/// `V,OMEGA`: two standard deviations, finite and not negative.
fn parse_std_pair(text: &str) -> Result<[f32; 2], String> {
    let numbers: Vec<f32> = text
        .split(',')
        .map(|t| t.trim().parse::<f32>().map_err(|e| format!("{t:?}: {e}")))
        .collect::<Result<_, _>>()?;
    match numbers[..] {
        [v, omega] if [v, omega].iter().all(|s| s.is_finite() && *s >= 0.0) => Ok([v, omega]),
        _ => Err(format!("{text:?}: give two stds, finite and not negative, as V,OMEGA")),
    }
}

/// `--integrator`.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum IntegratorArg {
    /// Exact arcs in 20 ms sub-steps.
    Arc,
    /// Stage 4.1.1's integrator.
    Stage,
}

/// `--laser`.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum LaserArg {
    /// Hokuyo UTM-30LX as ROS publishes it.
    Utm30lx,
    /// The seed's Stage ranger.
    Stage,
}

impl EvalArgs {
    /// The episode rules these flags ask for.
    fn episode_config(&self) -> EpisodeConfig {
        EpisodeConfig {
            integrator: match self.integrator {
                IntegratorArg::Arc => Integrator::Arc,
                IntegratorArg::Stage => Integrator::Stage,
            },
            laser: match self.laser {
                LaserArg::Utm30lx => LaserSpec::UTM30LX,
                LaserArg::Stage => LaserSpec::STAGE_SEED,
            },
            ..EpisodeConfig::evaluation()
        }
    }
}

/// The bytes of a weights file, or of a `trainer rl` checkpoint's f32 export (its mean
/// action, through policy-core, whose forward pass agrees with the host network within 1e-5).
pub(crate) fn policy_bytes(path: &Path) -> Result<Vec<u8>, Box<dyn std::error::Error>> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    match Checkpoint::from_bytes(&bytes) {
        Ok(c) => Ok(export_checkpoint(&c, NumericKind::F32, "checkpoint", "unknown")?),
        Err(CheckpointError::NotACheckpoint) => Ok(bytes),
        Err(e) => Err(format!("{}: {e}", path.display()).into()),
    }
}

/// The pairs of a map: given, shipped (built-in maps), or drawn with the evaluation seed.
pub(crate) fn map_pairs(
    name: &str,
    world: &navsim::sim::world::World,
    given: Option<&Path>,
) -> Result<Vec<pairs::Pair>, Box<dyn std::error::Error>> {
    if let Some(path) = given {
        return Ok(pairs::read(path)?);
    }
    pairs::evaluation_set(name, world)
}

/// Evaluates and prints.
pub fn eval(args: &EvalArgs) -> Result<(), Box<dyn std::error::Error>> {
    // A bad --escape-std is refused before any map is read.
    args.driver.layer_config()?;
    let maps = navsim::maps::validation::expand(&args.maps);
    if args.pairs.is_some() && maps.len() != 1 {
        return Err("--pairs needs exactly one map in --maps".into());
    }
    let config = args.episode_config();
    let mut worlds = Vec::new();
    for name in &maps {
        let world = resolve_world(name)?;
        // Name the map as it was given (a file's path), whatever went wrong with its pairs.
        let pairs = map_pairs(name, &world, args.pairs.as_deref()).map_err(|e| format!("{name}: {e}"))?;
        worlds.push((name, world, pairs));
    }
    if args.record.is_some() && args.driver.planner.is_some() {
        return Err("--record records a policy's episodes; the baseline planner's are not recorded".into());
    }
    let mut recording =
        args.record.as_deref().map(|path| Recording::create(path, &config.laser)).transpose()?;
    let evaluated = args.driver.with_driver(&config.laser, |driver| {
        worlds
            .into_iter()
            .map(|(name, world, pairs)| {
                let pairs = &pairs[..args.episodes.min(pairs.len())];
                (name, evaluate_map(driver, world, pairs, config, recording.as_mut()))
            })
            .collect::<Vec<_>>()
    })?;
    if let Some(recording) = recording {
        recording.finish()?;
    }
    let all: Vec<(String, Episode)> = evaluated
        .into_iter()
        .flat_map(|(name, episodes)| episodes.into_iter().map(|e| (name.clone(), e)))
        .collect();
    let report = Report::of(&all);
    if let Some(path) = &args.trajectories {
        let traces: Vec<_> = all.iter().map(|(_, e)| e.trace.clone()).collect();
        navsim::files::write_atomically(path, to_json_lines(&traces).as_bytes())
            .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        report.lines().iter().for_each(|line| println!("{line}"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;
    use controller::escape::EscapeConfig;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: EvalArgs,
    }

    #[test]
    fn every_layer_runs_unless_asked_and_the_escape_std_needs_the_escape() {
        let parse = |extra: &[&str]| Cli::try_parse_from([&["eval", "--policy", "p"], extra].concat());
        let config = |extra: &[&str]| parse(extra).unwrap().args.driver.layer_config();
        assert_eq!(config(&[]), Ok(LayerConfig::KOBUKI), "the deployed configuration by default");
        assert_eq!(config(&["--layers", "none"]), Ok(LayerConfig::OFF));
        let tuned = config(&["--layers", "field,escape", "--escape-std", "0.05,0.1"]).unwrap();
        let kobuki = LayerConfig::KOBUKI;
        assert_eq!(tuned.escape, Some(EscapeConfig { noise_std: [0.05, 0.1], ..EscapeConfig::KOBUKI }));
        assert_eq!((tuned.safety_field, tuned.detour, tuned.rear_limit), (kobuki.safety_field, None, false));
        assert!(config(&["--layers", "field", "--escape-std", "0.05,0.1"]).is_err(), "without the escape");
        for bad in ["0.05", "0.05,0.1,0.2", "-0.1,0.2", "0.1,NaN", "a,b"] {
            assert!(parse(&["--escape-std", bad]).is_err(), "{bad}");
        }
        assert!(parse(&["--layers", "safety"]).is_err(), "an unknown layer");
    }

    #[test]
    fn a_planner_replaces_the_policy_and_takes_no_layers() {
        let parse = |words: &[&str]| Cli::try_parse_from([&["eval"], words].concat());
        let args = parse(&["--planner", "move-base"]).unwrap().args;
        assert_eq!(args.driver.planner, Some(PlannerArg::MoveBase));
        assert!(parse(&[]).is_err(), "neither a policy nor a planner");
        assert!(parse(&["--planner", "move-base", "--policy", "p"]).is_err(), "both");
        assert!(
            parse(&["--planner", "move-base", "--layers", "field"]).is_err(),
            "the layers are the policy's"
        );
        assert!(parse(&["--planner", "move-base", "--escape-std", "0.1,0.1"]).is_err());
        assert!(parse(&["--planner", "dwb"]).is_err(), "an unknown planner");
    }
}
