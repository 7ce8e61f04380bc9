//! The classical map-less baseline a TurtleBot user would run instead of the learned policy:
//! ROS move_base with no prior map, on the robot we simulate and with what the policy sees
//! (the scan, odometry and the target; never the map).
//!
//! - [`costmap`]: a rolling costmap built from the laser as the robot drives (costmap_2d's
//!   obstacle and inflation layers);
//! - [`plan`]: navfn's global plan on it, replanned at `planner_frequency`;
//! - the local planner is the expert's dynamic window ([`navsim::expert::local`]) configured
//!   as the TurtleBot's dwa_local_planner, checking its roll-outs against the scan and the
//!   costmap;
//! - [`recovery`]: move_base's recovery behaviours when the robot makes no progress;
//! - [`params`]: every parameter under move_base's name, with the TurtleBot's values.
//!
//! [`MoveBase`] is move_base's state machine at the 5 Hz control period; [`run_move_base`]
//! drives an evaluation episode with it, as `trainer eval --planner move-base` does. Its
//! design and what it leaves out of move_base are in `docs/baseline.md`.

pub mod costmap;
pub mod params;
pub mod plan;
pub mod recovery;

use costmap::RollingCostmap;
use navsim::expert::local::LocalPlanner;
use navsim::pairs::Pair;
use navsim::rollout::EpisodeRun;
use navsim::sim::LaserSpec;
use navsim::sim::env::Env;
use navsim::sim::robot::{PERIOD, Pose};
pub use params::{Checked, MoveBaseParams, ParamError};
use plan::{Following, GlobalPlan};
use recovery::{Behaviour, Rotation, default_behaviours};
use serde::Serialize;
use std::time::Instant;

/// What started the recoveries (move_base's `recovery_trigger_`): progress of that kind
/// resets the list to its first behaviour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Trigger {
    /// No plan for `planner_patience`.
    Planning,
    /// No admissible command for `controller_patience`.
    Controlling,
    /// Less than `oscillation_distance` in `oscillation_timeout`.
    Oscillation,
}

/// What move_base is doing.
#[derive(Clone, Copy, Debug, PartialEq)]
enum State {
    /// Waiting for a plan (after the goal, or after a recovery): the base stands.
    Planning,
    /// Following a plan with the local planner.
    Controlling,
    /// A rotation recovery.
    Rotating(Rotation),
    /// All recoveries failed: the goal is given up, the base stands.
    Aborted,
}

/// What the stack did in an episode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct MoveBaseCounts {
    /// Recovery behaviours started.
    pub recoveries: usize,
    /// Control periods spent rotating in a recovery.
    pub recovery_steps: usize,
    /// Global plans made.
    pub plans: usize,
    /// Global planning attempts that found no path.
    pub failed_plans: usize,
    /// Control periods in which the local planner found no admissible command.
    pub no_command_steps: usize,
    /// Whether move_base gave up on the goal.
    pub aborted: bool,
    /// Costmap cells crossed by the rays, over all scans.
    pub ray_cells: usize,
}

/// move_base, from one goal on.
#[derive(Clone, Debug)]
pub struct MoveBase {
    params: MoveBaseParams,
    behaviours: Vec<Behaviour>,
    costmap: RollingCostmap,
    local: LocalPlanner,
    plan: Option<GlobalPlan>,
    state: State,
    /// Control periods since the goal.
    step: usize,
    last_plan_attempt: Option<usize>,
    last_valid_plan: usize,
    last_valid_control: usize,
    /// Where and when the robot last moved `oscillation_distance`.
    oscillation: ([f64; 2], usize),
    trigger: Option<Trigger>,
    recovery_index: usize,
    counts: MoveBaseCounts,
}

impl MoveBase {
    /// move_base with an empty costmap, given a goal with the robot at `start`.
    pub fn new(checked: &Checked, start: Pose) -> Self {
        let params = *checked.params();
        let mut costmap = RollingCostmap::new(&params);
        costmap.centre_on(start[0], start[1]);
        MoveBase {
            behaviours: default_behaviours(&params),
            costmap,
            local: LocalPlanner::new(params.dwa()),
            plan: None,
            state: State::Planning,
            step: 0,
            last_plan_attempt: None,
            last_valid_plan: 0,
            last_valid_control: 0,
            oscillation: ([start[0], start[1]], 0),
            trigger: None,
            recovery_index: 0,
            counts: MoveBaseCounts::default(),
            params,
        }
    }

