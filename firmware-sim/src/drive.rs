//! A real TurtleBot2 from a laptop: the firmware's [`Controller`] run on Linux against the
//! Kobuki's serial port and the Hokuyo's, in real time, exactly as the board runs it (same
//! packet finder, SCIP decoder, supervisor and safety field).
//!
//! The loop polls both lines every [`POLL`], passes what arrived to the controller with the
//! milliseconds since the start, writes its answers to the base, and runs a control cycle
//! every 200 ms. It ends when the goal is reached, at the time limit, on a stop request
//! (Ctrl-C), or when a device has been silent for too long; every ending sends the base a
//! zero command and the laser `QT`, so the robot is never left driving.

use crate::serial::Serial;
use controller::layers::{LayerConfig, LayersError};
use controller::{Controller, Counters, Cycle, State, laser_start};
use kobuki_protocol::{BaseControl, Command, Pose2D};
use policy_core::Policy;
use std::fmt;
use std::io;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How often the lines are read: a quarter of the Kobuki's 20 ms feedback period, so that
/// every feedback packet is answered within 5 ms, as on the board.
const POLL: Duration = Duration::from_millis(5);
/// SCIP 2.0 "QT": stop the measurement and turn the laser off (docs/scip2.md).
const LASER_STOP: &[u8] = b"QT\n";

/// How a drive is run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveOptions {
    /// The goal in the start pose's frame (x ahead, y to the left), metres.
    pub goal: [f32; 2],
    /// The longest drive.
    pub time_limit: Duration,
    /// A device silent for this long ends the drive with an error.
    pub silence_limit: Duration,
    /// The controller's layers.
    pub layers: LayerConfig,
}

impl DriveOptions {
    /// The evaluation's 5-minute limit, 2 s of silence at most, every layer of the controller
    /// with the Kobuki's parameters.
    pub fn to(goal: [f32; 2]) -> Self {
        DriveOptions {
            goal,
            time_limit: Duration::from_secs(300),
            silence_limit: Duration::from_secs(2),
            layers: LayerConfig::KOBUKI,
        }
    }
}

/// Why a drive ended normally.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum DriveEnd {
    /// Within the tolerance of the goal (by odometry).
    GoalReached,
    /// A stop was requested (Ctrl-C).
    Interrupted,
    /// The time limit passed.
    TimeLimit,
}

/// A drive that could not go on. The base was sent a stop before this was returned.
#[derive(Debug)]
#[non_exhaustive]
pub enum DriveError {
    /// Reading or writing a line failed.
    Io {
        /// The device.
        path: PathBuf,
        /// Why.
        source: io::Error,
    },
    /// A device sent nothing usable for too long: the base no feedback packet, or the laser
    /// no complete scan.
    Silent {
        /// "Kobuki" or "laser".
        device: &'static str,
        /// Its port.
        path: PathBuf,
        /// How long it had been silent.
        silent_for: Duration,
        /// Bytes received from it in all.
        bytes_received: usize,
    },
    /// The layers' parameters cannot be used.
    Layers(LayersError),
}

impl fmt::Display for DriveError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DriveError::Io { path, source } => write!(f, "{}: {source}", path.display()),
            DriveError::Silent { device, path, silent_for, bytes_received } => write!(
                f,
                "no valid {} from the {device} on {} for {:.1} s ({bytes_received} bytes received in all): \
                 is it powered, and is this its port?",
                if *device == "laser" { "scan" } else { "feedback" },
                path.display(),
                silent_for.as_secs_f64()
            ),
            DriveError::Layers(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for DriveError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            DriveError::Io { source, .. } => Some(source),
            DriveError::Silent { .. } => None,
            DriveError::Layers(e) => Some(e),
        }
    }
}

/// What a control cycle shows the user.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Status<'a> {
    /// Seconds since the start.
    pub elapsed_s: f64,
    /// The scan the cycle read.
    pub scan: &'a [f32],
    /// The cycle.
    pub cycle: Cycle,
    /// The odometry pose.
    pub pose: Pose2D,
    /// The counters so far.
    pub counters: Counters,
}

/// How a drive went.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveSummary {
    /// Why it ended.
    pub end: DriveEnd,
    /// Seconds driven.
    pub seconds: f64,
    /// The odometry pose at the end (start pose frame).
    pub pose: Pose2D,
    /// Distance to the goal at the end, by odometry, m.
    pub distance_to_goal: f32,
    /// The controller's counters.
    pub counters: Counters,
    /// Bytes received from the base and from the laser, and sent to the base.
    pub bytes: [usize; 3],
}

