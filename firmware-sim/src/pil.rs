//! `firmware-sim pil`: builds the Cortex-M4F image of `firmware/pil` with the project's
//! Debian toolchain, runs it in qemu-system-arm (mps2-an386), checks that its int8 outputs are
//! bit-identical to the host's, and reports instructions per stage, flash and RAM against the
//! budgets.
//!
//! Instructions are counted with QEMU's `-icount shift=0` (one instruction per nanosecond of
//! virtual time) and SysTick on the 25 MHz core clock: one tick is 40 instructions, so each
//! stage is exact to +/-40 instructions.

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
/// Budget: flash for code and weights, bytes.
pub const FLASH_BUDGET: u64 = 512 * 1024;
/// Budget: RAM for data, bss and stack, bytes.
pub const RAM_BUDGET: u64 = 64 * 1024;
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
    /// Whether every output is bit-identical to the host runtime's.
    pub bit_exact: bool,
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
    /// Whether the int8 image meets every budget and is bit-exact.
    pub within_budget: bool,
}

/// Why the PIL stage could not run.
#[derive(Debug)]
pub struct PilError(pub String);

impl std::fmt::Display for PilError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for PilError {}

fn err(message: impl Into<String>) -> PilError {
    PilError(message.into())
}

/// Where things are.
#[derive(Clone, Debug)]
pub struct PilSetup {
    /// Repository root (holds `firmware/pil`).
    pub repo: PathBuf,
    /// Toolchain folder made by `scripts/install-cortex-m-toolchain.sh`.
    pub toolchain: PathBuf,
    /// Build folder.
    pub target_dir: PathBuf,
}

impl PilSetup {
    /// The repository this binary was built from and the toolchain in `CORTEX_M_HOME` (or
    /// the installer's default).
    pub fn default_for_repo() -> Self {
        let repo = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
        let toolchain = std::env::var_os("CORTEX_M_HOME").map(PathBuf::from).unwrap_or_else(|| {
            let cache = std::env::var_os("XDG_CACHE_HOME").map(PathBuf::from).unwrap_or_else(|| {
                PathBuf::from(std::env::var_os("HOME").unwrap_or_default()).join(".cache")
            });
            cache.join("rinav/cortex-m")
        });
        let target_dir = repo.join("target/pil");
        PilSetup { repo, toolchain, target_dir }
    }

    fn tool(&self, name: &str) -> Result<PathBuf, PilError> {
        let path = self.toolchain.join("bin").join(name);
        if path.exists() {
            Ok(path)
        } else {
            Err(err(format!(
                "{} not found: install the Cortex-M toolchain with scripts/install-cortex-m-toolchain.sh \
                 (or set CORTEX_M_HOME)",
                path.display()
            )))
        }
    }
}

/// The embedded inputs: u32 count, then per sample 1080 f32 ranges and the f32 target.
pub fn encode_inputs(samples: &[Sample]) -> Vec<u8> {
    let mut bytes = (samples.len() as u32).to_le_bytes().to_vec();
    for s in samples {
        for r in s.scan.iter().chain([&s.target.x, &s.target.y]) {
            bytes.extend_from_slice(&r.to_le_bytes());
        }
    }
    bytes
}

/// Parsed output of one run.
#[derive(Debug, Default)]
struct Run {
    decode_ticks: u64,
    outputs: Vec<(u32, u32)>,
    observe_ticks: Vec<u64>,
    layer_ticks: Vec<Vec<u64>>,
    stack: u64,
}

fn parse_run(text: &str) -> Result<Run, PilError> {
    let mut run = Run::default();
    let mut done = false;
    let number = |s: Option<&str>, what: &str| -> Result<u64, PilError> {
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
            Some("stack") => run.stack = number(words.next(), "stack")?,
            Some("done") => done = true,
            Some("error") => return Err(err(format!("the image reported: {line}"))),
            _ => {}
        }
    }
    if done { Ok(run) } else { Err(err(format!("the image did not finish:\n{text}"))) }
}

fn build(setup: &PilSetup, weights: &Path, inputs: &Path, kind: &str) -> Result<PathBuf, PilError> {
    let cargo = setup.tool("deb-cargo")?;
    // One build folder for both images: the second build recompiles only the image crate.
    let target_dir = &setup.target_dir;
    let output = Command::new(cargo)
        .args(["build", "--release", "--quiet"])
        .current_dir(setup.repo.join("firmware/pil"))
        .env("PIL_WEIGHTS", weights)
        .env("PIL_INPUTS", inputs)
        .env("CARGO_TARGET_DIR", target_dir)
        .output()
        .map_err(|e| err(format!("cannot run the Cortex-M cargo: {e}")))?;
    if !output.status.success() {
        return Err(err(format!(
            "building the {kind} image failed:\n{}",
            String::from_utf8_lossy(&output.stderr)
        )));
    }
    Ok(target_dir.join("thumbv7em-none-eabihf/release/pil-image"))
}

