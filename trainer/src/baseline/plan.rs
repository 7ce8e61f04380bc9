//! The global planner on the rolling costmap, as navfn plans for move_base: Dijkstra from the
//! target over the costmap's cells, a cell costing `COST_NEUTRAL + COST_FACTOR · cost`
//! (navfn's `navfn.h`: 50 and 0.8), inscribed and lethal cells impassable, unknown cells free
//! (`allow_unknown`), the robot's own cell always passable (navfn's `clearRobotCell`). The
//! plan is the steepest descent of that potential from the robot.
//!
//! A target beyond the window is reached through the unknown, free space around it: every
//! border cell on a side that faces the target is a source, starting at its straight-line
//! distance to the target. (A TurtleBot without a map is run with a global costmap large
//! enough to hold the goal; this is what such a costmap gives outside the sensor's reach.)

use super::costmap::{INSCRIBED_INFLATED_OBSTACLE, RollingCostmap, padded_cells, padded_distances};
use navsim::expert::global::NavigationFunction;
use navsim::expert::local::Guide;

/// navfn's cost of a free cell.
const COST_NEUTRAL: f64 = 50.0;
/// navfn's cost per unit of costmap cost.
const COST_FACTOR: f64 = 0.8;

/// A global plan: the potential, the path from the robot, and every cell's distance to the
/// path.
#[derive(Clone, Debug)]
pub struct GlobalPlan {
    navigation: NavigationFunction,
    path: Vec<[f64; 2]>,
    origin: [f64; 2],
    width: usize,
    height: usize,
    resolution: f64,
    path_distance: Vec<f32>,
}

impl GlobalPlan {
    /// Plans from `robot` to `target` on `costmap`; `None` when no path exists (the robot
    /// enclosed by inscribed cells, or the target's cell inscribed).
    pub fn new(costmap: &RollingCostmap, robot: [f64; 2], target: [f64; 2]) -> Option<Self> {
        let (width, height) = costmap.size();
        let resolution = costmap.resolution();
        let origin = costmap.origin();
        let costs = costmap.costs();
        let robot_cell = costmap.index_of(robot[0], robot[1])?;
        let weight = |c: usize| {
            let cost = costs[c];
            if c == robot_cell {
                Some(1.0)
            } else if cost >= INSCRIBED_INFLATED_OBSTACLE {
                None
            } else {
                Some(1.0 + COST_FACTOR * f64::from(cost) / COST_NEUTRAL)
            }
        };
        let sources = match costmap.index_of(target[0], target[1]) {
            Some(cell) => vec![(cell, 0.0)],
            None => border_sources(costmap, target),
        };
        let navigation = NavigationFunction::on_grid(width, height, resolution, origin, weight, sources);
        let path = navigation.plan(robot);
        if path.is_empty() {
            return None;
        }
        let mut on_path = vec![false; width * height];
        for point in &path {
            if let Some(c) = costmap.index_of(point[0], point[1]) {
                on_path[c] = true;
            }
        }
        let path_distance =
            padded_distances(width, height, resolution, path_pad(width, height), |c| on_path[c]);
        Some(GlobalPlan { navigation, path, origin, width, height, resolution, path_distance })
    }

    /// Cells the path-distance transform of a plan on `costmap` covers.
    pub fn transform_cells(costmap: &RollingCostmap) -> usize {
        let (width, height) = costmap.size();
        padded_cells(width, height, path_pad(width, height))
    }

    /// The path from the robot's cell, cell centres in the map frame.
    pub fn path(&self) -> &[[f64; 2]] {
        &self.path
    }
}

/// The padding of the path-distance transform: exact up to half the window beyond its border,
/// far more than a roll-out reaches.
fn path_pad(width: usize, height: usize) -> usize {
    width.max(height) / 2
}

/// The border cells on the sides of the window that face an outside target, each starting at
/// its distance to the target: the segment from such a cell to the target leaves the window
/// at once, so the unknown space it crosses is free.
fn border_sources(costmap: &RollingCostmap, target: [f64; 2]) -> Vec<(usize, f64)> {
    let (width, height) = costmap.size();
    let [x0, y0] = costmap.origin();
    let (x1, y1) = (x0 + width as f64 * costmap.resolution(), y0 + height as f64 * costmap.resolution());
    let faces = [target[0] < x0, target[0] > x1, target[1] < y0, target[1] > y1];
    (0..width * height)
        .filter(|c| {
            let (i, j) = (c % width, c / width);
            let sides = [i == 0, i == width - 1, j == 0, j == height - 1];
            sides.iter().zip(faces).any(|(&side, face)| side && face)
        })
        .map(|c| {
            let [x, y] = costmap.centre_of(c);
            (c, (target[0] - x).hypot(target[1] - y))
        })
        .collect()
}

/// What dwa_local_planner follows: the latest global plan, and the costmap as it is now.
pub struct Following<'a> {
    /// The plan.
    pub plan: &'a GlobalPlan,
    /// The costmap of this control period.
    pub costmap: &'a RollingCostmap,
}