fn io_error(serial: &Serial) -> impl FnOnce(io::Error) -> DriveError + '_ {
    move |source| DriveError::Io { path: serial.path().to_owned(), source }
}

/// The stop written to the base when the drive ends, for whatever reason.
fn stop_devices(kobuki: &mut Serial, laser: &mut Serial) -> Result<(), DriveError> {
    let mut packet = [0u8; 16];
    let n = Command::BaseControl(BaseControl::STOP)
        .encode(&mut packet)
        .map_err(|e| io_error(kobuki)(io::Error::other(e.to_string())))?;
    let base = kobuki.write_all(&packet[..n]).map_err(io_error(kobuki));
    let laser = laser.write_all(LASER_STOP).map_err(io_error(laser));
    base.and(laser)
}

/// Drives to `options.goal` until it is reached, the time limit passes or `stop` is set;
/// calls `status` after every control cycle. The base is sent a stop however it ends.
pub fn drive(
    kobuki: &mut Serial,
    laser: &mut Serial,
    policy: Policy<'_>,
    options: DriveOptions,
    stop: &AtomicBool,
    status: impl FnMut(&Status<'_>),
) -> Result<DriveSummary, DriveError> {
    let result = run(kobuki, laser, policy, options, stop, status);
    let stopped = stop_devices(kobuki, laser);
    let summary = result?;
    stopped.map(|()| summary)
}

fn run(
    kobuki: &mut Serial,
    laser: &mut Serial,
    policy: Policy<'_>,
    options: DriveOptions,
    stop: &AtomicBool,
    mut status: impl FnMut(&Status<'_>),
) -> Result<DriveSummary, DriveError> {
    let mut controller: Controller<'_> = Controller::new(policy);
    controller.set_layers(options.layers).map_err(DriveError::Layers)?;
    controller.set_goal(Some(options.goal));
    // QT first: a laser left streaming by an earlier run would refuse a second MD.
    let mut command = [0u8; 32];
    let n = laser_start(&mut command).map_err(|e| io_error(laser)(io::Error::other(e.to_string())))?;
    laser.write_all(LASER_STOP).map_err(io_error(laser))?;
    laser.write_all(&command[..n]).map_err(io_error(laser))?;

    let started = Instant::now();
    let (mut last_feedback, mut last_scan) = (Duration::ZERO, Duration::ZERO);
    let mut bytes = [0usize; 3];
    let mut buffer = Vec::with_capacity(8192);
    let mut reply = [0u8; 512];
    loop {
        let elapsed = started.elapsed();
        let now_ms = elapsed.as_millis() as u64;
        let before = controller.counters();

        buffer.clear();
        bytes[1] += laser.read_available(&mut buffer).map_err(io_error(laser))?;
        controller.on_laser_bytes(&buffer, now_ms);
        buffer.clear();
        bytes[0] += kobuki.read_available(&mut buffer).map_err(io_error(kobuki))?;
        let n = controller.on_kobuki_bytes(&buffer, now_ms, &mut reply);
        kobuki.write_all(&reply[..n]).map_err(io_error(kobuki))?;
        bytes[2] += n;

        let after = controller.counters();
        if after.feedback_packets > before.feedback_packets {
            last_feedback = elapsed;
        }
        if after.scans > before.scans {
            last_scan = elapsed;
        }
        for (device, serial, last, received) in
            [("Kobuki", &*kobuki, last_feedback, bytes[0]), ("laser", &*laser, last_scan, bytes[1])]
        {
            let silent_for = elapsed.saturating_sub(last);
            if silent_for > options.silence_limit {
                return Err(DriveError::Silent {
                    device,
                    path: serial.path().to_owned(),
                    silent_for,
                    bytes_received: received,
                });
            }
        }

        let end = if let Some(cycle) = controller.tick(now_ms) {
            let pose = controller.pose();
            let scan = controller.scan();
            status(&Status { elapsed_s: elapsed.as_secs_f64(), scan, cycle, pose, counters: after });
            (cycle.state == State::GoalReached).then_some(DriveEnd::GoalReached)
        } else {
            None
        };
        let end = end
            .or(stop.load(Ordering::Relaxed).then_some(DriveEnd::Interrupted))
            .or((elapsed > options.time_limit).then_some(DriveEnd::TimeLimit));
        if let Some(end) = end {
            let pose = controller.pose();
            let distance_to_goal = (options.goal[0] - pose.x).hypot(options.goal[1] - pose.y);
            return Ok(DriveSummary {
                end,
                seconds: elapsed.as_secs_f64(),
                pose,
                distance_to_goal,
                counters: controller.counters(),
                bytes,
            });
        }
        std::thread::sleep(POLL);
    }
}
