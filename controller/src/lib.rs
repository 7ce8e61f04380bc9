//! The 5 Hz control loop as a state machine that owns no I/O: bytes in from the base and the
//! laser, bytes out to the base, the clock passed in as milliseconds.
//!
//! - Laser bytes go through the SCIP 2.0 decoder; a complete, checked scan replaces the last
//!   one and refreshes the supervisor's scan clock.
//! - Base bytes go through the Kobuki packet finder; every valid packet with basic sensor data
//!   updates the odometry and the hazard sensors, and is answered with the current command,
//!   exactly as the reference driver re-sends its command once per feedback packet (50 Hz),
//!   so that the base never runs on a stale command. A corrupted packet is dropped by its
//!   checksum and answered with nothing; the base then times out on its own.
//! - [`Controller::tick`] runs the policy every [`PERIOD_MS`]: the goal (odometry frame)
//!   becomes the relative target and the policy gives (v, omega); its [`layers`] (the four
//!   below, with the Kobuki's speed limits before the field) make the command, converted to
//!   (speed, radius) as `DiffDrive::velocityCommands` does. Within
//!   [`robot::GOAL_TOLERANCE`] of the goal the command is a stop.
//! - The [`detour`], on by default, drives instead of the policy while the robot gets no
//!   closer to its target: it follows the boundary in the way (TangentBug's side, Bug2's
//!   leaving rule) and hands back once closer and with the way free.
//! - The deadlock [`escape`], on by default, adds noise to the command while the policy's
//!   recent commands net no motion (standing still or chattering in front of an obstacle).
//! - The laser [`safety`] field, on by default, then limits (v, omega) so that the robot can
//!   stop before any return of the whole scan along its arc, and the rear limit, on by
//!   default, stops any reversing: the laser does not see the 90 deg behind.
//! - The [`supervisor`] always wins: while any stop holds, the command sent is (0, 0).
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

#[cfg(feature = "can")]
pub mod can;
pub mod detour;
pub mod escape;
pub mod layers;
pub mod safety;
pub mod supervisor;

use escape::{EscapeConfig, EscapeConfigError};
use kobuki_protocol::{
    self as kobuki, BaseControl, Command, Event as KobukiEvent, Feedback, Odometry, PacketFinder, Pose2D,
    Resync,
};
use layers::{LayerConfig, Layers, LayersError};
use policy_core::mlp::{DEFAULT_WIDTH, Workspace};
use policy_core::obs::Target;
use policy_core::policy::{Action, Policy};
use policy_core::robot;
use safety::{Limited, SafetyConfig};
use scip2::{self as scip, Decoder, Event as ScipEvent, Repeat, ScanRange};
use supervisor::{Hazards, Stops, Supervisor};

pub use policy_core::robot::PERIOD_MS;
/// Distance to the goal below which the robot stops, m: the training success radius.
const GOAL_TOLERANCE_M: f32 = robot::GOAL_TOLERANCE as f32;
/// Beams the policy reads: the robot's laser, whose SCIP steps the driver decodes.
const BEAMS: usize = robot::laser::BEAMS;
const _: () = assert!(scip::BEAMS == BEAMS, "the SCIP driver's beams are the robot's laser's");

/// Where the controller stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum State {
    /// No goal: standing still.
    Idle,
    /// Driving to the goal.
    Driving,
    /// Within the tolerance of the goal: standing still.
    GoalReached,
    /// The supervisor holds a stop.
    SafetyStop,
}

impl State {
    /// The state's name in reports and recordings.
    pub fn name(self) -> &'static str {
        match self {
            State::Idle => "idle",
            State::Driving => "driving",
            State::GoalReached => "goal_reached",
            State::SafetyStop => "safety_stop",
        }
    }

    /// The state of a CAN status frame's code; `None` for a code no state has.
    pub fn from_code(code: u8) -> Option<State> {
        [State::Idle, State::Driving, State::GoalReached, State::SafetyStop]
            .into_iter()
            .find(|s| s.code() == code)
    }

    /// Code of the state in the CAN status frame.
    pub fn code(self) -> u8 {
        match self {
            State::Idle => 0,
            State::Driving => 1,
            State::GoalReached => 2,
            State::SafetyStop => 3,
        }
    }
}

