//! The local planner: a dynamic-window approach (Fox, Burgard & Thrun 1997, as ROS
//! dwa_local_planner implements it). Candidate commands within the velocity and acceleration
//! limits are rolled out as arcs for a short horizon, checked against the obstacles the laser
//! sees (and those its [`Guide`] remembers), and scored by the guide's cost-to-go, its path
//! distance and obstacle cost, the heading towards the plan and the clearance. Near the
//! target a simple approach controller takes over, because the seed's success test (centre
//! within 0.1 m at the end of a 0.2 s step) needs the robot to slow down onto the target.
//!
//! Two planners drive it: the expert, whose guide is a navigation function on the known map
//! ([`super::global::NavigationFunction`]), and the map-less move_base baseline
//! (`crate::baseline`), whose guide is its rolling costmap's plan.

use crate::sim::distance::DistanceField;
use crate::sim::grid::{Cell, Grid};
use crate::sim::raycast::LaserSpec;
use crate::sim::robot::{PERIOD, Pose, RADIUS, integrate_arc, wrap_angle};

/// Limits and weights of the local planner. Defaults follow the TurtleBot's
/// `dwa_local_planner_params.yaml` where it has them (max_vel_x 0.5, acc_lim_x 1.0,
/// acc_lim_theta 2.0, sim_time 1.7); the angular limit is the RL policy's range, 1 rad/s
/// (seed `options.py` `rot_vel_high`), so that the policy can imitate every command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DwaConfig {
    /// Largest forward speed, m/s.
    pub max_v: f64,
    /// Largest |omega|, rad/s.
    pub max_omega: f64,
    /// Linear acceleration limit, m/s^2.
    pub acc_v: f64,
    /// Angular acceleration limit, rad/s^2.
    pub acc_omega: f64,
    /// Roll-out horizon, s.
    pub horizon: f64,
    /// Roll-out step, s.
    pub dt: f64,
    /// Samples of v and of omega in the window.
    pub samples: (usize, usize),
    /// Samples slower than both of these (|v| m/s, |omega| rad/s) are not tried: they would
    /// not move the base (dwa_local_planner's `min_trans_vel`, `min_rot_vel`).
    pub min_speeds: (f64, f64),
    /// Clearance beyond the robot radius that every roll-out must keep, m.
    pub safety_margin: f64,
    /// Distance along the global plan to the point the heading term aims at, m.
    pub lookahead: f64,
    /// Weight of the cost-to-go at a roll-out's end, per m (dwa_local_planner's
    /// `goal_distance_bias`, which also weighs the forward point's cost-to-go).
    pub goal_weight: f64,
    /// Weight of the end's distance to the plan, per m (`path_distance_bias`, which also
    /// weighs the forward point's distance to the plan).
    pub path_weight: f64,
    /// Weight of the highest costmap cost (0 to 254) along a roll-out (`occdist_scale`).
    pub obstacle_weight: f64,
    /// Distance ahead of a roll-out's end of the second scoring point, m
    /// (`forward_point_distance`); 0 scores the end alone.
    pub forward_point: f64,
    /// Weight of the heading error (rad) against the navigation function (m).
    pub heading_weight: f64,
    /// Weight of the clearance penalty, m per m of missing clearance below `comfort`.
    pub clearance_weight: f64,
    /// Clearance below which trajectories are penalised, m.
    pub comfort: f64,
    /// Reward for speed, per m/s, so that standing still is never the best choice while the
    /// plan leads on.
    pub speed_weight: f64,
    /// Distance to the target below which the approach controller drives, m.
    pub approach_radius: f64,
}

impl Default for DwaConfig {
    fn default() -> Self {
        DwaConfig {
            max_v: 0.5,
            max_omega: 1.0,
            acc_v: 1.0,
            acc_omega: 2.0,
            horizon: 1.7,
            dt: 0.1,
            samples: (9, 17),
            min_speeds: (0.0, 0.0),
            safety_margin: 0.01,
            lookahead: 0.8,
            goal_weight: 1.0,
            path_weight: 0.0,
            obstacle_weight: 0.0,
            forward_point: 0.0,
            heading_weight: 0.4,
            clearance_weight: 4.0,
            comfort: 0.4,
            speed_weight: 0.2,
            approach_radius: 0.5,
        }
    }
}

