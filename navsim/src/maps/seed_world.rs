//! The seed's training world (ethz-asl/rl-navigation, `maps/train_map.png` and
//! `train_map.npy`): 20 m x 20 m, centred on the origin, four 10 m x 10 m rooms. Top-left is
//! training map 1, top-right map 2, bottom-right map 3, bottom-left is empty.
//!
//! Two drawings of it:
//! - `tm1`, `tm2`, `tm3`, `tm123`: the seed's own Stage floorplan `train_map.png` (a copy is
//!   `maps/seed/train_map.png`) placed exactly as Stage 4.1.1 places it
//!   ([`super::stage_floorplan`]): the obstacles' 520 px bounding box stretched to the world's
//!   `size [20 20]`, so one cell is 20/520 m (3.85 cm) and walls are 3 cells (0.115 m) thick.
//!   This is the world the paper's policies were trained in; `tools/stage-reference/` records
//!   Stage itself and the tests in `navsim/tests/stage_conformance.rs` compare.
//! - `tm1-npy`, `tm2-npy`, `tm3-npy`, `tm123-npy`: the earlier redrawing from the exact segment
//!   and pillar list of `train_map.npy` (1 cm lattice, zero-thickness walls) with 0.1 m walls
//!   on 5 cm cells, which the shipped default `results/c1000+CPO` was trained on. Some wall
//!   ends and gaps differ from Stage's by up to metres (the npy is not the PNG).
//!
//! In both, each room map is a crop of the whole drawing, so `tm1` is exactly the top-left
//! quarter of `tm123`.

use super::draw::{Shape, fill};
use super::image::decode;
use super::stage_floorplan::place;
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

/// The npy world drawn into a `side` x `side` metre grid whose lower-left corner is `origin`.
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

/// Training map 1 from the npy: x in [-10, 0], y in [0, 10].
pub fn tm1_npy() -> Grid {
    world([-HALF, 0.0], HALF)
}

/// Training map 2 from the npy: x in [0, 10], y in [0, 10].
pub fn tm2_npy() -> Grid {
    world([0.0, 0.0], HALF)
}

/// Training map 3 from the npy: x in [0, 10], y in [-10, 0].
pub fn tm3_npy() -> Grid {
    world([0.0, -HALF], HALF)
}

/// The whole world from the npy: x, y in [-10, 10].
pub fn tm123_npy() -> Grid {
    world([-HALF, -HALF], 2.0 * HALF)
}

/// The seed's Stage floorplan (`maps/stage/train_env.world`: `bitmap "../train_map.png"`,
/// `size [20.0 20.0 2.0]`, `pose [0 0 0 0]`).
const STAGE_BITMAP: &[u8] = include_bytes!("../../../maps/seed/train_map.png");

/// The whole world as Stage places the floorplan: x, y in [-10, 10].
pub fn tm123() -> Grid {
    // The embedded file is fixed at build time; the tests decode and place it.
    let image = decode(STAGE_BITMAP).expect("maps/seed/train_map.png decodes");
    place(&image, [2.0 * HALF, 2.0 * HALF], [0.0, 0.0]).expect("the seed floorplan places")
}

/// The quarter of [`tm123`] whose lower-left corner is `quarter` halves from the world's.
fn room(quarter: [usize; 2]) -> Grid {
    let world = tm123();
    let (w, h) = (world.width() / 2, world.height() / 2);
    let cells = (0..h)
        .flat_map(|j| (0..w).map(move |i| (i, j)))
        .map(|(i, j)| world.cells()[(quarter[1] * h + j) * world.width() + quarter[0] * w + i])
        .collect();
    let [x0, y0] = world.origin();
    let res = world.resolution();
    let origin = [x0 + (quarter[0] * w) as f64 * res, y0 + (quarter[1] * h) as f64 * res];
    Grid::new(w, h, res, origin, cells)
}

/// Training map 1 as Stage places it: x in [-10, 0], y in [0, 10].
pub fn tm1() -> Grid {
    room([0, 1])
}

/// Training map 2 as Stage places it: x in [0, 10], y in [0, 10].
pub fn tm2() -> Grid {
    room([1, 1])
}

/// Training map 3 as Stage places it: x in [0, 10], y in [-10, 0].
pub fn tm3() -> Grid {
    room([1, 0])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stage_places_the_seed_bitmap_on_a_520_pixel_box_with_3_pixel_walls() {
        // The box and wall width counted in the seed PNG (maps/seed/train_map.png): dark
        // columns 138-657, rows 137-656; the outer wall is 3 px thick.
        let world = tm123();
        assert_eq!((world.width(), world.height()), (520, 520));
        assert_eq!(world.resolution(), 20.0 / 520.0);
        assert_eq!(world.origin(), [-10.0, -10.0]);
        // Row 65 (y = -7.5) crosses the empty bottom-left room: only the outer wall is at its left.
        let thickness = (0..20).take_while(|&i| world.cell(i, 65) == Some(Cell::Occupied)).count();
        assert_eq!(thickness, 3);
    }

    #[test]
    fn each_room_is_a_quarter_of_the_world() {
        let world = tm123();
        let res = world.resolution();
        for (room, corner) in [(tm1(), [-10.0, 0.0]), (tm2(), [0.0, 0.0]), (tm3(), [0.0, -10.0])] {
            assert_eq!((room.width(), room.height()), (260, 260));
            assert!(
                (room.origin()[0] - corner[0]).abs() < 1e-12 && (room.origin()[1] - corner[1]).abs() < 1e-12
            );
            for j in 0..260 {
                for i in 0..260 {
                    let [x, y] = room.centre_of(i, j);
                    let (wi, wj) = world.cell_of(x, y);
                    assert_eq!(
                        room.cell(i as usize, j as usize),
                        world.cell(wi as usize, wj as usize),
                        "{res}"
                    );
                }
            }
        }
    }
}
