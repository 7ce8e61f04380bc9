//! Closed-loop SIL episodes: the `policy-core` controller drives the virtual Kobuki through
//! byte links, sees the world through the virtual Hokuyo, and is judged on the evaluation
//! rules (success within 0.1 m of the target, a crash ends the episode, 5 minutes at most).

use super::hokuyo::VirtualHokuyo;
use super::kobuki::VirtualKobuki;
use super::link::{Faults, Link, LinkStats};
use super::pty::PtyPair;
use controller::layers::LayerConfig;
use controller::{Controller, Cycle, PERIOD_MS, State, laser_start};
use kobuki_protocol::{Event, PacketFinder, Resync, SubPayloads};
use navsim::evaluation::{Episode, LayerCounts};
use navsim::maps::episodes::EpisodeTrace;
use navsim::pairs::Pair;
use navsim::rollout::{Recording, Sent};
use navsim::sim::env::{EVALUATION_TIMEOUT, GOAL_TOLERANCE, Outcome};
use navsim::sim::world::World;
use policy_core::Policy;
use std::io;
use std::time::Instant;

/// Simulation time step, ms: a common divisor of the 20 ms feedback, 25 ms scan and 200 ms
/// control periods.
const TICK_MS: u64 = 5;
/// ID of the base control sub-payload (docs/kobuki-protocol.md §2).
const BASE_CONTROL_ID: u8 = 0x01;

/// What carries the bytes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LinkKind {
    /// In-memory queues.
    #[default]
    Memory,
    /// A real pseudo-terminal pair per device, configured as a 115200 8N1 serial line.
    Pty,
}

/// How an episode is run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SilConfig {
    /// Fault model of every link.
    pub faults: Faults,
    /// Seed of the fault randomness.
    pub seed: u64,
    /// Memory or pseudo-terminal links (the faults apply on top of either).
    pub link: LinkKind,
    /// The controller's layers (all on by default, as in the firmware).
    pub layers: LayerConfig,
}

impl Default for SilConfig {
    fn default() -> Self {
        SilConfig {
            faults: Faults::default(),
            seed: 0,
            link: LinkKind::default(),
            layers: LayerConfig::KOBUKI,
        }
    }
}

/// One finished episode.
#[derive(Clone, Debug, PartialEq)]
pub struct SilEpisode {
    /// How it ended.
    pub outcome: Outcome,
    /// Control cycles run.
    pub cycles: u32,
    /// Compute time of every control cycle, microseconds.
    pub cycle_times_us: Vec<f64>,
    /// Cycles that ended in a safety stop.
    pub safety_stops: u32,
    /// Cycles in which each layer acted.
    pub layers: LayerCounts,
    /// Base bytes the controller's packet finder dropped.
    pub dropped_base_bytes: u32,
    /// Scans the controller's decoder rejected.
    pub rejected_scans: u32,
    /// Robot centre at the start, every control cycle and at the end, map frame.
    pub path: Vec<[f64; 2]>,
    /// What the four links did.
    pub links: LinkStats,
    /// Whether the robot moved while a safety stop held (must never happen).
    pub moved_while_stopped: bool,
}

impl SilEpisode {
    /// The episode as every evaluator describes it (no expert measure).
    pub fn evaluated(&self, pair: Pair) -> Episode {
        let trace = EpisodeTrace::ended(pair.start, pair.target, self.path.clone(), self.outcome);
        Episode::from_trace(trace, self.cycles as usize, self.layers)
    }
}

/// The virtual base's side: the base control commands in the bytes it received.
pub(crate) fn base_commands(finder: &mut PacketFinder, bytes: &[u8], mut on_command: impl FnMut(i16, i16)) {
    finder.feed(bytes, |event| {
        if let Event::Packet(packet) = event {
            for sub in SubPayloads::new(packet.payload()).flatten() {
                if let (BASE_CONTROL_ID, [s0, s1, r0, r1]) = (sub.id, sub.data) {
                    on_command(i16::from_le_bytes([*s0, *s1]), i16::from_le_bytes([*r0, *r1]));
                }
            }
        }
    });
}

/// What a control cycle sent, and which layer acted, as a recording takes it.
pub fn sent_of(cycle: &Cycle) -> Sent {
    Sent {
        v: cycle.sent.v,
        omega: cycle.sent.omega,
        limited: cycle.safety.is_some_and(|s| s.intervened),
        escaped: cycle.escaping,
        detoured: cycle.detouring,
        reverse_limited: cycle.reverse_limited,
    }
}

/// The pair's target in the odometry frame, whose origin is the start pose: the goal a
/// controller that has just started there is given.
pub fn goal_in_start_frame(pair: &Pair) -> [f32; 2] {
    let [sx, sy, st] = pair.start;
    let (dx, dy) = (pair.target[0] - sx, pair.target[1] - sy);
    [(st.cos() * dx + st.sin() * dy) as f32, (-st.sin() * dx + st.cos() * dy) as f32]
}

fn add(a: LinkStats, b: LinkStats) -> LinkStats {
    LinkStats { sent: a.sent + b.sent, corrupted: a.corrupted + b.corrupted, dropped: a.dropped + b.dropped }
}

/// Passes bytes through a pty, device to firmware (`up`) or back, when one is in use.
fn through(pty: &mut Option<PtyPair>, up: bool, buffer: &mut Vec<u8>) -> io::Result<()> {
    let Some(pty) = pty else { return Ok(()) };
    if up {
        pty.device_send(buffer)?;
        buffer.clear();
        pty.firmware_receive(buffer)
    } else {
        pty.firmware_send(buffer)?;
        buffer.clear();
        pty.device_receive(buffer)
    }
}

