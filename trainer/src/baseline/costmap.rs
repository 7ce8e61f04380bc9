//! The rolling costmap, as costmap_2d builds one from a laser with no prior map: a
//! robot-centred window that moves with the robot by whole cells, an obstacle layer (every
//! scan clears the cells its rays cross, up to `raytrace_range`, and marks the cells of its
//! returns nearer than `obstacle_range`; the cells under the footprint are cleared), and an
//! inflation layer (costs that decay with the distance to the nearest obstacle cell).
//! Cells nobody has seen are unknown, and unknown is free for planning, as move_base plans
//! without a map.
//!
//! Costs are costmap_2d's (`cost_values.h`): 254 lethal, 253 inscribed, 252 down to 0 by
//! `InflationLayer::computeCost` (see [`Inflation::cost`]).

use super::params::MoveBaseParams;
use navsim::sim::distance::DistanceField;
use navsim::sim::grid::{Cell, Grid};
use navsim::sim::raycast::LaserSpec;
use navsim::sim::robot::Pose;

/// An obstacle's own cell (costmap_2d `LETHAL_OBSTACLE`).
pub const LETHAL_OBSTACLE: u8 = 254;
/// A cell within the inscribed radius of an obstacle: the footprint would touch it
/// (costmap_2d `INSCRIBED_INFLATED_OBSTACLE`).
pub const INSCRIBED_INFLATED_OBSTACLE: u8 = 253;

/// What the obstacle layer holds in a cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mark {
    /// Never seen (or reset by a recovery).
    Unknown,
    /// A ray passed through it.
    Free,
    /// A return fell in it.
    Obstacle,
}

/// costmap_2d's inflation layer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inflation {
    /// Footprint radius with padding, m.
    pub inscribed_radius: f64,
    /// Distance over which costs decay, m.
    pub inflation_radius: f64,
    /// Exponential rate of the decay, 1/m.
    pub cost_scaling_factor: f64,
}

impl Inflation {
    /// The layer's reach in cells: `cellDistance(inflation_radius)`, the radius rounded up
    /// (less a hair, so that 0.5 m on 0.05 m cells is 10 cells whatever the rounding of the
    /// division).
    pub fn cell_radius(&self, resolution: f64) -> usize {
        (self.inflation_radius / resolution - 1e-9).ceil().max(0.0) as usize
    }

    /// The cost of a cell `distance` m (centre to centre) from the nearest obstacle cell on
    /// cells of `resolution`: `InflationLayer::computeCost`, 254 on the obstacle, 253 within
    /// the inscribed radius, `252 · exp(-cost_scaling_factor · (distance - inscribed_radius))`
    /// truncated beyond it, and 0 past the layer's reach.
    pub fn cost(&self, distance: f64, resolution: f64) -> u8 {
        if distance <= 0.0 {
            LETHAL_OBSTACLE
        } else if distance / resolution > self.cell_radius(resolution) as f64 + 1e-9 {
            0
        } else if distance <= self.inscribed_radius {
            INSCRIBED_INFLATED_OBSTACLE
        } else {
            let factor = (-self.cost_scaling_factor * (distance - self.inscribed_radius)).exp();
            (f64::from(INSCRIBED_INFLATED_OBSTACLE - 1) * factor) as u8
        }
    }
}

/// Distances, m, from every cell of a `width` x `height` window to the nearest cell for which
/// `blocked` holds, exact up to `pad` cells beyond the window's border (the distance
/// transform counts its own border as blocked, so the window is padded with free cells).
pub fn padded_distances(
    width: usize,
    height: usize,
    resolution: f64,
    pad: usize,
    blocked: impl Fn(usize) -> bool,
) -> Vec<f32> {
    let mut grid = Grid::free(width + 2 * pad, height + 2 * pad, resolution, [0.0, 0.0]);
    for c in (0..width * height).filter(|&c| blocked(c)) {
        grid.set(c % width + pad, c / width + pad, Cell::Occupied);
    }
    let field = DistanceField::new(&grid);
    (0..width * height).map(|c| field.at((c % width + pad) as i64, (c / width + pad) as i64)).collect()
}

