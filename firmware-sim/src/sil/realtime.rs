//! The virtual Kobuki and Hokuyo in real time, on pseudo-terminals: what a driver in another
//! thread or process (`firmware-sim drive`, or the board image in QEMU) opens as its base and
//! laser ports when no robot is at hand. The devices and the world are the SIL's
//! (`sil::kobuki`, `sil::hokuyo`); only the clock differs: the wall clock, read every
//! [`TICK`], or a clock someone else keeps ([`Pace::External`]: the HIL's image's uptime).

use super::hokuyo::{STEPS, VirtualHokuyo, distances_of_steps, step_ranges};
use super::kobuki::VirtualKobuki;
use super::link::{Faults, Link, LinkStats};
use super::pty::PtyPair;
use super::run::base_commands;
use kobuki_protocol::{PacketFinder, Resync};
use navsim::sim::robot::Pose;
use navsim::sim::world::World;
use std::io;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The devices' time step: the SIL's 5 ms, a divisor of the 20 ms feedback and 25 ms scan
/// periods.
const TICK: Duration = Duration::from_millis(5);
/// How often an external clock is read.
const EXTERNAL_POLL: Duration = Duration::from_millis(1);
/// Longest wait for a reader on an external clock to make room.
const BACKLOG_WAIT: Duration = Duration::from_secs(5);

/// What the virtual robot went through.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotLog {
    /// The final pose, map frame.
    pub pose: Pose,
    /// Whether the robot stalled against an obstacle at least once.
    pub crashed: bool,
    /// Every base control command received (speed mm/s, radius mm), in order.
    pub commands: Vec<(i16, i16)>,
    /// Everything the laser received (the driver's SCIP commands).
    pub laser_input: Vec<u8>,
    /// Feedback bytes sent to the driver.
    pub feedback_bytes: usize,
    /// Scan bytes sent to the driver.
    pub scan_bytes: usize,
    /// What the fault links did to the devices' output (base, laser).
    pub faults: [LinkStats; 2],
    /// Output bytes the lines did not take because the driver read too slowly.
    pub overrun_bytes: usize,
}

/// The robot as it is now, for a harness that judges (or records) an episode while it runs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Live {
    /// The pose, map frame.
    pub pose: Pose,
    /// Whether the robot has stalled against an obstacle.
    pub crashed: bool,
    /// Base control commands received so far.
    pub commands: usize,
    /// The base control in force (speed mm/s, radius mm).
    pub command: (i16, i16),
    /// Scans the laser has sent.
    pub scans: usize,
    /// The last of them, before any fault of the line.
    pub scan: Option<LiveScan>,
}

/// A scan as the virtual laser cast it.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveScan {
    /// The 1080 ranges of the policy's beams (steps 0-1079), m; infinite for no return.
    pub ranges: Arc<[f32]>,
    /// The pose it was cast from, map frame.
    pub pose: Pose,
}

/// Which devices answer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Devices {
    /// The base streams feedback and takes commands.
    pub kobuki: bool,
    /// The laser answers commands and streams scans.
    pub laser: bool,
}

impl Default for Devices {
    fn default() -> Self {
        Devices { kobuki: true, laser: true }
    }
}

/// A virtual robot running in its own thread until [`VirtualRobot::stop`].
#[derive(Debug)]
pub struct VirtualRobot {
    /// The base's port: the slave side of a pseudo-terminal, e.g. /dev/pts/3.
    pub kobuki_path: String,
    /// The laser's port.
    pub laser_path: String,
    stop: Arc<AtomicBool>,
    live: Arc<Mutex<Live>>,
    thread: JoinHandle<io::Result<RobotLog>>,
}

/// What the devices' time follows.
#[derive(Clone, Debug, Default)]
pub enum Pace {
    /// The wall clock, from the start.
    #[default]
    Wall,
    /// Milliseconds stored here by someone else (read every millisecond of wall time); the
    /// devices never run ahead of it.
    External(Arc<AtomicU64>),
}

