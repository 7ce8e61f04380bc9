//! Evaluation of a policy on fixed start/target pairs: success / timeout / crash, and on
//! successful episodes the path length and time relative to the expert planner on the same
//! pair (the paper's lambda_d and lambda_t against move_base, Sec. IV).
//!
//! Policies are exported weights files, run through `policy-core` (f32 or int8) exactly as on
//! the robot; the episode rules are the evaluation ones (a crash ends the episode, 5 minutes
//! at most).

use crate::expert::Expert;
use controller::safety::{self, SafetyConfig};
use navsim::maps::episodes::EpisodeTrace;
use navsim::pairs::Pair;
use navsim::sim::LaserSpec;
use navsim::sim::env::{Env, EpisodeConfig, Outcome};
use navsim::sim::robot::{PERIOD, Pose};
use navsim::sim::world::World;
use policy_core::Policy;
use policy_core::mlp::DefaultWorkspace;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::Arc;

/// Results on one map, or overall.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EvalResult {
    /// Episodes.
    pub episodes: usize,
    /// Fraction of 1.
    pub success: f64,
    /// Fraction of 1.
    pub timeout: f64,
    /// Fraction of 1.
    pub crash: f64,
    /// Mean of (policy path length / expert path length) over episodes both finished.
    pub lambda_d: Option<f64>,
    /// Mean of (policy time / expert time) over the same episodes.
    pub lambda_t: Option<f64>,
    /// Control steps in which the laser safety field changed the policy's command (0 when
    /// evaluated without it).
    #[serde(default)]
    pub safety_interventions: usize,
}

/// The `--json` report: `{"overall": R, "maps": {"NAME": R, ...}}`, and `"families": {"NAME":
/// R, ...}` when generated maps of one family were evaluated together (e.g. `--maps
/// validation`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    /// All maps together.
    pub overall: EvalResult,
    /// Per map.
    #[serde(default)]
    pub maps: BTreeMap<String, EvalResult>,
    /// Per family of generated maps ([`navsim::maps::generate::family_of`]), for the families
    /// of more than one map.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub families: BTreeMap<String, EvalResult>,
}

/// One evaluated episode.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluated {
    /// How the policy did.
    pub outcome: Outcome,
    /// Policy path length, m, and time, s.
    pub policy: (f64, f64),
    /// Expert path length and time, when the expert succeeded.
    pub expert: Option<(f64, f64)>,
    /// The policy's trajectory.
    pub trace: EpisodeTrace,
    /// Steps in which the safety field changed the command.
    pub interventions: usize,
}

/// One evaluated episode as it ran: the pose before each step and the command of that step.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeRun {
    /// How it ended.
    pub outcome: Outcome,
    /// The pose at the start and after every step (one more than `commands`).
    pub poses: Vec<Pose>,
    /// (v, omega) of every step, as sent.
    pub commands: Vec<(f64, f64)>,
    /// Steps in which the safety field changed the policy's command.
    pub interventions: usize,
}

impl EpisodeRun {
    /// The robot centre at the start and after every step.
    pub fn path(&self) -> Vec<[f64; 2]> {
        self.poses.iter().map(|p| [p[0], p[1]]).collect()
    }

    /// The episode as drawn on a map: its path, and where it crashed.
    pub fn trace(&self, pair: Pair) -> EpisodeTrace {
        let path = self.path();
        let crashes = if self.outcome == Outcome::Crash {
            path.last().copied().into_iter().collect()
        } else {
            Vec::new()
        };
        EpisodeTrace { start: pair.start, target: pair.target, path, outcome: self.outcome, crashes }
    }
}

/// The controller's laser safety field for the simulated laser `laser`: the Kobuki's field
/// with that laser's beam angles and mounting.
pub fn safety_field_for(laser: &LaserSpec) -> SafetyConfig {
    SafetyConfig {
        first_beam: laser.angle_min as f32,
        increment: laser.angle_increment as f32,
        laser_offset: laser.forward_offset as f32,
        ..SafetyConfig::KOBUKI
    }
}