/// Cells [`padded_distances`] transforms for a `width` x `height` window padded by `pad`.
pub fn padded_cells(width: usize, height: usize, pad: usize) -> usize {
    (width + 2 * pad) * (height + 2 * pad)
}

/// Calls `visit` on the cells of the Bresenham line from `from` to `to`, the last one
/// excluded (costmap_2d's `raytraceLine`: the cell of a return is not cleared), until
/// `visit` returns false. Returns how many cells were visited.
pub fn trace_line(from: (i64, i64), to: (i64, i64), mut visit: impl FnMut(i64, i64) -> bool) -> usize {
    let (dx, dy) = ((to.0 - from.0).abs(), (to.1 - from.1).abs());
    let (sx, sy) = ((to.0 - from.0).signum(), (to.1 - from.1).signum());
    let (mut x, mut y) = from;
    let mut error = dx - dy;
    let mut visited = 0;
    while (x, y) != to {
        if !visit(x, y) {
            break;
        }
        visited += 1;
        let doubled = 2 * error;
        if doubled > -dy {
            error -= dy;
            x += sx;
        }
        if doubled < dx {
            error += dx;
            y += sy;
        }
    }
    visited
}

/// The rolling window: obstacle marks, the distance to the nearest obstacle and the cost of
/// every cell.
#[derive(Clone, Debug)]
pub struct RollingCostmap {
    width: usize,
    height: usize,
    resolution: f64,
    /// Global index (`floor(x / resolution)`, `floor(y / resolution)`) of cell (0, 0).
    origin: (i64, i64),
    marks: Vec<Mark>,
    distance: Vec<f32>,
    cost: Vec<u8>,
    inflation: Inflation,
}

impl RollingCostmap {
    /// An all-unknown window of the parameters' size, centred on the map origin.
    pub fn new(params: &MoveBaseParams) -> Self {
        let cells = |side: f64| ((side / params.resolution).round() as usize).max(1);
        let (width, height) = (cells(params.width), cells(params.height));
        let mut costmap = RollingCostmap {
            width,
            height,
            resolution: params.resolution,
            origin: (-(width as i64) / 2, -(height as i64) / 2),
            marks: vec![Mark::Unknown; width * height],
            distance: Vec::new(),
            cost: Vec::new(),
            inflation: Inflation {
                inscribed_radius: params.inscribed_radius(),
                inflation_radius: params.inflation_radius,
                cost_scaling_factor: params.cost_scaling_factor,
            },
        };
        costmap.inflate();
        costmap
    }

    /// Columns and rows.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// Cell side, m.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// Map-frame position of the window's lower-left corner.
    pub fn origin(&self) -> [f64; 2] {
        [self.origin.0 as f64 * self.resolution, self.origin.1 as f64 * self.resolution]
    }

    /// The costs of all cells, row-major, row 0 at the bottom.
    pub fn costs(&self) -> &[u8] {
        &self.cost
    }

    fn global_cell(&self, x: f64, y: f64) -> (i64, i64) {
        ((x / self.resolution).floor() as i64, (y / self.resolution).floor() as i64)
    }

    fn index_of_global(&self, (gi, gj): (i64, i64)) -> Option<usize> {
        let (i, j) = (gi - self.origin.0, gj - self.origin.1);
        (i >= 0 && j >= 0 && i < self.width as i64 && j < self.height as i64)
            .then(|| j as usize * self.width + i as usize)
    }

    /// Row-major index of the cell holding a map-frame point, if it is in the window.
    pub fn index_of(&self, x: f64, y: f64) -> Option<usize> {
        self.index_of_global(self.global_cell(x, y))
    }

    /// Map-frame centre of cell `index`.
    pub fn centre_of(&self, index: usize) -> [f64; 2] {
        let (i, j) =
            ((index % self.width) as i64 + self.origin.0, (index / self.width) as i64 + self.origin.1);
        [(i as f64 + 0.5) * self.resolution, (j as f64 + 0.5) * self.resolution]
    }

