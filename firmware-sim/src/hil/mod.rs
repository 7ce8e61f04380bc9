//! `firmware-sim hil`: hardware in the loop, without hardware. Builds the board image
//! (`firmware/board`) with the weights given, runs it in `qemu-system-arm -M netduinoplus2`
//! (an STM32F405 with its USARTs modelled) against the virtual Kobuki and Hokuyo on the fixed
//! evaluation pairs of each map ([`episode`]), and reports the outcomes next to `trainer eval`'s
//! on the same pairs (with the laser safety field, as the image runs it), the bytes exchanged,
//! the cost of every control period in instructions, deadline misses, resets, flash and RAM.
//!
//! Instructions: the image counts busy core-clock cycles with SysTick; QEMU clocks the
//! netduinoplus2 at 168 MHz and, under `-icount shift=0`, runs one instruction per nanosecond,
//! so an instruction is 0.168 cycles of that count.

pub mod episode;
pub mod telemetry;

use crate::cortex_m::{CortexM, CortexMError, err, sizes};
use crate::sil::kobuki::{body_velocity, wheel_speeds};
use crate::sil::realtime::{Devices, OutputFaults};
use controller::can::ClockSource;
use controller::can::LayerActions;
use controller::layers::{LayerConfig, Layers};
use episode::{EpisodeSetup, HilEpisode, image_in, run_episode};
use navsim::evaluation::{Episode, ExpertReference, Report};
use navsim::maps::resolve_map;
use navsim::pairs::{self, Pair};
use navsim::rollout::{Recording, Sent, layers_for};
use navsim::sim::env::{EVALUATION_TIMEOUT, Env, EpisodeConfig, Outcome};
use navsim::sim::world::World;
use navsim::stats::percentile;
use policy_core::Policy;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, PoisonError};
use std::time::{Duration, Instant};

/// Core-clock cycles per instruction under QEMU: 168 MHz x 1 ns.
const CYCLES_PER_INSTRUCTION: f64 = 0.168;
/// The evaluation's time limit: 1500 control periods of 200 ms.
pub const EVALUATION_LIMIT: Duration =
    Duration::from_millis(EVALUATION_TIMEOUT as u64 * controller::PERIOD_MS);

/// How to run.
#[derive(Clone, Debug)]
pub struct HilConfig {
    /// Maps (built-in names or YAML files).
    pub maps: Vec<String>,
    /// Episodes per map: its first evaluation pairs.
    pub episodes: usize,
    /// Episodes run at the same time (each a QEMU and a virtual robot, mostly idle).
    pub jobs: usize,
    /// Time limit of an episode.
    pub time_limit: Duration,
    /// The devices that answer.
    pub devices: Devices,
    /// Faults on what the devices send.
    pub faults: OutputFaults,
}

impl Default for HilConfig {
    fn default() -> Self {
        HilConfig {
            maps: vec!["maze".into(), "clutter".into()],
            episodes: 100,
            jobs: 2,
            time_limit: EVALUATION_LIMIT,
            devices: Devices::default(),
            faults: OutputFaults::default(),
        }
    }
}

/// Bytes that crossed the image's ports.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Bytes {
    /// Kobuki feedback into the image (USART1).
    pub kobuki_in: u64,
    /// Base commands out of the image, as packets received by the base.
    pub kobuki_commands: u64,
    /// Laser scans into the image (USART2).
    pub laser_in: u64,
    /// SCIP commands out of the image.
    pub laser_out: u64,
    /// Goal lines into the image (USART3).
    pub host_in: u64,
    /// Heartbeat lines out of the image.
    pub host_out: u64,
    /// Bytes the fault model corrupted or dropped on the way in.
    pub faulted: u64,
    /// Received bytes the image reports lost (rings full, line errors).
    pub lost_in_image: u64,
    /// Device bytes the lines did not take (the image's side read too slowly).
    pub overrun: u64,
}

/// The `hil` report: the image's episodes as every evaluator reports them (`overall`, `maps`,
/// `families`: outcomes, path and time against the expert, the layers' actions from the
/// heartbeats), the simulator's on the same pairs, then what only the HIL measures.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct HilReport {
    /// The image's episodes.
    #[serde(flatten)]
    pub evaluation: Report,
    /// `trainer eval` (every layer, as the image runs them) on the same pairs.
    pub simulator: Report,
    /// Pairs where the image and the simulator ended the same way.
    pub same_outcome: usize,
    /// Control periods measured.
    pub cycles: usize,
    /// Instructions of a control period's work (every byte received, the cycle, the frames
    /// sent): median.
    pub cycle_instructions_p50: u64,
    /// 99th percentile.
    pub cycle_instructions_p99: u64,
    /// Largest.
    pub cycle_instructions_max: u64,
    /// Late or overrun control cycles, as the image counts them.
    pub deadline_misses: u64,
    /// Boots after the first within an episode (QEMU models no watchdog: any reset counts).
    pub watchdog_resets: usize,
    /// Heartbeats with the image's fault state (its panic handler ran).
    pub image_faults: u64,
    /// Episodes at whose end QEMU had exited (the image must never stop).
    pub image_exits: usize,
    /// Episodes in which the image's clock stopped (a hang).
    pub image_stalls: usize,
    /// Flash of the image: code, weights, initial data.
    pub flash_bytes: u64,
    /// RAM of the image: statics and the deepest stack reported.
    pub ram_bytes: u64,
    /// Of which stack.
    pub stack_bytes: u64,
    /// Bytes exchanged.
    pub bytes: Bytes,
    /// Wall time of the run, s.
    pub wall_seconds: f64,
}

