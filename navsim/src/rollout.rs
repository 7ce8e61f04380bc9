//! A policy's rollout on a start/target pair, as the evaluation runs it: the deterministic
//! action (the mean) through `policy-core` exactly as on the robot, optionally through the
//! firmware controller's laser safety field on the whole scan, until the episode ends. Here,
//! beside the simulator, so that the learning side (`trainer eval`, `trainer study`) and the
//! firmware harness (`firmware-sim hil`) score episodes with one loop.

use crate::maps::episodes::EpisodeTrace;
use crate::pairs::Pair;
use crate::sim::LaserSpec;
use crate::sim::env::{Env, Outcome};
use crate::sim::robot::Pose;
use controller::safety::{self, SafetyConfig};
use policy_core::Policy;
use policy_core::mlp::DefaultWorkspace;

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