/// How the virtual robot runs.
#[derive(Clone, Debug, Default)]
pub struct RobotOptions {
    /// The devices that answer.
    pub devices: Devices,
    /// Faults on what they send.
    pub faults: OutputFaults,
    /// Their clock.
    pub pace: Pace,
}

/// Faults on the devices' output: what the driver receives (the same model as the SIL's
/// links, without latency: the wall clock already has its own).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OutputFaults {
    /// Fault model of both devices' output.
    pub faults: Faults,
    /// Seed of the fault randomness.
    pub seed: u64,
}

impl VirtualRobot {
    /// Starts a robot at `start` (map frame) in `world`, with the devices that answer, on the
    /// wall clock.
    pub fn start(world: World, start: Pose, devices: Devices) -> io::Result<Self> {
        Self::start_with(world, start, RobotOptions { devices, ..RobotOptions::default() })
    }

    /// As [`start`](Self::start), with faults on what the devices send and a clock of choice.
    pub fn start_with(world: World, start: Pose, options: RobotOptions) -> io::Result<Self> {
        let mut kobuki_pty = PtyPair::open()?;
        let mut laser_pty = PtyPair::open()?;
        let (kobuki_path, laser_path) = (kobuki_pty.path.clone(), laser_pty.path.clone());
        let stop = Arc::new(AtomicBool::new(false));
        let live = Arc::new(Mutex::new(Live { pose: start, ..Live::default() }));
        let (stop_flag, live_state) = (Arc::clone(&stop), Arc::clone(&live));
        let thread = std::thread::spawn(move || {
            let ptys = (&mut kobuki_pty, &mut laser_pty);
            run(&world, start, &options, ptys, &stop_flag, &live_state)
        });
        Ok(VirtualRobot { kobuki_path, laser_path, stop, live, thread })
    }

    /// The robot now.
    pub fn live(&self) -> Live {
        self.live.lock().unwrap_or_else(PoisonError::into_inner).clone()
    }

    /// Whether the thread has ended (only on a pty failure before [`stop`](Self::stop)).
    pub fn is_finished(&self) -> bool {
        self.thread.is_finished()
    }

    /// Stops the devices and returns what happened.
    pub fn stop(self) -> io::Result<RobotLog> {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.join().map_err(|_| io::Error::other("the virtual robot's thread panicked"))?
    }
}

/// Bytes a driver may leave unread before the device's output is lost: a serial line with no
/// reader (the driver not started yet, or stalled) overruns the same way.
const UNREAD_LIMIT: usize = 4096;

/// Sends what the line takes; returns the bytes lost. On the wall clock a reader that falls
/// behind loses bytes, as on a serial line. On an external clock (the HIL's image) the
/// reader's slowness is the emulator's, not the line's: the devices wait for it (up to
/// [`BACKLOG_WAIT`]) instead, so that nothing is lost that silicon would have received.
fn send(pty: &mut PtyPair, bytes: &[u8], pace: &Pace) -> io::Result<usize> {
    if bytes.is_empty() {
        return Ok(0);
    }
    if let Pace::External(_) = pace {
        let started = Instant::now();
        let mut rest = bytes;
        while !rest.is_empty() && started.elapsed() < BACKLOG_WAIT {
            let unsent = pty.device_send_available(rest)?;
            rest = rest.get(rest.len() - unsent..).unwrap_or(&[]);
            if !rest.is_empty() {
                std::thread::sleep(EXTERNAL_POLL);
            }
        }
        return Ok(rest.len());
    }
    if pty.pending_for_firmware()? > UNREAD_LIMIT {
        return Ok(bytes.len());
    }
    pty.device_send_available(bytes)
}

