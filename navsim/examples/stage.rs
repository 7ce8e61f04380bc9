//! Real Stage 4.1.1 through `tools/stage-reference` (a development tool: nothing a user runs
//! or CI runs needs Stage). See `tools/stage-reference/README.md`.
//!
//! ```sh
//! S=tools/stage-reference/build; W=$S/world/stage/train_env.world
//! cargo run --release -p navsim --example stage -- record $S/stage-reference $W navsim/tests/data/stage
//! cargo run --release -p navsim --example stage -- episodes $S/stage-reference $W POLICY MAPS EPISODES OUT.json [TRACE_PAIR TRACE.jsonl]
//! ```
//!
//! `record` writes `scans.jsonl` (the 1080 ranges, millimetres, at poses drawn in `tm123`) and
//! `motion.jsonl` (command sequences, each command held for two `interval_sim` updates = 0.2 s,
//! with the pose and stall flag after each).
//!
//! `episodes` runs a weights file in Stage on the first EPISODES fixed pairs of each map (seed
//! rooms only: Stage holds the seed world), with the evaluation rules of `trainer eval` (a
//! stall is a crash, 0.1 m goal tolerance, 1500 steps), and writes the outcomes as JSON:
//! `{"MAP": ["success" | "timeout" | "crash", ...]}`. With TRACE_PAIR `MAP:K` it also writes
//! that episode step by step (pose, command, stall) as JSON lines.

use navsim::maps::resolve_map;
use navsim::pairs;
use navsim::sim::env::{EVALUATION_TIMEOUT, GOAL_TOLERANCE, target_in_robot_frame};
use navsim::sim::robot::STAGE_UPDATES;
use navsim::sim::world::World;
use policy_core::Policy;
use policy_core::mlp::DefaultWorkspace;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Stdio};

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

fn start(binary: &str, world_file: &str) -> (Stage, std::process::Child) {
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
    (stage, child)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("record") if args.len() == 4 => record(&args[1], &args[2], &args[3]),
        Some("episodes") if args.len() == 7 || args.len() == 9 => episodes(&args[1..]),
        _ => {
            eprintln!(
                "usage: stage record STAGE_REFERENCE WORLD OUT_DIR | stage episodes STAGE_REFERENCE WORLD POLICY MAPS EPISODES OUT.json [MAP:K TRACE.jsonl]"
            );
            std::process::exit(2);
        }
    }
}

fn record(binary: &str, world_file: &str, out: &str) {
    let (mut stage, mut child) = start(binary, world_file);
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

/// Runs a policy in Stage on the fixed pairs; see the module comment.
fn episodes(args: &[String]) {
    let [binary, world_file, policy_path, maps, episodes, out] = &args[..6] else { unreachable!() };
    let trace_at: Option<(String, usize, String)> = args.get(6).map(|at| {
        let (map, k) = at.split_once(':').expect("TRACE_PAIR is MAP:K");
        (map.to_string(), k.parse().expect("K"), args[7].clone())
    });
    let episodes: usize = episodes.parse().expect("EPISODES");
    let bytes = std::fs::read(policy_path).expect("read policy");
    let policy = Policy::from_bytes(&bytes).expect("weights file");
    let (mut stage, mut child) = start(binary, world_file);
    let mut ws = DefaultWorkspace::new();
    let mut report = serde_json::Map::new();
    for map in maps.split(',') {
        let world = World::new(map, resolve_map(map).expect("map").grid);
        let pairs = pairs::evaluation_set(map, &world).expect("pairs");
        let mut outcomes = Vec::new();
        for (k, pair) in pairs.iter().take(episodes).enumerate() {
            let tracing = trace_at.as_ref().is_some_and(|(m, i, _)| m == map && *i == k);
            let mut trace = String::new();
            stage.pose(pair.start);
            let mut state = stage.step(0.0, 0.0, 1);
            let mut outcome = "timeout";
            let mut previous = policy_core::Action::STOP;
            for _ in 0..EVALUATION_TIMEOUT {
                let [x, y, heading, _] = state;
                let target = target_in_robot_frame([x, y, heading], pair.target);
                let scan: Vec<f32> = stage.scan().iter().map(|&r| r as f32).collect();
                let (v, w) = match policy.step(&scan, target, previous, &mut ws) {
                    Ok((a, _)) => (f64::from(a.v), f64::from(a.omega)),
                    Err(_) => (0.0, 0.0),
                };
                previous = policy_core::Action { v: v as f32, omega: w as f32 };
                state = stage.step(v, w, STAGE_UPDATES);
                if tracing {
                    trace += &format!(
                        "{{\"pose\": [{x:?}, {y:?}, {heading:?}], \"command\": [{v:?}, {w:?}], \"after\": [{:?}, {:?}, {:?}, {}]}}\n",
                        state[0], state[1], state[2], state[3]
                    );
                }
                if state[3] == 1.0 {
                    outcome = "crash";
                    break;
                }
                if (pair.target[0] - state[0]).hypot(pair.target[1] - state[1]) <= GOAL_TOLERANCE {
                    outcome = "success";
                    break;
                }
            }
            if let Some((_, _, path)) = trace_at.as_ref().filter(|_| tracing) {
                std::fs::write(path, trace).expect("write trace");
            }
            outcomes.push(serde_json::Value::from(outcome));
        }
        report.insert(map.to_string(), serde_json::Value::Array(outcomes));
    }
    std::fs::write(out, serde_json::to_string(&report).expect("json")).expect("write outcomes");
    stage.ask("quit");
    let _ = child.wait();
}
