//! `firmware-sim hil`: hardware in the loop without hardware, the STM32F405 board image in
//! QEMU against the virtual Kobuki and Hokuyo in real time.

use crate::cortex_m::CortexM;
use crate::sil::link::Faults;
use crate::sil::realtime::{Devices, OutputFaults};
use crate::{hil, pil};
use std::path::PathBuf;

/// `firmware-sim hil`.
#[derive(clap::Args)]
pub struct HilArgs {
    /// The policy embedded: an int8 weights file.
    #[arg(long, default_value = "weights/default-int8.postcard")]
    pub policy: PathBuf,
    /// Maps (built-in names or YAML files), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "maze,clutter")]
    pub maps: Vec<String>,
    /// Episodes per map (the first N evaluation pairs).
    #[arg(long, default_value_t = 100)]
    pub episodes: usize,
    /// Episodes run at once (each a QEMU and a virtual robot; QEMU's byte-at-a-time
    /// delivery of the laser's 17 kB/s keeps about one core busy per episode).
    #[arg(long, default_value_t = 2)]
    pub jobs: usize,
    /// Time limit of an episode, s (the evaluation's: 1500 periods of 200 ms).
    #[arg(long, default_value_t = 300.0)]
    pub time_limit: f64,
    /// Faults on what the devices send to the image, e.g. corrupt=0.001,drop=0.001
    /// (probabilities per byte).
    #[arg(long, default_value = "", value_parser = Faults::parse)]
    pub faults: Faults,
    /// Seed of the fault randomness.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Keep the laser silent (a lost link: the image must hold the base still).
    #[arg(long)]
    pub silent_laser: bool,
    /// Record every episode as MCAP, in the order they finish (the map, each scan the
    /// laser cast with the pose it was cast from, the target, the command the base got,
    /// the heartbeat's state and layer actions).
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs the episodes on the image and prints the report; fails when the image faulted,
/// reset or stopped, or is over its flash or RAM budget.
pub fn run(args: &HilArgs) -> Result<(), Box<dyn std::error::Error>> {
    let config = hil::HilConfig {
        maps: args.maps.clone(),
        episodes: args.episodes,
        jobs: args.jobs,
        time_limit: super::time_limit(args.time_limit)?,
        devices: Devices { kobuki: true, laser: !args.silent_laser },
        faults: OutputFaults { faults: args.faults, seed: args.seed },
    };
    let progress = |k: usize, n: usize, map: &str, outcome: navsim::sim::env::Outcome, seconds: f64| {
        eprintln!("episode {k}/{n} ({map}): {outcome:?} after {seconds:.1} s");
    };
    let mut recording = super::recording(args.record.as_deref())?;
    let setup = CortexM::default_for_repo();
    let report = hil::run(&setup, &args.policy, &config, &progress, recording.as_mut())?;
    if let Some(recording) = recording {
        recording.finish()?;
    }
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print_hil(&report);
    }
    let broken = report.image_faults > 0
        || report.watchdog_resets > 0
        || report.image_exits > 0
        || report.image_stalls > 0;
    if broken {
        return Err("the board image faulted, reset or stopped".into());
    }
    if report.flash_bytes > pil::FLASH_BUDGET || report.ram_bytes > pil::RAM_BUDGET {
        return Err("the board image is over its flash or RAM budget".into());
    }
    Ok(())
}

fn print_hil(r: &hil::HilReport) {
    println!("the image:");
    r.evaluation.lines().iter().for_each(|line| println!("{line}"));
    println!("trainer eval on the same pairs, every layer:");
    r.simulator.lines().iter().for_each(|line| println!("{line}"));
    println!("same outcome on {} of {} pairs", r.same_outcome, r.evaluation.overall.episodes);
    println!(
        "control periods: {}, instructions p50 {} p99 {} max {} (budget {}); deadline misses {}; resets {}; faults {}",
        r.cycles,
        r.cycle_instructions_p50,
        r.cycle_instructions_p99,
        r.cycle_instructions_max,
        pil::CYCLE_INSTRUCTION_BUDGET,
        r.deadline_misses,
        r.watchdog_resets,
        r.image_faults
    );
    let seconds = r.evaluation.overall.steps as f64 * navsim::sim::robot::PERIOD;
    println!(
        "image: flash {} bytes, RAM {} bytes ({} stack); {seconds:.0} s of episodes on the image's clock in {:.0} s of wall time",
        r.flash_bytes, r.ram_bytes, r.stack_bytes, r.wall_seconds
    );
    println!("bytes: {:?}", r.bytes);
}
