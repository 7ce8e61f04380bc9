//! The `firmware-sim` command line: [`Cli`], its subcommands' argument definitions (clap), what
//! they run and print.

mod compare;
mod drive;
mod hil;
mod infer;
mod pil;
mod protocol;
mod run;
mod virtual_robot;

use clap::{Parser, Subcommand};
use navsim::record::RecordError;
use navsim::rollout::Recording;
use std::io;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Software-in-the-loop tools around the policy-core firmware.
#[derive(Parser)]
#[command(name = "firmware-sim", version, about)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Subcommand)]
pub enum Command {
    /// Run a policy on JSON lines from stdin: {"scan": [1080 ranges, m], "target": [x, y]} in
    /// (with "previous": [v, w], the command sent last, for a policy that reads it),
    /// {"v": m/s, "w": rad/s, "obs": [38 or 40 values]} out (the deterministic action). A bad
    /// line gets {"line": N, "error": "..."} and the run goes on; null stands for NaN and the
    /// strings "inf", "-inf", "nan" for themselves.
    Infer(infer::InferArgs),
    /// Accuracy of a policy (e.g. int8) against a reference policy (e.g. its f32 source) on
    /// synthetic scans of random rooms: mean and max |error| of v and omega.
    Compare(compare::CompareArgs),
    /// Software in the loop: closed-loop episodes of the policy-core controller against a
    /// virtual Kobuki and a virtual Hokuyo in the simulator, over byte links (memory or pty), on the
    /// fixed evaluation pairs of each map. Prints success / timeout / crash per map, the
    /// per-cycle compute time against the 200 ms period, deadline misses and safety stops.
    Run(run::RunArgs),
    /// Kobuki serial protocol tools.
    #[command(subcommand)]
    Kobuki(protocol::KobukiCommand),
    /// Hokuyo SCIP 2.0 tools.
    #[command(subcommand)]
    Scip(protocol::ScipCommand),
    /// Processor in the loop: build the Cortex-M4F image (firmware/pil) with the int8 and the
    /// f32 weights, run both in qemu-system-arm (mps2-an386), check the int8 outputs are
    /// bit-identical to the host's, and report instructions per stage, flash and RAM, and the
    /// whole control cycle of the controller (SCIP decoding, Kobuki framing, supervisor, policy,
    /// safety field). Exits non-zero when the int8 image is not bit-exact (outputs and cycle
    /// commands) or over a budget (1.5 M instructions per step and per whole cycle, 512 KiB
    /// flash, 64 KiB RAM).
    /// Needs scripts/install-cortex-m-toolchain.sh.
    Pil(pil::PilArgs),
    /// Hardware in the loop, without hardware: build the STM32F405 board image
    /// (firmware/board) with the weights, run it in qemu-system-arm's netduinoplus2 against
    /// the virtual Kobuki and Hokuyo in real time on the fixed pairs of each map, and report
    /// success / timeout / crash next to `trainer eval`'s through the same layers on the same pairs, the
    /// instructions of every control period (p50, p99, max), deadline misses, resets, bytes,
    /// flash and RAM. Exits non-zero when the image faulted, reset or stopped, or is over
    /// its flash (512 KiB) or RAM (64 KiB) budget. Needs scripts/install-cortex-m-toolchain.sh.
    Hil(hil::HilArgs),
    /// Drive a real TurtleBot2: the firmware's controller on this computer, against the
    /// Kobuki's serial port and the Hokuyo's (SCIP 2.0; its USB port is a CDC-ACM serial
    /// device), in real time, to a goal in the start pose's frame. A status line shows the
    /// distance to the goal, the state and the stops; Ctrl-C stops the base and the laser.
    Drive(drive::DriveArgs),
    /// A virtual Kobuki and Hokuyo on pseudo-terminals, in real time, in a simulated map: run
    /// `drive` against the two ports it prints to try it without a robot. Runs until Ctrl-C,
    /// then prints where the robot ended and whether it hit anything.
    VirtualRobot(virtual_robot::VirtualRobotArgs),
}

/// Runs a subcommand.
pub fn run(command: &Command) -> Result<(), Box<dyn std::error::Error>> {
    match command {
        Command::Infer(args) => infer::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Run(args) => run::run(args),
        Command::Kobuki(command) => protocol::kobuki(command),
        Command::Scip(command) => protocol::scip(command),
        Command::Pil(args) => pil::run(args),
        Command::Hil(args) => hil::run(args),
        Command::Drive(args) => drive::run(args),
        Command::VirtualRobot(args) => virtual_robot::run(args),
    }
}

/// The `--record` file of a simulated run (`run`, `hil`), with the evaluation's laser.
fn recording(record: Option<&Path>) -> Result<Option<Recording>, RecordError> {
    let laser = navsim::sim::LaserSpec::UTM30LX;
    record.map(|path| Recording::create(path, &laser)).transpose()
}

/// `--time-limit` (s) as a duration.
fn time_limit(seconds: f64) -> Result<Duration, String> {
    Duration::try_from_secs_f64(seconds).map_err(|e| format!("--time-limit {seconds}: {e}"))
}

/// Set by SIGINT and SIGTERM: `drive` and `virtual-robot` stop cleanly.
static STOP_REQUESTED: AtomicBool = AtomicBool::new(false);

extern "C" fn request_stop(_signal: libc::c_int) {
    STOP_REQUESTED.store(true, Ordering::Relaxed);
}

fn install_stop_handler() -> io::Result<()> {
    for signal in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
        if unsafe { libc::signal(signal, request_stop as *const () as libc::sighandler_t) } == libc::SIG_ERR {
            return Err(io::Error::last_os_error());
        }
    }
    Ok(())
}
