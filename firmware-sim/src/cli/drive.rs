//! `firmware-sim drive`: the firmware's controller on this computer drives a real TurtleBot2
//! (or a `virtual-robot`) over its serial ports to a goal.

use super::STOP_REQUESTED;
use crate::serial::{KOBUKI_BAUD, Serial};
use crate::{WeightsFile, drive};
use controller::layers::LayerSelection;
use navsim::evaluation::LayerCounts;
use navsim::numbers::parse_numbers;
use navsim::rollout::Recording;
use std::path::PathBuf;

/// `firmware-sim drive`.
#[derive(clap::Args)]
pub struct DriveArgs {
    /// The Kobuki's serial port (its USB-serial adapter, e.g. /dev/ttyUSB0; or a
    /// `virtual-robot`'s).
    #[arg(long)]
    pub kobuki_port: PathBuf,
    /// The laser's serial port (e.g. /dev/ttyACM0).
    #[arg(long)]
    pub laser_port: PathBuf,
    /// The policy: a weights file.
    #[arg(long, default_value = "weights/default-int8.postcard")]
    pub policy: PathBuf,
    /// The goal, metres, in the start pose's frame: x ahead, y to the left.
    #[arg(long, value_parser = parse_goal, allow_hyphen_values = true)]
    pub goal: [f32; 2],
    /// Give up after this many seconds.
    #[arg(long, default_value_t = 300.0)]
    pub time_limit: f64,
    /// The controller's layers.
    #[arg(long, default_value = "all", value_name = "LAYERS", help = controller::layers::selection::HELP)]
    pub layers: LayerSelection,
    /// Record the drive as MCAP (every control cycle: the scan, the odometry pose, the
    /// goal, the command before and after the layers, the state; in the odom frame).
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// Print a JSON summary at the end.
    #[arg(long)]
    pub json: bool,
}

fn parse_goal(text: &str) -> Result<[f32; 2], String> {
    parse_numbers::<2>(text).map(|[x, y]| [x as f32, y as f32])
}

/// Drives to the goal with a status line on stderr; stops the base on the way out and fails
/// when the time limit passed first.
pub fn run(args: &DriveArgs) -> Result<(), Box<dyn std::error::Error>> {
    let file = WeightsFile::read(&args.policy)?;
    let policy = file.policy()?;
    let laser_spec = navsim::sim::LaserSpec::UTM30LX;
    let mut recording =
        args.record.as_deref().map(|path| Recording::on_robot(path, &laser_spec)).transpose()?;
    let time_limit = super::time_limit(args.time_limit)?;
    let options = drive::DriveOptions {
        time_limit,
        layers: args.layers.config(),
        ..drive::DriveOptions::to(args.goal)
    };
    let mut kobuki = Serial::open(&args.kobuki_port, KOBUKI_BAUD)?;
    let mut laser = Serial::open(&args.laser_port, KOBUKI_BAUD)?;
    super::install_stop_handler()?;
    // SAFETY: isatty only inspects the descriptor.
    let terminal = unsafe { libc::isatty(2) } == 1;
    let goal = [f64::from(args.goal[0]), f64::from(args.goal[1])];
    let summary = drive::drive(&mut kobuki, &mut laser, policy, options, &STOP_REQUESTED, |s| {
        print_status(s, terminal);
        if let Some(recording) = recording.as_mut() {
            let pose = [f64::from(s.pose.x), f64::from(s.pose.y), f64::from(s.pose.heading)];
            let policy = s.cycle.action.map(|a| (a.v, a.omega));
            let time_ns = (s.elapsed_s * 1e9) as u64;
            let sent = crate::sil::run::sent_of(&s.cycle);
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
    if args.json {
        // The layers' counts under the keys every evaluator's report uses.
        let mut json = serde_json::to_value(LayerCounts::from(&c))?;
        json.as_object_mut().ok_or("the layer counts are not a JSON object")?.extend(
            serde_json::json!({
                "end": format!("{:?}", summary.end),
                "seconds": summary.seconds,
                "distance_to_goal": summary.distance_to_goal,
                "pose": [summary.pose.x, summary.pose.y, summary.pose.heading],
                "steps": c.cycles,
                "safety_stops": c.safety_stops,
                "policy_errors": c.policy_errors,
                "feedback_packets": c.feedback_packets,
                "dropped_base_bytes": c.dropped_base_bytes,
                "scans": c.scans,
                "rejected_scans": c.rejected_scans,
                "bytes_from_kobuki": summary.bytes[0],
                "bytes_from_laser": summary.bytes[1],
                "bytes_to_kobuki": summary.bytes[2],
            })
            .as_object()
            .cloned()
            .unwrap_or_default(),
        );
        println!("{json}");
    }
    eprintln!(
        "{:?} after {:.1} s, {:.2} m from the goal by odometry; the base was sent a stop",
        summary.end, summary.seconds, summary.distance_to_goal
    );
    if summary.end == drive::DriveEnd::TimeLimit {
        return Err("the time limit passed before the goal was reached".into());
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