    /// The mark of the cell holding a point; `None` outside the window.
    pub fn mark_at(&self, x: f64, y: f64) -> Option<Mark> {
        self.index_of(x, y).map(|c| self.marks[c])
    }

    /// The cost of the cell holding a point; outside the window nothing is known, which is
    /// free (0).
    pub fn cost_at(&self, x: f64, y: f64) -> u8 {
        self.index_of(x, y).map_or(0, |c| self.cost[c])
    }

    /// Distance from the centre of the cell holding a point to the nearest obstacle cell's
    /// centre, m (a lower bound beyond the inflation radius); infinite outside the window.
    pub fn distance_at(&self, x: f64, y: f64) -> f64 {
        self.index_of(x, y).map_or(f64::INFINITY, |c| f64::from(self.distance[c]))
    }

    /// Moves the window by whole cells so that the cell holding (x, y) is its centre cell;
    /// cells that stay inside keep their marks, new ones are unknown.
    pub fn centre_on(&mut self, x: f64, y: f64) {
        let (gi, gj) = self.global_cell(x, y);
        let origin = (gi - self.width as i64 / 2, gj - self.height as i64 / 2);
        if origin == self.origin {
            return;
        }
        let mut marks = vec![Mark::Unknown; self.width * self.height];
        for (c, mark) in marks.iter_mut().enumerate() {
            let global = ((c % self.width) as i64 + origin.0, (c / self.width) as i64 + origin.1);
            if let Some(old) = self.index_of_global(global) {
                *mark = self.marks[old];
            }
        }
        self.origin = origin;
        self.marks = marks;
    }

    /// One scan taken at `pose` by `laser`: the window recentred on the robot, every ray's
    /// cells cleared up to `raytrace_range`, the returns nearer than `obstacle_range` marked,
    /// the cells under a footprint of `footprint_radius` cleared, the costs recomputed.
    /// Non-finite, negative and no-return (max-range) readings are passed over, as
    /// costmap_2d's laser projection drops them. Returns how many cells the rays crossed.
    pub fn update(
        &mut self,
        pose: Pose,
        scan: &[f32],
        laser: &LaserSpec,
        obstacle_range: f64,
        raytrace_range: f64,
        footprint_radius: f64,
    ) -> usize {
        self.centre_on(pose[0], pose[1]);
        let sensor = laser.origin(pose);
        let from = self.global_cell(sensor[0], sensor[1]);
        let returns = scan.iter().enumerate().filter_map(|(k, &r)| {
            let r = f64::from(r);
            (r.is_finite() && r >= 0.0 && r < laser.max_range)
                .then(|| (r, pose[2] + laser.angle_min + laser.angle_increment * k as f64))
        });
        let point =
            |range: f64, angle: f64| [sensor[0] + range * angle.cos(), sensor[1] + range * angle.sin()];
        let mut crossed = 0;
        // Clearing first, then marking, as costmap_2d's obstacle layer updates.
        for (r, angle) in returns.clone() {
            let [x, y] = point(r.min(raytrace_range), angle);
            crossed +=
                trace_line(from, self.global_cell(x, y), |gi, gj| match self.index_of_global((gi, gj)) {
                    Some(c) => {
                        self.marks[c] = Mark::Free;
                        true
                    }
                    None => false,
                });
        }
        for (r, angle) in returns.filter(|&(r, _)| r < obstacle_range) {
            let [x, y] = point(r, angle);
            if let Some(c) = self.index_of(x, y) {
                self.marks[c] = Mark::Obstacle;
            }
        }
        self.clear_footprint(pose, footprint_radius);
        self.inflate();
        crossed
    }

    /// The cells whose centres lie under the footprint become free (costmap_2d's
    /// `footprint_clearing_enabled`).
    fn clear_footprint(&mut self, pose: Pose, radius: f64) {
        let reach = (radius / self.resolution).ceil() as i64 + 1;
        let (ci, cj) = self.global_cell(pose[0], pose[1]);
        for gj in cj - reach..=cj + reach {
            for gi in ci - reach..=ci + reach {
                let centre = [(gi as f64 + 0.5) * self.resolution, (gj as f64 + 0.5) * self.resolution];
                if (centre[0] - pose[0]).hypot(centre[1] - pose[1]) <= radius
                    && let Some(c) = self.index_of_global((gi, gj))
                {
                    self.marks[c] = Mark::Free;
                }
            }
        }
    }