/// Runs one episode from `pair` on `world`. Fails only when a pseudo-terminal fails or
/// `config.escape` cannot be used.
pub fn run_episode(
    policy: &Policy<'_>,
    world: &World,
    pair: Pair,
    config: SilConfig,
) -> io::Result<SilEpisode> {
    run_recorded_episode(policy, world, pair, config, None)
}

/// [`run_episode`], every control cycle into `recording` when given: the scan the controller
/// decoded, the base's true pose, the policy's command and what the controller sent.
pub fn run_recorded_episode(
    policy: &Policy<'_>,
    world: &World,
    pair: Pair,
    config: SilConfig,
    mut recording: Option<&mut Recording>,
) -> io::Result<SilEpisode> {
    if let Some(recording) = recording.as_deref_mut() {
        recording.begin(world, pair);
    }
    let caster = world.caster();
    let mut controller: Controller<'_> = Controller::new(policy.clone());
    controller.set_layers(config.layers).map_err(|e| io::Error::new(io::ErrorKind::InvalidInput, e))?;
    let mut base = VirtualKobuki::new(pair.start);
    let mut laser = VirtualHokuyo::default();
    let link = |k: u64| Link::new(config.faults, config.seed.wrapping_mul(4).wrapping_add(k));
    let (mut base_up, mut base_down, mut laser_up, mut laser_down) = (link(0), link(1), link(2), link(3));
    let mut base_finder = PacketFinder::new(Resync::Rescan);
    let (mut base_pty, mut laser_pty) = match config.link {
        LinkKind::Memory => (None, None),
        LinkKind::Pty => (Some(PtyPair::open()?), Some(PtyPair::open()?)),
    };

    controller.set_goal(Some(goal_in_start_frame(&pair)));
    let [sx, sy, _] = pair.start;
    let mut command = [0u8; 64];
    let n = laser_start(&mut command).unwrap_or(0);
    laser_down.send(&command[..n], 0);

    let mut episode = SilEpisode {
        outcome: Outcome::Timeout,
        cycles: 0,
        cycle_times_us: Vec::new(),
        safety_stops: 0,
        layers: LayerCounts::default(),
        dropped_base_bytes: 0,
        rejected_scans: 0,
        path: vec![[sx, sy]],
        links: LinkStats::default(),
        moved_while_stopped: false,
    };
    let end_ms = EVALUATION_TIMEOUT as u64 * PERIOD_MS;
    let mut buffer = Vec::new();
    let mut reply = [0u8; 512];
    let mut stopped_at: Option<[f64; 3]> = None;
    let mut now = 0;
    while now <= end_ms {
        // The devices.
        base.advance(now, caster);
        base_up.send(&base.output, now);
        base.output.clear();
        buffer.clear();
        laser_down.receive(now, &mut buffer);
        through(&mut laser_pty, false, &mut buffer)?;
        laser.receive(&buffer, now);
        laser.advance(now, caster, base.pose);
        laser_up.send(&laser.output, now);
        laser.output.clear();

        // The firmware.
        buffer.clear();
        laser_up.receive(now, &mut buffer);
        through(&mut laser_pty, true, &mut buffer)?;
        controller.on_laser_bytes(&buffer, now);
        buffer.clear();
        base_up.receive(now, &mut buffer);
        through(&mut base_pty, true, &mut buffer)?;
        let n = controller.on_kobuki_bytes(&buffer, now, &mut reply);
        base_down.send(&reply[..n], now);
        let started = Instant::now();
        if let Some(cycle) = controller.tick(now) {
            episode.cycle_times_us.push(started.elapsed().as_secs_f64() * 1e6);
            episode.path.push([base.pose[0], base.pose[1]]);
            if let Some(recording) = recording.as_deref_mut() {
                let policy = cycle.action.map(|a| (a.v, a.omega));
                let (scan, sent, state) = (controller.scan(), sent_of(&cycle), cycle.state.name());
                recording.period(scan, base.pose, pair.target, policy, sent, state);
            }
            // Safety: once a stop holds for a whole cycle, the base must not have moved
            // beyond what commands already in flight allow (one period).
            if cycle.state == State::SafetyStop {
                if let Some(p) = stopped_at {
                    let moved = (base.pose[0] - p[0]).hypot(base.pose[1] - p[1]);
                    episode.moved_while_stopped |= moved > 0.7 * (PERIOD_MS as f64 / 1000.0) + 1e-9;
                }
                stopped_at = Some(base.pose);
            } else {
                stopped_at = None;
            }
        }

        // The base takes the commands that reached it.
        buffer.clear();
        base_down.receive(now, &mut buffer);
        through(&mut base_pty, false, &mut buffer)?;
        base_commands(&mut base_finder, &buffer, |speed, radius| base.command = (speed, radius));

        if (base.pose[0] - pair.target[0]).hypot(base.pose[1] - pair.target[1]) < GOAL_TOLERANCE {
            episode.outcome = Outcome::Success;
            break;
        }
        if base.crashed {
            episode.outcome = Outcome::Crash;
            break;
        }
        now += TICK_MS;
    }
    if let Some(recording) = recording {
        recording.end(controller.scan(), base.pose, pair.target, episode.outcome);
    }
    episode.path.push([base.pose[0], base.pose[1]]);
    let counters = controller.counters();
    episode.cycles = counters.cycles;
    episode.safety_stops = counters.safety_stops;
    episode.layers = LayerCounts::from(&counters);
    episode.dropped_base_bytes = counters.dropped_base_bytes;
    episode.rejected_scans = counters.rejected_scans;
    episode.links = [base_up.stats, base_down.stats, laser_up.stats, laser_down.stats]
        .into_iter()
        .fold(LinkStats::default(), add);
    Ok(episode)
}
