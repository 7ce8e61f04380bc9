//! The building map families: what real SLAM maps of buildings have, a free space a Kobuki can
//! drive through, and the same map for the same seed.

use navsim::maps::connectivity::free_space;
use navsim::maps::generate::{Family, family_of, generate};
use navsim::sim::Cell;
use navsim::sim::robot::RADIUS;

#[test]
fn building_maps_are_slam_like_connected_and_deterministic() {
    for family in [Family::House, Family::Shop, Family::Warehouse, Family::Hall] {
        for seed in 0..6 {
            let map = generate(family, seed);
            let grid = &map.grid;
            let [x0, y0, x1, y1] = grid.bounds();
            let (w, h) = (x1 - x0, y1 - y0);
            // 10-32 m buildings in 1-2.5 m of unknown: the canvas is 12-37 m on a side.
            assert!((12.0..=37.0).contains(&w) && (10.0..=25.0).contains(&h), "{}: {w} x {h}", map.name);
            let count = |c: Cell| grid.cells().iter().filter(|&&x| x == c).count() as f64;
            let cells = grid.cells().len() as f64;
            // Unknown space around (and speckled inside) the building, as map_server saves it.
            assert!(count(Cell::Unknown) / cells > 0.1, "{}: unknown share", map.name);
            assert_eq!(grid.cell(0, 0), Some(Cell::Unknown), "{}: the corner is outside", map.name);
            // The largest region the robot fits in holds most of the free floor.
            let space = free_space(grid, RADIUS);
            let drivable = space.region_cells as f64 * grid.resolution().powi(2) / (w * h);
            eprintln!("{}: connected {:.3}, drivable {drivable:.3}", map.name, space.connected_fraction());
            assert!(space.connected_fraction() > 0.98, "{}: {}", map.name, space.connected_fraction());
            assert!(drivable > 0.1, "{}: the drivable region is {drivable}", map.name);
            assert_eq!(generate(family, seed), map, "{}: the same seed gives the same map", map.name);
        }
        assert_ne!(generate(family, 1).grid, generate(family, 2).grid, "{family:?}: seeds differ");
    }
}

#[test]
fn a_generated_map_is_named_after_its_family() {
    for family in Family::ALL {
        let map = generate(family, 9001);
        assert_eq!(family_of(&map.name), family.name());
    }
    assert_eq!(family_of("maze"), "maze");
    assert_eq!(family_of("my-office"), "my-office");
}
