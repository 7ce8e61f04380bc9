//! Shortest-path distances to a target: 8-connected Dijkstra on a coarse grid whose obstacles
//! are dilated, the seed's navigation function for the shortest-path reward (seed
//! `utils/map.py` l.26-66: 0.1 m cells, obstacles dilated by ceil(0.1/0.1) = 1 cell, step cost
//! 0.1 or 0.1·sqrt 2, recomputed for every target). The expert's global planner uses the same
//! field on its own costmap.

use super::grid::Grid;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// Cell side of the seed's Dijkstra grid, metres.
pub const SEED_RESOLUTION: f64 = 0.1;
/// Dilation of obstacles on that grid, cells (seed `--obstacle_padding 0.1`).
pub const SEED_DILATION: usize = 1;

/// A blocked/free mask on a grid of its own resolution, aligned with the map's origin.
#[derive(Clone, Debug, PartialEq)]
pub struct CoarseMask {
    width: usize,
    height: usize,
    resolution: f64,
    origin: [f64; 2],
    blocked: Vec<bool>,
}

impl CoarseMask {
    /// Rasterises `grid` to cells of `resolution` (a coarse cell is blocked if any map cell
    /// overlapping it is) and dilates the result by `dilation` cells (8-neighbourhood, square).
    pub fn new(grid: &Grid, resolution: f64, dilation: usize) -> Self {
        let [x0, y0, x1, y1] = grid.bounds();
        let width = ((x1 - x0) / resolution - 1e-9).ceil() as usize;
        let height = ((y1 - y0) / resolution - 1e-9).ceil() as usize;
        let mut raw = vec![false; width * height];
        for j in 0..grid.height() {
            for i in 0..grid.width() {
                if !grid.is_blocked(i as i64, j as i64) {
                    continue;
                }
                // The coarse cells this map cell overlaps.
                let lo = |c: usize| ((c as f64 * grid.resolution()) / resolution + 1e-9).floor() as usize;
                let hi =
                    |c: usize| (((c + 1) as f64 * grid.resolution()) / resolution - 1e-9).floor() as usize;
                for cj in lo(j)..=hi(j).min(height - 1) {
                    for ci in lo(i)..=hi(i).min(width - 1) {
                        raw[cj * width + ci] = true;
                    }
                }
            }
        }
        let d = dilation as i64;
        let mut blocked = raw.clone();
        for j in 0..height as i64 {
            for i in 0..width as i64 {
                if raw[(j as usize) * width + i as usize] {
                    for nj in (j - d).max(0)..=(j + d).min(height as i64 - 1) {
                        for ni in (i - d).max(0)..=(i + d).min(width as i64 - 1) {
                            blocked[nj as usize * width + ni as usize] = true;
                        }
                    }
                }
            }
        }
        CoarseMask { width, height, resolution, origin: [x0, y0], blocked }
    }

    /// The seed's Dijkstra mask: 0.1 m cells, obstacles dilated by one cell.
    pub fn seed(grid: &Grid) -> Self {
        Self::new(grid, SEED_RESOLUTION, SEED_DILATION)
    }

    /// The cell of a map-frame point, if inside.
    pub fn cell_of(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let i = ((x - self.origin[0]) / self.resolution).floor();
        let j = ((y - self.origin[1]) / self.resolution).floor();
        (i >= 0.0 && j >= 0.0 && (i as usize) < self.width && (j as usize) < self.height)
            .then_some((i as usize, j as usize))
    }

    /// Whether cell (i, j) is blocked.
    pub fn is_blocked(&self, i: usize, j: usize) -> bool {
        self.blocked[j * self.width + i]
    }

    /// Columns and rows.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// Cell side, metres.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// Map-frame centre of cell (i, j).
    pub fn centre_of(&self, i: usize, j: usize) -> [f64; 2] {
        [
            self.origin[0] + (i as f64 + 0.5) * self.resolution,
            self.origin[1] + (j as f64 + 0.5) * self.resolution,
        ]
    }
}

/// Shortest-path distances (metres) from every cell of a [`CoarseMask`] to a target cell;
/// `f64::INFINITY` for blocked and unreachable cells.
#[derive(Clone, Debug)]
pub struct DistanceToTarget {
    mask_width: usize,
    distance: Vec<f64>,
}

#[derive(PartialEq)]
struct Entry(f64, usize);

impl Eq for Entry {}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        // Min-heap on distance; ties by index keep the order deterministic.
        other.0.total_cmp(&self.0).then_with(|| other.1.cmp(&self.1))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// 8-connected Dijkstra from `source` on a `width` x `height` grid with cells of side
/// `resolution`: `weight[c]` multiplies the cost of moving through cell c (`None` = blocked).
/// A move between two cells costs its length times the mean of their weights. Returns the
/// cost-to-source of every cell (`f64::INFINITY` where unreachable).
pub fn dijkstra_8(
    width: usize,
    height: usize,
    resolution: f64,
    weight: impl Fn(usize) -> Option<f64>,
    source: (usize, usize),
) -> Vec<f64> {
    let start = (source.0 < width && source.1 < height).then(|| (source.1 * width + source.0, 0.0));
    dijkstra_8_from(width, height, resolution, weight, start)
}

