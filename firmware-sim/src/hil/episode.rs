//! One hardware-in-the-loop episode: the board image in `qemu-system-arm -M netduinoplus2`,
//! its USART1 and USART2 on the virtual Kobuki's and Hokuyo's pseudo-terminals, its USART3 on
//! a third one that this harness reads (the heartbeat, the clock) and writes (the goal, once
//! the image has booted).
//!
//! Time: the image runs on QEMU's virtual clock, which `-icount shift=0` advances one
//! nanosecond per instruction and, while the core sleeps, at the host's pace. QEMU hands a
//! USART one byte per main-loop round, tens of microseconds of host time that the virtual
//! clock does not see; at the 17 kB/s of a 5 Hz laser the image's clock falls behind the wall
//! clock by half or more. So the devices run on the image's clock instead: its uptime, which
//! it reports every 20 ms (`controller::can::Clock`), is the virtual robot's time
//! ([`Pace::External`]), and the episode's time limit is counted on it too. From the image's
//! side the world then moves in real time; the host just takes longer.
//!
//! The robot is judged as in the evaluation: success within the goal tolerance of the target,
//! a stall is a crash, a time limit.

use super::telemetry::Telemetry;
use crate::cortex_m::{CortexMError, err};
use crate::sil::pty::PtyPair;
use crate::sil::realtime::{Devices, LiveScan, OutputFaults, Pace, RobotLog, RobotOptions, VirtualRobot};
use crate::sil::run::goal_in_start_frame;
use controller::can::slcan;
use controller::can::{BasicFrame, Goal, LayerActions, Message, encode};
use navsim::evaluation::Episode;
use navsim::maps::episodes::EpisodeTrace;
use navsim::pairs::Pair;
use navsim::sim::env::{GOAL_TOLERANCE, Outcome};
use navsim::sim::world::World;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// How often the harness looks at the robot and the host port.
const POLL: Duration = Duration::from_millis(10);
/// Longest wait for the image's boot frame.
const BOOT_TIMEOUT: Duration = Duration::from_secs(20);
/// Longest wall time without the image's clock moving: it has hung (or faulted).
const STALL_TIMEOUT: Duration = Duration::from_secs(10);

/// What an episode needs.
#[derive(Clone, Debug)]
pub struct EpisodeSetup {
    /// qemu-system-arm.
    pub qemu: PathBuf,
    /// The board image (ELF).
    pub image: PathBuf,
    /// The devices that answer.
    pub devices: Devices,
    /// Faults on the devices' output.
    pub faults: OutputFaults,
    /// Give up after this long from the goal, on the image's clock.
    pub time_limit: Duration,
    /// Keep every scan of the episode, with what the base was told ([`HilEpisode::samples`]).
    pub record: bool,
}

/// One scan of a recorded episode, with what the robot was doing when the harness saw it.
#[derive(Clone, Debug)]
pub struct HilSample {
    /// Since the goal was sent, on the image's clock, ms.
    pub elapsed_ms: u64,
    /// The scan as the laser cast it, and the pose it was cast from.
    pub scan: LiveScan,
    /// The base control in force (speed mm/s, radius mm).
    pub command: (i16, i16),
    /// The image's last heartbeat: the controller's state and the layers that acted.
    pub state: &'static str,
    /// Its layer actions.
    pub layers: LayerActions,
}

/// One finished episode.
#[derive(Debug)]
pub struct HilEpisode {
    /// How it ended.
    pub outcome: Outcome,
    /// What the image reported.
    pub telemetry: Telemetry,
    /// What the virtual robot went through.
    pub robot: RobotLog,
    /// Time from the goal to the end on the image's clock, s.
    pub seconds: f64,
    /// Wall time of the episode, s.
    pub wall_seconds: f64,
    /// Whether the image's clock stopped moving (a hang or a fault), ending the episode.
    pub image_stalled: bool,
    /// Bytes sent to the image's host port.
    pub host_bytes_sent: usize,
    /// Whether QEMU was still running at the end (it must be: the image never exits).
    pub image_alive: bool,
    /// Every scan after the goal, when [`EpisodeSetup::record`] asks for them.
    pub samples: Vec<HilSample>,
    /// The robot's centre, map frame: at the start, at every heartbeat after the goal, at the
    /// end.
    pub path: Vec<[f64; 2]>,
    /// Heartbeats (control cycles) after the goal.
    pub cycles: usize,
}

impl HilEpisode {
    /// The episode as every evaluator describes it (no expert measure), timed on the image's
    /// clock.
    pub fn evaluated(&self, pair: Pair) -> Episode {
        let trace = EpisodeTrace::ended(pair.start, pair.target, self.path.clone(), self.outcome);
        let layers = self.telemetry.layers;
        Episode { seconds: self.seconds, ..Episode::from_trace(trace, self.cycles, layers) }
    }
}

/// Kills QEMU when dropped, whatever ends the episode.
struct Qemu(Child);

impl Drop for Qemu {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn start_qemu(setup: &EpisodeSetup, serials: [&str; 3]) -> Result<Qemu, CortexMError> {
    let mut command = Command::new(&setup.qemu);
    command.args(["-M", "netduinoplus2", "-nographic", "-monitor", "none", "-icount", "shift=0", "-kernel"]);
    command.arg(&setup.image);
    // netduinoplus2 connects the n-th -serial to the n-th USART: USART1, USART2, USART3.
    for path in serials {
        command.arg("-serial").arg(path);
    }
    let child = command
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| err(format!("cannot start {}: {e}", setup.qemu.display())))?;
    Ok(Qemu(child))
}