    /// What it did so far.
    pub fn counts(&self) -> MoveBaseCounts {
        self.counts
    }

    /// The costmap as of the last period.
    pub fn costmap(&self) -> &RollingCostmap {
        &self.costmap
    }

    /// The command for the next control period, from the scan taken at `pose` (odometry)
    /// and the target, both in the odometry frame.
    pub fn command(&mut self, pose: Pose, target: [f64; 2], scan: &[f32], laser: &LaserSpec) -> (f64, f64) {
        let p = self.params;
        self.counts.ray_cells +=
            self.costmap.update(pose, scan, laser, p.obstacle_range, p.raytrace_range, p.robot_radius);
        let here = [pose[0], pose[1]];
        if distance(here, self.oscillation.0) >= p.oscillation_distance {
            self.oscillation = (here, self.step);
            if self.trigger == Some(Trigger::Oscillation) {
                self.recovery_index = 0;
            }
        }
        let command = self.cycle(pose, target, scan, laser);
        self.local.sent(command);
        self.step += 1;
        command
    }

    fn elapsed(&self, since: usize) -> f64 {
        (self.step - since) as f64 * PERIOD
    }

    /// One period of move_base's `executeCycle`, with its planner thread's work folded in.
    fn cycle(&mut self, pose: Pose, target: [f64; 2], scan: &[f32], laser: &LaserSpec) -> (f64, f64) {
        if let State::Rotating(mut rotation) = self.state {
            self.counts.recovery_steps += 1;
            if let Some(omega) = rotation.next(pose[2], &self.params) {
                self.state = State::Rotating(rotation);
                return (0.0, omega);
            }
            self.state = State::Planning;
        }
        if self.state == State::Aborted {
            return (0.0, 0.0);
        }
        self.plan_if_due([pose[0], pose[1]], target);
        if self.state == State::Planning {
            if self.elapsed(self.last_valid_plan) > self.params.planner_patience {
                return self.recover(pose, Trigger::Planning);
            }
            return (0.0, 0.0);
        }
        if self.params.oscillation_timeout > 0.0
            && self.elapsed(self.oscillation.1) > self.params.oscillation_timeout
        {
            return self.recover(pose, Trigger::Oscillation);
        }
        let Some(plan) = &self.plan else { return (0.0, 0.0) };
        let guide = Following { plan, costmap: &self.costmap };
        match self.local.velocity(pose, target, scan, laser, &guide) {
            Some(command) => {
                self.last_valid_control = self.step;
                if self.trigger == Some(Trigger::Controlling) {
                    self.recovery_index = 0;
                }
                command
            }
            None => {
                self.counts.no_command_steps += 1;
                if self.elapsed(self.last_valid_control) > self.params.controller_patience {
                    return self.recover(pose, Trigger::Controlling);
                }
                (0.0, 0.0)
            }
        }
    }

    /// The planner at `planner_frequency` (at once when a plan is awaited and none was tried
    /// since). A new plan replaces the old; a failed one keeps it.
    fn plan_if_due(&mut self, robot: [f64; 2], target: [f64; 2]) {
        let period = self.params.planner_period_steps();
        let due = match self.last_plan_attempt {
            None => true,
            Some(attempt) => self.step - attempt >= period,
        };
        if !due {
            return;
        }
        self.last_plan_attempt = Some(self.step);
        match GlobalPlan::new(&self.costmap, robot, target) {
            Some(plan) => {
                self.counts.plans += 1;
                self.plan = Some(plan);
                self.last_valid_plan = self.step;
                if self.trigger == Some(Trigger::Planning) {
                    self.recovery_index = 0;
                }
                if self.state == State::Planning {
                    self.state = State::Controlling;
                }
            }
            None => self.counts.failed_plans += 1,
        }
    }

