//! Where a round robot fits, and which of that space is connected: what a map needs so that
//! start/target pairs can be drawn in it, and what the map tests and generators check.

use crate::sim::Grid;
use std::collections::VecDeque;

/// The cells (as offsets) whose squares come closer than `radius` metres to the centre of cell
/// (0, 0): a disc of that radius on a cell's centre overlaps exactly those cells.
pub(crate) struct DiscStencil {
    offsets: Vec<(i64, i64)>,
}

impl DiscStencil {
    pub(crate) fn new(radius: f64, resolution: f64) -> DiscStencil {
        let r = radius / resolution;
        let reach = r.ceil() as i64 + 1;
        let gap = |d: i64| (d.abs() as f64 - 0.5).max(0.0);
        let offsets = (-reach..=reach)
            .flat_map(|dj| (-reach..=reach).map(move |di| (di, dj)))
            .filter(|&(di, dj)| gap(di).hypot(gap(dj)) < r)
            .collect();
        DiscStencil { offsets }
    }

    /// Marks in `mask` the cells a disc touching cell (i, j) can be centred on.
    pub(crate) fn paint(&self, mask: &mut [bool], width: usize, height: usize, i: usize, j: usize) {
        for &(di, dj) in &self.offsets {
            let (x, y) = (i as i64 + di, j as i64 + dj);
            if x >= 0 && y >= 0 && (x as usize) < width && (y as usize) < height {
                mask[y as usize * width + x as usize] = true;
            }
        }
    }
}

/// Row-major flags: a disc of `radius` centred on the cell's centre would overlap a blocked
/// cell (occupied, unknown, or outside the grid).
pub fn collision_mask(grid: &Grid, radius: f64) -> Vec<bool> {
    let (width, height, resolution) = (grid.width(), grid.height(), grid.resolution());
    // Outside the grid is blocked: a cell collides when its centre is nearer than `radius` to
    // the grid's edge.
    let near_edge =
        |k: usize, n: usize| ((k as f64 + 0.5).min(n as f64 - k as f64 - 0.5)) * resolution < radius;
    let mut mask: Vec<bool> = (0..height)
        .flat_map(|j| (0..width).map(move |i| near_edge(i, width) || near_edge(j, height)))
        .collect();
    let disc = DiscStencil::new(radius, resolution);
    for (index, _) in grid.blocked_cells().iter().enumerate().filter(|(_, b)| **b) {
        disc.paint(&mut mask, width, height, index % width, index / width);
    }
    mask
}

/// The space a round robot can drive in.
#[derive(Clone, Debug, PartialEq)]
pub struct FreeSpace {
    /// Cells where the robot fits.
    pub fits: usize,
    /// Row-major flags of the largest 4-connected region of such cells.
    pub region: Vec<bool>,
    /// Cells in that region.
    pub region_cells: usize,
}

impl FreeSpace {
    /// The share of the cells where the robot fits that lie in the largest region: 1 when all
    /// free space is one connected piece.
    pub fn connected_fraction(&self) -> f64 {
        if self.fits == 0 { 0.0 } else { self.region_cells as f64 / self.fits as f64 }
    }
}

/// Where a disc of `radius` fits in `grid`, and its largest connected region.
pub fn free_space(grid: &Grid, radius: f64) -> FreeSpace {
    let (width, height) = (grid.width(), grid.height());
    let fit: Vec<bool> = collision_mask(grid, radius).iter().map(|c| !c).collect();
    let mut label = vec![usize::MAX; fit.len()];
    let mut sizes = Vec::new();
    for seed in 0..fit.len() {
        if !fit[seed] || label[seed] != usize::MAX {
            continue;
        }
        let id = sizes.len();
        let mut size = 0;
        let mut queue = VecDeque::from([seed]);
        label[seed] = id;
        while let Some(at) = queue.pop_front() {
            size += 1;
            let (i, j) = (at % width, at / width);
            let neighbours = [
                (i > 0).then(|| at - 1),
                (i + 1 < width).then(|| at + 1),
                (j > 0).then(|| at - width),
                (j + 1 < height).then(|| at + width),
            ];
            for next in neighbours.into_iter().flatten() {
                if fit[next] && label[next] == usize::MAX {
                    label[next] = id;
                    queue.push_back(next);
                }
            }
        }
        sizes.push(size);
    }
    let largest = (0..sizes.len()).max_by_key(|&id| (sizes[id], std::cmp::Reverse(id)));
    let region = label.iter().map(|&l| Some(l) == largest).collect();
    FreeSpace { fits: sizes.iter().sum(), region, region_cells: largest.map_or(0, |id| sizes[id]) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Cell;

    #[test]
    fn the_disc_stencil_matches_hand_counts() {
        // Radius 0.15 on 0.1 m cells: the 4 neighbours' squares are 0.05 away, the diagonal
        // ones 0.0707, the next ring 0.15 (not < 0.15). So 9 cells.
        assert_eq!(DiscStencil::new(0.15, 0.1).offsets.len(), 9);
        // Radius 0.05 exactly: the neighbours' squares are 0.05 away, not nearer: 1 cell.
        assert_eq!(DiscStencil::new(0.05, 0.1).offsets.len(), 1);
    }

    #[test]
    fn a_wall_with_a_door_is_one_region_and_without_it_two() {
        // 1.1 m x 0.5 m at 0.1 m, a wall filling column 5 (x in [0.5, 0.6]), robot radius
        // 0.12. A cell's centre must be >= 0.12 from the grid's edges and the wall: columns 1..=3
        // and 7..=9 (column 0's centre is 0.05 from the edge, column 4's 0.05 from the wall),
        // rows 1..=3. Two regions of 9 cells.
        let mut grid = Grid::free(11, 5, 0.1, [0.0, 0.0]);
        for j in 0..5 {
            grid.set(5, j, Cell::Occupied);
        }
        let closed = free_space(&grid, 0.12);
        assert_eq!(closed.fits, 18);
        assert_eq!(closed.region_cells, 9);
        assert!((closed.connected_fraction() - 0.5).abs() < 1e-12);
        // Ties go to the region found first (the left one).
        assert!(closed.region[2 * 11 + 2] && !closed.region[2 * 11 + 8]);
        // A door in rows 1..=3: row 2's centre is 0.158 from the wall's remaining squares.
        for j in 1..4 {
            grid.set(5, j, Cell::Free);
        }
        let open = free_space(&grid, 0.12);
        assert_eq!(open.connected_fraction(), 1.0);
    }
}
