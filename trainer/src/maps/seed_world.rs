//! The seed's training world (ethz-asl/rl-navigation, `maps/train_map.png` and
//! `train_map.npy`): 20 m x 20 m, centred on the origin, four 10 m x 10 m rooms. Top-left is
//! training map 1, top-right map 2, bottom-right map 3, bottom-left is empty.
//!
//! The geometry is the exact segment and pillar list extracted from `train_map.npy` (1 cm
//! lattice, zero-thickness walls). Stage draws walls about 0.115 m thick; we draw them 0.1 m
//! thick (two 5 cm cells) centred on the seed's lines, pillars as 0.115 m squares. The outer
//! walls lie inside the 20 m square, as in Stage, which stretches the dark pixels' bounding box
//! (walls included) to the world's size. Each room map is a crop of the same drawing, so
//! `tm1` is exactly the top-left quarter of `tm123`.

use super::draw::{Shape, fill};
use crate::sim::{Cell, Grid};

/// Cell side of the rasterised world.
const RESOLUTION: f64 = 0.05;
/// Wall thickness.
const WALL: f64 = 0.1;
/// Pillar side (3 px of Stage's 520 px for 20 m).
const PILLAR: f64 = 0.115;
/// Half the world's side.
const HALF: f64 = 10.0;

/// Interior walls of the three training rooms, (from, to), metres.
const SEGMENTS: [([f64; 2], [f64; 2]); 28] = [
    // Map 1 (top-left).
    ([-10.0, 7.0], [-8.0, 7.0]),
    ([-8.0, 3.0], [-6.0, 3.0]),
    ([-4.0, 3.0], [-2.0, 3.0]),
    ([-2.0, 7.0], [0.0, 7.0]),
    ([-7.0, 4.0], [-7.0, 6.0]),
    ([-5.0, 6.0], [-5.0, 8.0]),
    ([-3.0, 0.0], [-3.0, 2.0]),
    // Map 2 (top-right).
    ([0.0, 3.0], [1.25, 3.0]),
    ([3.0, 8.0], [6.0, 8.0]),
    ([5.0, 2.0], [8.0, 2.0]),
    ([8.75, 2.0], [10.0, 2.0]),
    ([2.0, 0.0], [2.0, 4.0]),
    ([3.0, 6.0], [3.0, 8.0]),
    ([4.25, 4.0], [4.25, 6.0]),
    ([8.0, 5.0], [8.0, 8.0]),
    // Map 3 (bottom-right).
    ([1.5, -9.0], [4.5, -9.0]),
    ([1.5, -5.0], [5.0, -5.0]),
    ([6.5, -3.0], [7.0, -3.0]),
    ([7.0, -1.5], [9.0, -1.5]),
    ([7.25, -5.0], [9.25, -5.0]),
    ([8.0, -7.5], [10.0, -7.5]),
    ([1.5, -9.0], [1.5, -3.0]),
    ([3.5, -4.25], [3.5, -3.75]),
    ([3.5, -3.0], [3.5, -2.5]),
    ([5.5, -3.0], [5.5, -2.0]),
    ([6.5, -8.0], [6.5, -5.0]),
    ([8.0, -1.5], [8.0, 0.0]),
    ([8.5, -10.0], [8.5, -9.0]),
];

/// Point pillars of maps 2 and 3.
const PILLARS: [[f64; 2]; 5] = [[1.5, 7.0], [6.0, 4.0], [3.0, -1.0], [3.5, -6.5], [7.0, -9.0]];

/// The world drawn into a `side` x `side` metre grid whose lower-left corner is `origin`.
fn world(origin: [f64; 2], side: f64) -> Grid {
    let cells = (side / RESOLUTION).round() as usize;
    let mut grid = Grid::free(cells, cells, RESOLUTION, origin);
    let (lo, hi) = (-HALF, HALF);
    let mut shapes = vec![
        // Outer walls, inside the square.
        Shape::aabb([lo, lo], [hi, lo + WALL]),
        Shape::aabb([lo, hi - WALL], [hi, hi]),
        Shape::aabb([lo, lo], [lo + WALL, hi]),
        Shape::aabb([hi - WALL, lo], [hi, hi]),
        // Dividing walls, centred on the axes.
        Shape::wall([0.0, lo], [0.0, hi], WALL),
        Shape::wall([lo, 0.0], [hi, 0.0], WALL),
    ];
    shapes.extend(SEGMENTS.iter().map(|&(a, b)| Shape::wall(a, b, WALL)));
    shapes.extend(PILLARS.iter().map(|&p| Shape::square(p, PILLAR)));
    for shape in &shapes {
        fill(&mut grid, shape, Cell::Occupied);
    }
    grid
}

/// Training map 1: x in [-10, 0], y in [0, 10].
pub fn tm1() -> Grid {
    world([-HALF, 0.0], HALF)
}

/// Training map 2: x in [0, 10], y in [0, 10].
pub fn tm2() -> Grid {
    world([0.0, 0.0], HALF)
}

/// Training map 3: x in [0, 10], y in [-10, 0].
pub fn tm3() -> Grid {
    world([0.0, -HALF], HALF)
}

/// The whole world: x, y in [-10, 10].
pub fn tm123() -> Grid {
    world([-HALF, -HALF], 2.0 * HALF)
}