/// What the local planner follows, and what it avoids beyond the current scan.
pub trait Guide {
    /// Cost-to-go from a map-frame point to the target, m of free space (navfn's potential);
    /// infinite where the target cannot be reached.
    fn cost_to_go(&self, point: [f64; 2]) -> f64;
    /// The point `distance` m along the plan from `from`: the "carrot" the heading term aims
    /// at. `None` if `from` cannot reach the target.
    fn lookahead(&self, from: [f64; 2], distance: f64) -> Option<[f64; 2]>;
    /// Distance from a point to the nearest obstacle the guide remembers (seen in earlier
    /// scans), m. A plan on the known map remembers none.
    fn remembered_clearance(&self, _point: [f64; 2]) -> f64 {
        f64::INFINITY
    }
    /// Distance from a point to the plan, m (dwa_local_planner's path distance).
    fn path_distance(&self, _point: [f64; 2]) -> f64 {
        0.0
    }
    /// The costmap cost of a point, 0 to 254 (costmap_2d's scale).
    fn obstacle_cost(&self, _point: [f64; 2]) -> f64 {
        0.0
    }
}

/// What dwa_local_planner charges for an unreachable cell, as a distance, m: its map grid
/// scores such a cell as the grid's cell count, 6,400 on the TurtleBot's 4 m local costmap at
/// 0.05 m, which is 320 m.
const UNREACHABLE_DISTANCE: f64 = 320.0;

/// Side of the local obstacle grid, m: roll-outs stay within max_v · horizon + radius of the
/// robot, and its border must be farther than `comfort` from them.
const LOCAL_SIZE: f64 = 5.0;
/// Cell side of the local obstacle grid, m: fine, because clearances are read conservatively
/// (one cell diagonal less than the centre-to-centre distance).
const LOCAL_RESOLUTION: f64 = 0.025;

/// The obstacles the current scan shows, as a distance field around the robot.
struct LocalObstacles {
    field: DistanceField,
    grid: Grid,
}

impl LocalObstacles {
    fn new(pose: Pose, scan: &[f32], laser: &LaserSpec) -> Self {
        let cells = (LOCAL_SIZE / LOCAL_RESOLUTION) as usize;
        let origin = [pose[0] - LOCAL_SIZE / 2.0, pose[1] - LOCAL_SIZE / 2.0];
        let mut grid = Grid::free(cells, cells, LOCAL_RESOLUTION, origin);
        let [lx, ly] = laser.origin(pose);
        for (k, &r) in scan.iter().enumerate() {
            // Only real returns are obstacles; +inf / max range is free space.
            if !r.is_finite() || f64::from(r) >= laser.max_range {
                continue;
            }
            let a = pose[2] + laser.angle_min + laser.angle_increment * k as f64;
            let (x, y) = (lx + f64::from(r) * a.cos(), ly + f64::from(r) * a.sin());
            let (i, j) = grid.cell_of(x, y);
            if i >= 0 && j >= 0 {
                grid.set(i as usize, j as usize, Cell::Occupied);
            }
        }
        LocalObstacles { field: DistanceField::new(&grid), grid }
    }

    /// Clearance of a point: distance to the nearest scan point, conservatively.
    fn clearance(&self, x: f64, y: f64) -> f64 {
        let (i, j) = self.grid.cell_of(x, y);
        f64::from(self.field.at(i, j)) - LOCAL_RESOLUTION * std::f64::consts::SQRT_2
    }
}

/// Steps without forward motion after which the planner backs off (move_base's recovery
/// behaviours, reduced to the one that helps a disc robot wedged at a corner).
const STUCK_STEPS: usize = 5;
/// Back-off speed, m/s, and duration, steps.
const BACK_OFF: (f64, usize) = (-0.15, 3);

/// A dynamic-window local planner with its last command.
#[derive(Clone, Debug)]
pub struct LocalPlanner {
    config: DwaConfig,
    last: (f64, f64),
    /// Consecutive steps without forward motion.
    idle: usize,
    /// Back-off steps still to drive.
    backing: usize,
}

impl LocalPlanner {
    /// A planner at rest.
    pub fn new(config: DwaConfig) -> Self {
        LocalPlanner { config, last: (0.0, 0.0), idle: 0, backing: 0 }
    }