/// The symbol the board image's panic-check build calls from its panic handler.
const PANIC_CHECK_SYMBOL: &str = "reachable_panic_in_the_board_image";

/// Builds the board image with `weights` embedded; returns its path. Builds its panic-check
/// variant first (firmware/board's `panic-check` feature): a panic reachable anywhere in the
/// image fails the link, and so this. Both in one folder, so that the dependencies (the
/// STM32F405 register crate above all) compile once; the second build replaces the binary.
pub fn build_image(setup: &CortexM, weights: &Path) -> Result<std::path::PathBuf, CortexMError> {
    let weights = std::fs::canonicalize(weights).map_err(|e| err(format!("{}: {e}", weights.display())))?;
    let env = [("BOARD_WEIGHTS", weights.as_path())];
    setup.build("board", "board", "panic-check", &env).map_err(|stderr| {
        let why =
            if stderr.contains(PANIC_CHECK_SYMBOL) { " (a panic is reachable in the image)" } else { "" };
        err(format!("building the board image's panic check failed{why}:\n{stderr}"))
    })?;
    let folder = setup
        .build("board", "board", "", &env)
        .map_err(|stderr| err(format!("building the board image failed:\n{stderr}")))?;
    Ok(image_in(&folder))
}

/// `trainer eval` on one pair through `layers` (every layer, as the board's controller runs
/// them): its episode loop, `navsim::rollout`.
fn simulated(policy: &Policy<'_>, layers: Option<&Layers>, world: &World, pair: Pair) -> Episode {
    let mut env = Env::new(Arc::new(vec![world.clone()]), EpisodeConfig::evaluation(), 0);
    let run = navsim::rollout::run_through_controller(policy, &mut env, pair, layers, None);
    run.evaluated(pair, &env)
}

/// One finished episode, for a progress display: its number, how many there are, the map,
/// how it ended, and its time on the image's clock, s.
pub type Progress<'a> = &'a (dyn Fn(usize, usize, &str, Outcome, f64) + Sync);

/// Writes a finished episode into `recording`: the map and the pair, every scan with the pose
/// it was cast from, the base control in force (as (v, omega)) and the heartbeat's state and
/// layer actions, then the outcome. The network's own command is not on the image's host
/// port, so `/command/policy` has no messages.
fn record_episode(recording: &mut Recording, world: &World, pair: Pair, episode: &HilEpisode) {
    recording.begin(world, pair);
    for sample in &episode.samples {
        let (v, omega) = body_velocity(wheel_speeds(sample.command.0, sample.command.1));
        let sent = Sent {
            v: v as f32,
            omega: omega as f32,
            limited: sample.layers.has(LayerActions::SAFETY_FIELD),
            escaped: sample.layers.has(LayerActions::ESCAPE),
            detoured: sample.layers.has(LayerActions::DETOUR),
            reverse_limited: sample.layers.has(LayerActions::REVERSE_LIMIT),
        };
        let (scan, pose) = (&sample.scan.ranges, sample.scan.pose);
        recording.period_after(
            sample.elapsed_ms * 1_000_000,
            scan,
            pose,
            pair.target,
            None,
            sent,
            sample.state,
        );
    }
    // The last scan with the pose it was cast from: a scan and a pose recorded together are
    // always a pair (the robot's final pose is at most one scan period, 25 ms, further on).
    if let Some(last) = episode.samples.last() {
        recording.end(&last.scan.ranges, last.scan.pose, pair.target, episode.outcome);
    }
}