/// [`dijkstra_8`] from several sources, each cell index with the cost it starts at (a
/// blocked or out-of-grid source is passed over): the cost-to-go to whichever source is
/// cheapest to reach, counting its start cost.
pub fn dijkstra_8_from(
    width: usize,
    height: usize,
    resolution: f64,
    weight: impl Fn(usize) -> Option<f64>,
    sources: impl IntoIterator<Item = (usize, f64)>,
) -> Vec<f64> {
    let mut distance = vec![f64::INFINITY; width * height];
    let mut heap = BinaryHeap::new();
    for (start, cost) in sources {
        if start < width * height && weight(start).is_some() && cost < distance[start] {
            distance[start] = cost;
            heap.push(Entry(cost, start));
        }
    }
    let diagonal = resolution * std::f64::consts::SQRT_2;
    while let Some(Entry(d, index)) = heap.pop() {
        if d > distance[index] {
            continue;
        }
        let Some(here) = weight(index) else { continue };
        let (i, j) = ((index % width) as i64, (index / width) as i64);
        for (di, dj) in [(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)] {
            let (ni, nj) = (i + di, j + dj);
            if ni < 0 || nj < 0 || ni >= width as i64 || nj >= height as i64 {
                continue;
            }
            let next = nj as usize * width + ni as usize;
            let Some(there) = weight(next) else { continue };
            let length = if di != 0 && dj != 0 { diagonal } else { resolution };
            let nd = d + length * 0.5 * (here + there);
            if nd < distance[next] {
                distance[next] = nd;
                heap.push(Entry(nd, next));
            }
        }
    }
    distance
}

impl DistanceToTarget {
    /// Dijkstra from the cell containing `target`. If that cell is blocked or outside the
    /// mask the field is infinite everywhere (the seed's behaviour: no shaping).
    pub fn new(mask: &CoarseMask, target: [f64; 2]) -> Self {
        let (w, h) = mask.size();
        let source = mask.cell_of(target[0], target[1]).unwrap_or((usize::MAX, usize::MAX));
        let distance = dijkstra_8(w, h, mask.resolution(), |c| (!mask.blocked[c]).then_some(1.0), source);
        DistanceToTarget { mask_width: w, distance }
    }

    /// Distance from the cell containing (x, y); infinite outside the mask.
    pub fn at(&self, mask: &CoarseMask, x: f64, y: f64) -> f64 {
        mask.cell_of(x, y).map_or(f64::INFINITY, |(i, j)| self.distance[j * self.mask_width + i])
    }

    /// Distance of cell (i, j).
    pub fn cell(&self, i: usize, j: usize) -> f64 {
        self.distance[j * self.mask_width + i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::grid::Cell;

    #[test]
    fn open_grid_distances_are_octile() {
        let grid = Grid::free(50, 40, 0.1, [0.0, 0.0]);
        let mask = CoarseMask::new(&grid, 0.1, 0);
        let field = DistanceToTarget::new(&mask, [0.05, 0.05]);
        // 5 cells right and 3 up: 3 diagonal + 2 straight steps.
        let expected = 0.1 * (3.0 * std::f64::consts::SQRT_2 + 2.0);
        assert!((field.cell(5, 3) - expected).abs() < 1e-12);
        assert_eq!(field.cell(0, 0), 0.0);
    }

    #[test]
    fn a_wall_forces_the_detour_computed_by_hand() {
        // 7 x 5 cells; a wall at column 3, rows 0..=3, leaves a gap in row 4 (top).
        let mut grid = Grid::free(7, 5, 0.1, [0.0, 0.0]);
        for j in 0..4 {
            grid.set(3, j, Cell::Occupied);
        }
        let mask = CoarseMask::new(&grid, 0.1, 0);
        let field = DistanceToTarget::new(&mask, [0.05, 0.05]); // target cell (0, 0)
        // Every route from (6, 0) passes the opening (3, 4). Octile distances (diagonal moves
        // may pass the wall's corner, as in the seed): (0,0)->(3,4) is 3 diagonals + 1
        // straight, and so is (3,4)->(6,0).
        let expected = 0.1 * 2.0 * (3.0 * std::f64::consts::SQRT_2 + 1.0);
        assert!((field.cell(6, 0) - expected).abs() < 1e-12, "{}", field.cell(6, 0));
        assert!(field.cell(3, 0).is_infinite());
    }

    #[test]
    fn coarsening_and_dilation() {
        // 0.05 m map, one occupied cell at map cell (5, 5) = x, y in [0.25, 0.3): coarse (2, 2).
        let mut grid = Grid::free(40, 40, 0.05, [-1.0, -1.0]);
        grid.set(25, 25, Cell::Occupied); // x, y in [0.25, 0.30)
        let mask = CoarseMask::seed(&grid);
        assert_eq!(mask.size(), (20, 20));
        let (ci, cj) = mask.cell_of(0.27, 0.27).unwrap();
        assert_eq!((ci, cj), (12, 12));
        for j in 0..20usize {
            for i in 0..20usize {
                let near = i.abs_diff(12) <= 1 && j.abs_diff(12) <= 1;
                assert_eq!(mask.is_blocked(i, j), near, "({i},{j})");
            }
        }
    }
}