/// What one control cycle decided.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cycle {
    /// The state after the cycle.
    pub state: State,
    /// The policy's action, if it ran.
    pub action: Option<Action>,
    /// Whether the detour drove instead of the policy.
    pub detouring: bool,
    /// Whether the deadlock escape added noise to it.
    pub escaping: bool,
    /// Whether the rear limit stopped a reversing command.
    pub reverse_limited: bool,
    /// What the safety field made of it, when the field is on and the policy ran.
    pub safety: Option<Limited>,
    /// The command that will be sent (a stop unless driving).
    pub command: BaseControl,
    /// The same as (v, omega), m/s and rad/s, after every layer ([`Action::STOP`] unless
    /// driving).
    pub sent: Action,
    /// The supervisor's verdict.
    pub stops: Stops,
    /// Distance to the goal, m (odometry).
    pub distance_to_goal: Option<f32>,
}

/// Counters for tests, the SIL report and the CAN heartbeat.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Control cycles run.
    pub cycles: u32,
    /// Cycles that ended in a safety stop.
    pub safety_stops: u32,
    /// Valid feedback packets.
    pub feedback_packets: u32,
    /// Base bytes the packet finder dropped (garbage, bad checksums).
    pub dropped_base_bytes: u32,
    /// Complete, checked scans.
    pub scans: u32,
    /// Scans rejected by the decoder (checksums, framing, status).
    pub rejected_scans: u32,
    /// Policy steps that failed (e.g. a non-finite output): answered with a stop.
    pub policy_errors: u32,
    /// Cycles in which the safety field slowed the policy's command.
    pub safety_interventions: u32,
    /// Cycles in which the deadlock escape added noise to the policy's command.
    pub escapes: u32,
    /// Cycles in which the detour drove instead of the policy.
    pub detours: u32,
    /// Cycles in which the rear limit stopped a reversing command.
    pub reverse_limits: u32,
}

/// The command that starts the laser: `MD` over steps 0..1079, every scan, until `QT`.
pub fn laser_start(out: &mut [u8]) -> Result<usize, scip::CommandError> {
    laser_start_every(0, out)
}

/// Scans a 40 Hz laser skips between two it sends for one per control period (200 ms = 8
/// scans of 25 ms): what a serial line's bandwidth allows (docs/scip2.md §5.1, interval).
pub const FIVE_HZ_INTERVAL: u8 = 7;

/// The command that starts the laser sending one scan in `interval + 1` (0..=9), until `QT`.
pub fn laser_start_every(interval: u8, out: &mut [u8]) -> Result<usize, scip::CommandError> {
    scip::Command::Continuous {
        encoding: scip::Encoding::ThreeChar,
        range: ScanRange::BEAMS,
        repeat: Repeat { interval, scans: 0 },
    }
    .encode(out)
}

/// The navigation controller. `WIDTH` is the policy workspace capacity.
#[derive(Clone, Debug)]
pub struct Controller<'p, const WIDTH: usize = DEFAULT_WIDTH> {
    policy: Policy<'p>,
    workspace: Workspace<WIDTH>,
    layers: Layers,
    supervisor: Supervisor,
    odometry: Odometry,
    finder: PacketFinder,
    laser: Decoder,
    scan: [f32; BEAMS],
    goal: Option<[f32; 2]>,
    /// The command of the last cycle, before the supervisor's veto.
    command: BaseControl,
    /// The (v, omega) the last cycle sent after every layer ([`Action::STOP`] unless it
    /// drove): the previous command a policy that reads it is given.
    sent: Action,
    state: State,
    next_cycle_ms: Option<u64>,
    counters: Counters,
}

impl<'p, const WIDTH: usize> Controller<'p, WIDTH> {
    /// A controller at rest, with no goal, with the Kobuki's deadlock escape
    /// ([`EscapeConfig::KOBUKI`]) and safety field ([`SafetyConfig::KOBUKI`]).
    pub fn new(policy: Policy<'p>) -> Self {
        Controller {
            policy,
            workspace: Workspace::new(),
            layers: Layers::kobuki(),
            supervisor: Supervisor::default(),
            odometry: Odometry::new(),
            // Re-scanning the dropped bytes recovers packets that a corrupted length byte
            // would otherwise swallow, and the tiling check rejects the 1 in 256 false headers
            // whose XOR passes by chance (see `kobuki::finder`).
            finder: PacketFinder::new(Resync::Rescan).with_tiling_check(),
            laser: Decoder::new(),
            scan: [f32::NAN; BEAMS],
            goal: None,
            command: BaseControl::STOP,
            sent: Action::STOP,
            state: State::Idle,
            next_cycle_ms: None,
            counters: Counters::default(),
        }
    }

