//! Closed-loop SIL episodes: the policy-core controller drives the virtual Kobuki to targets
//! through the Kobuki and SCIP 2.0 byte protocols, with and without link faults.

use firmware_sim::sil::link::Faults;
use firmware_sim::sil::run::{LinkKind, SilConfig, run_episode};
use navsim::pairs::Pair;
use navsim::sim::env::Outcome;
use navsim::sim::grid::{Cell, Grid};
use navsim::sim::world::World;
use policy_core::Policy;

fn homing_policy() -> Vec<u8> {
    trainer::export::homing_weights().unwrap()
}

/// An 8 m x 8 m room with a border wall.
fn room() -> World {
    let mut grid = Grid::free(160, 160, 0.05, [0.0, 0.0]);
    for k in 0..160 {
        for (i, j) in [(k, 0), (k, 159), (0, k), (159, k)] {
            grid.set(i, j, Cell::Occupied);
        }
    }
    World::new("room", grid)
}

const PAIRS: [Pair; 3] = [
    Pair { start: [1.5, 1.5, 0.0], target: [6.0, 5.0] },
    Pair { start: [6.0, 2.0, 2.5], target: [2.0, 6.5] },
    Pair { start: [4.0, 4.0, -1.0], target: [4.5, 1.0] },
];

#[test]
fn the_controller_drives_the_virtual_base_to_its_targets() {
    let bytes = homing_policy();
    let policy = Policy::from_bytes(&bytes).unwrap();
    let world = room();
    for pair in PAIRS {
        let episode = run_episode(&policy, &world, pair, SilConfig::default()).unwrap();
        assert_eq!(episode.outcome, Outcome::Success, "{pair:?}: {} cycles", episode.cycles);
        assert_eq!(episode.rejected_scans, 0);
        assert_eq!(episode.dropped_base_bytes, 0);
        assert!(!episode.moved_while_stopped);
        // The straight-line distance at 0.05-0.3 m/s: well within the 5-minute limit.
        assert!(episode.cycles < 600, "{} cycles", episode.cycles);
    }
}

#[test]
fn the_same_episode_over_pseudo_terminals() {
    let bytes = homing_policy();
    let policy = Policy::from_bytes(&bytes).unwrap();
    let world = room();
    let memory = run_episode(&policy, &world, PAIRS[1], SilConfig::default()).unwrap();
    let pty =
        run_episode(&policy, &world, PAIRS[1], SilConfig { link: LinkKind::Pty, ..SilConfig::default() })
            .unwrap();
    assert_eq!(pty.outcome, Outcome::Success);
    // The kernel's tty layer in raw mode changes no byte: the same episode, cycle for cycle.
    assert_eq!((pty.cycles, &pty.path), (memory.cycles, &memory.path));
}

#[test]
fn corrupted_and_lossy_links_are_survived_safely() {
    let bytes = homing_policy();
    let policy = Policy::from_bytes(&bytes).unwrap();
    let world = room();
    let faults = Faults::parse("corrupt=0.0005,drop=0.0005,latency=4,jitter=6").unwrap();
    let mut rejected = 0;
    for (k, pair) in PAIRS.into_iter().enumerate() {
        let episode =
            run_episode(&policy, &world, pair, SilConfig { faults, seed: k as u64, ..SilConfig::default() })
                .unwrap();
        assert_ne!(episode.outcome, Outcome::Crash, "{pair:?}");
        assert!(!episode.moved_while_stopped);
        assert!(episode.links.corrupted > 0 && episode.links.dropped > 0);
        rejected += episode.dropped_base_bytes + episode.rejected_scans;
    }
    assert!(rejected > 0, "corrupted packets and scans are rejected, not acted on");
}

#[test]
fn silent_links_stop_the_robot() {
    let bytes = homing_policy();
    let policy = Policy::from_bytes(&bytes).unwrap();
    // Every byte on every link lost: no scan and no feedback, so the supervisor must hold the
    // robot still for the whole episode.
    let faults = Faults::parse("drop=1").unwrap();
    let episode =
        run_episode(&policy, &room(), PAIRS[0], SilConfig { faults, seed: 1, ..SilConfig::default() })
            .unwrap();
    assert_eq!(episode.outcome, Outcome::Timeout);
    assert_eq!(episode.safety_stops, episode.cycles);
    let [x, y] = episode.path.last().copied().unwrap();
    assert_eq!([x, y], [1.5, 1.5], "the base never moved");
}