fn run_qemu(setup: &PilSetup, elf: &Path) -> Result<String, PilError> {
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

/// (flash without the inputs, RAM without the stack) from `arm-none-eabi-size -A`.
fn sizes(setup: &PilSetup, elf: &Path, inputs_len: u64) -> Result<(u64, u64), PilError> {
    let out = Command::new(setup.tool("arm-none-eabi-size")?)
        .arg("-A")
        .arg(elf)
        .output()
        .map_err(|e| err(format!("cannot run arm-none-eabi-size: {e}")))?;
    let text = String::from_utf8_lossy(&out.stdout);
    let size_of = |name: &str| {
        text.lines()
            .find_map(|l| {
                let mut w = l.split_whitespace();
                (w.next() == Some(name)).then(|| w.next().and_then(|s| s.parse::<u64>().ok())).flatten()
            })
            .unwrap_or(0)
    };
    let flash = size_of(".vector_table") + size_of(".text") + size_of(".rodata") + size_of(".data");
    let ram = size_of(".data") + size_of(".bss") + size_of(".uninit");
    Ok((flash.saturating_sub(inputs_len), ram))
}

/// The host's outputs on the same samples, as bits.
fn host_outputs(weights: &[u8], samples: &[Sample]) -> Result<Vec<(u32, u32)>, PilError> {
    let policy = Policy::from_bytes(weights).map_err(|e| err(format!("weights: {e}")))?;
    let mut ws = DefaultWorkspace::new();
    samples
        .iter()
        .map(|s| {
            let (a, _) =
                policy.step(&s.scan, s.target, &mut ws).map_err(|e| err(format!("host step: {e}")))?;
            Ok((a.v.to_bits(), a.omega.to_bits()))
        })
        .collect()
}

fn mean(values: impl Iterator<Item = u64>, n: usize) -> u64 {
    values.sum::<u64>() / n.max(1) as u64
}

fn measure(
    setup: &PilSetup,
    weights: &Path,
    inputs: &Path,
    samples: &[Sample],
    kind: &str,
) -> Result<ImageReport, PilError> {
    let bytes = std::fs::read(weights).map_err(|e| err(format!("{}: {e}", weights.display())))?;
    let elf = build(setup, weights, inputs, kind)?;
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
    let (flash, ram) = sizes(setup, &elf, inputs_len)?;
    Ok(ImageReport {
        weights: weights.display().to_string(),
        stages: Stages { observe, layers: layer_means, total },
        decode_instructions: run.decode_ticks * INSTRUCTIONS_PER_TICK,
        flash_bytes: flash,
        ram_bytes: ram + run.stack,
        stack_bytes: run.stack,
        bit_exact: host_outputs(&bytes, samples)? == run.outputs,
    })
}

/// Builds and runs both images on `count` synthetic samples from `seed`.
pub fn run(
    setup: &PilSetup,
    int8: &Path,
    f32: &Path,
    count: usize,
    seed: u64,
) -> Result<PilReport, PilError> {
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
    std::fs::create_dir_all(&setup.target_dir).map_err(|e| err(e.to_string()))?;
    let inputs = setup.target_dir.join("inputs.bin");
    navsim::files::write_atomically(&inputs, &encode_inputs(&samples)).map_err(|e| err(e.to_string()))?;
    let absolute = |p: &Path| std::fs::canonicalize(p).map_err(|e| err(format!("{}: {e}", p.display())));
    let int8_report = measure(setup, &absolute(int8)?, &inputs, &samples, "int8")?;
    let f32_report = measure(setup, &absolute(f32)?, &inputs, &samples, "f32")?;
    let within_budget = int8_report.bit_exact
        && int8_report.stages.total <= STEP_INSTRUCTION_BUDGET
        && int8_report.flash_bytes <= FLASH_BUDGET
        && int8_report.ram_bytes <= RAM_BUDGET;
    Ok(PilReport {
        bit_exact: int8_report.bit_exact,
        instructions_per_step_int8: int8_report.stages.total,
        instructions_per_step_f32: f32_report.stages.total,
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
        let text = "decode 100\nsample 0 3d4db000 bea33000 421 5328 19518 2132 19\nstack 5872\ndone\n";
        let run = parse_run(text).unwrap();
        assert_eq!(run.decode_ticks, 100);
        assert_eq!(run.outputs, vec![(0x3d4d_b000, 0xbea3_3000)]);
        assert_eq!(run.layer_ticks, vec![vec![5328, 19518, 2132, 19]]);
        assert_eq!(run.stack, 5872);
        assert!(parse_run("decode 1\n").is_err(), "an unfinished run is an error");
        assert!(parse_run("error weights bad\n").is_err());
    }

    #[test]
    fn inputs_layout() {
        let samples = synthetic::samples(2, 3);
        let bytes = encode_inputs(&samples);
        assert_eq!(bytes.len(), 4 + 2 * 4 * 1082);
        assert_eq!(&bytes[..4], &2u32.to_le_bytes());
        let x = f32::from_le_bytes(bytes[4 + 4 * 1080..4 + 4 * 1081].try_into().unwrap());
        assert_eq!(x, samples[0].target.x);
    }
}
