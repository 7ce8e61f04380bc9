//! The expert's global planner: a navigation function (cost-to-go to the target) on an
//! inflated costmap of the known map, in the style of ROS move_base's navfn on costmap_2d.
//!
//! Cells where the robot disc would touch an obstacle are lethal; near obstacles the cost of
//! moving through a cell rises exponentially, so plans keep a margin but still pass doors
//! (costmap_2d inflation: cost ~ exp(-scaling · (distance - inscribed radius))).

use super::local::Guide;
use crate::sim::navigation::dijkstra_8_from;
use crate::sim::robot::RADIUS;
use crate::sim::world::World;

/// Clearance below which a cell is "inscribed" for planning, m: the robot radius plus the
/// margin the local planner keeps (its own clearance test is conservative by about one local
/// cell diagonal), so that plans never ask for what the local planner refuses. Inscribed cells
/// are not forbidden (the robot may find itself in one and must be led out) but cost
/// [`INSCRIBED_WEIGHT`]; only cells where the disc would touch an obstacle are lethal.
pub const LETHAL_CLEARANCE: f64 = RADIUS + 0.06;
/// Cost multiplier of inscribed cells.
const INSCRIBED_WEIGHT: f64 = 50.0;
/// Extra cost at the lethal boundary, relative to free space (costmap_2d's "inscribed" cost
/// scaled to a multiplier).
const INFLATION_GAIN: f64 = 6.0;
/// Exponential decay of the inflation cost, 1/m (costmap_2d `cost_scaling_factor`, scaled
/// for a 0.178 m robot).
const INFLATION_DECAY: f64 = 5.0;

/// Cost-to-go to a target on the map grid.
#[derive(Clone, Debug)]
pub struct NavigationFunction {
    width: usize,
    height: usize,
    resolution: f64,
    origin: [f64; 2],
    value: Vec<f64>,
}

impl NavigationFunction {
    /// Plans from every cell to `target` on `world`'s map.
    pub fn new(world: &World, target: [f64; 2]) -> Self {
        let grid = world.grid();
        let field = world.caster().field();
        let (width, height, res) = (grid.width(), grid.height(), grid.resolution());
        // Distance from a cell centre to the nearest blocked cell's boundary, approximately.
        let weights: Vec<Option<f64>> = (0..width * height)
            .map(|c| {
                let clearance = f64::from(field.at((c % width) as i64, (c / width) as i64)) - res / 2.0;
                if clearance < RADIUS {
                    None
                } else if clearance < LETHAL_CLEARANCE {
                    Some(INSCRIBED_WEIGHT)
                } else {
                    Some(1.0 + INFLATION_GAIN * (-INFLATION_DECAY * (clearance - LETHAL_CLEARANCE)).exp())
                }
            })
            .collect();
        let (ti, tj) = grid.cell_of(target[0], target[1]);
        let source =
            (ti >= 0 && tj >= 0 && (ti as usize) < width).then(|| (tj as usize * width + ti as usize, 0.0));
        Self::on_grid(width, height, res, grid.origin(), |c| weights[c], source)
    }

    /// The navigation function on any grid of `width` x `height` cells of side `resolution`
    /// whose lower-left corner is at `origin`: `weight` multiplies the cost of moving through
    /// a cell (`None` = lethal), `sources` are cells and the cost-to-go they start at (the
    /// target's cell at 0, or the cells a target off the grid is reached from).
    pub fn on_grid(
        width: usize,
        height: usize,
        resolution: f64,
        origin: [f64; 2],
        weight: impl Fn(usize) -> Option<f64>,
        sources: impl IntoIterator<Item = (usize, f64)>,
    ) -> Self {
        let value = dijkstra_8_from(width, height, resolution, weight, sources);
        NavigationFunction { width, height, resolution, origin, value }
    }

    fn cell_value(&self, i: i64, j: i64) -> f64 {
        if i < 0 || j < 0 || i >= self.width as i64 || j >= self.height as i64 {
            return f64::INFINITY;
        }
        self.value[j as usize * self.width + i as usize]
    }

    /// Cost-to-go at a map-frame point: bilinear between cell centres where all four are
    /// finite, the cell's own value otherwise (infinite in lethal cells).
    pub fn value(&self, x: f64, y: f64) -> f64 {
        let u = (x - self.origin[0]) / self.resolution - 0.5;
        let v = (y - self.origin[1]) / self.resolution - 0.5;
        let (i, j) = (u.floor() as i64, v.floor() as i64);
        let (fu, fv) = (u - i as f64, v - j as f64);
        let corners = [
            self.cell_value(i, j),
            self.cell_value(i + 1, j),
            self.cell_value(i, j + 1),
            self.cell_value(i + 1, j + 1),
        ];
        if corners.iter().all(|c| c.is_finite()) {
            let bottom = corners[0] * (1.0 - fu) + corners[1] * fu;
            let top = corners[2] * (1.0 - fu) + corners[3] * fu;
            bottom * (1.0 - fv) + top * fv
        } else {
            self.cell_value(
                ((x - self.origin[0]) / self.resolution).floor() as i64,
                ((y - self.origin[1]) / self.resolution).floor() as i64,
            )
        }
    }

    /// The point `distance` metres along the global plan from `from` (the plan's end if it is
    /// shorter): the "carrot" the local planner steers towards. `None` if `from` cannot reach
    /// the target.
    pub fn lookahead(&self, from: [f64; 2], distance: f64) -> Option<[f64; 2]> {
        let steps = (distance / self.resolution).ceil() as usize;
        self.descend(from, steps).last().copied()
    }

    /// The global plan from `start`: steepest descent from cell to cell until the target cell,
    /// as map-frame cell centres (empty if `start` cannot reach the target).
    pub fn plan(&self, start: [f64; 2]) -> Vec<[f64; 2]> {
        self.descend(start, usize::MAX)
    }

    /// Steepest descent from the cell of `start` for at most `steps` cells.
    fn descend(&self, start: [f64; 2], steps: usize) -> Vec<[f64; 2]> {
        let mut i = ((start[0] - self.origin[0]) / self.resolution).floor() as i64;
        let mut j = ((start[1] - self.origin[1]) / self.resolution).floor() as i64;
        let mut path = Vec::new();
        if !self.cell_value(i, j).is_finite() {
            return path;
        }
        let centre = |i: i64, j: i64| {
            [
                self.origin[0] + (i as f64 + 0.5) * self.resolution,
                self.origin[1] + (j as f64 + 0.5) * self.resolution,
            ]
        };
        path.push(centre(i, j));
        while self.cell_value(i, j) > 0.0 && path.len() <= steps {
            let mut best = (self.cell_value(i, j), (i, j));
            for dj in -1..=1 {
                for di in -1..=1 {
                    let v = self.cell_value(i + di, j + dj);
                    if v < best.0 {
                        best = (v, (i + di, j + dj));
                    }
                }
            }
            if best.1 == (i, j) {
                break;
            }
            (i, j) = best.1;
            path.push(centre(i, j));
        }
        path
    }
}

impl Guide for NavigationFunction {
    fn cost_to_go(&self, point: [f64; 2]) -> f64 {
        self.value(point[0], point[1])
    }

    fn lookahead(&self, from: [f64; 2], distance: f64) -> Option<[f64; 2]> {
        NavigationFunction::lookahead(self, from, distance)
    }
}
