//! `firmware-sim pil`: builds the Cortex-M4F image of `firmware/pil` with the project's
//! Debian toolchain, runs it in qemu-system-arm (mps2-an386), checks that its int8 outputs are
//! bit-identical to the host's, and reports instructions per stage, flash and RAM against the
//! budgets. The same build links `panic-check`, an image whose panic handler calls a symbol
//! that exists nowhere: it links only if no panic is reachable from the controller's cycle.
//!
//! Instructions are counted with QEMU's `-icount shift=0` (one instruction per nanosecond of
//! virtual time) and SysTick on the 25 MHz core clock: one tick is 40 instructions, so each
//! stage is exact to +/-40 instructions.

use crate::cortex_m::{CortexM, CortexMError, err, sizes};
use crate::sil::hokuyo::{self, VirtualHokuyo};
use crate::sil::kobuki::VirtualKobuki;
use crate::synthetic::{self, Sample};
use policy_core::mlp::DefaultWorkspace;
use policy_core::{NumericKind, Policy};
use serde::Serialize;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Instructions per SysTick tick: 25 MHz core clock, 1 instruction per ns under icount 0.
pub const INSTRUCTIONS_PER_TICK: u64 = 40;
/// Budget: instructions per int8 policy step (under 5% of 200 ms at 168 MHz, 2 cycles each).
pub const STEP_INSTRUCTION_BUDGET: u64 = 1_500_000;
/// Budget: instructions of the whole int8 control cycle (the largest over the samples).
pub const CYCLE_INSTRUCTION_BUDGET: u64 = 1_500_000;
/// Budget: flash for code and weights, bytes.
pub const FLASH_BUDGET: u64 = 512 * 1024;
/// Budget: RAM for data, bss and stack, bytes.
pub const RAM_BUDGET: u64 = 64 * 1024;
/// The symbol the panic check's handler calls (defined nowhere: the link fails if reachable).
const PANIC_CHECK_SYMBOL: &str = "reachable_panic_in_the_controller_cycle";
/// Longest a QEMU run may take.
const RUN_TIMEOUT: Duration = Duration::from_secs(120);

/// Instructions of one policy step by stage (means over the samples).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Stages {
    /// Pooling and normalisation of the scan and target (`obs::observe`).
    pub observe: u64,
    /// Each layer (the first includes quantising the input).
    pub layers: Vec<u64>,
    /// Their sum.
    pub total: u64,
}

/// Instructions of a control cycle's parts (means over the samples).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct CycleParts {
    /// One Kobuki feedback packet: the packet finder, odometry, the supervisor's hazards, and
    /// the framing of the answer.
    pub base_bytes: u64,
    /// One 1080-beam MD scan message: the SCIP decoder with its check characters.
    pub laser_bytes: u64,
    /// `Controller::tick`: the supervisor's verdict, the policy step (observation included),
    /// the safety field and the command's conversion.
    pub tick: u64,
}

/// Measurements of one image.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ImageReport {
    /// Weights file embedded.
    pub weights: String,
    /// Instructions per policy step, by stage.
    pub stages: Stages,
    /// Instructions to decode and check the weights file at boot (CRC over it included).
    pub decode_instructions: u64,
    /// Flash: vector table, code, read-only data and initialised data, without the embedded
    /// test scans.
    pub flash_bytes: u64,
    /// RAM: data, bss and the measured stack high-water mark.
    pub ram_bytes: u64,
    /// Of which stack.
    pub stack_bytes: u64,
    /// Whether every output is bit-identical to the host runtime's, and the int8 dot kernel
    /// agreed with the definition on every random row pair of its self-test.
    pub bit_exact: bool,
    /// Random row pairs of the kernel self-test (`policy_core::quant::kernel_self_test`) run
    /// on the target, and how many disagreed.
    pub kernel_self_test: (u64, u64),
    /// Instructions of one whole control cycle (mean over the samples): the 1080-beam scan's
    /// SCIP bytes decoded, a Kobuki feedback packet found and answered, the supervisor, the
    /// policy step and the safety field.
    pub cycle_instructions: u64,
    /// The largest of them.
    pub cycle_instructions_max: u64,
    /// The cycle by part (means).
    pub cycle_parts: CycleParts,
    /// Whether every cycle decided the command (state, speed, radius) the host's controller
    /// decides on the same bytes.
    pub cycle_bit_exact: bool,
}