    /// move_base's CLEARING state: the next recovery behaviour, then planning afresh; when
    /// none is left, the goal is aborted.
    fn recover(&mut self, pose: Pose, trigger: Trigger) -> (f64, f64) {
        self.trigger = Some(trigger);
        let Some(&behaviour) = self.behaviours.get(self.recovery_index) else {
            self.state = State::Aborted;
            self.counts.aborted = true;
            return (0.0, 0.0);
        };
        self.recovery_index += 1;
        self.counts.recoveries += 1;
        self.oscillation.1 = self.step;
        self.plan = None;
        self.last_plan_attempt = None;
        self.state = State::Planning;
        match behaviour {
            Behaviour::Clear { side } => {
                self.costmap.clear_outside(pose[0], pose[1], side);
                (0.0, 0.0)
            }
            Behaviour::Rotate => {
                let mut rotation = Rotation::new(pose[2]);
                let omega = rotation.next(pose[2], &self.params).unwrap_or(0.0);
                self.counts.recovery_steps += 1;
                self.state = State::Rotating(rotation);
                (0.0, omega)
            }
        }
    }
}

fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// One evaluation episode of the baseline.
#[derive(Clone, Debug, PartialEq)]
pub struct BaselineEpisode {
    /// The episode as it ran.
    pub run: EpisodeRun,
    /// What the stack did.
    pub counts: MoveBaseCounts,
    /// Host compute time of every control period, s.
    pub step_seconds: Vec<f64>,
}