    /// The expert's command for the next period: the best admissible arc, else a turn in place
    /// towards the plan, and a short back-off after five periods without forward motion.
    /// `behind_is_clear` tells whether backing off at the back-off speed for one period is
    /// collision-free on the known map (the laser does not see behind the robot).
    pub fn command(
        &mut self,
        pose: Pose,
        target: [f64; 2],
        scan: &[f32],
        laser: &LaserSpec,
        guide: &impl Guide,
        behind_is_clear: impl Fn(f64) -> bool,
    ) -> (f64, f64) {
        let obstacles = LocalObstacles::new(pose, scan, laser);
        let to_target = (target[0] - pose[0]).hypot(target[1] - pose[1]);
        let command = if to_target < self.config.approach_radius {
            self.idle = 0;
            self.approach(pose, target, to_target, &obstacles, guide)
        } else if self.backing > 0 && behind_is_clear(BACK_OFF.0) {
            self.backing -= 1;
            (BACK_OFF.0, 0.0)
        } else {
            self.backing = 0;
            let command =
                self.dynamic_window(pose, &obstacles, guide).unwrap_or_else(|| self.recover(pose, guide));
            self.idle = if command.0 > 0.01 { 0 } else { self.idle + 1 };
            if self.idle >= STUCK_STEPS {
                self.idle = 0;
                self.backing = BACK_OFF.1;
            }
            command
        };
        self.last = command;
        command
    }

    /// dwa_local_planner's `computeVelocityCommands` as move_base calls it: the approach
    /// controller near the target, else the best admissible arc; `None` when no arc is
    /// admissible (move_base then publishes zero and, after its patience, recovers).
    pub fn velocity(
        &mut self,
        pose: Pose,
        target: [f64; 2],
        scan: &[f32],
        laser: &LaserSpec,
        guide: &impl Guide,
    ) -> Option<(f64, f64)> {
        let obstacles = LocalObstacles::new(pose, scan, laser);
        let to_target = (target[0] - pose[0]).hypot(target[1] - pose[1]);
        let command = if to_target < self.config.approach_radius {
            Some(self.approach(pose, target, to_target, &obstacles, guide))
        } else {
            self.dynamic_window(pose, &obstacles, guide)
        };
        self.last = command.unwrap_or((0.0, 0.0));
        command
    }

    /// Tells the planner what the base was sent instead of its own command (a recovery's
    /// rotation), so that its dynamic window starts from the base's speed.
    pub fn sent(&mut self, command: (f64, f64)) {
        self.last = command;
    }

    /// Along the arc of (v, omega) from `pose` over `duration` (the start excluded): the
    /// minimum clearance to the scan and to what `guide` remembers, the highest costmap cost,
    /// and the end.
    fn roll_out(
        &self,
        pose: Pose,
        (v, omega): (f64, f64),
        duration: f64,
        obstacles: &LocalObstacles,
        guide: &impl Guide,
    ) -> (f64, f64, Pose) {
        let steps = (duration / self.config.dt).round().max(1.0) as usize;
        let mut p = pose;
        let (mut clearance, mut cost) = (f64::INFINITY, 0.0f64);
        for _ in 0..steps {
            p = integrate_arc(p, v, omega, self.config.dt);
            let point = [p[0], p[1]];
            clearance = clearance.min(obstacles.clearance(p[0], p[1])).min(guide.remembered_clearance(point));
            cost = cost.max(guide.obstacle_cost(point));
        }
        (clearance, cost, p)
    }