/// The `pil` report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PilReport {
    /// int8 outputs bit-identical to the host int8 runtime on every sample.
    pub bit_exact: bool,
    /// Instructions per int8 policy step (observation, all layers).
    pub instructions_per_step_int8: u64,
    /// Instructions per f32 policy step.
    pub instructions_per_step_f32: u64,
    /// Instructions of the int8 image's whole control cycle (mean; see [`ImageReport`]).
    pub cycle_instructions: u64,
    /// Whether the int8 image's largest cycle is within [`CYCLE_INSTRUCTION_BUDGET`].
    pub cycle_within_budget: bool,
    /// Flash of the int8 image (code + weights), bytes.
    pub flash_bytes: u64,
    /// RAM of the int8 image (data + bss + stack high-water), bytes.
    pub ram_bytes: u64,
    /// Samples run.
    pub samples: usize,
    /// The int8 image.
    pub int8: ImageReport,
    /// The f32 image (measured; its weights alone exceed the flash budget).
    pub f32: ImageReport,
    /// Whether the int8 image is bit-exact (policy outputs and cycle commands) and meets the
    /// step, whole-cycle, flash and RAM budgets.
    pub within_budget: bool,
}

/// The embedded inputs: u32 count, then per sample 1080 f32 ranges, the f32 target (x, y) and
/// the f32 previous command (v, omega).
pub fn encode_inputs(samples: &[Sample]) -> Vec<u8> {
    let mut bytes = (samples.len() as u32).to_le_bytes().to_vec();
    for s in samples {
        for r in s.scan.iter().chain([&s.target.x, &s.target.y, &s.previous.v, &s.previous.omega]) {
            bytes.extend_from_slice(&r.to_le_bytes());
        }
    }
    bytes
}

/// The samples as the controller receives them on the robot: per sample a u32 length and the
/// SCIP 2.0 MD message of its scan (from the SIL's virtual Hokuyo, answering the controller's
/// start command), then a u32 length and one Kobuki feedback packet (from the virtual Kobuki,
/// standing at the origin).
pub fn encode_cycles(samples: &[Sample]) -> Vec<u8> {
    let mut bytes = Vec::new();
    let mut record = |part: &[u8]| {
        bytes.extend_from_slice(&(part.len() as u32).to_le_bytes());
        bytes.extend_from_slice(part);
    };
    let caster = navsim::sim::raycast::RayCaster::new(navsim::sim::Grid::free(20, 20, 0.05, [-0.5, -0.5]));
    let mut start = [0u8; 32];
    let start_len = controller::laser_start(&mut start).unwrap_or(0);
    for (k, sample) in samples.iter().enumerate() {
        let now = CYCLE_PERIOD_MS * (k as u64 + 1);
        let mut laser = VirtualHokuyo::default();
        laser.receive(&start[..start_len], now);
        laser.output.clear();
        laser.advance_with(now, || hokuyo::distances_of(&sample.scan));
        record(&laser.output);
        let mut base = VirtualKobuki::new([0.0, 0.0, 0.0]);
        base.advance(0, &caster);
        record(&base.output);
    }
    bytes
}

/// Milliseconds between the image's control cycles: the 5 Hz period.
const CYCLE_PERIOD_MS: u64 = 200;

/// What the host's controller decides on the same bytes, cycle by cycle, as the image runs them.
fn host_cycles(weights: &[u8], samples: &[Sample], cycles: &[u8]) -> Result<Vec<CycleCommand>, CortexMError> {
    let policy = Policy::from_bytes(weights).map_err(|e| err(format!("weights: {e}")))?;
    let mut controller: controller::Controller<'_> = controller::Controller::new(policy);
    let mut rest = cycles;
    let mut take = || -> Result<&[u8], CortexMError> {
        let (len, tail) = rest.split_first_chunk::<4>().ok_or_else(|| err("cycles truncated"))?;
        let len = u32::from_le_bytes(*len) as usize;
        let (record, tail) = tail.split_at_checked(len).ok_or_else(|| err("cycles truncated"))?;
        rest = tail;
        Ok(record)
    };
    let mut answer = [0u8; 64];
    let mut decided = Vec::new();
    for (k, sample) in samples.iter().enumerate() {
        let (scan, feedback) = (take()?, take()?);
        controller.set_goal(Some([sample.target.x, sample.target.y]));
        let now = CYCLE_PERIOD_MS * (k as u64 + 1);
        controller.on_kobuki_bytes(feedback, now, &mut answer);
        controller.on_laser_bytes(scan, now);
        let cycle = controller.tick(now).ok_or_else(|| err(format!("no control cycle at {now} ms")))?;
        decided.push((cycle.state.code(), cycle.command.speed, cycle.command.radius));
    }
    Ok(decided)
}

