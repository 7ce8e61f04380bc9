//! The hand-designed built-in maps that the seed does not ship: the paper's imitation-learning
//! maps (`simple` shapes, `complex` office) and its test maps (`maze`, `clutter`), redrawn from
//! the descriptions and figures of Pfeiffer et al. 2018. Every gap a robot is meant to pass is
//! at least 0.7 m wide.

use super::draw::{Shape, border, fill};
use super::procedural::{Dice, Placer, RESOLUTION, noisy_blob};
use crate::sim::{Cell, Grid};
use std::f64::consts::FRAC_PI_4;

const BORDER: f64 = 0.1;

/// A closed `width` x `height` metre room with its lower-left corner at `origin`, holding
/// `shapes`.
fn room(origin: [f64; 2], width: f64, height: f64, shapes: &[Shape]) -> Grid {
    let cells = |metres: f64| (metres / RESOLUTION).round() as usize;
    let mut grid = Grid::free(cells(width), cells(height), RESOLUTION, origin);
    border(&mut grid, BORDER);
    for shape in shapes {
        fill(&mut grid, shape, Cell::Occupied);
    }
    grid
}

fn disc(x: f64, y: f64, radius: f64) -> Shape {
    Shape::Disc { centre: [x, y], radius }
}

fn bar(from: [f64; 2], to: [f64; 2], thickness: f64) -> Shape {
    Shape::wall(from, to, thickness)
}

/// The IL "simple shapes" map: a 10 m x 10 m room, x and y in [-5, 5], with a handful of
/// isolated boxes, discs and short walls.
pub fn simple() -> Grid {
    room(
        [-5.0, -5.0],
        10.0,
        10.0,
        &[
            Shape::square([-2.5, 2.5], 1.0),
            disc(2.5, 2.5, 0.5),
            bar([-1.0, 0.0], [1.0, 0.0], 0.2),
            Shape::Rect { centre: [-2.5, -2.5], half: [0.45, 0.45], angle: FRAC_PI_4 },
            disc(2.3, -2.6, 0.35),
            bar([3.2, -0.8], [3.2, 0.8], 0.2),
            Shape::aabb([-0.3, 2.6], [0.3, 4.0]),
            disc(0.0, -3.2, 0.4),
            bar([-4.0, -0.2], [-3.0, 0.8], 0.2),
        ],
    )
}

/// The IL "complex" map: a 20 m x 14 m office, x in [0, 20], y in [0, 14]. A corridor runs
/// along y in [6, 8]; four rooms lie south of it and four north, each with a door onto the
/// corridor, two with a door to a neighbour (doors are 1 m gaps between wall centre lines,
/// 0.9 m clear); desks, chairs, shelves, a meeting table and corridor plants clutter them.
pub fn complex() -> Grid {
    const W: f64 = 0.1;
    let wall = |a: [f64; 2], b: [f64; 2]| bar(a, b, W);
    let desk = |x: f64, y: f64, w: f64, h: f64| Shape::aabb([x, y], [x + w, y + h]);
    let chair = |x: f64, y: f64| disc(x, y, 0.22);
    let mut shapes = vec![
        // Corridor walls, with doors (gaps) into the rooms. South side, rooms split at x = 5,
        // 10 and 14; doors at x in [3, 4], [7.5, 8.5], [11, 12], [16, 17].
        wall([0.0, 6.0], [3.0, 6.0]),
        wall([4.0, 6.0], [7.5, 6.0]),
        wall([8.5, 6.0], [11.0, 6.0]),
        wall([12.0, 6.0], [16.0, 6.0]),
        wall([17.0, 6.0], [20.0, 6.0]),
        // North side, rooms split at x = 4, 8 and 13; doors at x in [1.5, 2.5], [5, 6],
        // [10, 11], [15, 16].
        wall([0.0, 8.0], [1.5, 8.0]),
        wall([2.5, 8.0], [5.0, 8.0]),
        wall([6.0, 8.0], [10.0, 8.0]),
        wall([11.0, 8.0], [15.0, 8.0]),
        wall([16.0, 8.0], [20.0, 8.0]),
        // South room walls; S1-S2 share a door at y in [1.5, 2.5].
        wall([5.0, 0.0], [5.0, 1.5]),
        wall([5.0, 2.5], [5.0, 6.0]),
        wall([10.0, 0.0], [10.0, 6.0]),
        wall([14.0, 0.0], [14.0, 6.0]),
        // North room walls; N3-N4 share a door at y in [11.5, 12.5].
        wall([4.0, 8.0], [4.0, 14.0]),
        wall([8.0, 8.0], [8.0, 14.0]),
        wall([13.0, 8.0], [13.0, 11.5]),
        wall([13.0, 12.5], [13.0, 14.0]),
        // S1 (x 0-5): a desk and chair, a shelf on the west wall.
        desk(1.0, 0.9, 1.6, 0.7),
        chair(1.8, 2.0),
        desk(0.1, 3.4, 0.45, 1.8),
        // S2 (x 5-10): an L-shaped desk, a chair, a cabinet.
        desk(6.2, 3.6, 2.0, 0.6),
        desk(7.6, 2.2, 0.6, 1.4),
        chair(7.0, 3.0),
        desk(9.3, 0.1, 0.6, 0.8),
        // S3 (x 10-14): storage, two rows of shelves.
        desk(10.8, 1.0, 0.4, 3.5),
        desk(12.6, 1.0, 0.4, 3.5),
        // S4 (x 14-20): open plan, two desk islands with chairs, a shelf on the east wall.
        desk(15.4, 1.0, 2.4, 1.2),
        desk(15.4, 3.4, 2.4, 1.2),
        chair(16.0, 0.55),
        chair(16.6, 2.8),
        chair(18.25, 4.0),
        desk(19.35, 1.0, 0.55, 2.5),
        // Corridor plants, against its walls.
        disc(6.5, 6.35, 0.22),
        disc(13.0, 7.65, 0.22),
        disc(19.0, 6.35, 0.22),
        // N1 (x 0-4): a desk, a chair, a bookshelf on the north wall.
        desk(0.8, 10.0, 1.4, 0.7),
        chair(1.5, 11.1),
        desk(0.6, 13.4, 2.2, 0.5),
        // N2 (x 4-8): two desks facing each other.
        desk(4.8, 10.5, 0.7, 1.4),
        desk(6.7, 10.5, 0.7, 1.4),
        chair(5.9, 11.2),
        // N3 (x 8-13): a meeting room with a round table and six chairs.
        disc(10.5, 11.2, 0.9),
        // N4 (x 13-20): a kitchen counter, a sofa and a coffee table.
        desk(14.0, 13.3, 3.5, 0.6),
        desk(18.9, 9.0, 1.0, 2.2),
        disc(17.4, 10.1, 0.35),
    ];
    shapes.extend((0..6).map(|k| {
        let angle = std::f64::consts::TAU * f64::from(k) / 6.0;
        chair(10.5 + 1.3 * angle.cos(), 11.2 + 1.3 * angle.sin())
    }));
    room([0.0, 0.0], 20.0, 14.0, &shapes)
}