fn exited(qemu: &mut Qemu) -> Result<Option<String>, CortexMError> {
    match qemu.0.try_wait().map_err(|e| err(e.to_string()))? {
        Some(status) => {
            let mut stderr = String::new();
            if let Some(mut pipe) = qemu.0.stderr.take() {
                let _ = pipe.read_to_string(&mut stderr);
            }
            Ok(Some(format!("qemu exited ({status}): {}", stderr.trim())))
        }
        None => Ok(None),
    }
}

fn goal_line(pair: &Pair) -> Vec<u8> {
    let [x, y] = goal_in_start_frame(pair);
    let goal = Goal { x_mm: (x * 1000.0).round() as i32, y_mm: (y * 1000.0).round() as i32 };
    let mut line = [0u8; slcan::MAX_LINE + 1];
    let n = encode::<BasicFrame>(&Message::Goal(goal))
        .ok()
        .and_then(|frame| slcan::encode(&frame, &mut line).ok())
        .unwrap_or(0);
    line.get(..n).unwrap_or(&[]).to_vec()
}

/// Runs `pair` on `world`.
pub fn run_episode(setup: &EpisodeSetup, world: World, pair: Pair) -> Result<HilEpisode, CortexMError> {
    let io = |e: std::io::Error| err(format!("pseudo-terminal: {e}"));
    let clock = Arc::new(AtomicU64::new(0));
    let options = RobotOptions {
        devices: setup.devices,
        faults: setup.faults,
        pace: Pace::External(Arc::clone(&clock)),
    };
    let robot = VirtualRobot::start_with(world, pair.start, options).map_err(io)?;
    let mut host = PtyPair::open().map_err(io)?;
    let mut qemu = start_qemu(setup, [&robot.kobuki_path, &robot.laser_path, &host.path])?;
    let mut telemetry = Telemetry::default();
    let mut buffer = Vec::new();
    let started = Instant::now();
    let (mut goal_sent_ms, mut host_bytes_sent) = (None::<u64>, 0);
    let (mut last_uptime, mut last_progress) = (None::<u32>, Instant::now());
    let mut image_stalled = false;
    let (mut samples, mut scans_seen) = (Vec::new(), 0);
    let mut path = vec![[pair.start[0], pair.start[1]]];
    let (mut heartbeats_at_goal, mut heartbeats_seen) = (0, 0);
    let outcome = loop {
        std::thread::sleep(POLL);
        if let Some(why) = exited(&mut qemu)? {
            return Err(err(why));
        }
        buffer.clear();
        host.device_read_available(&mut buffer).map_err(io)?;
        telemetry.push(&buffer);
        if telemetry.uptime_ms != last_uptime {
            (last_uptime, last_progress) = (telemetry.uptime_ms, Instant::now());
        }
        let now_ms = u64::from(telemetry.uptime_ms.unwrap_or(0));
        clock.store(now_ms, Ordering::Relaxed);
        let Some(goal_ms) = goal_sent_ms else {
            if !telemetry.boots.is_empty() {
                let line = goal_line(&pair);
                host.device_send(&line).map_err(io)?;
                host_bytes_sent += line.len();
                goal_sent_ms = Some(now_ms);
                (heartbeats_at_goal, heartbeats_seen) = (telemetry.heartbeats, telemetry.heartbeats);
            } else if started.elapsed() > BOOT_TIMEOUT {
                return Err(err(format!("the image sent no boot frame within {BOOT_TIMEOUT:?}")));
            }
            continue;
        };
        let live = robot.live();
        if telemetry.heartbeats != heartbeats_seen {
            heartbeats_seen = telemetry.heartbeats;
            path.push([live.pose[0], live.pose[1]]);
        }
        if setup.record && live.scans != scans_seen {
            scans_seen = live.scans;
            if let Some(scan) = live.scan.clone() {
                samples.push(HilSample {
                    elapsed_ms: now_ms.saturating_sub(goal_ms),
                    scan,
                    command: live.command,
                    state: telemetry.state_name(),
                    layers: telemetry.status.map_or(LayerActions(0), |s| s.layers),
                });
            }
        }
        if (live.pose[0] - pair.target[0]).hypot(live.pose[1] - pair.target[1]) < GOAL_TOLERANCE {
            break Outcome::Success;
        }
        if live.crashed {
            break Outcome::Crash;
        }
        if now_ms.saturating_sub(goal_ms) > setup.time_limit.as_millis() as u64 {
            break Outcome::Timeout;
        }
        if last_progress.elapsed() > STALL_TIMEOUT {
            image_stalled = true;
            break Outcome::Timeout;
        }
    };
    let seconds =
        goal_sent_ms.map_or(0.0, |t| clock.load(Ordering::Relaxed).saturating_sub(t) as f64 / 1000.0);
    // What the image sent up to the end.
    buffer.clear();
    host.device_read_available(&mut buffer).map_err(io)?;
    telemetry.push(&buffer);
    let image_alive = exited(&mut qemu)?.is_none();
    drop(qemu);
    let robot = robot.stop().map_err(io)?;
    path.push([robot.pose[0], robot.pose[1]]);
    let wall_seconds = started.elapsed().as_secs_f64();
    let cycles = telemetry.heartbeats.saturating_sub(heartbeats_at_goal) as usize;
    Ok(HilEpisode {
        outcome,
        telemetry,
        robot,
        seconds,
        wall_seconds,
        host_bytes_sent,
        image_alive,
        image_stalled,
        samples,
        path,
        cycles,
    })
}

/// The image file inside a board build folder.
pub fn image_in(folder: &Path) -> PathBuf {
    folder.join("board-image")
}
