//! Hardware in the loop: the board image (firmware/board) in QEMU's netduinoplus2 against the
//! virtual Kobuki and Hokuyo. These need the Cortex-M toolchain
//! (scripts/install-cortex-m-toolchain.sh), so they are ignored in the plain test run; CI
//! installs the toolchain and runs them with `--include-ignored`.

use controller::State;
use controller::supervisor::Stops;
use firmware_sim::cortex_m::CortexM;
use firmware_sim::hil::episode::{EpisodeSetup, HilEpisode, run_episode};
use firmware_sim::hil::{self, HilConfig};
use firmware_sim::sil::link::Faults;
use firmware_sim::sil::realtime::{Devices, OutputFaults};
use navsim::maps::resolve_map;
use navsim::pairs;
use navsim::rollout::Recording;
use navsim::sim::LaserSpec;
use navsim::sim::env::Outcome;
use navsim::sim::world::World;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

fn weights() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../weights/default-int8.postcard")
}

fn setup(devices: Devices, faults: OutputFaults, seconds: u64) -> EpisodeSetup {
    let cortex = CortexM::default_for_repo();
    let image = hil::build_image(&cortex, &weights()).unwrap();
    EpisodeSetup {
        qemu: cortex.toolchain.join("bin/qemu-system-arm"),
        image,
        devices,
        faults,
        time_limit: Duration::from_secs(seconds),
        record: false,
    }
}

fn first_pair(name: &str) -> (World, pairs::Pair) {
    let map = resolve_map(name).unwrap();
    let world = World::new(map.name.clone(), map.grid);
    let pair = pairs::evaluation_set(name, &world).unwrap()[0];
    (world, pair)
}

/// The image kept running: no fault, no reset, its clock never stopped, QEMU still up.
fn assert_image_survived(episode: &HilEpisode) {
    let t = &episode.telemetry;
    assert_eq!(t.faults, 0, "the image's panic handler ran");
    assert_eq!(t.resets(), 0, "the image reset");
    assert!(!episode.image_stalled, "the image's clock stopped");
    assert!(episode.image_alive, "QEMU exited");
    assert!(t.busy_cycles.len() >= 5, "only {} control periods reported", t.busy_cycles.len());
}

#[test]
#[ignore = "needs the Cortex-M toolchain (scripts/install-cortex-m-toolchain.sh); CI runs it"]
fn the_image_drives_the_virtual_robot_to_the_goal_within_its_budgets_and_its_run_is_recorded() {
    let config = HilConfig { maps: vec!["maze".into()], episodes: 2, ..HilConfig::default() };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("hil.mcap");
    let mut recording = Recording::create(&path, &LaserSpec::UTM30LX).unwrap();
    let report = hil::run(
        &CortexM::default_for_repo(),
        &weights(),
        &config,
        &|_, _, _, _, _| {},
        Some(&mut recording),
    )
    .unwrap();
    recording.finish().unwrap();
    check_recording(&path, &report);
    let (image, simulator) = (&report.evaluation.overall, &report.simulator.overall);
    assert_eq!(image.episodes, 2);
    assert_eq!(simulator.success, 1.0, "trainer eval reaches both goals: {report:?}");
    // The image runs on its own clock against devices on it, not in lockstep with the
    // simulator, so an episode can end differently; both failing would be a broken loop.
    assert!(image.success >= 0.5, "the image reaches neither goal: {report:?}");
    // One heartbeat per 200 ms period on the image's clock, and a path driven that the
    // expert's on the same pairs bounds from below (lambda_d at least about 1).
    assert!(image.steps > 20, "{} heartbeats after the goal", image.steps);
    assert!(image.lambda_d.is_none_or(|d| d > 0.9), "lambda_d {:?}", image.lambda_d);
    assert_eq!(
        (report.image_faults, report.watchdog_resets, report.image_exits, report.image_stalls),
        (0, 0, 0, 0)
    );
    assert!(report.cycles > 20);
    // A period holds one policy step (0.84 M instructions in PIL), so it cannot cost less.
    assert!(
        (800_000..3_000_000).contains(&report.cycle_instructions_p50),
        "p50 {} instructions",
        report.cycle_instructions_p50
    );
    assert!(report.flash_bytes <= 512 * 1024 && report.ram_bytes <= 64 * 1024, "{report:?}");
    assert!(report.bytes.kobuki_commands > 100 && report.bytes.laser_in > 100_000, "{:?}", report.bytes);
}

#[test]
#[ignore = "needs the Cortex-M toolchain (scripts/install-cortex-m-toolchain.sh); CI runs it"]
fn garbage_and_lost_bytes_on_both_lines_never_bring_the_image_down() {
    // 2 % of the bytes from the base and the laser corrupted, 2 % dropped: most scans and many
    // feedback packets fail their checks.
    let faults = OutputFaults { faults: Faults::parse("corrupt=0.02,drop=0.02").unwrap(), seed: 7 };
    let (world, pair) = first_pair("maze");
    let episode = run_episode(&setup(Devices::default(), faults, 15), world, pair).unwrap();
    assert_image_survived(&episode);
    let [base, laser] = episode.robot.faults;
    assert!(base.corrupted > 10 && base.dropped > 10 && laser.corrupted > 100 && laser.dropped > 100);
    // Whatever happened, the controller answered: it kept commanding the base.
    assert!(episode.robot.commands.len() > 100, "{} commands", episode.robot.commands.len());
    assert_ne!(episode.outcome, Outcome::Crash, "garbage must not drive the robot into a wall");
}