impl Guide for Following<'_> {
    fn cost_to_go(&self, point: [f64; 2]) -> f64 {
        self.plan.navigation.value(point[0], point[1])
    }

    fn lookahead(&self, from: [f64; 2], distance: f64) -> Option<[f64; 2]> {
        self.plan.navigation.lookahead(from, distance)
    }

    fn remembered_clearance(&self, point: [f64; 2]) -> f64 {
        self.costmap.distance_at(point[0], point[1])
    }

    fn path_distance(&self, point: [f64; 2]) -> f64 {
        let plan = self.plan;
        let i = ((point[0] - plan.origin[0]) / plan.resolution).floor();
        let j = ((point[1] - plan.origin[1]) / plan.resolution).floor();
        if i < 0.0 || j < 0.0 || i >= plan.width as f64 || j >= plan.height as f64 {
            return f64::INFINITY;
        }
        f64::from(plan.path_distance[j as usize * plan.width + i as usize])
    }

    fn obstacle_cost(&self, point: [f64; 2]) -> f64 {
        f64::from(self.costmap.cost_at(point[0], point[1]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baseline::params::MoveBaseParams;
    use navsim::sim::raycast::LaserSpec;

    /// A laser of `n` beams over [-pi/2, pi/2], mounted at the robot centre.
    fn fan(n: usize) -> LaserSpec {
        let step = std::f64::consts::PI / (n - 1) as f64;
        LaserSpec {
            beams: n,
            angle_min: -std::f64::consts::FRAC_PI_2,
            angle_increment: step,
            forward_offset: 0.0,
            max_range: 30.0,
        }
    }

    /// The ranges a fan at the origin facing +x reads of a wall x = 1 m, |y| <= half: beams
    /// that hit it read their distance, the others no return.
    fn wall_scan(laser: &LaserSpec, half: f64) -> Vec<f32> {
        (0..laser.beams)
            .map(|k| {
                let a = laser.angle_min + laser.angle_increment * k as f64;
                let r = 1.0 / a.cos();
                if a.cos() > 1e-6 && (r * a.sin()).abs() <= half { r as f32 } else { 30.0 }
            })
            .collect()
    }

    #[test]
    fn a_plan_goes_round_a_single_wall() {
        let params = MoveBaseParams::TURTLEBOT;
        let laser = fan(721);
        let mut costmap = RollingCostmap::new(&params);
        // A 2 m wall 1 m ahead; the target 2 m ahead, straight behind it.
        costmap.update([0.0, 0.0, 0.0], &wall_scan(&laser, 1.0), &laser, 2.5, 3.0, 0.18);
        let plan = GlobalPlan::new(&costmap, [0.0, 0.0], [2.0, 0.0]).expect("a path round the wall");
        let path = plan.path();
        let last = path.last().unwrap();
        assert!((last[0] - 2.0).abs() < 0.05 && last[1].abs() < 0.05, "ends at the target: {last:?}");
        // It passes the wall's plane x = 1 beyond an end (|y| > 1 + inscribed radius), never
        // through it, and keeps the inscribed radius from every wall cell.
        let crossing = path.iter().find(|p| p[0] >= 1.0).unwrap();
        assert!(crossing[1].abs() > 1.0 + 0.19, "crosses at {crossing:?}");
        for p in path {
            let to_wall = (p[0] - 1.0).hypot((p[1].abs() - 1.0).max(0.0));
            // Less one cell diagonal: the marked cells' centres are off the wall by half one.
            assert!(to_wall > 0.19 - 0.036, "{p:?} within the inscribed radius of the wall");
        }
        // Its length: round an end of the wall, no shorter than the straight lines via the
        // wall's end and no longer than twice that.
        let length: f64 = path.windows(2).map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1])).sum();
        let via_end = 2.0 * f64::hypot(1.0, 1.0 + 0.19);
        assert!(length >= via_end - 0.1 && length < 2.0 * via_end, "{length:.2} m");
    }

    #[test]
    fn a_target_beyond_the_window_is_planned_towards_across_the_unknown() {
        let params = MoveBaseParams::TURTLEBOT;
        let costmap = RollingCostmap::new(&params);
        let plan = GlobalPlan::new(&costmap, [0.0, 0.0], [10.0, 3.0]).unwrap();
        let last = *plan.path().last().unwrap();
        // Towards the target until the window's east border (x = 4 m), between the robot's
        // and the target's y (8-connected moves slide along the border to where the
        // straight line out is shortest).
        assert!(last[0] > 3.9 && (0.0..=3.05).contains(&last[1]), "{last:?}");
        // The cost-to-go is the distance, within what 8-connected moves over 4 m add.
        let following = Following { plan: &plan, costmap: &costmap };
        let cost = following.cost_to_go([0.0, 0.0]);
        let distance = f64::hypot(10.0, 3.0);
        assert!(cost >= distance - 0.05 && cost < distance + 0.35, "cost-to-go {cost:.2}");
    }

    #[test]
    fn no_plan_when_the_target_is_walled_in() {
        let params = MoveBaseParams::TURTLEBOT;
        let mut costmap = RollingCostmap::new(&params);
        // Returns all round a circle of 0.8 m about (2, 0): the target at its centre.
        let laser = LaserSpec {
            beams: 720,
            angle_min: 0.0,
            angle_increment: std::f64::consts::TAU / 720.0,
            forward_offset: 0.0,
            max_range: 30.0,
        };
        let scan = vec![0.8f32; 720];
        costmap.update([2.0, 0.0, 0.0], &scan, &laser, 2.5, 3.0, 0.18);
        assert!(GlobalPlan::new(&costmap, [2.0, 0.0], [2.2, 0.1]).is_some(), "from inside");
        assert!(GlobalPlan::new(&costmap, [0.0, 0.0], [2.0, 0.0]).is_none(), "from outside");
        assert!(GlobalPlan::new(&costmap, [2.0, 0.0], [0.0, 0.0]).is_none(), "to outside");
    }
}
