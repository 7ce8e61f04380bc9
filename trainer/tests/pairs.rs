//! The shipped evaluation sets can be redrawn exactly and are valid episodes.

use trainer::maps::builtin::BUILTINS;
use trainer::sim::pairs::{EVALUATION_PAIRS, EVALUATION_SEED, generate, read};
use trainer::sim::robot::collides;
use trainer::sim::world::World;

#[test]
fn shipped_evaluation_pairs_are_reproducible_and_valid() {
    for builtin in BUILTINS {
        let map = builtin.load().unwrap();
        let world = World::new(map.name.clone(), map.grid);
        let path = format!("{}/../maps/pairs/{}.jsonl", env!("CARGO_MANIFEST_DIR"), builtin.name);
        let shipped = read(std::path::Path::new(&path)).unwrap();
        assert_eq!(shipped.len(), EVALUATION_PAIRS, "{}", builtin.name);
        let redrawn = generate(&world, EVALUATION_PAIRS, EVALUATION_SEED).unwrap();
        for (k, (a, b)) in shipped.iter().zip(&redrawn).enumerate() {
            assert_eq!(a, b, "{} pair {k}: the shipped set differs from the sampler's", builtin.name);
        }
        for pair in &shipped {
            let start = [pair.start[0], pair.start[1]];
            assert!(
                world.is_spawnable(start[0], start[1]) && world.is_spawnable(pair.target[0], pair.target[1])
            );
            assert!(world.connected(start, pair.target), "{}: {pair:?}", builtin.name);
            assert!(!collides(world.caster(), start[0], start[1]));
        }
    }
}

#[test]
fn shipped_building_validation_pairs_are_reproducible_and_follow_the_building_rule() {
    use trainer::maps::{resolve_map, validation};
    use trainer::sim::pairs::{BUILDING_CLEARANCE, BUILDING_MIN_DISTANCE, BUILDING_PAIRS, building_pairs};
    let names = validation::names();
    assert_eq!(names.len(), 20);
    for name in names {
        let map = resolve_map(&name).unwrap();
        let world = World::new(map.name.clone(), map.grid);
        let path = format!("{}/../maps/pairs/{name}.jsonl", env!("CARGO_MANIFEST_DIR"));
        let shipped = read(std::path::Path::new(&path)).unwrap();
        assert_eq!(shipped.len(), BUILDING_PAIRS, "{name}");
        assert_eq!(
            shipped,
            building_pairs(&world, BUILDING_PAIRS, EVALUATION_SEED).unwrap(),
            "{name}: redrawn"
        );
        let field = world.caster().field();
        for pair in &shipped {
            let start = [pair.start[0], pair.start[1]];
            // The clearance from the distance field at the points' cells (a cell's centre may
            // lie up to half a diagonal from the point).
            for p in [start, pair.target] {
                let (i, j) = world.grid().cell_of(p[0], p[1]);
                assert!(f64::from(field.at(i, j)) >= BUILDING_CLEARANCE - 0.036, "{name}: {p:?}");
            }
            let apart = (start[0] - pair.target[0]).hypot(start[1] - pair.target[1]);
            assert!(apart >= BUILDING_MIN_DISTANCE, "{name}: {pair:?}");
        }
    }
}
