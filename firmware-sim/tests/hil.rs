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
use navsim::sim::env::Outcome;
use navsim::sim::world::World;
use std::path::PathBuf;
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
fn the_image_drives_the_virtual_robot_to_the_goal_within_its_budgets() {
    let config = HilConfig { maps: vec!["maze".into()], episodes: 2, ..HilConfig::default() };
    let report = hil::run(&CortexM::default_for_repo(), &weights(), &config, &|_, _, _, _, _| {}).unwrap();
    assert_eq!(report.episodes, 2);
    assert_eq!(report.eval_success, 1.0, "trainer eval reaches both goals: {report:?}");
    // The image runs on its own clock against devices on it, not in lockstep with the
    // simulator, so an episode can end differently; both failing would be a broken loop.
    assert!(report.success >= 0.5, "the image reaches neither goal: {report:?}");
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
