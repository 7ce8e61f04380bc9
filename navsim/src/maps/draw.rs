//! Drawing shapes into grids, in map-frame metres. A cell takes a shape's value when the cell's
//! centre lies inside the shape: that rule is exact (no anti-aliasing, no drawing-order
//! effects other than overwriting) and the same at every resolution, so the generated maps are
//! deterministic down to the byte.

use crate::sim::{Cell, Grid};
use std::f64::consts::TAU;

/// A shape in the map frame.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// A rectangle with half-sides `half`, turned by `angle` (radians, counter-clockwise) about
    /// its centre.
    Rect {
        /// Centre.
        centre: [f64; 2],
        /// Half the side lengths along the rectangle's own axes.
        half: [f64; 2],
        /// Rotation.
        angle: f64,
    },
    /// A disc.
    Disc {
        /// Centre.
        centre: [f64; 2],
        /// Radius.
        radius: f64,
    },
    /// A star-shaped blob: its boundary lies at `radii[k]` from the centre in the direction
    /// `k * 2 pi / radii.len()`, linearly interpolated in between.
    Blob {
        /// Centre.
        centre: [f64; 2],
        /// Boundary distances at equally spaced angles, starting along +x.
        radii: Vec<f64>,
    },
}

impl Shape {
    /// A straight wall of `thickness` from `a` to `b`. Its ends reach half a thickness beyond
    /// `a` and `b`, so walls that meet at a point close the corner.
    pub fn wall(a: [f64; 2], b: [f64; 2], thickness: f64) -> Shape {
        let centre = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let t = thickness / 2.0;
        // Axis-aligned walls stay unrotated: cos(pi/2) is not exactly 0 in floating point.
        if dy == 0.0 {
            Shape::Rect { centre, half: [dx.abs() / 2.0 + t, t], angle: 0.0 }
        } else if dx == 0.0 {
            Shape::Rect { centre, half: [t, dy.abs() / 2.0 + t], angle: 0.0 }
        } else {
            Shape::Rect { centre, half: [dx.hypot(dy) / 2.0 + t, t], angle: dy.atan2(dx) }
        }
    }

    /// An axis-aligned square.
    pub fn square(centre: [f64; 2], side: f64) -> Shape {
        Shape::Rect { centre, half: [side / 2.0; 2], angle: 0.0 }
    }

    /// An axis-aligned box from its lower-left and upper-right corners.
    pub fn aabb(min: [f64; 2], max: [f64; 2]) -> Shape {
        let centre = [(min[0] + max[0]) / 2.0, (min[1] + max[1]) / 2.0];
        Shape::Rect { centre, half: [(max[0] - min[0]) / 2.0, (max[1] - min[1]) / 2.0], angle: 0.0 }
    }

    /// Whether `p` lies inside (boundary included).
    pub fn contains(&self, p: [f64; 2]) -> bool {
        match self {
            Shape::Rect { centre, half, angle } => {
                let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
                let (s, c) = if *angle == 0.0 { (0.0, 1.0) } else { angle.sin_cos() };
                (c * dx + s * dy).abs() <= half[0] && (-s * dx + c * dy).abs() <= half[1]
            }
            Shape::Disc { centre, radius } => (p[0] - centre[0]).hypot(p[1] - centre[1]) <= *radius,
            Shape::Blob { centre, radii } => {
                let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
                let sector = dy.atan2(dx).rem_euclid(TAU) / TAU * radii.len() as f64;
                let k = (sector.floor() as usize).min(radii.len() - 1);
                let w = sector - k as f64;
                let boundary = radii[k] * (1.0 - w) + radii[(k + 1) % radii.len()] * w;
                dx.hypot(dy) <= boundary
            }
        }
    }

    /// Bounding box: (min x, min y, max x, max y).
    pub fn bounds(&self) -> [f64; 4] {
        let (centre, ex, ey) = match self {
            Shape::Rect { centre, half, angle } => {
                let (s, c) = angle.sin_cos();
                (centre, half[0] * c.abs() + half[1] * s.abs(), half[0] * s.abs() + half[1] * c.abs())
            }
            Shape::Disc { centre, radius } => (centre, *radius, *radius),
            Shape::Blob { centre, radii } => {
                let r = radii.iter().copied().fold(0.0, f64::max);
                (centre, r, r)
            }
        };
        [centre[0] - ex, centre[1] - ey, centre[0] + ex, centre[1] + ey]
    }
}