/// Parsed output of one run.
#[derive(Debug, Default)]
struct Run {
    decode_ticks: u64,
    outputs: Vec<(u32, u32)>,
    observe_ticks: Vec<u64>,
    layer_ticks: Vec<Vec<u64>>,
    /// Per control cycle: (state code, speed, radius), and the ticks of its parts (the base's
    /// bytes, the laser's bytes, `tick`).
    cycles: Vec<(CycleCommand, [u64; 3])>,
    /// The kernel self-test: (trials, mismatches).
    kernel: Option<(u64, u64)>,
    stack: u64,
}

/// What a control cycle decided: the state's code and the base command (speed mm/s, radius mm).
type CycleCommand = (u8, i16, i16);

fn parse_run(text: &str) -> Result<Run, CortexMError> {
    let mut run = Run::default();
    let mut done = false;
    let number = |s: Option<&str>, what: &str| -> Result<u64, CortexMError> {
        s.and_then(|s| s.parse().ok())
            .ok_or_else(|| err(format!("bad {what} in the image's output:\n{text}")))
    };
    for line in text.lines() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("decode") => run.decode_ticks = number(words.next(), "decode ticks")?,
            Some("sample") => {
                let _index = words.next();
                let hex = |w: Option<&str>| {
                    w.and_then(|w| u32::from_str_radix(w, 16).ok())
                        .ok_or_else(|| err(format!("bad output line from the image: {line}")))
                };
                let (v, w) = (hex(words.next())?, hex(words.next())?);
                run.outputs.push((v, w));
                run.observe_ticks.push(number(words.next(), "observe ticks")?);
                run.layer_ticks.push(words.map(|t| t.parse().unwrap_or(0)).collect());
            }
            Some("cycle") => {
                let _index = words.next();
                let mut field = || {
                    words
                        .next()
                        .and_then(|w| w.parse::<i64>().ok())
                        .ok_or_else(|| err(format!("bad cycle line: {line}")))
                };
                let (state, speed, radius) = (field()?, field()?, field()?);
                let parts = [field()?, field()?, field()?].map(|t| t.max(0) as u64);
                let command = (
                    u8::try_from(state).map_err(|_| err(format!("bad cycle line: {line}")))?,
                    i16::try_from(speed).map_err(|_| err(format!("bad cycle line: {line}")))?,
                    i16::try_from(radius).map_err(|_| err(format!("bad cycle line: {line}")))?,
                );
                run.cycles.push((command, parts));
            }
            Some("kernel") => {
                let trials = number(words.next(), "kernel trials")?;
                run.kernel = Some((trials, number(words.next(), "kernel mismatches")?));
            }
            Some("stack") => run.stack = number(words.next(), "stack")?,
            Some("done") => done = true,
            Some("error") => return Err(err(format!("the image reported: {line}"))),
            _ => {}
        }
    }
    if done { Ok(run) } else { Err(err(format!("the image did not finish:\n{text}"))) }
}

fn build(
    setup: &CortexM,
    weights: &Path,
    inputs: &Path,
    cycles: &Path,
    kind: &str,
) -> Result<PathBuf, CortexMError> {
    // One build folder for both images: the second build recompiles only the image crate.
    let env = [("PIL_WEIGHTS", weights), ("PIL_INPUTS", inputs), ("PIL_CYCLES", cycles)];
    let folder = setup.build("pil", "pil", "", &env).map_err(|stderr| {
        let why = if stderr.contains(PANIC_CHECK_SYMBOL) {
            " (a panic is reachable in the controller's cycle: firmware/pil/src/bin/panic-check.rs)"
        } else {
            ""
        };
        err(format!("building the {kind} images failed{why}:\n{stderr}"))
    })?;
    Ok(folder.join("pil-image"))
}

