//! Evaluation of a policy on fixed start/target pairs: success / timeout / crash, and on
//! successful episodes the path length and time relative to the expert planner on the same
//! pair (the paper's lambda_d and lambda_t against move_base, Sec. IV).
//!
//! Policies are exported weights files, run through `policy-core` (f32 or int8) exactly as on
//! the robot; the episode rules are the evaluation ones (a crash ends the episode, 5 minutes
//! at most). The classical map-less baseline ([`crate::baseline`]) is scored by the same
//! loop on the same pairs, so that every table can hold its row.

use crate::baseline::{self, Checked};
use crate::expert::Expert;
use controller::layers::{LayerConfig, Layers, LayersError};
use controller::safety::SafetyConfig;
use navsim::maps::episodes::EpisodeTrace;
use navsim::pairs::Pair;
use navsim::rollout::{EpisodeRun, Recording, run_through_controller};
use navsim::sim::LaserSpec;
use navsim::sim::env::{Env, EpisodeConfig, Outcome};
use navsim::sim::robot::PERIOD;
use navsim::sim::world::World;
use policy_core::Policy;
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
    /// Control steps driven, all episodes together: what the layer counts below are shares
    /// of.
    #[serde(default)]
    pub steps: usize,
    /// Control steps in which the laser safety field changed the policy's command (0 when
    /// evaluated without it).
    #[serde(default)]
    pub safety_interventions: usize,
    /// Control steps in which the deadlock escape added noise to it (0 when evaluated
    /// without it).
    #[serde(default)]
    pub escapes: usize,
    /// Control steps in which the controller's detour drove instead of the policy.
    #[serde(default)]
    pub detours: usize,
    /// Control steps in which the rear limit stopped a reversing command.
    #[serde(default)]
    pub reverse_limits: usize,
    /// Recovery behaviours started (the baseline's; 0 for a policy).
    #[serde(default)]
    pub recoveries: usize,
    /// Time spent rotating in recoveries, s.
    #[serde(default)]
    pub recovery_seconds: f64,
    /// Episodes whose goal the planner gave up on (the baseline after its last recovery);
    /// they end as timeouts.
    #[serde(default)]
    pub aborted: usize,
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
    /// Steps in which the deadlock escape added noise to it.
    pub escapes: usize,
    /// Steps in which the detour drove instead of the policy.
    pub detours: usize,
    /// Steps in which the rear limit stopped a reversing command.
    pub reverse_limits: usize,
    /// What the baseline stack did (zero for a policy).
    pub baseline: baseline::MoveBaseCounts,
}

/// What drives the robot in an evaluation.
#[derive(Clone, Copy, Debug)]
pub enum Driver<'a> {
    /// A weights file's policy (its mean action), through the controller's layers when
    /// given.
    Policy {
        /// The policy.
        policy: &'a Policy<'a>,
        /// The layers between it and the base.
        layers: Option<&'a Layers>,
    },
    /// The classical map-less baseline with these parameters.
    MoveBase(&'a Checked),
}

impl Driver<'_> {
    /// Runs the episode of `pair` on `env` to its end, a policy's into `recording` when given;
    /// the baseline's counts are zero for a policy.
    pub fn run(
        self,
        env: &mut Env,
        pair: Pair,
        recording: Option<&mut Recording>,
    ) -> (EpisodeRun, baseline::MoveBaseCounts) {
        match self {
            Driver::Policy { policy, layers } => {
                (run_through_controller(policy, env, pair, layers, recording), Default::default())
            }
            Driver::MoveBase(params) => {
                let episode = baseline::run_move_base(params, env, pair);
                (episode.run, episode.counts)
            }
        }
    }
}

/// The controller's laser safety field for the simulated laser `laser`: the Kobuki's field
/// with that laser's beam angles and mounting.
pub fn safety_field_for(laser: &LaserSpec) -> SafetyConfig {
    SafetyConfig::KOBUKI.with_laser(
        laser.angle_min as f32,
        laser.angle_increment as f32,
        laser.forward_offset as f32,
    )
}

/// The firmware controller's layers of `config` for the simulated laser `laser` (the safety
/// field and the detour read the scan with that laser's beam angles and mounting). `None`
/// when every layer is off: the policy alone.
pub fn layers_for(laser: &LaserSpec, config: LayerConfig) -> Result<Option<Layers>, LayersError> {
    if config == LayerConfig::OFF {
        return Ok(None);
    }
    let (first, increment, offset) =
        (laser.angle_min as f32, laser.angle_increment as f32, laser.forward_offset as f32);
    Layers::with(LayerConfig {
        detour: config.detour.map(|d| d.with_laser(first, increment, offset)),
        safety_field: config.safety_field.map(|f| f.with_laser(first, increment, offset)),
        ..config
    })
    .map(Some)
}

/// Evaluates `driver` on `pairs` of `world` (with the expert on each pair for the ratios),
/// under `config` (normally [`EpisodeConfig::evaluation`]), a policy's episodes into
/// `recording` when given.
pub fn evaluate_map(
    driver: Driver<'_>,
    world: World,
    pairs: &[Pair],
    config: EpisodeConfig,
    mut recording: Option<&mut Recording>,
) -> Vec<Evaluated> {
    let worlds = Arc::new(vec![world]);
    let mut env = Env::new(worlds.clone(), config, 0);
    let mut expert_env = Env::new(worlds, config, 0);
    let expert = Expert::default();
    pairs
        .iter()
        .map(|&pair| {
            let (run, baseline) = driver.run(&mut env, pair, recording.as_deref_mut());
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
                escapes: run.escapes,
                detours: run.detours,
                reverse_limits: run.reverse_limits,
                baseline,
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
        steps: episodes.iter().map(|e| e.trace.path.len().saturating_sub(1)).sum(),
        safety_interventions: episodes.iter().map(|e| e.interventions).sum(),
        escapes: episodes.iter().map(|e| e.escapes).sum(),
        detours: episodes.iter().map(|e| e.detours).sum(),
        reverse_limits: episodes.iter().map(|e| e.reverse_limits).sum(),
        recoveries: episodes.iter().map(|e| e.baseline.recoveries).sum(),
        recovery_seconds: episodes.iter().map(|e| e.baseline.recovery_steps as f64 * PERIOD).sum(),
        aborted: episodes.iter().filter(|e| e.baseline.aborted).count(),
    }
}