/// The cells of `grid` whose centres lie in `shape`.
pub fn cells_in(grid: &Grid, shape: &Shape) -> Vec<(usize, usize)> {
    let [x0, y0, x1, y1] = shape.bounds();
    let (i0, j0) = grid.cell_of(x0, y0);
    let (i1, j1) = grid.cell_of(x1, y1);
    let clamp = |v: i64, n: usize| v.clamp(0, n as i64 - 1) as usize;
    let (i0, i1) = (clamp(i0, grid.width()), clamp(i1, grid.width()));
    let (j0, j1) = (clamp(j0, grid.height()), clamp(j1, grid.height()));
    let mut cells = Vec::new();
    for j in j0..=j1 {
        for i in i0..=i1 {
            if shape.contains(grid.centre_of(i as i64, j as i64)) {
                cells.push((i, j));
            }
        }
    }
    cells
}

/// Sets the cells whose centres lie in `shape`.
pub fn fill(grid: &mut Grid, shape: &Shape, cell: Cell) {
    for (i, j) in cells_in(grid, shape) {
        grid.set(i, j, cell);
    }
}

/// Walls of `thickness` along the four edges of the grid, inside it.
pub fn border(grid: &mut Grid, thickness: f64) {
    let [x0, y0, x1, y1] = grid.bounds();
    for shape in [
        Shape::aabb([x0, y0], [x1, y0 + thickness]),
        Shape::aabb([x0, y1 - thickness], [x1, y1]),
        Shape::aabb([x0, y0], [x0 + thickness, y1]),
        Shape::aabb([x1 - thickness, y0], [x1, y1]),
    ] {
        fill(grid, &shape, Cell::Occupied);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn occupied(grid: &Grid) -> Vec<(usize, usize)> {
        (0..grid.height())
            .flat_map(|j| (0..grid.width()).map(move |i| (i, j)))
            .filter(|&(i, j)| grid.cell(i, j) == Some(Cell::Occupied))
            .collect()
    }

    #[test]
    fn a_wall_covers_the_cells_whose_centres_it_contains() {
        // 0.1 m cells from (0, 0): centres at 0.05, 0.15, ... A wall from (0.2, 0.3) to
        // (0.5, 0.3), 0.2 thick, spans x in [0.1, 0.6], y in [0.2, 0.4]: centres 0.15..0.55
        // (i = 1..=5) and 0.25, 0.35 (j = 2, 3).
        let mut grid = Grid::free(10, 10, 0.1, [0.0, 0.0]);
        fill(&mut grid, &Shape::wall([0.2, 0.3], [0.5, 0.3], 0.2), Cell::Occupied);
        let expected: Vec<(usize, usize)> = (2..=3).flat_map(|j| (1..=5).map(move |i| (i, j))).collect();
        assert_eq!(occupied(&grid), expected);
    }

    #[test]
    fn rotated_rectangles_discs_and_blobs() {
        // A 45-degree bar through the centre of a 1 m grid covers its diagonal cells.
        let mut grid = Grid::free(10, 10, 0.1, [0.0, 0.0]);
        fill(&mut grid, &Shape::wall([0.05, 0.05], [0.95, 0.95], 0.05), Cell::Occupied);
        assert_eq!(occupied(&grid), (0..10).map(|k| (k, k)).collect::<Vec<_>>());
        // A disc of radius 0.12 at the centre of cell (5, 5) holds it and its 4 neighbours
        // (at 0.1), not the diagonal ones (at 0.141).
        let mut grid = Grid::free(10, 10, 0.1, [0.0, 0.0]);
        fill(&mut grid, &Shape::Disc { centre: [0.55, 0.55], radius: 0.12 }, Cell::Occupied);
        assert_eq!(occupied(&grid), [(5, 4), (4, 5), (5, 5), (6, 5), (5, 6)]);
        // A blob whose radius is 0.3 towards +x and 0.05 elsewhere reaches 2 cells along +x.
        let mut radii = vec![0.05; 8];
        radii[0] = 0.3;
        let blob = Shape::Blob { centre: [0.55, 0.55], radii };
        assert!(blob.contains([0.8, 0.55]) && !blob.contains([0.3, 0.55]) && !blob.contains([0.55, 0.8]));
    }

    #[test]
    fn border_walls_lie_inside_the_grid() {
        let mut grid = Grid::free(5, 4, 0.1, [-1.0, 2.0]);
        border(&mut grid, 0.1);
        let free: Vec<(usize, usize)> = (1..3).flat_map(|j| (1..4).map(move |i| (i, j))).collect();
        for j in 0..4 {
            for i in 0..5 {
                let expected = if free.contains(&(i, j)) { Cell::Free } else { Cell::Occupied };
                assert_eq!(grid.cell(i, j), Some(expected), "({i}, {j})");
            }
        }
    }
}
