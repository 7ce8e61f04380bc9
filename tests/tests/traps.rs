//! The classic traps of map-less navigation, hand-built, each from a fixed start and target.
//! The shipped int8 default solves the cup and the dead end through the controller's layers
//! as the firmware runs them, and the same layers without the detour do not, so the detour
//! is what solves them. The other three are run for the report and for the rear limit (in no
//! trap does any command reverse): the wall open at one end is solved with and without the
//! detour, the room with its door behind the robot and the field of posts by neither yet
//! (the detour circles the room past the door; the posts' 0.5 m gaps are narrower than
//! twice the 0.45 m it keeps from a boundary).

use controller::layers::LayerConfig;
use navsim::pairs::Pair;
use navsim::sim::env::{Env, EpisodeConfig, Outcome};
use navsim::sim::grid::{Cell, Grid};
use navsim::sim::world::World;
use policy_core::Policy;
use std::sync::Arc;

const DEFAULT_INT8: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../weights/default-int8.postcard");

/// A walled 14 m x 10 m room on 0.05 m cells with the blocks [x0, x1) x [y0, y1), m.
fn room(name: &str, blocks: &[[f64; 4]]) -> World {
    let (w, h) = (280, 200);
    let mut grid = Grid::free(w, h, 0.05, [0.0, 0.0]);
    let border =
        [[0.0, 14.0, 0.0, 0.1], [0.0, 14.0, 9.9, 10.0], [0.0, 0.1, 0.0, 10.0], [13.9, 14.0, 0.0, 10.0]];
    for [x0, x1, y0, y1] in border.iter().chain(blocks) {
        let cells = |a: f64, b: f64| (a / 0.05).round() as usize..(b / 0.05).round() as usize;
        for j in cells(*y0, *y1) {
            for i in cells(*x0, *x1) {
                grid.set(i, j, Cell::Occupied);
            }
        }
    }
    World::new(name, grid)
}

/// The traps, each with its pair.
fn traps() -> Vec<(World, Pair)> {
    let pair = |start: [f64; 3], target: [f64; 2]| Pair { start, target };
    // Posts of 0.15 m in three staggered rows 0.7 m apart across the whole room, 0.5 m
    // between posts: wider than the footprint (0.356 m) and than the safety field's 0.414 m,
    // by less than a post.
    let mut posts = Vec::new();
    for row in 0..3 {
        let x = 6.0 + 0.7 * row as f64;
        let offset = if row % 2 == 0 { 0.0 } else { 0.325 };
        let mut y = 0.6 + offset;
        while y < 9.4 {
            posts.push([x, x + 0.15, y, y + 0.15]);
            y += 0.65;
        }
    }
    vec![
        // A cup opening away from the target, the robot inside facing its bottom.
        (
            room("cup", &[[7.0, 7.2, 3.0, 7.0], [4.5, 7.2, 3.0, 3.2], [4.5, 7.2, 6.8, 7.0]]),
            pair([6.0, 5.0, 0.0], [9.5, 5.0]),
        ),
        // A wall from the room's side to 1.4 m short of the other, the target straight behind.
        (room("long-wall", &[[7.0, 7.2, 0.1, 8.5]]), pair([5.5, 5.0, 0.0], [8.7, 5.0])),
        // A dead-end corridor 1.1 m wide and 3.5 m deep, the target beyond its end.
        (
            room("dead-end", &[[4.0, 7.5, 4.3, 4.45], [4.0, 7.5, 5.55, 5.7], [7.5, 7.65, 4.3, 5.7]]),
            pair([6.5, 5.0, 0.0], [9.5, 5.0]),
        ),
        // A 4 m room whose only door (1 m) is behind the robot, the target beyond its far wall.
        (
            room(
                "door-behind",
                &[
                    [4.0, 8.15, 3.0, 3.15],
                    [4.0, 8.15, 7.0, 7.15],
                    [8.0, 8.15, 3.0, 7.15],
                    [4.0, 4.15, 3.0, 4.5],
                    [4.0, 4.15, 5.5, 7.15],
                ],
            ),
            pair([6.5, 5.0, 0.0], [10.0, 5.0]),
        ),
        // Three staggered rows of posts with gaps just wider than the robot.
        (room("post-field", &posts), pair([4.0, 5.0, 0.0], [10.0, 5.0])),
    ]
}

fn run(policy: &Policy<'_>, world: &World, pair: Pair, config: LayerConfig) -> navsim::rollout::EpisodeRun {
    let episode = EpisodeConfig::evaluation();
    let layers = navsim::rollout::layers_for(&episode.laser, config).unwrap();
    let mut env = Env::new(Arc::new(vec![world.clone()]), episode, 0);
    navsim::rollout::run_through_controller(policy, &mut env, pair, layers.as_ref(), None)
}

#[test]
fn the_detour_is_what_solves_the_cup_and_the_dead_end() {
    let bytes = std::fs::read(DEFAULT_INT8).unwrap();
    let policy = Policy::from_bytes(&bytes).unwrap();
    let without_detour = LayerConfig { detour: None, ..LayerConfig::KOBUKI };
    let mut report = Vec::new();
    for (world, pair) in traps() {
        let with = run(&policy, &world, pair, LayerConfig::KOBUKI);
        let without = run(&policy, &world, pair, without_detour);
        report.push(format!(
            "{}: layers {:?} ({} detour periods), without the detour {:?}",
            world.name(),
            with.outcome,
            with.layers.detours,
            without.outcome
        ));
        for run in [&with, &without] {
            let last = run.commands.last().copied().unwrap_or((0.0, 0.0));
            assert!(!(run.outcome == Outcome::Crash && last.0 < 0.0), "{}: a reversing crash", world.name());
            assert!(
                run.commands.iter().all(|c| c.0 >= 0.0),
                "{}: reversed through the rear limit",
                world.name()
            );
        }
    }
    println!("{}", report.join("\n"));
    for line in report.iter().filter(|l| ["cup", "dead-end"].iter().any(|t| l.starts_with(t))) {
        assert!(line.contains("layers Success") && line.ends_with("Timeout"), "{}", report.join("\n"));
    }
}