/// Runs the HIL on `config.maps` with the weights file `weights`, telling `progress` about
/// every finished episode and writing it into `recording` when one is given (in the order
/// they finish).
pub fn run(
    setup: &CortexM,
    weights: &Path,
    config: &HilConfig,
    progress: Progress<'_>,
    recording: Option<&mut Recording>,
) -> Result<HilReport, CortexMError> {
    let started = Instant::now();
    let bytes = std::fs::read(weights).map_err(|e| err(format!("{}: {e}", weights.display())))?;
    let policy = Policy::from_bytes(&bytes).map_err(|e| err(format!("{}: {e}", weights.display())))?;
    let image = build_image(setup, weights)?;
    let (flash_bytes, statics) = sizes(setup, &image)?;
    let episode_setup = EpisodeSetup {
        qemu: setup.tool("qemu-system-arm")?,
        image,
        devices: config.devices,
        faults: config.faults,
        time_limit: config.time_limit,
        record: recording.is_some(),
    };
    let recording = recording.map(Mutex::new);
    let mut work: Vec<(String, World, Pair)> = Vec::new();
    for name in &config.maps {
        let map = resolve_map(name).map_err(|e| err(format!("{name}: {e}")))?;
        let world = World::new(map.name.clone(), map.grid);
        let pairs = pairs::evaluation_set(name, &world).map_err(|e| err(format!("{name}: {e}")))?;
        work.extend(pairs.into_iter().take(config.episodes).map(|p| (name.clone(), world.clone(), p)));
    }
    let next = AtomicUsize::new(0);
    let results: Vec<Result<(usize, HilEpisode), CortexMError>> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..config.jobs.clamp(1, work.len().max(1)))
            .map(|_| {
                scope.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let k = next.fetch_add(1, Ordering::Relaxed);
                        let Some((name, world, pair)) = work.get(k) else { break };
                        let mut episode = run_episode(&episode_setup, world.clone(), *pair);
                        if let Ok(e) = &mut episode {
                            progress(k + 1, work.len(), name, e.outcome, e.seconds);
                            if let Some(recording) = &recording {
                                let mut recording = recording.lock().unwrap_or_else(PoisonError::into_inner);
                                record_episode(&mut recording, world, *pair, e);
                            }
                            e.samples = Vec::new();
                        }
                        done.push(episode.map(|e| (k, e)));
                    }
                    done
                })
            })
            .collect();
        workers.into_iter().flat_map(|w| w.join().unwrap_or_default()).collect()
    });
    let mut episodes: Vec<(usize, HilEpisode)> = results.into_iter().collect::<Result<_, _>>()?;
    episodes.sort_by_key(|(k, _)| *k);
    if let Some((_, e)) =
        episodes.iter().find(|(_, e)| e.telemetry.boots.first() != Some(&ClockSource::Unmodelled))
    {
        return Err(err(format!(
            "the image booted on {:?}, not QEMU's unmodelled clock: its cycle counts are not instructions",
            e.telemetry.boots.first()
        )));
    }

    let mut report = HilReport { flash_bytes, ..HilReport::default() };
    let layers = layers_for(&EpisodeConfig::evaluation().laser, LayerConfig::KOBUKI)
        .map_err(|e| err(format!("the layers: {e}")))?;
    let (mut image_episodes, mut simulator_episodes) = (Vec::new(), Vec::new());
    let mut experts: BTreeMap<&str, ExpertReference> = BTreeMap::new();
    for (k, episode) in &episodes {
        let Some((name, world, pair)) = work.get(*k) else { continue };
        let expert = experts
            .entry(name)
            .or_insert_with(|| ExpertReference::new(world.clone(), EpisodeConfig::evaluation()))
            .measure(*pair);
        let simulator = Episode { expert, ..simulated(&policy, layers.as_ref(), world, *pair) };
        report.same_outcome += usize::from(simulator.outcome == episode.outcome);
        image_episodes.push((name.clone(), Episode { expert, ..episode.evaluated(*pair) }));
        simulator_episodes.push((name.clone(), simulator));
    }
    report.evaluation = Report::of(&image_episodes);
    report.simulator = Report::of(&simulator_episodes);

    let mut instructions: Vec<u64> = episodes
        .iter()
        .flat_map(|(_, e)| e.telemetry.busy_cycles.iter())
        .map(|&c| (f64::from(c) / CYCLES_PER_INSTRUCTION).round() as u64)
        .collect();
    instructions.sort_unstable();
    report.cycles = instructions.len();
    report.cycle_instructions_p50 = percentile(&instructions, 0.5);
    report.cycle_instructions_p99 = percentile(&instructions, 0.99);
    report.cycle_instructions_max = instructions.last().copied().unwrap_or(0);
    for (_, e) in &episodes {
        let t = &e.telemetry;
        report.deadline_misses += u64::from(t.deadline_misses);
        report.watchdog_resets += t.resets();
        report.image_faults += u64::from(t.faults);
        report.image_exits += usize::from(!e.image_alive);
        report.image_stalls += usize::from(e.image_stalled);
        report.stack_bytes = report.stack_bytes.max(u64::from(t.stack_bytes));
        let b = &mut report.bytes;
        b.kobuki_in += e.robot.feedback_bytes as u64;
        b.kobuki_commands += e.robot.commands.len() as u64;
        b.laser_in += e.robot.scan_bytes as u64;
        b.laser_out += e.robot.laser_input.len() as u64;
        b.host_in += e.host_bytes_sent as u64;
        b.host_out += t.bytes as u64;
        b.faulted += e.robot.faults.iter().map(|s| s.corrupted + s.dropped).sum::<u64>();
        b.lost_in_image += u64::from(t.lost_bytes);
        b.overrun += e.robot.overrun_bytes as u64;
    }
    report.ram_bytes = statics + report.stack_bytes;
    report.wall_seconds = started.elapsed().as_secs_f64();
    Ok(report)
}