/// Runs the policy (deterministic action: the mean) from a pair until the episode ends,
/// through `safety_field` when given (as the firmware's controller runs it, on the whole scan).
pub fn run_policy(
    policy: &Policy<'_>,
    env: &mut Env,
    pair: Pair,
    safety_field: Option<&SafetyConfig>,
) -> EpisodeRun {
    env.reset_to(env.world_index(), pair.start, pair.target);
    let mut ws = DefaultWorkspace::new();
    let (mut poses, mut commands, mut interventions) = (vec![pair.start], Vec::new(), 0);
    loop {
        let target = env.relative_target();
        let (mut v, mut w) = match policy.step(env.scan(), target, &mut ws) {
            Ok((a, _)) => (a.v, a.omega),
            // The firmware stops on an error; the simulated robot does the same.
            Err(_) => (0.0, 0.0),
        };
        if let Some(field) = safety_field {
            let limited = safety::limit(field, env.last_scan(), v, w);
            interventions += usize::from(limited.intervened);
            (v, w) = (limited.v, limited.omega);
        }
        let (v, w) = (f64::from(v), f64::from(w));
        let t = env.step(v, w);
        commands.push((v, w));
        poses.push(env.pose());
        if let Some(outcome) = t.outcome {
            return EpisodeRun { outcome, poses, commands, interventions };
        }
    }
}

/// Evaluates `policy` on `pairs` of `world` (with the expert on each pair for the ratios),
/// under `config` (normally [`EpisodeConfig::evaluation`]).
pub fn evaluate_map(
    policy: &Policy<'_>,
    world: World,
    pairs: &[Pair],
    config: EpisodeConfig,
    safety_field: Option<&SafetyConfig>,
) -> Vec<Evaluated> {
    let worlds = Arc::new(vec![world]);
    let mut env = Env::new(worlds.clone(), config, 0);
    let mut expert_env = Env::new(worlds, config, 0);
    let expert = Expert::default();
    pairs
        .iter()
        .map(|&pair| {
            let run = run_policy(policy, &mut env, pair, safety_field);
            let policy_measure = (env.path_length(), env.steps() as f64 * PERIOD);
            expert_env.reset_to(0, pair.start, pair.target);
            let reference = expert.run(&mut expert_env, |_, _| {});
            let expert_measure = (reference.outcome == Outcome::Success)
                .then_some((reference.path_length, reference.steps as f64 * PERIOD));
            Evaluated {
                outcome: run.outcome,
                policy: policy_measure,
                expert: expert_measure,
                trace: run.trace(pair),
                interventions: run.interventions,
            }
        })
        .collect()
}

/// Summarises evaluated episodes.
pub fn summarise(episodes: &[Evaluated]) -> EvalResult {
    let n = episodes.len().max(1) as f64;
    let share = |o: Outcome| episodes.iter().filter(|e| e.outcome == o).count() as f64 / n;
    let ratios: Vec<(f64, f64)> = episodes
        .iter()
        .filter(|e| e.outcome == Outcome::Success)
        .filter_map(|e| e.expert.map(|(d, t)| (e.policy.0 / d.max(1e-9), e.policy.1 / t.max(1e-9))))
        .collect();
    let mean = |f: fn(&(f64, f64)) -> f64| {
        (!ratios.is_empty()).then(|| ratios.iter().map(f).sum::<f64>() / ratios.len() as f64)
    };
    EvalResult {
        episodes: episodes.len(),
        success: share(Outcome::Success),
        timeout: share(Outcome::Timeout),
        crash: share(Outcome::Crash),
        lambda_d: mean(|r| r.0),
        lambda_t: mean(|r| r.1),
        safety_interventions: episodes.iter().map(|e| e.interventions).sum(),
    }
}
