//! The `posts` family: obstacle courses of thin posts between two walls, the kind of course
//! map-less navigation is benchmarked on. A corridor 14 m long and 4.8 m wide between walls;
//! in its middle a 4.5 m x 4.5 m field of 0.15 m posts on a jittered lattice with gaps of
//! 0.5-1.2 m (the footprint's 0.356 m plus what drawing on 5 cm cells takes, up to a
//! comfortable doorway),
//! some pairs merged into short walls; the course starts 2 m before the field
//! ([`START_X`]) and its target lies 10 m ahead ([`TARGET_X`]). Every course is passable for
//! the Kobuki's footprint: a layout the footprint cannot cross is redrawn (from the same seed's
//! stream, so a map stays a function of its seed).

use super::draw::{Shape, border, fill};
use super::procedural::Dice;
use crate::sim::distance::DistanceField;
use crate::sim::robot::RADIUS;
use crate::sim::{Cell, Grid};
use std::collections::VecDeque;

/// Length of the corridor along x, m.
pub const LENGTH: f64 = 14.0;
/// Width of the corridor along y, wall to wall (outer), m.
pub const WIDTH: f64 = 5.0;
/// Side of the post field, m, centred on the origin.
pub const FIELD: f64 = 4.5;
/// Where a course starts: 2 m before the field.
pub const START_X: f64 = -FIELD / 2.0 - 2.0;
/// Where its target lies: 10 m ahead of the start.
pub const TARGET_X: f64 = START_X + 10.0;
/// Side of a post, m.
const POST: f64 = 0.15;
/// Gaps between neighbouring posts, m: 0.5 m at the least, so that a gap stays wider than
/// the footprint once its posts are drawn on 5 cm cells (each can grow by up to a cell).
const GAP: [f64; 2] = [0.5, 1.2];
/// Chance that a post is merged with its neighbour along x or y into a short wall.
const MERGE: f64 = 0.12;
/// Clearance a footprint position needs beyond the radius for the course to count as
/// passable, m.
const PASS_MARGIN: f64 = 0.01;
/// Layouts tried before the field is thinned (every other post removed) to make it passable.
const ATTEMPTS: usize = 20;
/// Thickness of the walls, m.
const WALL: f64 = 0.1;

/// The course of `dice`'s seed at `resolution`.
pub(super) fn course(dice: &mut Dice, resolution: f64) -> Grid {
    for _ in 0..ATTEMPTS {
        let grid = layout(dice, resolution, false);
        if passable(&grid) {
            return grid;
        }
    }
    layout(dice, resolution, true)
}

fn empty(resolution: f64) -> Grid {
    let cells = |side: f64| (side / resolution).round() as usize;
    let mut grid = Grid::free(cells(LENGTH), cells(WIDTH), resolution, [-LENGTH / 2.0, -WIDTH / 2.0]);
    border(&mut grid, WALL);
    grid
}

/// One layout: posts on a lattice of one spacing per axis, jittered by up to a quarter of the
/// gap; `thin` keeps every other post only.
fn layout(dice: &mut Dice, resolution: f64, thin: bool) -> Grid {
    let mut grid = empty(resolution);
    let spacing = [POST + dice.uniform(GAP[0], GAP[1]), POST + dice.uniform(GAP[0], GAP[1])];
    let counts = spacing.map(|s| (FIELD / s).floor() as usize + 1);
    let lo = [0, 1].map(|a| -((counts[a] - 1) as f64) * spacing[a] / 2.0);
    // Two neighbours moving apart or together by a quarter of the spare gap each keep at
    // least the smallest gap.
    let jitter = |dice: &mut Dice, s: f64| dice.uniform(-1.0, 1.0) * (s - POST - GAP[0]).max(0.0) / 4.0;
    for i in 0..counts[0] {
        for j in 0..counts[1] {
            if thin && (i + j) % 2 == 1 {
                continue;
            }
            let centre = [
                lo[0] + i as f64 * spacing[0] + jitter(dice, spacing[0]),
                lo[1] + j as f64 * spacing[1] + jitter(dice, spacing[1]),
            ];
            fill(&mut grid, &Shape::square(centre, POST), Cell::Occupied);
            if dice.chance(MERGE) {
                let axis = dice.below(2);
                let mut end = centre;
                end[axis] += spacing[axis];
                fill(&mut grid, &Shape::wall(centre, end, POST / 2.0), Cell::Occupied);
            }
        }
    }
    grid
}