    /// ClearCostmapRecovery: every cell whose centre lies outside the square of side `side`
    /// centred on (x, y) becomes unknown; the costs are recomputed.
    pub fn clear_outside(&mut self, x: f64, y: f64, side: f64) {
        for c in 0..self.marks.len() {
            let [cx, cy] = self.centre_of(c);
            if (cx - x).abs() > side / 2.0 || (cy - y).abs() > side / 2.0 {
                self.marks[c] = Mark::Unknown;
            }
        }
        self.inflate();
    }

    /// The padding of the inflation's distance transform: one cell beyond its reach.
    fn inflation_pad(&self) -> usize {
        self.inflation.cell_radius(self.resolution) + 1
    }

    /// Cells the inflation's distance transform covers, every period.
    pub fn inflation_transform_cells(&self) -> usize {
        padded_cells(self.width, self.height, self.inflation_pad())
    }

    /// Recomputes the distance to the nearest obstacle cell and the cost of every cell.
    fn inflate(&mut self) {
        let pad = self.inflation_pad();
        let marks = &self.marks;
        self.distance =
            padded_distances(self.width, self.height, self.resolution, pad, |c| marks[c] == Mark::Obstacle);
        self.cost =
            self.distance.iter().map(|&d| self.inflation.cost(f64::from(d), self.resolution)).collect();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn costmap() -> RollingCostmap {
        RollingCostmap::new(&MoveBaseParams::TURTLEBOT)
    }

    /// A laser of one beam straight ahead, mounted at the robot centre.
    const ONE_BEAM: LaserSpec =
        LaserSpec { beams: 1, angle_min: 0.0, angle_increment: 0.0, forward_offset: 0.0, max_range: 30.0 };

    #[test]
    fn a_return_marks_its_cell_and_a_later_ray_through_it_clears_it() {
        let mut map = costmap();
        // A return 1.0 m ahead of a robot at (0.01, 0.01) facing +x: the cell of (1.01, 0.01).
        map.update([0.01, 0.01, 0.0], &[1.0], &ONE_BEAM, 2.5, 3.0, 0.18);
        assert_eq!(map.mark_at(1.01, 0.01), Some(Mark::Obstacle));
        assert_eq!(map.mark_at(0.51, 0.01), Some(Mark::Free), "the ray before the return");
        assert_eq!(map.mark_at(1.51, 0.01), Some(Mark::Unknown), "beyond the return");
        assert_eq!(map.cost_at(1.01, 0.01), LETHAL_OBSTACLE);
        // The obstacle is gone: the next ray reaches 2.0 m and clears its cell.
        map.update([0.01, 0.01, 0.0], &[2.0], &ONE_BEAM, 2.5, 3.0, 0.18);
        assert_eq!(map.mark_at(1.01, 0.01), Some(Mark::Free));
        assert_eq!(map.mark_at(2.01, 0.01), Some(Mark::Obstacle));
        assert_eq!(map.cost_at(1.01, 0.01), 0, "1 m from the only obstacle, beyond the inflation radius");
    }

    #[test]
    fn far_returns_clear_without_marking_and_no_return_does_nothing() {
        let mut map = costmap();
        map.update([0.01, 0.01, 0.0], &[2.7], &ONE_BEAM, 2.5, 3.0, 0.18);
        assert_eq!(map.mark_at(2.71, 0.01), Some(Mark::Unknown), "beyond obstacle_range: not marked");
        assert_eq!(map.mark_at(2.51, 0.01), Some(Mark::Free));
        let mut map = costmap();
        map.update([0.01, 0.01, 0.0], &[10.0], &ONE_BEAM, 2.5, 3.0, 0.18);
        assert_eq!(map.mark_at(2.96, 0.01), Some(Mark::Free), "cleared up to raytrace_range");
        assert_eq!(map.mark_at(3.06, 0.01), Some(Mark::Unknown));
        for reading in [30.0, f32::NAN, f32::INFINITY, -1.0] {
            let mut map = costmap();
            map.update([0.01, 0.01, 0.0], &[reading], &ONE_BEAM, 2.5, 3.0, 0.18);
            assert_eq!(map.mark_at(1.01, 0.01), Some(Mark::Unknown), "{reading}");
        }
    }

    #[test]
    fn the_window_rolls_with_the_robot_and_keeps_what_it_saw() {
        let mut map = costmap();
        map.update([0.01, 0.01, 0.0], &[1.0], &ONE_BEAM, 2.5, 3.0, 0.18);
        map.centre_on(2.0, 0.0);
        assert_eq!(map.mark_at(1.01, 0.01), Some(Mark::Obstacle));
        let [ox, oy] = map.origin();
        assert!((ox + 2.0).abs() < 1e-9 && (oy + 4.0).abs() < 1e-9, "({ox}, {oy})");
        map.centre_on(6.0, 0.0);
        assert_eq!(map.mark_at(1.01, 0.01), None, "outside the window now");
        map.centre_on(2.0, 0.0);
        assert_eq!(map.mark_at(1.01, 0.01), Some(Mark::Unknown), "forgotten once outside");
    }

    /// costmap_2d's formula written out for one obstacle cell at 0.05 m, inscribed radius
    /// 0.19, inflation radius 0.5, scaling 5: cost(d) = floor(252 exp(-5 (d - 0.19))).
    #[test]
    fn the_inflation_profile_is_costmap_2ds() {
        let mut map = costmap();
        map.update([0.01, 0.01, 0.0], &[1.0], &ONE_BEAM, 2.5, 3.0, 0.18);
        let obstacle = map.index_of(1.01, 0.01).unwrap();
        let [ox, oy] = map.centre_of(obstacle);
        for (di, dj) in
            [(0, 0), (1, 0), (2, 2), (3, 0), (4, 0), (5, 1), (7, 0), (6, 6), (10, 0), (8, 6), (11, 0)]
        {
            let d = 0.05 * f64::hypot(di as f64, dj as f64);
            let expected: u8 = if d == 0.0 {
                254
            } else if d > 0.5 + 1e-9 {
                0
            } else if d <= 0.19 {
                253
            } else {
                (252.0 * (-5.0 * (d - 0.19)).exp()).floor() as u8
            };
            let got = map.cost_at(ox + 0.05 * di as f64, oy + 0.05 * dj as f64);
            assert_eq!(got, expected, "({di}, {dj}) at {d:.4} m");
        }
        // Hand values: 0.2 m -> 252 e^-0.05 = 239.7; 0.35 m -> 252 e^-0.8 = 113.2.
        assert_eq!(map.cost_at(ox + 0.2, oy), 239);
        assert_eq!(map.cost_at(ox + 0.35, oy), 113);
    }

    #[test]
    fn a_reset_forgets_what_lies_outside_its_square() {
        let mut map = costmap();
        map.update([0.01, 0.01, 0.0], &[2.0], &ONE_BEAM, 2.5, 3.0, 0.18);
        map.clear_outside(0.0, 0.0, 3.0);
        assert_eq!(map.mark_at(2.01, 0.01), Some(Mark::Unknown));
        assert_eq!(map.mark_at(1.01, 0.01), Some(Mark::Free), "inside the 3 m square");
        assert_eq!(map.cost_at(2.01, 0.01), 0);
    }

    #[test]
    fn bresenham_visits_every_cell_but_the_last() {
        let mut cells = Vec::new();
        trace_line((0, 0), (5, 2), |i, j| {
            cells.push((i, j));
            true
        });
        assert_eq!(cells, vec![(0, 0), (1, 0), (2, 1), (3, 1), (4, 2)]);
        assert_eq!(trace_line((3, 3), (3, 3), |_, _| true), 0);
    }
}
