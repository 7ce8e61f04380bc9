//! What a laser SLAM map adds to a drawing of a building (as gmapping / slam_toolbox maps
//! saved by map_server show it): ragged walls 1-3 cells thick, small gaps where the laser
//! saw through a wall or never saw it, and isolated speckle (occupied and unknown cells) in
//! free space. (Unknown space around the building and rooms left unknown behind a closed
//! door are drawn by the families themselves, [`super::buildings`].)
//!
//! Every artefact keeps the free space the robot needs: bumps grow walls by one cell, gaps
//! are too narrow to drive through (at most 0.15 m, the Kobuki is 0.354 m wide), and speckle
//! stays 0.45 m from everything else.

use super::connectivity::collision_mask;
use super::procedural::Dice;
use crate::sim::{Cell, Grid};

/// How strong the artefacts are, from 0 (a clean drawing) to 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Artefacts {
    /// Probability that a wall cell facing free space grows a one-cell bump.
    pub(crate) raggedness: f64,
    /// Gaps per 10 m of wall face.
    pub(crate) gaps_per_10m: f64,
    /// Isolated occupied and unknown cells per 10 m^2 of free floor.
    pub(crate) speckle_per_10m2: f64,
}

impl Artefacts {
    /// Artefacts drawn for one map: each in a range seen on real maps, all scaled by one
    /// strength in [0.3, 1].
    pub(crate) fn draw(dice: &mut Dice) -> Artefacts {
        let strength = dice.uniform(0.3, 1.0);
        Artefacts {
            raggedness: 0.3 * strength,
            gaps_per_10m: 1.5 * strength,
            speckle_per_10m2: 1.0 * strength,
        }
    }
}

/// The cells of `grid` that are occupied and have a free 4-neighbour (a wall's face), with
/// that neighbour's direction.
fn faces(grid: &Grid) -> Vec<(usize, usize, (i64, i64))> {
    let mut out = Vec::new();
    for j in 0..grid.height() {
        for i in 0..grid.width() {
            if grid.cell(i, j) != Some(Cell::Occupied) {
                continue;
            }
            for d in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
                let (x, y) = (i as i64 + d.0, j as i64 + d.1);
                if x >= 0 && y >= 0 && grid.cell(x as usize, y as usize) == Some(Cell::Free) {
                    out.push((i, j, d));
                }
            }
        }
    }
    out
}

/// Applies `artefacts` to `grid`.
pub(crate) fn apply(grid: &mut Grid, artefacts: &Artefacts, dice: &mut Dice) {
    let resolution = grid.resolution();
    // Ragged walls: one-cell bumps on the faces.
    for (i, j, (di, dj)) in faces(grid) {
        if dice.chance(artefacts.raggedness) {
            grid.set((i as i64 + di) as usize, (j as i64 + dj) as usize, Cell::Occupied);
        }
    }
    // Gaps: a short run of cells through the wall, along the face's normal, opened to free
    // (the laser sees through; 1-3 cells wide, no robot fits).
    let faces = faces(grid);
    let face_length = faces.len() as f64 * resolution;
    let gaps = (face_length / 10.0 * artefacts.gaps_per_10m).round() as usize;
    for _ in 0..gaps.min(faces.len()) {
        let (i, j, (di, dj)) = faces[dice.below(faces.len())];
        let width = 1 + dice.below(3) as i64;
        for w in 0..width {
            // Across the wall: up to 4 cells deep, stopping at the first non-occupied cell.
            let (si, sj) = (i as i64 + w * dj.abs(), j as i64 + w * di.abs());
            for depth in 0..4 {
                let (x, y) = (si - depth * di, sj - depth * dj);
                if x < 0 || y < 0 || grid.cell(x as usize, y as usize) != Some(Cell::Occupied) {
                    break;
                }
                grid.set(x as usize, y as usize, Cell::Free);
            }
        }
    }
    // Speckle in open floor only: cells 0.45 m from every obstacle.
    let open = collision_mask(grid, 0.45);
    let open_cells: Vec<usize> = (0..open.len()).filter(|&k| !open[k]).collect();
    let area = open_cells.len() as f64 * resolution * resolution;
    let specks = (area / 10.0 * artefacts.speckle_per_10m2).round() as usize;
    let width = grid.width();
    for _ in 0..specks.min(open_cells.len()) {
        let k = open_cells[dice.below(open_cells.len())];
        let cell = if dice.chance(0.7) { Cell::Occupied } else { Cell::Unknown };
        grid.set(k % width, k / width, cell);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::maps::connectivity::free_space;
    use crate::maps::draw::{Shape, fill};

    /// A 12 m x 8 m room split by a wall with a 0.9 m door.
    fn room() -> Grid {
        let mut grid = Grid::free(240, 160, 0.05, [0.0, 0.0]);
        crate::maps::draw::border(&mut grid, 0.1);
        fill(&mut grid, &Shape::aabb([5.95, 0.0], [6.05, 8.0]), Cell::Occupied);
        fill(&mut grid, &Shape::aabb([5.9, 3.5], [6.1, 4.4]), Cell::Free);
        grid
    }

    #[test]
    fn artefacts_roughen_walls_and_speckle_the_floor_but_keep_the_robot_s_free_space_connected() {
        let clean = room();
        let strongest = Artefacts { raggedness: 0.3, gaps_per_10m: 1.5, speckle_per_10m2: 1.0 };
        let mut grid = clean.clone();
        apply(&mut grid, &strongest, &mut Dice::new(4, 0));
        let count = |g: &Grid, c: Cell| g.cells().iter().filter(|&&x| x == c).count();
        // Bumps: about 0.3 of the free cells next to a wall became occupied (fewer where a
        // cell faces two walls, or a gap opened).
        let next_to_walls = (1..159)
            .flat_map(|j| (1..239).map(move |i| (i, j)))
            .filter(|&(i, j)| {
                clean.cell(i, j) == Some(Cell::Free)
                    && [(i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)]
                        .iter()
                        .any(|&(x, y)| clean.cell(x, y) == Some(Cell::Occupied))
            })
            .count();
        let grown = count(&grid, Cell::Occupied) as f64 - count(&clean, Cell::Occupied) as f64;
        assert!((0.15..0.35).contains(&(grown / next_to_walls as f64)), "{grown} of {next_to_walls}");
        // Speckle: about 1 per 10 m^2 of the floor 0.45 m from everything (about 75 m^2).
        let open = collision_mask(&clean, 0.45);
        let specks = (0..open.len()).filter(|&k| !open[k] && grid.cells()[k] != Cell::Free).count();
        assert!((4..=12).contains(&specks), "{specks}");
        // Gaps: wall cells of the drawing that are free now, in runs of at most 3 cells along
        // a wall (0.15 m, where no robot fits).
        let opened = (0..clean.cells().len())
            .filter(|&k| clean.cells()[k] == Cell::Occupied && grid.cells()[k] == Cell::Free)
            .count();
        assert!(opened > 0, "gaps");
        // The Kobuki still reaches both halves: one connected region.
        let space = free_space(&grid, crate::sim::robot::RADIUS);
        assert!(space.connected_fraction() > 0.99, "{}", space.connected_fraction());
    }
}