    /// Sets the safety field's parameters, or turns it off (`None`).
    pub fn set_safety_field(&mut self, field: Option<SafetyConfig>) {
        self.layers.set_safety_field(field);
    }

    /// Sets the deadlock escape's parameters, or turns it off (`None`); parameters that
    /// cannot be used are refused and the escape stays as it was.
    pub fn set_escape(&mut self, escape: Option<EscapeConfig>) -> Result<(), EscapeConfigError> {
        self.layers.set_escape(escape)
    }

    /// Replaces every layer by those of `config`; a configuration that cannot be used is
    /// refused and the layers stay as they were.
    pub fn set_layers(&mut self, config: LayerConfig) -> Result<(), LayersError> {
        self.layers = Layers::with(config)?;
        Ok(())
    }

    /// Sets (or clears) the goal, in the odometry frame, metres. A new goal starts the
    /// deadlock escape's history and noise over.
    pub fn set_goal(&mut self, goal: Option<[f32; 2]>) {
        self.goal = goal.filter(|g| g.iter().all(|v| v.is_finite()));
        self.layers.reset();
    }

    /// The odometry pose.
    pub fn pose(&self) -> Pose2D {
        self.odometry.pose()
    }

    /// The counters.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// The state after the last cycle.
    pub fn state(&self) -> State {
        self.state
    }

    /// The last complete scan, in beam order (NaN before the first).
    pub fn scan(&self) -> &[f32] {
        &self.scan
    }

    /// Bytes from the laser, received at `now_ms`.
    pub fn on_laser_bytes(&mut self, mut bytes: &[u8], now_ms: u64) {
        while !bytes.is_empty() {
            let (used, event) = self.laser.push(bytes);
            match event {
                Some(Ok(ScipEvent::Scan(scan))) => match scan.beams() {
                    Some(beams) => {
                        self.scan.copy_from_slice(beams);
                        self.counters.scans = self.counters.scans.saturating_add(1);
                        self.supervisor.on_scan(now_ms);
                    }
                    None => self.counters.rejected_scans = self.counters.rejected_scans.saturating_add(1),
                },
                Some(Ok(ScipEvent::Reply(_))) | None => {}
                Some(Err(_)) => self.counters.rejected_scans = self.counters.rejected_scans.saturating_add(1),
            }
            bytes = bytes.get(used.max(1)..).unwrap_or(&[]);
        }
    }

    /// A whole scan already decoded elsewhere (a ROS `LaserScan` mapped onto the UTM-30LX's
    /// beams, say), received at `now_ms`: it replaces the last one and refreshes the
    /// supervisor's scan clock, as a scan decoded from the laser's bytes does.
    pub fn on_scan(&mut self, beams: &[f32; BEAMS], now_ms: u64) {
        self.scan.copy_from_slice(beams);
        self.counters.scans = self.counters.scans.saturating_add(1);
        self.supervisor.on_scan(now_ms);
    }

    /// An odometry pose from elsewhere (a ROS `Odometry`), received at `now_ms`: it replaces
    /// the pose and refreshes the supervisor's feedback clock, as a feedback packet does, with
    /// no hazard sensor. A pose that is not finite is refused (`false`) and changes nothing.
    pub fn on_odometry(&mut self, pose: Pose2D, now_ms: u64) -> bool {
        if !(pose.x.is_finite() && pose.y.is_finite() && pose.heading.is_finite()) {
            return false;
        }
        self.odometry.set_pose(pose);
        self.counters.feedback_packets = self.counters.feedback_packets.saturating_add(1);
        self.supervisor.on_feedback(now_ms, Hazards::default());
        true
    }

    /// The command to send now: the last cycle's, unless a stop holds.
    fn safe_command(&self, now_ms: u64) -> BaseControl {
        if self.state == State::Driving && !self.supervisor.check(now_ms).any() {
            self.command
        } else {
            BaseControl::STOP
        }
    }