fn run_qemu(setup: &CortexM, elf: &Path) -> Result<String, CortexMError> {
    let mut child = Command::new(setup.tool("qemu-system-arm")?)
        .args(["-cpu", "cortex-m4", "-machine", "mps2-an386", "-nographic"])
        .args(["-semihosting-config", "enable=on,target=native", "-icount", "shift=0", "-kernel"])
        .arg(elf)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| err(format!("cannot start qemu: {e}")))?;
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().map_err(|e| err(e.to_string()))? {
            break status;
        }
        if start.elapsed() > RUN_TIMEOUT {
            let _ = child.kill();
            return Err(err(format!("qemu did not finish within {RUN_TIMEOUT:?}")));
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut out = String::new();
    if let Some(mut stdout) = child.stdout.take() {
        stdout.read_to_string(&mut out).map_err(|e| err(e.to_string()))?;
    }
    if !status.success() {
        return Err(err(format!("the image exited with {status}:\n{out}")));
    }
    Ok(out)
}

/// The host's outputs on the same samples, as bits.
fn host_outputs(weights: &[u8], samples: &[Sample]) -> Result<Vec<(u32, u32)>, CortexMError> {
    let policy = Policy::from_bytes(weights).map_err(|e| err(format!("weights: {e}")))?;
    let mut ws = DefaultWorkspace::new();
    samples
        .iter()
        .map(|s| {
            let (a, _) = policy
                .step(&s.scan, s.target, s.previous, &mut ws)
                .map_err(|e| err(format!("host step: {e}")))?;
            Ok((a.v.to_bits(), a.omega.to_bits()))
        })
        .collect()
}

fn mean(values: impl Iterator<Item = u64>, n: usize) -> u64 {
    values.sum::<u64>() / n.max(1) as u64
}

fn measure(
    setup: &CortexM,
    weights: &Path,
    (inputs, cycles): (&Path, &Path),
    samples: &[Sample],
    kind: &str,
) -> Result<ImageReport, CortexMError> {
    let bytes = std::fs::read(weights).map_err(|e| err(format!("{}: {e}", weights.display())))?;
    let cycle_bytes = std::fs::read(cycles).map_err(|e| err(format!("{}: {e}", cycles.display())))?;
    let elf = build(setup, weights, inputs, cycles, kind)?;
    let run = parse_run(&run_qemu(setup, &elf)?)?;
    if run.outputs.len() != samples.len() {
        return Err(err(format!("the image answered {} of {} samples", run.outputs.len(), samples.len())));
    }
    let n = samples.len();
    let layers = run.layer_ticks.first().map_or(0, Vec::len);
    let observe = mean(run.observe_ticks.iter().copied(), n) * INSTRUCTIONS_PER_TICK;
    let layer_means: Vec<u64> = (0..layers)
        .map(|l| {
            mean(run.layer_ticks.iter().map(|t| t.get(l).copied().unwrap_or(0)), n) * INSTRUCTIONS_PER_TICK
        })
        .collect();
    let total = observe + layer_means.iter().sum::<u64>();
    let inputs_len = std::fs::metadata(inputs).map(|m| m.len()).unwrap_or(0);
    let cycles_len = cycle_bytes.len() as u64;
    let (flash, ram) = sizes(setup, &elf)?;
    let flash = flash.saturating_sub(inputs_len + cycles_len);
    if run.cycles.len() != samples.len() {
        return Err(err(format!("the image ran {} of {} control cycles", run.cycles.len(), samples.len())));
    }
    let cycle_ticks = run.cycles.iter().map(|(_, t)| t.iter().sum::<u64>());
    let part = |k: usize| mean(run.cycles.iter().map(|(_, t)| t[k]), n) * INSTRUCTIONS_PER_TICK;
    let decided: Vec<CycleCommand> = run.cycles.iter().map(|(c, _)| *c).collect();
    let kernel = run.kernel.ok_or_else(|| err("the image reported no kernel self-test"))?;
    Ok(ImageReport {
        weights: weights.display().to_string(),
        stages: Stages { observe, layers: layer_means, total },
        decode_instructions: run.decode_ticks * INSTRUCTIONS_PER_TICK,
        flash_bytes: flash,
        ram_bytes: ram + run.stack,
        stack_bytes: run.stack,
        bit_exact: host_outputs(&bytes, samples)? == run.outputs && kernel.1 == 0,
        kernel_self_test: kernel,
        cycle_instructions: mean(cycle_ticks.clone(), n) * INSTRUCTIONS_PER_TICK,
        cycle_instructions_max: cycle_ticks.max().unwrap_or(0) * INSTRUCTIONS_PER_TICK,
        cycle_parts: CycleParts { base_bytes: part(0), laser_bytes: part(1), tick: part(2) },
        cycle_bit_exact: host_cycles(&bytes, samples, &cycle_bytes)? == decided,
    })
}

