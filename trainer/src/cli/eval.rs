//! `trainer eval`.

use crate::baseline::MoveBaseParams;
use crate::eval::{Driver, EvalReport, Evaluated, evaluate_map, summarise};
use crate::rl::checkpoint::{Checkpoint, CheckpointError};
use crate::rl::export::export_checkpoint;
use controller::detour::DetourConfig;
use controller::escape::EscapeConfig;
use controller::layers::LayerConfig;
use controller::safety::SafetyConfig;
use navsim::maps::episodes::to_json_lines;
use navsim::maps::generate::family_of;
use navsim::maps::resolve_world;
use navsim::pairs::{self, EVALUATION_PAIRS};
use navsim::rollout::Recording;
use navsim::sim::LaserSpec;
use navsim::sim::env::EpisodeConfig;
use navsim::sim::robot::Integrator;
use policy_core::Policy;
use policy_core::weights::NumericKind;
use std::collections::BTreeMap;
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
    /// Run the policy through the firmware controller's laser safety field
    /// (`controller::safety`, the Kobuki's parameters): the command is limited
    /// so that the robot can stop before any return of the whole 270 deg scan.
    #[arg(long, conflicts_with = "planner")]
    pub safety_field: bool,
    /// Run the policy through the firmware controller's deadlock escape
    /// (`controller::escape`, the Kobuki's parameters): while 2 s of commands net under 5 cm
    /// and 0.2 rad, noise is added to the next 2 s of them. Seeded: the evaluation stays
    /// deterministic.
    #[arg(long, conflicts_with = "planner")]
    pub escape: bool,
    /// The escape's noise stds of v (m/s) and omega (rad/s), instead of the Kobuki's 0.1,0.2.
    #[arg(long, value_parser = parse_std_pair, requires = "escape", value_name = "V,OMEGA")]
    pub escape_std: Option<[f32; 2]>,
    /// Run the policy through the firmware controller's detour (`controller::detour`, the
    /// Kobuki's parameters): after 10 s without getting 0.25 m closer to the target, the
    /// controller follows the boundary in the way until it is closer and the way is free.
    #[arg(long, conflicts_with = "planner")]
    pub detour: bool,
    /// Run the policy through the firmware controller's rear limit (`controller::layers`):
    /// no reversing into the 90 deg the laser does not see.
    #[arg(long, conflicts_with = "planner")]
    pub rear_limit: bool,
    /// Every layer of the firmware controller, as it runs on the robot: detour, escape,
    /// field, rear limit.
    #[arg(long, conflicts_with_all = ["planner", "safety_field", "escape", "detour", "rear_limit"])]
    pub all_layers: bool,
}

/// `--planner`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PlannerArg {
    /// move_base with a rolling costmap, navfn and dwa_local_planner (`crate::baseline`).
    MoveBase,
}

impl DriverArgs {
    /// The deadlock escape these flags ask for.
    fn escape_config(&self) -> Option<EscapeConfig> {
        let noise_std = self.escape_std.unwrap_or(EscapeConfig::KOBUKI.noise_std);
        (self.escape || self.all_layers).then_some(EscapeConfig { noise_std, ..EscapeConfig::KOBUKI })
    }

    /// The controller's layers these flags ask for.
    pub fn layer_config(&self) -> LayerConfig {
        let all = self.all_layers;
        LayerConfig {
            detour: (self.detour || all).then_some(DetourConfig::KOBUKI),
            escape: self.escape_config(),
            safety_field: (self.safety_field || all).then_some(SafetyConfig::KOBUKI),
            rear_limit: self.rear_limit || all,
        }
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
        let layers = crate::eval::layers_for(laser, self.layer_config())?;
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
    /// Write every trajectory (JSON lines, for `trainer maps render --episodes`).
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
    let mut report = EvalReport::default();
    let mut all: Vec<Evaluated> = Vec::new();
    let mut families: BTreeMap<&str, (usize, Vec<Evaluated>)> = BTreeMap::new();
    for (name, episodes) in evaluated {
        report.maps.insert(name.clone(), summarise(&episodes));
        let family = families.entry(family_of(name)).or_default();
        family.0 += 1;
        family.1.extend(episodes.iter().cloned());
        all.extend(episodes);
    }
    report.overall = summarise(&all);
    for (family, (map_count, episodes)) in families {
        if map_count > 1 {
            report.families.insert(family.to_string(), summarise(&episodes));
        }
    }
    if let Some(path) = &args.trajectories {
        let traces: Vec<_> = all.iter().map(|e| e.trace.clone()).collect();
        navsim::files::write_atomically(path, to_json_lines(&traces).as_bytes())
            .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        let ratio = |r: Option<f64>| r.map_or("-".to_string(), |r| format!("{r:.2}"));
        let overall = ("overall".to_string(), report.overall.clone());
        for (name, r) in report.maps.iter().chain(&report.families).chain([(&overall.0, &overall.1)]) {
            let share = |n: usize| 100.0 * n as f64 / r.steps.max(1) as f64;
            let recoveries = if args.driver.planner.is_some() {
                format!(
                    ", {} recoveries ({:.0} s rotating), {} aborted",
                    r.recoveries, r.recovery_seconds, r.aborted
                )
            } else {
                format!(
                    "; of {} periods: detour {:.1}%, escape {:.1}%, field {:.1}%, rear limit {:.1}%",
                    r.steps,
                    share(r.detours),
                    share(r.escapes),
                    share(r.safety_interventions),
                    share(r.reverse_limits)
                )
            };
            println!(
                "{name:>14}: {} episodes, success {:.1}%, timeout {:.1}%, crash {:.1}%, lambda_d {}, lambda_t {}{recoveries}",
                r.episodes,
                100.0 * r.success,
                100.0 * r.timeout,
                100.0 * r.crash,
                ratio(r.lambda_d),
                ratio(r.lambda_t)
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: EvalArgs,
    }

    #[test]
    fn the_escape_is_off_unless_asked_and_its_std_needs_it() {
        let parse = |extra: &[&str]| Cli::try_parse_from([&["eval", "--policy", "p"], extra].concat());
        assert_eq!(parse(&[]).unwrap().args.driver.escape_config(), None);
        assert_eq!(parse(&["--escape"]).unwrap().args.driver.escape_config(), Some(EscapeConfig::KOBUKI));
        let tuned =
            parse(&["--escape", "--escape-std", "0.05,0.1"]).unwrap().args.driver.escape_config().unwrap();
        assert_eq!(tuned, EscapeConfig { noise_std: [0.05, 0.1], ..EscapeConfig::KOBUKI });
        assert!(parse(&["--escape-std", "0.05,0.1"]).is_err(), "without --escape");
        for bad in ["0.05", "0.05,0.1,0.2", "-0.1,0.2", "0.1,NaN", "a,b"] {
            assert!(parse(&["--escape", "--escape-std", bad]).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_planner_replaces_the_policy_and_takes_no_layers() {
        let parse = |words: &[&str]| Cli::try_parse_from([&["eval"], words].concat());
        let args = parse(&["--planner", "move-base"]).unwrap().args;
        assert_eq!(args.driver.planner, Some(PlannerArg::MoveBase));
        assert!(parse(&[]).is_err(), "neither a policy nor a planner");
        assert!(parse(&["--planner", "move-base", "--policy", "p"]).is_err(), "both");
        assert!(parse(&["--planner", "move-base", "--safety-field"]).is_err(), "the layers are the policy's");
        assert!(parse(&["--planner", "move-base", "--escape"]).is_err());
        assert!(parse(&["--planner", "dwb"]).is_err(), "an unknown planner");
    }
}