/// Drives the episode of `pair` on `env` with move_base until it ends.
pub fn run_move_base(params: &Checked, env: &mut Env, pair: Pair) -> BaselineEpisode {
    env.reset_to(env.world_index(), pair.start, pair.target);
    let mut move_base = MoveBase::new(params, pair.start);
    let laser = env.config().laser;
    let (mut poses, mut commands, mut step_seconds) = (vec![pair.start], Vec::new(), Vec::new());
    loop {
        let (pose, target) = (env.pose(), env.target());
        let scan = env.scan();
        let started = Instant::now();
        let (v, omega) = move_base.command(pose, target, scan, &laser);
        step_seconds.push(started.elapsed().as_secs_f64());
        let transition = env.step(v, omega);
        commands.push((v, omega));
        poses.push(env.pose());
        if let Some(outcome) = transition.outcome {
            let run = EpisodeRun { outcome, poses, commands, layers: Default::default() };
            return BaselineEpisode { run, counts: move_base.counts(), step_seconds };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use navsim::sim::env::{EpisodeConfig, Outcome};
    use navsim::sim::grid::{Cell, Grid};
    use navsim::sim::world::World;
    use std::sync::Arc;

    /// A walled 12 m x 8 m room on 0.05 m cells with the blocks [x0, x1) x [y0, y1) (m),
    /// seen by the UTM-30LX.
    fn room(blocks: &[[f64; 4]]) -> Env {
        room_seen_by(blocks, LaserSpec::UTM30LX)
    }

    /// A laser that sees all round, from the robot centre.
    const ALL_ROUND: LaserSpec = LaserSpec {
        beams: 1440,
        angle_min: 0.0,
        angle_increment: std::f64::consts::TAU / 1440.0,
        forward_offset: 0.0,
        max_range: 30.0,
    };

    fn room_seen_by(blocks: &[[f64; 4]], laser: LaserSpec) -> Env {
        let (w, h) = (240, 160);
        let mut grid = Grid::free(w, h, 0.05, [0.0, 0.0]);
        let border =
            [[0.0, 12.0, 0.0, 0.1], [0.0, 12.0, 7.9, 8.0], [0.0, 0.1, 0.0, 8.0], [11.9, 12.0, 0.0, 8.0]];
        for [x0, x1, y0, y1] in border.iter().chain(blocks) {
            let cells = |a: f64, b: f64| (a / 0.05).round() as usize..(b / 0.05).round() as usize;
            for j in cells(*y0, *y1) {
                for i in cells(*x0, *x1) {
                    grid.set(i, j, Cell::Occupied);
                }
            }
        }
        let config = EpisodeConfig { timeout: 750, laser, ..EpisodeConfig::evaluation() };
        Env::new(Arc::new(vec![World::new("room", grid)]), config, 0)
    }

    fn pair(start: Pose, target: [f64; 2]) -> Pair {
        Pair { start, target }
    }

    #[test]
    fn a_u_shaped_cup_facing_the_target_is_left_and_never_crashed_into() {
        // The cup opens towards -x; the robot starts inside facing its bottom, the target is
        // straight behind it. Nothing of the cup is known at the start.
        let cup = [[6.0, 6.2, 2.0, 6.0], [3.5, 6.2, 2.0, 2.2], [3.5, 6.2, 5.8, 6.0]];
        let mut env = room(&cup);
        let params = MoveBaseParams::TURTLEBOT.checked().unwrap();
        let episode = run_move_base(&params, &mut env, pair([5.0, 4.0, 0.0], [8.5, 4.0]));
        assert_ne!(episode.run.outcome, Outcome::Crash);
        assert_eq!(episode.run.outcome, Outcome::Success, "{:?}", episode.counts);
        // It drove out of the cup's mouth (x < 3.5) on the way.
        assert!(episode.run.poses.iter().any(|p| p[0] < 3.5), "never left through the mouth");
        assert!(episode.counts.plans > 1, "replanned as the cup came into view");
    }

    /// The target in a closed 1.2 m box.
    const BOX: [[f64; 4]; 4] =
        [[7.0, 8.2, 3.4, 3.5], [7.0, 8.2, 4.6, 4.7], [7.0, 7.1, 3.4, 4.7], [8.1, 8.2, 3.4, 4.7]];

    #[test]
    fn an_unreachable_target_is_a_timeout_never_a_crash() {
        let mut env = room(&BOX);
        let params = MoveBaseParams::TURTLEBOT.checked().unwrap();
        let episode = run_move_base(&params, &mut env, pair([3.0, 4.0, 0.0], [7.6, 4.05]));
        // Each wall of the box is seen from outside only while the others are hidden or out
        // of obstacle_range, so plans come and go as the robot wanders round it.
        assert_eq!(episode.run.outcome, Outcome::Timeout);
        assert!(episode.counts.failed_plans > 0, "{:?}", episode.counts);
        let inside = |p: &Pose| (7.0..8.2).contains(&p[0]) && (3.4..4.7).contains(&p[1]);
        assert!(!episode.run.poses.iter().any(inside));
    }

    /// Shut in the box, with a laser that sees its four walls at once (the UTM-30LX's blind
    /// 90 deg behind would show a way out through the wall it has not seen).
    #[test]
    fn shut_in_it_runs_every_recovery_then_gives_up_and_stands() {
        let mut env = room_seen_by(&BOX, ALL_ROUND);
        let params = MoveBaseParams::TURTLEBOT.checked().unwrap();
        let episode = run_move_base(&params, &mut env, pair([7.6, 4.05, 0.0], [3.0, 4.0]));
        assert_eq!(episode.run.outcome, Outcome::Timeout);
        let counts = episode.counts;
        assert!(counts.aborted && counts.recoveries == 4 && counts.plans == 0, "{counts:?}");
        // The two rotations, each a full turn at 1 rad/s or a little slower (31 to 36 periods).
        assert!((62..=72).contains(&counts.recovery_steps), "{counts:?}");
        // Given up: the last commands are all zero.
        assert!(episode.run.commands.iter().rev().take(100).all(|&c| c == (0.0, 0.0)));
    }

    #[test]
    fn without_recoveries_it_gives_up_after_the_planners_patience() {
        let mut env = room_seen_by(&BOX, ALL_ROUND);
        let params = MoveBaseParams { recovery_behavior_enabled: false, ..MoveBaseParams::TURTLEBOT };
        let episode = run_move_base(&params.checked().unwrap(), &mut env, pair([7.6, 4.05, 0.0], [3.0, 4.0]));
        assert_eq!(episode.run.outcome, Outcome::Timeout);
        assert!(episode.counts.aborted && episode.counts.recoveries == 0, "{:?}", episode.counts);
        // Never a plan, so never a command.
        assert!(episode.run.commands.iter().all(|&c| c == (0.0, 0.0)));
    }

    #[test]
    fn it_sees_only_the_scan_odometry_and_target() {
        // Two worlds that differ only where the laser never reaches (behind a wall the robot
        // does not pass) give the same commands: the map itself is never read.
        let hidden = [[1.0, 1.5, 6.5, 7.0]];
        let wall = [[0.1, 11.9, 6.0, 6.1]];
        let (mut plain, mut other) = (room(&wall), room(&[wall[0], hidden[0]]));
        let params = MoveBaseParams::TURTLEBOT.checked().unwrap();
        let p = pair([2.0, 2.0, 0.0], [9.0, 4.0]);
        let (a, b) = (run_move_base(&params, &mut plain, p), run_move_base(&params, &mut other, p));
        assert_eq!(a.run.commands, b.run.commands);
        assert_eq!(a.run.outcome, Outcome::Success);
    }
}
