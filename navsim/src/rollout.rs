//! A policy's rollout on a start/target pair, as the evaluation runs it: the deterministic
//! action (the mean) through `policy-core` exactly as on the robot, optionally through the
//! firmware controller's layers on the whole scan ([`run_through_controller`]: its detour,
//! deadlock escape, laser safety field and rear limit), until the episode ends. Here, beside the simulator, so that the learning side (`trainer eval`, `trainer
//! study`) and the firmware harness (`firmware-sim hil`) score episodes with one loop.

use crate::evaluation::{self, LayerCounts};
use crate::maps::episodes::EpisodeTrace;
use crate::pairs::Pair;
use crate::record::{ControllerStatus, Episode, LaserGeometry, Period, RecordError, Recorder};
use crate::sim::LaserSpec;
use crate::sim::env::{Env, Outcome};
use crate::sim::robot::Pose;
use crate::sim::world::World;
use controller::layers::{LayerConfig, Layered, Layers, LayersError};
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
    /// How often each layer acted.
    pub layers: LayerCounts,
}

impl EpisodeRun {
    /// The robot centre at the start and after every step.
    pub fn path(&self) -> Vec<[f64; 2]> {
        self.poses.iter().map(|p| [p[0], p[1]]).collect()
    }

    /// The episode as every evaluator describes it, measured by the `env` it ran in (no
    /// expert measure, no recoveries).
    pub fn evaluated(&self, pair: Pair, env: &Env) -> evaluation::Episode {
        evaluation::Episode {
            path_length: env.path_length(),
            ..evaluation::Episode::from_trace(self.trace(pair), env.steps(), self.layers)
        }
    }

