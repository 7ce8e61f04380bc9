//! Records reference data from real Stage 4.1.1 through `tools/stage-reference` (a development
//! tool: nothing a user runs or CI runs needs Stage). See `tools/stage-reference/README.md`.
//!
//! ```sh
//! cargo run --release -p trainer --example stage_record -- \
//!     tools/stage-reference/build/stage-reference tools/stage-reference/build/world/stage/train_env.world \
//!     trainer/tests/data/stage
//! ```
//!
//! Writes `scans.jsonl` (the 1080 ranges, millimetres, at poses drawn in `tm123`) and
//! `motion.jsonl` (command sequences, each command held for two `interval_sim` updates = 0.2 s,
//! with the pose and stall flag after each).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Stdio};
use trainer::maps::resolve_map;
use trainer::sim::pairs;
use trainer::sim::world::World;

/// Scan poses and motion sequences recorded.
const SCAN_POSES: usize = 64;
const SEQUENCES: usize = 40;
const COMMANDS: usize = 30;
/// Seed of the poses and commands.
const SEED: u64 = 2018;

struct Stage {
    input: std::process::ChildStdin,
    output: BufReader<std::process::ChildStdout>,
}

impl Stage {
    fn ask(&mut self, request: &str) -> String {
        writeln!(self.input, "{request}").expect("write to stage-reference");
        self.input.flush().expect("flush");
        let mut line = String::new();
        self.output.read_line(&mut line).expect("read from stage-reference");
        assert!(!line.starts_with("error"), "{request}: {line}");
        line.trim().to_string()
    }

    fn pose(&mut self, pose: [f64; 3]) {
        self.ask(&format!("pose {:.17} {:.17} {:.17}", pose[0], pose[1], pose[2]));
    }

    /// Holds (v, w) for `updates` updates; the pose and stall after.
    fn step(&mut self, v: f64, w: f64, updates: usize) -> [f64; 4] {
        let reply = self.ask(&format!("step {v:.17} {w:.17} {updates}"));
        let fields: Vec<f64> = reply.split_whitespace().map(|f| f.parse().expect("number")).collect();
        [fields[0], fields[1], fields[2], fields[3]]
    }

    fn scan(&mut self) -> Vec<f64> {
        let reply = self.ask("scan");
        let mut fields: Vec<f64> = reply.split_whitespace().map(|f| f.parse().expect("number")).collect();
        let count = fields.pop().expect("count") as usize;
        assert_eq!(fields.len(), count);
        fields
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [binary, world_file, out] = args.as_slice() else {
        eprintln!("usage: stage_record STAGE_REFERENCE WORLD_FILE OUT_DIR");
        std::process::exit(2);
    };
    let mut child = Command::new(binary)
        .arg(world_file)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("start stage-reference");
    let mut stage = Stage {
        input: child.stdin.take().expect("stdin"),
        output: BufReader::new(child.stdout.take().expect("stdout")),
    };
    // Skip Stage's loading banner.
    let mut line = String::new();
    while line.trim() != "ready" {
        line.clear();
        assert!(stage.output.read_line(&mut line).expect("read banner") > 0, "stage-reference exited");
    }
    std::fs::create_dir_all(out).expect("out dir");
    let world = World::new("tm123", resolve_map("tm123").expect("tm123").grid);
    let starts = pairs::generate(&world, SCAN_POSES + SEQUENCES, SEED).expect("poses");

    let mut scans = String::new();
    for pair in &starts[..SCAN_POSES] {
        stage.pose(pair.start);
        let [x, y, a, _] = stage.step(0.0, 0.0, 1);
        let ranges: Vec<String> =
            stage.scan().iter().map(|r| format!("{}", (r * 1000.0).round() as i64)).collect();
        scans += &format!("{{\"pose\": [{x:?}, {y:?}, {a:?}], \"ranges_mm\": [{}]}}\n", ranges.join(", "));
    }
    std::fs::write(format!("{out}/scans.jsonl"), scans).expect("write scans");

    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    let mut motion = String::new();
    for (k, pair) in starts[SCAN_POSES..].iter().enumerate() {
        stage.pose(pair.start);
        let start = stage.step(0.0, 0.0, 1);
        // Every fourth sequence asks for more than the base's limits (v beyond 0.7 m/s, |w|
        // beyond 180 deg/s) to record Stage's clipping; the others stay within.
        let (v_hi, w_hi) = if k % 4 == 3 { (1.2, 4.5) } else { (0.7, 1.5) };
        let mut commands = Vec::new();
        let mut poses = Vec::new();
        for _ in 0..COMMANDS {
            let (v, w) = (rng.random_range(-0.1..v_hi), rng.random_range(-w_hi..w_hi));
            let [x, y, a, stalled] = stage.step(v, w, 2);
            commands.push(format!("[{v:?}, {w:?}]"));
            poses.push(format!("[{x:?}, {y:?}, {a:?}, {stalled}]"));
        }
        motion += &format!(
            "{{\"start\": [{:?}, {:?}, {:?}], \"commands\": [{}], \"poses\": [{}]}}\n",
            start[0],
            start[1],
            start[2],
            commands.join(", "),
            poses.join(", ")
        );
    }
    std::fs::write(format!("{out}/motion.jsonl"), motion).expect("write motion");
    stage.ask("quit");
    let _ = child.wait();
}
