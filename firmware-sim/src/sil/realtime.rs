//! The virtual Kobuki and Hokuyo in real time, on pseudo-terminals: what a driver in another
//! thread or process (`firmware-sim drive`) opens as its base and laser ports when no robot
//! is at hand. The devices and the world are the SIL's (`sil::kobuki`, `sil::hokuyo`); only
//! the clock differs: here it is the wall clock, read every [`TICK`].

use super::hokuyo::VirtualHokuyo;
use super::kobuki::VirtualKobuki;
use super::pty::PtyPair;
use super::run::base_commands;
use kobuki_protocol::{PacketFinder, Resync};
use navsim::sim::robot::Pose;
use navsim::sim::world::World;
use std::io;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The devices' time step: the SIL's 5 ms, a divisor of the 20 ms feedback and 25 ms scan
/// periods.
const TICK: Duration = Duration::from_millis(5);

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
    thread: JoinHandle<io::Result<RobotLog>>,
}

impl VirtualRobot {
    /// Starts a robot at `start` (map frame) in `world`, with the devices that answer.
    pub fn start(world: World, start: Pose, devices: Devices) -> io::Result<Self> {
        let mut kobuki_pty = PtyPair::open()?;
        let mut laser_pty = PtyPair::open()?;
        let (kobuki_path, laser_path) = (kobuki_pty.path.clone(), laser_pty.path.clone());
        let stop = Arc::new(AtomicBool::new(false));
        let stop_flag = Arc::clone(&stop);
        let thread = std::thread::spawn(move || {
            run(&world, start, devices, &mut kobuki_pty, &mut laser_pty, &stop_flag)
        });
        Ok(VirtualRobot { kobuki_path, laser_path, stop, thread })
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

fn send(pty: &mut PtyPair, bytes: &[u8]) -> io::Result<()> {
    if bytes.is_empty() || pty.pending_for_firmware()? > UNREAD_LIMIT {
        return Ok(());
    }
    pty.device_send(bytes)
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
    devices: Devices,
    kobuki_pty: &mut PtyPair,
    laser_pty: &mut PtyPair,
    stop: &AtomicBool,
) -> io::Result<RobotLog> {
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
    };
    let mut buffer = Vec::new();
    let started = Instant::now();
    let mut ticks = 0u32;
    loop {
        // One more pass after the stop request, so that what the driver sent last (its stop
        // command) is taken.
        let last_pass = stop.load(Ordering::Relaxed);
        let now_ms = started.elapsed().as_millis() as u64;
        buffer.clear();
        receive(kobuki_pty, &mut buffer)?;
        if devices.kobuki {
            base_commands(&mut finder, &buffer, |speed, radius| {
                base.command = (speed, radius);
                log.commands.push((speed, radius));
            });
            base.advance(now_ms, caster);
            log.feedback_bytes += base.output.len();
            send(kobuki_pty, &base.output)?;
            base.output.clear();
        }
        buffer.clear();
        receive(laser_pty, &mut buffer)?;
        log.laser_input.extend_from_slice(&buffer);
        if devices.laser {
            laser.receive(&buffer, now_ms);
            laser.advance(now_ms, caster, base.pose);
            log.scan_bytes += laser.output.len();
            send(laser_pty, &laser.output)?;
            laser.output.clear();
        }
        if last_pass {
            break;
        }
        ticks += 1;
        if let Some(wait) = (TICK * ticks).checked_sub(started.elapsed()) {
            std::thread::sleep(wait);
        }
    }
    log.pose = base.pose;
    log.crashed = base.crashed;
    Ok(log)
}
