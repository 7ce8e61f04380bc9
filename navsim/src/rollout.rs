//! A policy's rollout on a start/target pair, as the evaluation runs it: the deterministic
//! action (the mean) through `policy-core` exactly as on the robot, optionally through the
//! firmware controller's layers on the whole scan (its deadlock escape and laser safety
//! field, which the callers wire in: navsim builds no firmware crate), until the episode
//! ends. Here, beside the simulator, so that the learning side (`trainer eval`, `trainer
//! study`) and the firmware harness (`firmware-sim hil`) score episodes with one loop.

use crate::maps::episodes::EpisodeTrace;
use crate::pairs::Pair;
use crate::sim::env::{Env, Outcome};
use crate::sim::robot::Pose;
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
    /// Steps in which the deadlock escape added noise to it.
    pub escapes: usize,
    /// Steps in which the detour drove instead of the policy.
    pub detours: usize,
    /// Steps in which the rear limit stopped a reversing command.
    pub reverse_limits: usize,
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

/// What the controller's layers sent for one of the policy's commands.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sent {
    /// Linear speed, m/s.
    pub v: f32,
    /// Angular speed, rad/s.
    pub omega: f32,
    /// Whether the safety field changed the command.
    pub limited: bool,
    /// Whether the deadlock escape added noise to it.
    pub escaped: bool,
    /// Whether the detour drove instead of the policy.
    pub detoured: bool,
    /// Whether the rear limit stopped a reversing command.
    pub reverse_limited: bool,
}

/// The firmware controller's layers between the policy and the base, for one episode:
/// `(scan, target, v, omega)` in (the whole scan, the target in the robot frame), what is
/// sent out. Stateful, since the detour and the deadlock escape remember what they saw.
pub type CommandLayers<'a> = &'a mut dyn FnMut(&[f32], [f32; 2], f32, f32) -> Sent;

/// Runs the policy (deterministic action: the mean) from a pair until the episode ends,
/// through `layers` when given (as the firmware's controller runs its deadlock escape and
/// safety field, on the whole scan).
pub fn run_policy(
    policy: &Policy<'_>,
    env: &mut Env,
    pair: Pair,
    mut layers: Option<CommandLayers<'_>>,
) -> EpisodeRun {
    env.reset_to(env.world_index(), pair.start, pair.target);
    let mut ws = DefaultWorkspace::new();
    let (mut poses, mut commands) = (vec![pair.start], Vec::new());
    let (mut interventions, mut escapes, mut detours, mut reverse_limits) = (0, 0, 0, 0);
    loop {
        let (target, previous) = (env.relative_target(), env.previous_command());
        let (v, w) = match policy.step(env.scan(), target, previous, &mut ws) {
            Ok((a, _)) => match layers.as_mut() {
                Some(layers) => {
                    let sent = layers(env.last_scan(), [target.x, target.y], a.v, a.omega);
                    interventions += usize::from(sent.limited);
                    escapes += usize::from(sent.escaped);
                    detours += usize::from(sent.detoured);
                    reverse_limits += usize::from(sent.reverse_limited);
                    (sent.v, sent.omega)
                }
                None => (a.v, a.omega),
            },
            // The firmware stops on an error; the simulated robot does the same.
            Err(_) => (0.0, 0.0),
        };
        let (v, w) = (f64::from(v), f64::from(w));
        let t = env.step(v, w);
        commands.push((v, w));
        poses.push(env.pose());
        if let Some(outcome) = t.outcome {
            return EpisodeRun { outcome, poses, commands, interventions, escapes, detours, reverse_limits };
        }
    }
}