/// Builds and runs both images on `count` synthetic samples from `seed`.
pub fn run(
    setup: &CortexM,
    int8: &Path,
    f32: &Path,
    count: usize,
    seed: u64,
) -> Result<PilReport, CortexMError> {
    for (path, kind) in [(int8, NumericKind::Int8), (f32, NumericKind::F32)] {
        let bytes = std::fs::read(path).map_err(|e| err(format!("{}: {e}", path.display())))?;
        let numeric = Policy::from_bytes(&bytes)
            .map_err(|e| err(format!("{}: {e}", path.display())))?
            .model()
            .header()
            .numeric;
        if numeric != kind {
            return Err(err(format!("{} holds {numeric:?} weights, expected {kind:?}", path.display())));
        }
    }
    let samples = synthetic::samples(count, seed);
    let pil_dir = setup.target_dir.join("pil");
    std::fs::create_dir_all(&pil_dir).map_err(|e| err(e.to_string()))?;
    let inputs = pil_dir.join("inputs.bin");
    navsim::files::write_atomically(&inputs, &encode_inputs(&samples)).map_err(|e| err(e.to_string()))?;
    let cycles = pil_dir.join("cycles.bin");
    navsim::files::write_atomically(&cycles, &encode_cycles(&samples)).map_err(|e| err(e.to_string()))?;
    let absolute = |p: &Path| std::fs::canonicalize(p).map_err(|e| err(format!("{}: {e}", p.display())));
    let files = (inputs.as_path(), cycles.as_path());
    let int8_report = measure(setup, &absolute(int8)?, files, &samples, "int8")?;
    let f32_report = measure(setup, &absolute(f32)?, files, &samples, "f32")?;
    let within_budget = int8_report.bit_exact
        && int8_report.cycle_bit_exact
        && int8_report.stages.total <= STEP_INSTRUCTION_BUDGET
        && int8_report.cycle_instructions_max <= CYCLE_INSTRUCTION_BUDGET
        && int8_report.flash_bytes <= FLASH_BUDGET
        && int8_report.ram_bytes <= RAM_BUDGET;
    Ok(PilReport {
        bit_exact: int8_report.bit_exact,
        instructions_per_step_int8: int8_report.stages.total,
        instructions_per_step_f32: f32_report.stages.total,
        cycle_instructions: int8_report.cycle_instructions,
        cycle_within_budget: int8_report.cycle_instructions_max <= CYCLE_INSTRUCTION_BUDGET,
        flash_bytes: int8_report.flash_bytes,
        ram_bytes: int8_report.ram_bytes,
        samples: count,
        int8: int8_report,
        f32: f32_report,
        within_budget,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_image_protocol() {
        let text = "decode 100\nsample 0 3d4db000 bea33000 421 5328 19518 2132 19\ncycle 0 1 250 -1200 300 20000 9700\nkernel 3965 0 123\nstack 5872\ndone\n";
        let run = parse_run(text).unwrap();
        assert_eq!(run.cycles, vec![((1, 250, -1200), [300, 20000, 9700])]);
        assert_eq!(run.decode_ticks, 100);
        assert_eq!(run.outputs, vec![(0x3d4d_b000, 0xbea3_3000)]);
        assert_eq!(run.layer_ticks, vec![vec![5328, 19518, 2132, 19]]);
        assert_eq!(run.stack, 5872);
        assert_eq!(run.kernel, Some((3965, 0)));
        assert!(parse_run("decode 1\n").is_err(), "an unfinished run is an error");
        assert!(parse_run("error weights bad\n").is_err());
    }

    #[test]
    fn inputs_layout() {
        let samples = synthetic::samples(2, 3);
        let bytes = encode_inputs(&samples);
        assert_eq!(bytes.len(), 4 + 2 * 4 * 1084);
        assert_eq!(&bytes[..4], &2u32.to_le_bytes());
        let at = |i: usize| f32::from_le_bytes(bytes[4 + 4 * i..8 + 4 * i].try_into().unwrap());
        assert_eq!(at(1080), samples[0].target.x);
        assert_eq!(at(1083), samples[0].previous.omega);
        assert_eq!(at(1084 + 1082), samples[1].previous.v);
    }
}