fn receive(pty: &mut PtyPair, out: &mut Vec<u8>) -> io::Result<usize> {
    match pty.device_read_available(out) {
        // EIO: no process has the slave open (yet, or any more).
        Err(e) if e.raw_os_error() == Some(libc::EIO) => Ok(0),
        other => other,
    }
}

fn run(
    world: &World,
    start: Pose,
    options: &RobotOptions,
    (kobuki_pty, laser_pty): (&mut PtyPair, &mut PtyPair),
    stop: &AtomicBool,
    live: &Mutex<Live>,
) -> io::Result<RobotLog> {
    let (devices, faults) = (options.devices, options.faults);
    let caster = world.caster();
    let mut base = VirtualKobuki::new(start);
    let mut laser = VirtualHokuyo::default();
    let mut finder = PacketFinder::new(Resync::Rescan);
    let mut log = RobotLog {
        pose: start,
        crashed: false,
        commands: Vec::new(),
        laser_input: Vec::new(),
        feedback_bytes: 0,
        scan_bytes: 0,
        faults: [LinkStats::default(); 2],
        overrun_bytes: 0,
    };
    let link = |k: u64| Link::new(faults.faults, faults.seed.wrapping_mul(2).wrapping_add(k));
    let (mut base_link, mut laser_link) = (link(0), link(1));
    let mut faulty = Vec::new();
    let mut buffer = Vec::new();
    let (mut scans, mut last_scan) = (0, None);
    let started = Instant::now();
    let mut ticks = 0u32;
    loop {
        // One more pass after the stop request, so that what the driver sent last (its stop
        // command) is taken.
        let last_pass = stop.load(Ordering::Relaxed);
        let now_ms = match &options.pace {
            Pace::Wall => started.elapsed().as_millis() as u64,
            Pace::External(clock) => clock.load(Ordering::Relaxed),
        };
        buffer.clear();
        receive(kobuki_pty, &mut buffer)?;
        if devices.kobuki {
            base_commands(&mut finder, &buffer, |speed, radius| {
                base.command = (speed, radius);
                log.commands.push((speed, radius));
            });
            base.advance(now_ms, caster);
            log.feedback_bytes += base.output.len();
            faulty.clear();
            base_link.send(&base.output, now_ms);
            base_link.receive(now_ms, &mut faulty);
            log.overrun_bytes += send(kobuki_pty, &faulty, &options.pace)?;
            base.output.clear();
        }
        buffer.clear();
        receive(laser_pty, &mut buffer)?;
        log.laser_input.extend_from_slice(&buffer);
        if devices.laser {
            laser.receive(&buffer, now_ms);
            laser.advance_with(now_ms, || {
                let ranges = step_ranges(caster, base.pose);
                scans += 1;
                let beams = Arc::from(ranges.get(..STEPS - 1).unwrap_or(&ranges));
                last_scan = Some(LiveScan { ranges: beams, pose: base.pose });
                distances_of_steps(&ranges)
            });
            log.scan_bytes += laser.output.len();
            faulty.clear();
            laser_link.send(&laser.output, now_ms);
            laser_link.receive(now_ms, &mut faulty);
            log.overrun_bytes += send(laser_pty, &faulty, &options.pace)?;
            laser.output.clear();
        }
        *live.lock().unwrap_or_else(PoisonError::into_inner) = Live {
            pose: base.pose,
            crashed: base.crashed,
            commands: log.commands.len(),
            command: base.command,
            scans,
            scan: last_scan.clone(),
        };
        if last_pass {
            break;
        }
        match options.pace {
            Pace::Wall => {
                ticks += 1;
                if let Some(wait) = (TICK * ticks).checked_sub(started.elapsed()) {
                    std::thread::sleep(wait);
                }
            }
            Pace::External(_) => std::thread::sleep(EXTERNAL_POLL),
        }
    }
    log.pose = base.pose;
    log.crashed = base.crashed;
    log.faults = [base_link.stats, laser_link.stats];
    Ok(log)
}