    fn dynamic_window(
        &self,
        pose: Pose,
        obstacles: &LocalObstacles,
        guide: &impl Guide,
    ) -> Option<(f64, f64)> {
        let c = &self.config;
        let (v0, w0) = self.last;
        let (v_lo, v_hi) =
            ((v0.max(0.0) - c.acc_v * PERIOD).max(0.0), (v0.max(0.0) + c.acc_v * PERIOD).min(c.max_v));
        let (w_lo, w_hi) =
            ((w0 - c.acc_omega * PERIOD).max(-c.max_omega), (w0 + c.acc_omega * PERIOD).min(c.max_omega));
        let carrot = guide.lookahead([pose[0], pose[1]], c.lookahead)?;
        // Keep the safety margin, but where the robot is already closer than that (a door
        // jamb), accept arcs that do not get closer still: otherwise it could never leave.
        let here = obstacles.clearance(pose[0], pose[1]).min(guide.remembered_clearance([pose[0], pose[1]]));
        let required = (RADIUS + c.safety_margin).min(here - 0.005).max(RADIUS);
        let lerp = |lo: f64, hi: f64, k: usize, n: usize| {
            if n <= 1 { hi } else { lo + (hi - lo) * k as f64 / (n - 1) as f64 }
        };
        let mut best: Option<(f64, (f64, f64))> = None;
        for a in 0..c.samples.0 {
            let v = lerp(v_lo, v_hi, a, c.samples.0);
            for b in 0..c.samples.1 {
                let w = lerp(w_lo, w_hi, b, c.samples.1);
                if v.abs() < c.min_speeds.0 && w.abs() < c.min_speeds.1 {
                    continue;
                }
                let (clearance, cost, end) = self.roll_out(pose, (v, w), c.horizon, obstacles, guide);
                if clearance < required {
                    continue;
                }
                let value = guide.cost_to_go([end[0], end[1]]);
                if !value.is_finite() {
                    continue;
                }
                let aim = (carrot[1] - end[1]).atan2(carrot[0] - end[0]);
                let heading_error = wrap_angle(aim - end[2]).abs();
                let crowding = (c.comfort - (clearance - RADIUS)).max(0.0);
                let score = c.goal_weight * value
                    + c.path_weight * guide.path_distance([end[0], end[1]])
                    + self.forward_point_score(end, guide)
                    + c.obstacle_weight * cost
                    + c.heading_weight * heading_error
                    + c.clearance_weight * crowding
                    - c.speed_weight * v;
                if best.is_none_or(|(s, _)| score < s) {
                    best = Some((score, (v, w)));
                }
            }
        }
        best.map(|(_, command)| command)
    }

    /// dwa_local_planner's second scoring point, `forward_point` ahead of the end on its
    /// heading: its distance to the plan keeps the robot's nose on the plan, its cost-to-go
    /// draws the nose to the target. A nose in an unreachable cell does not make the arc
    /// inadmissible (the planner's forward-point scorers do not stop on failure) but costs
    /// what the planner charges such a cell.
    fn forward_point_score(&self, end: Pose, guide: &impl Guide) -> f64 {
        let c = &self.config;
        if c.forward_point <= 0.0 {
            return 0.0;
        }
        let nose = [end[0] + c.forward_point * end[2].cos(), end[1] + c.forward_point * end[2].sin()];
        let value = guide.cost_to_go(nose);
        let front = c.goal_weight * if value.is_finite() { value } else { UNREACHABLE_DISTANCE };
        front + c.path_weight * guide.path_distance(nose).min(UNREACHABLE_DISTANCE)
    }

    /// No admissible arc: turn in place towards the plan (a disc turning in place sweeps
    /// nothing new, so this is always safe).
    fn recover(&self, pose: Pose, guide: &impl Guide) -> (f64, f64) {
        let aim = guide
            .lookahead([pose[0], pose[1]], self.config.lookahead)
            .map_or(pose[2] + 1.0, |p| (p[1] - pose[1]).atan2(p[0] - pose[0]));
        (0.0, wrap_angle(aim - pose[2]).signum() * self.config.max_omega)
    }

    /// Close to the target: face it, then drive onto it, slowing so that the 0.2 s step ends
    /// near its centre.
    fn approach(
        &self,
        pose: Pose,
        target: [f64; 2],
        distance: f64,
        obstacles: &LocalObstacles,
        guide: &impl Guide,
    ) -> (f64, f64) {
        let c = &self.config;
        let bearing = wrap_angle((target[1] - pose[1]).atan2(target[0] - pose[0]) - pose[2]);
        let omega = (2.0 * bearing).clamp(-c.max_omega, c.max_omega);
        if bearing.abs() > 0.35 {
            return (0.0, omega);
        }
        let v = (distance / PERIOD).min(c.max_v) * bearing.cos();
        let (clearance, _, _) = self.roll_out(pose, (v, omega), PERIOD, obstacles, guide);
        if clearance < RADIUS + 0.01 { (0.0, omega) } else { (v, omega) }
    }
}
