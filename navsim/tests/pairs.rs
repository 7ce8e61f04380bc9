//! The shipped evaluation sets can be redrawn exactly and are valid episodes.

use navsim::maps::builtin::BUILTINS;
use navsim::pairs::{EVALUATION_PAIRS, EVALUATION_SEED, SHIPPED, evaluation_set, generate, read};
use navsim::sim::robot::collides;
use navsim::sim::world::World;

#[test]
fn the_compiled_in_sets_are_the_files_in_maps_pairs_one_per_built_in_validation_map_and_post_field() {
    let folder = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../maps/pairs");
    let mut on_disk: Vec<String> = std::fs::read_dir(&folder)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().trim_end_matches(".jsonl").to_string())
        .collect();
    on_disk.sort();
    let mut expected: Vec<String> = BUILTINS.iter().map(|b| b.name.to_string()).collect();
    expected.extend(navsim::maps::validation::names());
    expected.extend(navsim::maps::validation::post_field_names());
    expected.sort();
    let mut compiled: Vec<String> = SHIPPED.iter().map(|(name, _)| name.to_string()).collect();
    compiled.sort();
    assert_eq!(compiled, expected);
    assert_eq!(on_disk, expected);
    for (name, text) in SHIPPED {
        let file = read(&folder.join(format!("{name}.jsonl"))).unwrap();
        assert_eq!(navsim::pairs::parse(text, name).unwrap(), file, "{name}");
    }
}

#[test]
fn shipped_evaluation_pairs_are_reproducible_and_valid() {
    for builtin in BUILTINS {
        let map = builtin.load().unwrap();
        let world = World::new(map.name.clone(), map.grid);
        let shipped = evaluation_set(builtin.name, &world).unwrap();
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
    use navsim::maps::{resolve_map, validation};
    use navsim::pairs::{BUILDING_CLEARANCE, BUILDING_MIN_DISTANCE, BUILDING_PAIRS, building_pairs};
    let names = validation::names();
    assert_eq!(names.len(), 20);
    for name in names {
        let map = resolve_map(&name).unwrap();
        let world = World::new(map.name.clone(), map.grid);
        let shipped = evaluation_set(&name, &world).unwrap();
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

#[test]
fn shipped_post_field_pairs_are_reproducible_and_run_from_the_start_line_to_10_m_ahead() {
    use navsim::maps::{posts, resolve_map, validation};
    use navsim::pairs::course_pairs;
    let names = validation::post_field_names();
    assert_eq!(names.len(), 10);
    for name in names {
        let map = resolve_map(&name).unwrap();
        assert!(posts::passable(&map.grid), "{name}");
        let world = World::new(map.name.clone(), map.grid);
        let shipped = evaluation_set(&name, &world).unwrap();
        assert_eq!(shipped.len(), 10, "{name}");
        assert_eq!(shipped, course_pairs(&world, 10, EVALUATION_SEED).unwrap(), "{name}: redrawn");
        for pair in &shipped {
            assert_eq!(
                (pair.start[0], pair.start[2], pair.target[0]),
                (posts::START_X, 0.0, posts::TARGET_X)
            );
            assert!((pair.target[0] - pair.start[0] - 10.0).abs() < 1e-12);
            assert!(
                world.is_spawnable(pair.start[0], pair.start[1])
                    && world.is_spawnable(pair.target[0], pair.target[1])
            );
            assert!(!collides(world.caster(), pair.start[0], pair.start[1]));
        }
    }
}