#[test]
#[ignore = "needs the Cortex-M toolchain (scripts/install-cortex-m-toolchain.sh); CI runs it"]
fn a_silent_laser_or_base_gives_a_safe_stop() {
    let stale_scan = Stops { stale_scan: true, ..Stops::default() }.bits();
    let stale_feedback = Stops { stale_feedback: true, ..Stops::default() }.bits();
    for (devices, stop_bit) in [
        (Devices { kobuki: true, laser: false }, stale_scan),
        (Devices { kobuki: false, laser: true }, stale_feedback),
    ] {
        let (world, pair) = first_pair("maze");
        let episode = run_episode(&setup(devices, OutputFaults::default(), 8), world, pair).unwrap();
        assert_image_survived(&episode);
        assert_eq!(episode.outcome, Outcome::Timeout, "{devices:?}");
        let status = episode.telemetry.status.unwrap();
        assert_eq!(status.state, State::SafetyStop.code(), "{devices:?}: {status:?}");
        assert_ne!(status.safety & stop_bit, 0, "{devices:?}: {status:?}");
        let moved = (episode.robot.pose[0] - pair.start[0]).hypot(episode.robot.pose[1] - pair.start[1]);
        assert!(moved < 1e-9, "{devices:?}: the base moved {moved} m");
        assert!(episode.robot.commands.iter().all(|&(speed, _)| speed == 0), "{devices:?}");
    }
}

/// The recording of a HIL run read back with the `mcap` crate's reader: an episode per
/// episode, every scan with its pose, the command and the state, no network command (the
/// image does not report it), scans 200 ms apart on the image's clock (the driver asks the
/// laser for every 8th of its 25 ms scans), each one the simulator's own scan from the pose
/// recorded with it, and the outcomes of the report.
fn check_recording(path: &Path, report: &hil::HilReport) {
    let bytes = std::fs::read(path).unwrap();
    let world = navsim::maps::resolve_world("maze").unwrap();
    let mut topics: BTreeMap<String, Vec<(u64, Value)>> = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        let value: Value = serde_json::from_slice(&message.data).unwrap();
        topics.entry(message.channel.topic.clone()).or_default().push((message.log_time, value));
    }
    let count = |topic: &str| topics.get(topic).map_or(0, Vec::len);
    assert_eq!((count("/map"), count("/episode"), count("/command/policy")), (2, 2, 0));
    let scans = &topics["/scan"];
    assert!(scans.len() > 20, "{} scans", scans.len());
    for topic in ["/pose", "/tf", "/command/sent", "/controller", "/target"] {
        assert_eq!(count(topic), scans.len(), "{topic}");
    }
    let laser = LaserSpec::UTM30LX;
    let mut cast = vec![0.0f32; laser.beams];
    for ((_, scan), (_, pose)) in scans.iter().zip(&topics["/pose"]).step_by(7) {
        let p = &pose["pose"];
        let (x, y) = (p["position"]["x"].as_f64().unwrap(), p["position"]["y"].as_f64().unwrap());
        let heading =
            2.0 * p["orientation"]["z"].as_f64().unwrap().atan2(p["orientation"]["w"].as_f64().unwrap());
        laser.scan(world.caster(), [x, y, heading], &mut cast);
        let ranges = scan["ranges"].as_array().unwrap();
        assert_eq!(ranges.len(), 1080);
        for (k, (r, c)) in ranges.iter().zip(&cast).enumerate() {
            match r.as_f64() {
                Some(r) => assert!((r - f64::from(*c)).abs() < 1e-3, "beam {k}: {r} recorded, {c} cast"),
                None => assert!(!c.is_finite(), "beam {k}: no return recorded, {c} cast"),
            }
        }
    }
    let mut gaps: Vec<u64> = scans.windows(2).map(|w| w[1].0.saturating_sub(w[0].0)).collect();
    gaps.sort_unstable();
    let median = gaps[gaps.len() / 2];
    assert!((150_000_000..=250_000_000).contains(&median), "median scan gap {median} ns");
    let states: Vec<&str> = topics["/controller"].iter().map(|(_, v)| v["state"].as_str().unwrap()).collect();
    assert!(states.contains(&"driving"), "{states:?}");
    let ends = states.iter().filter(|s| ["success", "timeout", "crash"].contains(s)).count();
    assert_eq!(ends, 2);
    let successes = states.iter().filter(|&&s| s == "success").count();
    let overall = &report.evaluation.overall;
    assert_eq!(successes as f64, overall.success * overall.episodes as f64);
}