/// The test map of the paper's trajectory figure ("maze"): a 10 m x 10 m field, x and y in
/// [-5, 5], of discs, squares, a thick bar and diagonal bars.
pub fn maze() -> Grid {
    room(
        [-5.0, -5.0],
        10.0,
        10.0,
        &[
            // The thick bar.
            Shape::aabb([-3.2, 0.6], [0.8, 1.4]),
            // Diagonal bars.
            bar([1.8, 1.6], [3.6, 3.4], 0.25),
            bar([-3.8, -1.0], [-2.2, -2.6], 0.25),
            bar([1.2, -1.4], [3.2, -3.4], 0.25),
            bar([-2.2, 2.6], [-0.8, 4.0], 0.25),
            // Discs.
            disc(3.6, 0.4, 0.4),
            disc(-4.0, 3.0, 0.35),
            disc(-0.2, -1.2, 0.45),
            disc(-1.2, -3.9, 0.3),
            disc(1.6, 0.1, 0.3),
            // Squares.
            Shape::square([-4.0, -0.2], 0.8),
            Shape::square([0.9, 3.4], 0.8),
            Shape::square([3.8, -1.6], 0.7),
            Shape::square([-2.0, -0.6], 0.6),
            Shape::square([-3.6, -3.8], 0.7),
            Shape::square([2.8, 4.2], 0.5),
        ],
    )
}

/// The test map of the paper's "blobs" figure ("clutter"): a 10 m x 10 m room, x and y in
/// [-5, 5], divided in part by thin (5 cm) walls, with noisy blobs scattered from a fixed seed,
/// 0.75 m apart.
pub fn clutter() -> Grid {
    // Thin walls one cell thick: their centre lines sit on cell centres (x.x25).
    let thin = |a: [f64; 2], b: [f64; 2]| bar(a, b, 0.05);
    let walls = [
        thin([-5.0, 1.525], [-2.0, 1.525]),
        thin([1.525, 5.0], [1.525, 2.5]),
        thin([5.0, -1.025], [2.5, -1.025]),
        thin([-1.025, -5.0], [-1.025, -2.5]),
        thin([-0.525, 0.275], [1.025, 0.275]),
    ];
    let mut placer = Placer::new(room([-5.0, -5.0], 10.0, 10.0, &walls), 0.75);
    let mut dice = Dice::new(2018, 0);
    for _ in 0..300 {
        let centre = placer.point(&mut dice, 0.5);
        let radius = dice.uniform(0.2, 0.7);
        placer.place(&noisy_blob(&mut dice, centre, radius));
    }
    placer.into_grid()
}
