//! `firmware-sim`: command-line front end.

use clap::{Parser, Subcommand};
use firmware_sim::layer_switches::LayerSwitches;
use firmware_sim::serial::{KOBUKI_BAUD, Serial};
use firmware_sim::sil::link::Faults;
use firmware_sim::sil::realtime::{Devices, OutputFaults, VirtualRobot};
use firmware_sim::sil::report;
use firmware_sim::sil::run::{LinkKind, SilConfig};
use firmware_sim::{WeightsFile, compare, drive, hil, infer, pil, synthetic, tools, visited};
use navsim::numbers::parse_numbers;
use navsim::rollout::Recording;
use std::io;
use std::io::Read;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

/// Software-in-the-loop tools around the policy-core firmware.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a policy on JSON lines from stdin: {"scan": [1080 ranges, m], "target": [x, y]} in
    /// (with "previous": [v, w], the command sent last, for a policy that reads it),
    /// {"v": m/s, "w": rad/s, "obs": [38 or 40 values]} out (the deterministic action). A bad
    /// line gets {"line": N, "error": "..."} and the run goes on; null stands for NaN and the
    /// strings "inf", "-inf", "nan" for themselves.
    Infer {
        /// The policy: a weights file (policy-core postcard format).
        #[arg(long)]
        policy: PathBuf,
    },
    /// Accuracy of a policy (e.g. int8) against a reference policy (e.g. its f32 source) on
    /// synthetic scans of random rooms: mean and max |error| of v and omega.
    Compare {
        /// The policy to judge: a weights file.
        #[arg(long)]
        policy: PathBuf,
        /// The reference policy: a weights file.
        #[arg(long)]
        reference: PathBuf,
        /// Number of observations.
        #[arg(long, default_value_t = 10_000)]
        observations: usize,
        /// Seed of the synthetic rooms.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Instead of synthetic rooms, the observations the reference policy meets on the
        /// fixed evaluation pairs of these maps (comma-separated; --observations is ignored).
        #[arg(long, value_delimiter = ',')]
        maps: Vec<String>,
        /// With --maps: episodes per map (the first N evaluation pairs).
        #[arg(long, default_value_t = 100)]
        episodes: usize,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Software in the loop: closed-loop episodes of the policy-core controller against a
    /// virtual Kobuki and a virtual Hokuyo in the simulator, over byte links (memory or pty), on the
    /// fixed evaluation pairs of each map. Prints success / timeout / crash per map, the
    /// per-cycle compute time against the 200 ms period, deadline misses and safety stops.
    Run {
        /// The policy: a weights file.
        #[arg(long)]
        policy: PathBuf,
        /// Maps (built-in names or YAML files), comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "maze,clutter")]
        maps: Vec<String>,
        /// Episodes per map (the first N evaluation pairs).
        #[arg(long, default_value_t = 100)]
        episodes: usize,
        /// Link faults, e.g. corrupt=0.001,drop=0.001,latency=5,jitter=3 (probabilities per
        /// byte, milliseconds).
        #[arg(long, default_value = "")]
        faults: String,
        /// Seed of the fault randomness.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Byte links: in memory, or real pseudo-terminal pairs set up as 115200 8N1 lines.
        #[arg(long, value_enum, default_value = "memory")]
        link: Link,
        /// Exit non-zero when the 99th-percentile cycle compute time exceeds this, ms.
        #[arg(long)]
        budget_ms: Option<f64>,
        #[command(flatten)]
        layers: LayerSwitches,
        /// Record every episode as MCAP (the map, the scan the controller decoded, the base's
        /// true pose, the target, the command before and after the layers, the state).
        #[arg(long, value_name = "FILE.mcap")]
        record: Option<PathBuf>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Kobuki serial protocol tools.
    #[command(subcommand)]
    Kobuki(KobukiCommand),
    /// Hokuyo SCIP 2.0 tools.
    #[command(subcommand)]
    Scip(ScipCommand),
    /// Processor in the loop: build the Cortex-M4F image (firmware/pil) with the int8 and the
    /// f32 weights, run both in qemu-system-arm (mps2-an386), check the int8 outputs are
    /// bit-identical to the host's, and report instructions per stage, flash and RAM, and the
    /// whole control cycle of the controller (SCIP decoding, Kobuki framing, supervisor, policy,
    /// safety field). Exits non-zero when the int8 image is not bit-exact (outputs and cycle
    /// commands) or over a budget (1.5 M instructions per step and per whole cycle, 512 KiB
    /// flash, 64 KiB RAM).
    /// Needs scripts/install-cortex-m-toolchain.sh.
    Pil {
        /// The int8 policy: a weights file.
        #[arg(long, default_value = "weights/default-int8.postcard")]
        policy: PathBuf,
        /// Its f32 policy, measured too: a weights file.
        #[arg(long, default_value = "weights/default-f32.postcard")]
        f32_policy: PathBuf,
        /// Embedded synthetic scans.
        #[arg(long, default_value_t = 8)]
        samples: usize,
        /// Seed of the scans.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Hardware in the loop, without hardware: build the STM32F405 board image
    /// (firmware/board) with the weights, run it in qemu-system-arm's netduinoplus2 against
    /// the virtual Kobuki and Hokuyo in real time on the fixed pairs of each map, and report
    /// success / timeout / crash next to `trainer eval --safety-field` on the same pairs, the
    /// instructions of every control period (p50, p99, max), deadline misses, resets, bytes,
    /// flash and RAM. Exits non-zero when the image faulted, reset or stopped, or is over
    /// its flash (512 KiB) or RAM (64 KiB) budget. Needs scripts/install-cortex-m-toolchain.sh.
    Hil {
        /// The policy embedded: an int8 weights file.
        #[arg(long, default_value = "weights/default-int8.postcard")]
        policy: PathBuf,
        /// Maps (built-in names or YAML files), comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "maze,clutter")]
        maps: Vec<String>,
        /// Episodes per map (the first N evaluation pairs).
        #[arg(long, default_value_t = 100)]
        episodes: usize,
        /// Episodes run at once (each a QEMU and a virtual robot; QEMU's byte-at-a-time
        /// delivery of the laser's 17 kB/s keeps about one core busy per episode).
        #[arg(long, default_value_t = 2)]
        jobs: usize,
        /// Time limit of an episode, s (the evaluation's: 1500 periods of 200 ms).
        #[arg(long, default_value_t = 300.0)]
        time_limit: f64,
        /// Faults on what the devices send to the image, e.g. corrupt=0.001,drop=0.001
        /// (probabilities per byte).
        #[arg(long, default_value = "")]
        faults: String,
        /// Seed of the fault randomness.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Keep the laser silent (a lost link: the image must hold the base still).
        #[arg(long)]
        silent_laser: bool,
        /// Record every episode as MCAP, in the order they finish (the map, each scan the
        /// laser cast with the pose it was cast from, the target, the command the base got,
        /// the heartbeat's state and layer actions).
        #[arg(long, value_name = "FILE.mcap")]
        record: Option<PathBuf>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Drive a real TurtleBot2: the firmware's controller on this computer, against the
    /// Kobuki's serial port and the Hokuyo's (SCIP 2.0; its USB port is a CDC-ACM serial
    /// device), in real time, to a goal in the start pose's frame. A status line shows the
    /// distance to the goal, the state and the stops; Ctrl-C stops the base and the laser.
    Drive {
        /// The Kobuki's serial port (its USB-serial adapter, e.g. /dev/ttyUSB0; or a
        /// `virtual-robot`'s).
        #[arg(long)]
        kobuki: PathBuf,
        /// The laser's serial port (e.g. /dev/ttyACM0).
        #[arg(long)]
        laser: PathBuf,
        /// The policy: a weights file.
        #[arg(long, default_value = "weights/default-int8.postcard")]
        policy: PathBuf,
        /// The goal, metres, in the start pose's frame: x ahead, y to the left.
        #[arg(long, value_parser = parse_goal, allow_hyphen_values = true)]
        goal: [f32; 2],
        /// Give up after this many seconds.
        #[arg(long, default_value_t = 300.0)]
        time_limit: f64,
        #[command(flatten)]
        layers: LayerSwitches,
        /// Record the drive as MCAP (every control cycle: the scan, the odometry pose, the
        /// goal, the command before and after the layers, the state; in the odom frame).
        #[arg(long, value_name = "FILE.mcap")]
        record: Option<PathBuf>,
        /// Print a JSON summary at the end.
        #[arg(long)]
        json: bool,
    },
    /// A virtual Kobuki and Hokuyo on pseudo-terminals, in real time, in a simulated map: run
    /// `drive` against the two ports it prints to try it without a robot. Runs until Ctrl-C,
    /// then prints where the robot ended and whether it hit anything.
    VirtualRobot {
        /// The map: a built-in name or a map_server YAML file.
        #[arg(long, default_value = "tm1")]
        map: String,
        /// The start pose in the map frame: x, y (m), heading (rad). Default: the start of
        /// the map's first evaluation pair.
        #[arg(long, value_parser = parse_pose, allow_hyphen_values = true)]
        start: Option<[f64; 3]>,
    },
}

fn parse_goal(text: &str) -> Result<[f32; 2], String> {
    parse_numbers::<2>(text).map(|[x, y]| [x as f32, y as f32])
}

fn parse_pose(text: &str) -> Result<[f64; 3], String> {
    parse_numbers::<3>(text)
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

/// One status line: rewritten in place on a terminal, once a second in a log.
fn print_status(status: &drive::Status, terminal: bool) {
    if !terminal && !status.counters.cycles.is_multiple_of(5) {
        return;
    }
    let c = &status.cycle;
    let distance = c.distance_to_goal.map_or("-".to_string(), |d| format!("{d:.2} m"));
    let (v, w) = c.safety.map(|l| (l.v, l.omega)).or(c.action.map(|a| (a.v, a.omega))).unwrap_or((0.0, 0.0));
    let stops = c.stops;
    let held: Vec<&str> = [
        (stops.bumper, "bumper"),
        (stops.wheel_drop, "wheel drop"),
        (stops.cliff, "cliff"),
        (stops.stale_feedback, "no feedback"),
        (stops.stale_scan, "no scan"),
    ]
    .into_iter()
    .filter_map(|(on, name)| on.then_some(name))
    .collect();
    let line = format!(
        "{:7.1} s  {:?}  to goal {distance}  v {v:+.2} m/s  w {w:+.2} rad/s  pose ({:+.2}, {:+.2}, {:+.0} deg)  stops: {}  field slowed {}  escapes {}  detours {}  reverse limits {}",
        status.elapsed_s,
        c.state,
        status.pose.x,
        status.pose.y,
        status.pose.heading.to_degrees(),
        if held.is_empty() { "none".to_string() } else { held.join(", ") },
        status.counters.safety_interventions,
        status.counters.escapes,
        status.counters.detours,
        status.counters.reverse_limits,
    );
    if terminal {
        eprint!("\r{line}\x1b[K");
    } else {
        eprintln!("{line}");
    }
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum Link {
    /// In-memory byte queues.
    Memory,
    /// Pseudo-terminal pairs (raw 115200 8N1).
    Pty,
}

#[derive(Subcommand)]
enum KobukiCommand {
    /// Print the base control packet for (v, omega) as hex, converted as the reference
    /// driver's DiffDrive::velocityCommands does.
    Encode {
        /// Linear velocity, m/s.
        #[arg(long, allow_hyphen_values = true)]
        v: f64,
        /// Angular velocity, rad/s (counter-clockwise positive).
        #[arg(long, allow_hyphen_values = true)]
        w: f64,
    },
    /// Decode a robot-to-host byte stream from stdin (hex with any whitespace, or raw bytes
    /// with --raw): one JSON line per packet with every decoded field, and one per discarded
    /// byte run.
    Decode {
        /// Read raw bytes instead of hex.
        #[arg(long)]
        raw: bool,
    },
}

#[derive(Subcommand)]
enum ScipCommand {
    /// Decode SCIP 2.0 replies from stdin (raw bytes): JSON with the timestamp and ranges in
    /// metres (null for invalid readings, "inf" for no return) for every scan, and the status
    /// of every other reply.
    Decode,
}

fn stdin_bytes() -> Result<Vec<u8>, std::io::Error> {
    let mut bytes = Vec::new();
    io::stdin().lock().read_to_end(&mut bytes)?;
    Ok(bytes)
}

fn print_hil(r: &hil::HilReport) {
    for (name, m) in &r.maps {
        let e = r.eval_maps.get(name).cloned().unwrap_or_default();
        println!(
            "{name}: {} episodes, success {:.1}% timeout {:.1}% crash {:.1}%  (trainer eval: {:.1}% / {:.1}% / {:.1}%)",
            m.episodes,
            100.0 * m.success,
            100.0 * m.timeout,
            100.0 * m.crash,
            100.0 * e.success,
            100.0 * e.timeout,
            100.0 * e.crash
        );
    }
    println!(
        "overall: success {:.1}% (trainer eval {:.1}%), same outcome on {} of {} pairs",
        100.0 * r.success,
        100.0 * r.eval_success,
        r.same_outcome,
        r.episodes
    );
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
    let l = &r.layer_cycles;
    println!(
        "layers: of {} control cycles, safety field {}, escape {}, detour {}, rear limit {}",
        r.heartbeats, l.safety_field, l.escape, l.detour, l.reverse_limit
    );
    println!(
        "image: flash {} bytes, RAM {} bytes ({} stack); {:.0} s of episodes on the image's clock in {:.0} s of wall time",
        r.flash_bytes, r.ram_bytes, r.stack_bytes, r.episode_seconds, r.wall_seconds
    );
    println!("bytes: {:?}", r.bytes);
}

fn print_pil(report: &pil::PilReport) {
    for (name, image) in [("int8", &report.int8), ("f32", &report.f32)] {
        let s = &image.stages;
        println!(
            "{name}: {} instructions per step (observe {}, layers {:?}); decode at boot {}; bit-exact {}",
            s.total, s.observe, s.layers, image.decode_instructions, image.bit_exact
        );
        println!(
            "{name}: flash {} bytes (code + weights), RAM {} bytes ({} of them stack)",
            image.flash_bytes, image.ram_bytes, image.stack_bytes
        );
        let parts = &image.cycle_parts;
        println!(
            "{name}: control cycle {} instructions (max {}): base bytes {}, laser bytes {}, tick {}; commands as the host's: {}",
            image.cycle_instructions,
            image.cycle_instructions_max,
            parts.base_bytes,
            parts.laser_bytes,
            parts.tick,
            image.cycle_bit_exact
        );
    }
    println!(
        "budgets (int8): {} / {} instructions, {} / {} flash bytes, {} / {} RAM bytes: {}",
        report.instructions_per_step_int8,
        pil::STEP_INSTRUCTION_BUDGET,
        report.flash_bytes,
        pil::FLASH_BUDGET,
        report.ram_bytes,
        pil::RAM_BUDGET,
        if report.within_budget { "met" } else { "NOT MET" }
    );
    println!(
        "whole cycle (int8, largest): {} / {} instructions: {}",
        report.int8.cycle_instructions_max,
        pil::CYCLE_INSTRUCTION_BUDGET,
        if report.cycle_within_budget { "met" } else { "NOT MET" }
    );
}

fn run(cli: Cli) -> Result<(), Box<dyn std::error::Error>> {
    match cli.command {
        Command::Infer { policy } => {
            let file = WeightsFile::read(&policy)?;
            let policy = file.policy()?;
            let summary = infer::run(&policy, io::stdin().lock(), io::stdout().lock())?;
            if summary.rejected > 0 {
                eprintln!("firmware-sim: {} lines answered, {} rejected", summary.answered, summary.rejected);
            }
        }
        Command::Compare { policy, reference, observations, seed, maps, episodes, json } => {
            let (rf, cf) = (WeightsFile::read(&reference)?, WeightsFile::read(&policy)?);
            let (samples, source) = if maps.is_empty() {
                (synthetic::samples(observations, seed), format!("synthetic rooms, seed {seed}"))
            } else {
                let states = visited::visited_states(&rf.policy()?, &maps, episodes)?;
                (
                    states,
                    format!("the reference's own steps, {episodes} pairs of each of {}", maps.join(", ")),
                )
            };
            let result = compare::compare(&rf.policy()?, &cf.policy()?, &samples)
                .map_err(|e| format!("comparison failed: {e}"))?;
            if json {
                println!("{}", serde_json::to_string(&result)?);
            } else {
                println!("{} observations ({source}), {} vs {}", result.observations, cf.path, rf.path);
                for (name, unit, s) in [("v", "m/s", result.v), ("omega", "rad/s", result.w)] {
                    println!(
                        "{name:>5}: mean |err| {:.5} {unit} ({:.3}% of range), max |err| {:.5} {unit} ({:.3}% of range)",
                        s.mean_abs, s.mean_percent_of_range, s.max_abs, s.max_percent_of_range
                    );
                }
            }
        }
        Command::Run { policy, maps, episodes, faults, seed, link, budget_ms, layers, record, json } => {
            let faults = Faults::parse(&faults)?;
            let file = WeightsFile::read(&policy)?;
            let link = match link {
                Link::Memory => LinkKind::Memory,
                Link::Pty => LinkKind::Pty,
            };
            let layers = layers.config();
            let config = SilConfig { faults, seed, link, layers };
            let laser = navsim::sim::LaserSpec::UTM30LX;
            let mut recording = record.as_deref().map(|path| Recording::create(path, &laser)).transpose()?;
            let r = report::run(&file.policy()?, &maps, episodes, config, recording.as_mut())?;
            if let Some(recording) = recording {
                recording.finish()?;
            }
            if json {
                println!("{}", serde_json::to_string(&r)?);
            } else {
                for (name, m) in r.maps.iter().chain([(&"overall".to_string(), &r.overall)]) {
                    println!(
                        "{name:>10}: {} episodes, success {:.1}%, timeout {:.1}%, crash {:.1}%",
                        m.episodes,
                        100.0 * m.success,
                        100.0 * m.timeout,
                        100.0 * m.crash
                    );
                }
                let t = &r.timing;
                println!(
                    "cycle compute time over {} cycles: p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms (period 200 ms, {} deadline misses)",
                    t.cycles, t.p50_ms, t.p99_ms, t.max_ms, t.deadline_misses
                );
                println!(
                    "safety stops {}, safety-field interventions {}, escape cycles {}, detour cycles {}, reverse limits {}, unsafe episodes {}; links corrupted {} and dropped {} bytes; controller rejected {} base bytes and {} scans",
                    r.safety_stops,
                    r.safety_interventions,
                    r.escapes,
                    r.detours,
                    r.reverse_limits,
                    r.unsafe_episodes,
                    r.corrupted_bytes,
                    r.dropped_bytes,
                    r.rejected_base_bytes,
                    r.rejected_scans
                );
            }
            if r.unsafe_episodes > 0 {
                return Err("the base moved while a safety stop held".into());
            }
            if let Some(budget) = budget_ms
                && r.timing.p99_ms > budget
            {
                return Err(format!(
                    "p99 cycle time {:.3} ms exceeds the budget of {budget} ms",
                    r.timing.p99_ms
                )
                .into());
            }
        }
        Command::Kobuki(KobukiCommand::Encode { v, w }) => {
            let (control, bytes) = tools::kobuki_encode(v, w);
            println!("{}", tools::hex(&bytes));
            eprintln!("speed {} mm/s, radius {} mm", control.speed, control.radius);
        }
        Command::Kobuki(KobukiCommand::Decode { raw }) => {
            let input = stdin_bytes()?;
            let bytes = if raw { input } else { tools::parse_hex(&input)? };
            for value in tools::kobuki_decode(&bytes) {
                println!("{value}");
            }
        }
        Command::Scip(ScipCommand::Decode) => {
            for value in tools::scip_decode(&stdin_bytes()?) {
                println!("{value}");
            }
        }
        Command::Pil { policy, f32_policy, samples, seed, json } => {
            let report = pil::run(
                &firmware_sim::cortex_m::CortexM::default_for_repo(),
                &policy,
                &f32_policy,
                samples,
                seed,
            )?;
            if json {
                println!("{}", serde_json::to_string(&report)?);
            } else {
                print_pil(&report);
            }
            if !report.within_budget {
                return Err("the int8 image is not bit-exact or over a budget".into());
            }
        }
        Command::Hil {
            policy,
            maps,
            episodes,
            jobs,
            time_limit,
            faults,
            seed,
            silent_laser,
            record,
            json,
        } => {
            let time_limit = std::time::Duration::try_from_secs_f64(time_limit)
                .map_err(|e| format!("--time-limit {time_limit}: {e}"))?;
            let config = hil::HilConfig {
                maps,
                episodes,
                jobs,
                time_limit,
                devices: Devices { kobuki: true, laser: !silent_laser },
                faults: OutputFaults { faults: Faults::parse(&faults)?, seed },
            };
            let progress =
                |k: usize, n: usize, map: &str, outcome: navsim::sim::env::Outcome, seconds: f64| {
                    eprintln!("episode {k}/{n} ({map}): {outcome:?} after {seconds:.1} s");
                };
            let laser = navsim::sim::LaserSpec::UTM30LX;
            let mut recording = record.as_deref().map(|path| Recording::create(path, &laser)).transpose()?;
            let setup = firmware_sim::cortex_m::CortexM::default_for_repo();
            let report = hil::run(&setup, &policy, &config, &progress, recording.as_mut())?;
            if let Some(recording) = recording {
                recording.finish()?;
            }
            if json {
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
        }
        Command::Drive { kobuki, laser, policy, goal, time_limit, layers, record, json } => {
            let file = WeightsFile::read(&policy)?;
            let policy = file.policy()?;
            let laser_spec = navsim::sim::LaserSpec::UTM30LX;
            let mut recording =
                record.as_deref().map(|path| Recording::on_robot(path, &laser_spec)).transpose()?;
            let time_limit = std::time::Duration::try_from_secs_f64(time_limit)
                .map_err(|e| format!("--time-limit {time_limit}: {e}"))?;
            let options =
                drive::DriveOptions { time_limit, layers: layers.config(), ..drive::DriveOptions::to(goal) };
            let mut kobuki = Serial::open(&kobuki, KOBUKI_BAUD)?;
            let mut laser = Serial::open(&laser, KOBUKI_BAUD)?;
            install_stop_handler()?;
            // SAFETY: isatty only inspects the descriptor.
            let terminal = unsafe { libc::isatty(2) } == 1;
            let goal = [f64::from(goal[0]), f64::from(goal[1])];
            let summary = drive::drive(&mut kobuki, &mut laser, policy, options, &STOP_REQUESTED, |s| {
                print_status(s, terminal);
                if let Some(recording) = recording.as_mut() {
                    let pose = [f64::from(s.pose.x), f64::from(s.pose.y), f64::from(s.pose.heading)];
                    let policy = s.cycle.action.map(|a| (a.v, a.omega));
                    let time_ns = (s.elapsed_s * 1e9) as u64;
                    let sent = firmware_sim::sil::run::sent_of(&s.cycle);
                    recording.period_at(time_ns, s.scan, pose, goal, policy, sent, s.cycle.state.name());
                }
            });
            if terminal {
                eprintln!();
            }
            if let Some(recording) = recording {
                recording.finish()?;
            }
            let summary = summary?;
            let c = summary.counters;
            if json {
                println!(
                    "{}",
                    serde_json::json!({
                        "end": format!("{:?}", summary.end),
                        "seconds": summary.seconds,
                        "distance_to_goal": summary.distance_to_goal,
                        "pose": [summary.pose.x, summary.pose.y, summary.pose.heading],
                        "cycles": c.cycles,
                        "safety_stops": c.safety_stops,
                        "safety_interventions": c.safety_interventions,
                        "escapes": c.escapes,
                        "detours": c.detours,
                        "reverse_limits": c.reverse_limits,
                        "policy_errors": c.policy_errors,
                        "feedback_packets": c.feedback_packets,
                        "dropped_base_bytes": c.dropped_base_bytes,
                        "scans": c.scans,
                        "rejected_scans": c.rejected_scans,
                        "bytes_from_kobuki": summary.bytes[0],
                        "bytes_from_laser": summary.bytes[1],
                        "bytes_to_kobuki": summary.bytes[2],
                    })
                );
            }
            eprintln!(
                "{:?} after {:.1} s, {:.2} m from the goal by odometry; the base was sent a stop",
                summary.end, summary.seconds, summary.distance_to_goal
            );
            if summary.end == drive::DriveEnd::TimeLimit {
                return Err("the time limit passed before the goal was reached".into());
            }
        }
        Command::VirtualRobot { map, start } => {
            let world = navsim::maps::resolve_world(&map)?;
            let start = match start {
                Some(pose) => pose,
                None => navsim::pairs::evaluation_set(&map, &world)?
                    .first()
                    .map(|pair| pair.start)
                    .ok_or_else(|| format!("{map} has no evaluation pairs: give --start"))?,
            };
            let robot = VirtualRobot::start(world, start, Devices::default())?;
            install_stop_handler()?;
            println!("kobuki {}\nlaser {}", robot.kobuki_path, robot.laser_path);
            eprintln!("virtual robot in {map} at {start:?}: Ctrl-C ends it");
            while !STOP_REQUESTED.load(Ordering::Relaxed) && !robot.is_finished() {
                std::thread::sleep(std::time::Duration::from_millis(50));
            }
            let log = robot.stop()?;
            println!(
                "{}",
                serde_json::json!({
                    "pose": log.pose,
                    "crashed": log.crashed,
                    "commands": log.commands.len(),
                    "feedback_bytes": log.feedback_bytes,
                    "scan_bytes": log.scan_bytes,
                })
            );
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("firmware-sim: {e}");
            ExitCode::FAILURE
        }
    }
}