    /// The episode as drawn on a map: its path, and where it crashed.
    pub fn trace(&self, pair: Pair) -> EpisodeTrace {
        EpisodeTrace::ended(pair.start, pair.target, self.path(), self.outcome)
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

impl Sent {
    /// A command no layer changed.
    pub fn unchanged(v: f32, omega: f32) -> Self {
        Sent { v, omega, limited: false, escaped: false, detoured: false, reverse_limited: false }
    }

    /// The layers that acted on this command, as counts of one period.
    pub fn layer_counts(&self) -> LayerCounts {
        LayerCounts {
            safety_interventions: usize::from(self.limited),
            escapes: usize::from(self.escaped),
            detours: usize::from(self.detoured),
            reverse_limits: usize::from(self.reverse_limited),
        }
    }
}

/// The firmware controller's layers between the policy and the base, for one episode:
/// `(scan, target, v, omega)` in (the whole scan, the target in the robot frame), what is
/// sent out. Stateful, since the detour and the deadlock escape remember what they saw.
pub type CommandLayers<'a> = &'a mut dyn FnMut(&[f32], [f32; 2], f32, f32) -> Sent;

/// Runs the policy (deterministic action: the mean) from a pair until the episode ends,
/// through `layers` when given (as the firmware's controller runs its deadlock escape and
/// safety field, on the whole scan), every period into `recording` when given.
pub fn run_policy(
    policy: &Policy<'_>,
    env: &mut Env,
    pair: Pair,
    mut layers: Option<CommandLayers<'_>>,
    mut recording: Option<&mut Recording>,
) -> EpisodeRun {
    env.reset_to(env.world_index(), pair.start, pair.target);
    if let Some(recording) = recording.as_deref_mut() {
        recording.begin(env.world(), pair);
    }
    let mut ws = DefaultWorkspace::new();
    let (mut poses, mut commands) = (vec![pair.start], Vec::new());
    let mut counts = LayerCounts::default();
    loop {
        let (target, previous) = (env.relative_target(), env.previous_command());
        let action = policy.step(env.scan(), target, previous, &mut ws).ok().map(|(a, _)| a);
        let sent = match (action, layers.as_mut()) {
            (Some(a), Some(layers)) => layers(env.last_scan(), [target.x, target.y], a.v, a.omega),
            (Some(a), None) => Sent::unchanged(a.v, a.omega),
            // The firmware stops on an error; the simulated robot does the same.
            (None, _) => Sent::unchanged(0.0, 0.0),
        };
        counts += sent.layer_counts();
        if let Some(recording) = recording.as_deref_mut() {
            let state = if action.is_some() { "driving" } else { "safety_stop" };
            let policy = action.map(|a| (a.v, a.omega));
            recording.period(env.last_scan(), env.pose(), env.target(), policy, sent, state);
        }
        let (v, w) = (f64::from(sent.v), f64::from(sent.omega));
        let t = env.step(v, w);
        commands.push((v, w));
        poses.push(env.pose());
        if let Some(outcome) = t.outcome {
            if let Some(recording) = recording.as_deref_mut() {
                let (pose, target) = (env.pose(), env.target());
                recording.end(env.scan(), pose, target, outcome);
            }
            return EpisodeRun { outcome, poses, commands, layers: counts };
        }
    }
}

/// [`run_policy`] through the controller's `layers` when given, started afresh for the
/// episode (so every episode is deterministic on its own), into `recording` when given: the
/// loop `trainer eval` and the HIL's reference score the deployed controller with.
pub fn run_through_controller(
    policy: &Policy<'_>,
    env: &mut Env,
    pair: Pair,
    layers: Option<&Layers>,
    recording: Option<&mut Recording>,
) -> EpisodeRun {
    let Some(layers) = layers else { return run_policy(policy, env, pair, None, recording) };
    let mut layers = layers.clone();
    layers.reset();
    let mut send =
        |scan: &[f32], target: [f32; 2], v, omega| Sent::from(layers.apply(scan, target, v, omega));
    run_policy(policy, env, pair, Some(&mut send), recording)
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

impl From<Layered> for Sent {
    fn from(layered: Layered) -> Self {
        Sent {
            v: layered.v,
            omega: layered.omega,
            limited: layered.limited(),
            escaped: layered.escaping,
            detoured: layered.detouring,
            reverse_limited: layered.reverse_limited,
        }
    }
}

/// A simulated run being recorded ([`crate::record`]): the recorder, the run's simulated clock
/// and the first write error, after which nothing more is written (the run goes on; the
/// caller reports the error at the end).
pub struct Recording {
    recorder: Option<Recorder>,
    clock_ns: u64,
    episode_start_ns: u64,
    episodes: usize,
    error: Option<RecordError>,
}

/// From the robot centre to the target, m.
fn distance(pose: Pose, target: [f64; 2]) -> f64 {
    (target[0] - pose[0]).hypot(target[1] - pose[1])
}

/// Control period, ns.
const PERIOD_NS: u64 = policy_core::robot::PERIOD_MS * 1_000_000;
/// Simulated time between two recorded episodes, ns.
const EPISODE_GAP_NS: u64 = 1_000_000_000;

impl Recording {
    /// A recording into `path` of a simulated run (poses in the map frame) with scans of
    /// `laser`.
    pub fn create(path: &std::path::Path, laser: &LaserSpec) -> Result<Self, RecordError> {
        Self::in_frame(path, laser, "map")
    }

    /// A recording into `path` of a run on a robot (poses in the odometry frame, times given
    /// by [`Recording::period_at`]) with scans of `laser`.
    pub fn on_robot(path: &std::path::Path, laser: &LaserSpec) -> Result<Self, RecordError> {
        Self::in_frame(path, laser, "odom")
    }

    fn in_frame(path: &std::path::Path, laser: &LaserSpec, frame: &'static str) -> Result<Self, RecordError> {
        let geometry = LaserGeometry {
            angle_min: laser.angle_min,
            angle_increment: laser.angle_increment,
            forward_offset: laser.forward_offset,
        };
        let recorder = Recorder::create(path, frame, geometry)?;
        Ok(Recording { recorder: Some(recorder), clock_ns: 0, episode_start_ns: 0, episodes: 0, error: None })
    }

    /// [`Recording::period`] at `time_ns` on the run's own clock (a robot's).
    #[allow(clippy::too_many_arguments)]
    pub fn period_at(
        &mut self,
        time_ns: u64,
        scan: &[f32],
        pose: Pose,
        target: [f64; 2],
        policy: Option<(f32, f32)>,
        sent: Sent,
        state: &str,
    ) {
        self.clock_ns = time_ns;
        self.period(scan, pose, target, policy, sent, state);
    }

    /// [`Recording::period`] `elapsed_ns` after the start of the episode ([`Recording::begin`]):
    /// a run on a clock of its own, recorded once it has ended (the HIL's, on the board
    /// image's clock).
    #[allow(clippy::too_many_arguments)]
    pub fn period_after(
        &mut self,
        elapsed_ns: u64,
        scan: &[f32],
        pose: Pose,
        target: [f64; 2],
        policy: Option<(f32, f32)>,
        sent: Sent,
        state: &str,
    ) {
        self.period_at(self.episode_start_ns + elapsed_ns, scan, pose, target, policy, sent, state);
    }

    fn keep(&mut self, result: Result<(), RecordError>) {
        if let Err(e) = result {
            self.error.get_or_insert(e);
            self.recorder = None;
        }
    }

    /// The start of an episode on `world`: its map and pair.
    pub fn begin(&mut self, world: &World, pair: Pair) {
        self.episode_start_ns = self.clock_ns;
        let Some(recorder) = self.recorder.as_mut() else { return };
        let episode =
            Episode { index: self.episodes, map: world.name(), start: pair.start, target: pair.target };
        let result = recorder
            .map(self.clock_ns, world.grid())
            .and_then(|()| recorder.episode(self.clock_ns, &episode));
        self.episodes += 1;
        self.keep(result);
    }

    /// One period: the scan the controller read, the true pose and the target (map frame),
    /// the policy's command (when it ran), what was sent and the controller's state.
    pub fn period(
        &mut self,
        scan: &[f32],
        pose: Pose,
        target: [f64; 2],
        policy: Option<(f32, f32)>,
        sent: Sent,
        state: &str,
    ) {
        let Some(recorder) = self.recorder.as_mut() else { return };
        let status = ControllerStatus {
            state,
            distance_to_goal: Some(distance(pose, target)),
            safety_limited: sent.limited,
            escaping: sent.escaped,
            detouring: sent.detoured,
            reverse_limited: sent.reverse_limited,
        };
        let period = Period {
            time_ns: self.clock_ns,
            scan,
            pose,
            target: Some(target),
            policy,
            sent: (sent.v, sent.omega),
            status,
        };
        let result = recorder.period(&period);
        self.clock_ns += PERIOD_NS;
        self.keep(result);
    }

    /// The end of an episode: the scan from where it ended and how.
    pub fn end(&mut self, scan: &[f32], pose: Pose, target: [f64; 2], outcome: Outcome) {
        let Some(recorder) = self.recorder.as_mut() else { return };
        let state = match outcome {
            Outcome::Success => "success",
            Outcome::Timeout => "timeout",
            Outcome::Crash => "crash",
        };
        let status = ControllerStatus {
            state,
            distance_to_goal: Some(distance(pose, target)),
            ..ControllerStatus::default()
        };
        let period = Period {
            time_ns: self.clock_ns,
            scan,
            pose,
            target: Some(target),
            policy: None,
            sent: (0.0, 0.0),
            status,
        };
        let result = recorder.period(&period);
        self.clock_ns += EPISODE_GAP_NS;
        self.keep(result);
    }

    /// Closes the file; the first error of the run, if any.
    pub fn finish(self) -> Result<(), RecordError> {
        if let Some(e) = self.error {
            return Err(e);
        }
        self.recorder.map_or(Ok(()), Recorder::finish)
    }
}