/// Whether a footprint can get from the start line to the target line: a flood over the cells
/// whose clearance (from the cell centre to the nearest blocked cell's edge) is at least the
/// radius plus [`PASS_MARGIN`].
pub fn passable(grid: &Grid) -> bool {
    let field = DistanceField::new(grid);
    let res = grid.resolution();
    let free = |i: i64, j: i64| f64::from(field.at(i, j)) - res / 2.0 >= RADIUS + PASS_MARGIN;
    let (w, h) = (grid.width() as i64, grid.height() as i64);
    let (start_i, _) = grid.cell_of(START_X, 0.0);
    let (target_i, _) = grid.cell_of(TARGET_X, 0.0);
    let mut seen = vec![false; (w * h) as usize];
    let mut queue: VecDeque<(i64, i64)> =
        (0..h).filter(|&j| free(start_i, j)).map(|j| (start_i, j)).collect();
    for &(i, j) in &queue {
        seen[(j * w + i) as usize] = true;
    }
    while let Some((i, j)) = queue.pop_front() {
        if i >= target_i {
            return true;
        }
        for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)] {
            let (ni, nj) = (i + di, j + dj);
            if ni < 0 || nj < 0 || ni >= w || nj >= h || seen[(nj * w + ni) as usize] || !free(ni, nj) {
                continue;
            }
            seen[(nj * w + ni) as usize] = true;
            queue.push_back((ni, nj));
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wall_across_is_impassable_and_a_gap_wider_than_the_robot_is_not() {
        let mut grid = empty(0.05);
        assert!(passable(&grid));
        fill(&mut grid, &Shape::wall([0.0, -2.5], [0.0, 2.5], 0.05), Cell::Occupied);
        assert!(!passable(&grid), "closed");
        // A 0.6 m gap: about 0.225 m of clearance at its middle, on 5 cm cells.
        let mut grid = empty(0.05);
        fill(&mut grid, &Shape::wall([0.0, -2.5], [0.0, -0.3], 0.05), Cell::Occupied);
        fill(&mut grid, &Shape::wall([0.0, 0.3], [0.0, 2.5], 0.05), Cell::Occupied);
        assert!(passable(&grid), "a 0.6 m gap");
        // A 0.4 m gap: about 0.175 m at its middle, less than the radius 0.178.
        let mut grid = empty(0.05);
        fill(&mut grid, &Shape::wall([0.0, -2.5], [0.0, -0.2], 0.05), Cell::Occupied);
        fill(&mut grid, &Shape::wall([0.0, 0.2], [0.0, 2.5], 0.05), Cell::Occupied);
        assert!(!passable(&grid), "a 0.4 m gap");
    }

    #[test]
    fn courses_are_passable_and_the_field_is_where_it_should_be() {
        for seed in 1..=12 {
            let grid = course(&mut Dice::new(seed, 7), 0.05);
            assert!(passable(&grid), "seed {seed}");
            // Nothing but the walls before the field and after it.
            for x in [START_X, -FIELD / 2.0 - 0.5, FIELD / 2.0 + 0.5, TARGET_X] {
                for y in [-1.5, 0.0, 1.5] {
                    let (i, j) = grid.cell_of(x, y);
                    assert!(!grid.is_blocked(i, j), "seed {seed}: ({x}, {y})");
                }
            }
            // Posts in the field.
            let blocked = (0..grid.height())
                .flat_map(|j| (0..grid.width()).map(move |i| (i, j)))
                .filter(|&(i, j)| {
                    let [x, y] = grid.centre_of(i as i64, j as i64);
                    x.abs() < FIELD / 2.0 && y.abs() < FIELD / 2.0 && grid.is_blocked(i as i64, j as i64)
                })
                .count();
            assert!(blocked > 100, "seed {seed}: {blocked} cells of posts");
        }
    }
}