    /// Bytes from the base, received at `now_ms`. Writes the answer (one base control packet
    /// per valid feedback packet, at most as many as fit) into `out`; returns its length.
    pub fn on_kobuki_bytes(&mut self, bytes: &[u8], now_ms: u64, out: &mut [u8]) -> usize {
        let mut feedback_packets = 0usize;
        let (odometry, supervisor, counters) = (&mut self.odometry, &mut self.supervisor, &mut self.counters);
        self.finder.feed(bytes, |event| match event {
            KobukiEvent::Packet(packet) => {
                for feedback in packet.feedback().flatten() {
                    if let Feedback::BasicSensorData(data) = feedback {
                        odometry.update_from(&data);
                        supervisor.on_feedback(
                            now_ms,
                            Hazards {
                                bumper: data.bumper != 0,
                                wheel_drop: data.wheel_drop != 0,
                                cliff: data.cliff != 0,
                            },
                        );
                        counters.feedback_packets = counters.feedback_packets.saturating_add(1);
                        feedback_packets += 1;
                    }
                }
            }
            KobukiEvent::Dropped(dropped) => {
                counters.dropped_base_bytes =
                    counters.dropped_base_bytes.saturating_add(dropped.count as u32);
            }
        });
        let command = Command::BaseControl(self.safe_command(now_ms));
        let mut written = 0;
        for _ in 0..feedback_packets {
            match out.get_mut(written..).map(|rest| command.encode(rest)) {
                Some(Ok(n)) => written += n,
                _ => break,
            }
        }
        written
    }

    /// Runs a control cycle if one is due at `now_ms` (every [`PERIOD_MS`] from the first
    /// call); the command is sent with the next feedback packets.
    pub fn tick(&mut self, now_ms: u64) -> Option<Cycle> {
        let due = self.next_cycle_ms.unwrap_or(now_ms);
        if now_ms < due {
            return None;
        }
        self.next_cycle_ms = Some(due.saturating_add(PERIOD_MS).max(now_ms.saturating_add(1)));
        self.counters.cycles = self.counters.cycles.saturating_add(1);
        let stops = self.supervisor.check(now_ms);
        let pose = self.odometry.pose();
        let relative = self.goal.map(|[gx, gy]| {
            let (dx, dy) = (gx - pose.x, gy - pose.y);
            let (s, c) = (libm::sinf(pose.heading), libm::cosf(pose.heading));
            Target { x: c * dx + s * dy, y: -s * dx + c * dy }
        });
        let distance = relative.map(|t| libm::hypotf(t.x, t.y));
        let mut action = None;
        let mut safety = None;
        let (mut escaping, mut detouring, mut reverse_limited) = (false, false, false);
        self.command = BaseControl::STOP;
        let previous = core::mem::replace(&mut self.sent, Action::STOP);
        self.state = match (relative, distance) {
            (None, _) => State::Idle,
            (_, Some(d)) if d < GOAL_TOLERANCE_M => State::GoalReached,
            _ if stops.any() => State::SafetyStop,
            (Some(target), _) => match self.policy.step(&self.scan, target, previous, &mut self.workspace) {
                Ok((a, _report)) => {
                    let layered = self.layers.apply(&self.scan, [target.x, target.y], a.v, a.omega);
                    if layered.escaping {
                        self.counters.escapes = self.counters.escapes.saturating_add(1);
                    }
                    if layered.detouring {
                        self.counters.detours = self.counters.detours.saturating_add(1);
                    }
                    if layered.reverse_limited {
                        self.counters.reverse_limits = self.counters.reverse_limits.saturating_add(1);
                    }
                    if layered.limited() {
                        self.counters.safety_interventions =
                            self.counters.safety_interventions.saturating_add(1);
                    }
                    (escaping, detouring, reverse_limited, safety) =
                        (layered.escaping, layered.detouring, layered.reverse_limited, layered.safety);
                    self.command = kobuki::velocity_commands(f64::from(layered.v), f64::from(layered.omega));
                    self.sent = Action { v: layered.v, omega: layered.omega };
                    action = Some(a);
                    State::Driving
                }
                Err(_) => {
                    self.counters.policy_errors = self.counters.policy_errors.saturating_add(1);
                    State::SafetyStop
                }
            },
        };
        if self.state == State::SafetyStop {
            self.counters.safety_stops = self.counters.safety_stops.saturating_add(1);
        }
        Some(Cycle {
            state: self.state,
            action,
            detouring,
            escaping,
            reverse_limited,
            safety,
            command: self.safe_command(now_ms),
            sent: self.sent,
            stops,
            distance_to_goal: distance,
        })
    }
}
