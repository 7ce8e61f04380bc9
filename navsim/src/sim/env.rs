//! One navigation episode at a time: reset to a start and a target, step with (v, omega),
//! observe through `policy-core` (the same observation code the firmware runs).

use super::domain::{Domain, Imperfections};
use super::navigation::DistanceToTarget;
use super::raycast::LaserSpec;
use super::robot::{self, Pose};
use super::world::{SpawnError, World};
use policy_core::obs::{Action, ObsConfig, ObsError, ObsReport, Target, observe};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Reward for reaching the target (seed `--goal_reward 10`).
pub const GOAL_REWARD: f64 = 10.0;
pub use policy_core::robot::GOAL_TOLERANCE;
/// Training timeout: 300 actions = 60 s (seed `--max_action_count 300`).
pub const TRAINING_TIMEOUT: usize = 300;
/// Evaluation timeout: 5 minutes at 5 Hz.
pub const EVALUATION_TIMEOUT: usize = 1500;

/// The shaping term of the reward (seed `base_environment.py` l.162-221).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RewardKind {
    /// Only the goal reward.
    Sparse,
    /// Progress in Euclidean distance to the target, -(d_{t+1} - d_t).
    Euclidean,
    /// Progress in shortest-path distance on the seed's 0.1 m Dijkstra grid; 0 on a step where
    /// either distance is infinite (the seed's rule). The seed's default.
    ShortestPath,
}

/// How episodes run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeConfig {
    /// Reward shaping.
    pub reward: RewardKind,
    /// Fixed penalty subtracted on a stalled step (0 for CPO; 0.1 or 1.0 for the TRPO
    /// baselines "TRPO_c0.1" and "TRPO_c1.0").
    pub collision_penalty: f64,
    /// Steps before a timeout.
    pub timeout: usize,
    /// Whether a stall ends the episode as a crash (evaluation) or the episode goes on
    /// (training, as in Stage).
    pub end_on_crash: bool,
    /// The laser.
    pub laser: LaserSpec,
    /// What varies from episode to episode where the real robot differs from the simulator
    /// (off by default, and for evaluation).
    pub domain: Domain,
    /// Observation pipeline.
    pub observation: ObsConfig,
    /// Cast only what the observation reads: the beams it pools (the frontal 180 deg: 720 of
    /// 1080), each only as far as its sector's nearest return so far and the observation's
    /// `range_max` ([`LaserSpec::scan_sector_minimums`]). The observation is bit-identical;
    /// the step is cheaper. [`Env::scan`] then holds stale values outside the pooled beams
    /// and lower bounds instead of ranges on all but each sector's nearest beam. When the
    /// episode's imperfections touch the scan, the pooled beams are cast whole (noise and
    /// dropouts must see every true range). For learning only: the expert and the firmware
    /// read whole scans.
    pub observation_only: bool,
    /// How commands move the robot: exact arcs (default) or Stage's integrator.
    pub integrator: robot::Integrator,
    /// Clip every command to the observation's [`ObsConfig::previous_command`] ranges before
    /// driving it (no effect without them). For learning a policy that reads its previous
    /// command: the command it is told of is then always one it could have given, and a
    /// sampled action outside the ranges (a reversing v for a forward-only policy) is not
    /// driven. Evaluation drives what the controller sends, as the firmware does.
    pub clip_commands: bool,
}

impl EpisodeConfig {
    /// Training: 300 steps, crashes do not end the episode.
    pub fn training(reward: RewardKind) -> Self {
        EpisodeConfig {
            reward,
            collision_penalty: 0.0,
            timeout: TRAINING_TIMEOUT,
            end_on_crash: false,
            laser: LaserSpec::UTM30LX,
            domain: Domain::OFF,
            observation: ObsConfig::PAPER,
            observation_only: false,
            integrator: robot::Integrator::Arc,
            clip_commands: false,
        }
    }

    /// Evaluation: 1500 steps, a crash ends the episode.
    pub fn evaluation() -> Self {
        EpisodeConfig {
            timeout: EVALUATION_TIMEOUT,
            end_on_crash: true,
            ..Self::training(RewardKind::Sparse)
        }
    }
}

/// `target` (map frame) relative to a robot at `pose`: x forward, y left, as the policy reads it.
pub fn target_in_robot_frame(pose: Pose, target: [f64; 2]) -> Target {
    let [x, y, heading] = pose;
    let (dx, dy) = (target[0] - x, target[1] - y);
    let (s, c) = heading.sin_cos();
    Target { x: (c * dx + s * dy) as f32, y: (-s * dx + c * dy) as f32 }
}

/// How an episode ended: the paper's evaluation categories, and the `outcome` of an episode
/// trace ([`crate::maps::episodes`]) in lower case.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Outcome {
    /// The robot centre came within [`GOAL_TOLERANCE`] of the target.
    Success,
    /// [`EpisodeConfig::timeout`] steps passed.
    Timeout,
    /// The robot stalled and the configuration ends episodes on crashes.
    Crash,
}

/// What one step returned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition {
    /// Reward of the step.
    pub reward: f64,
    /// Safety cost of the step: 1 if the robot stalled.
    pub cost: f64,
    /// How the episode ended at this step; `None` while it goes on.
    pub outcome: Option<Outcome>,
}

impl Transition {
    /// Whether the episode ended.
    pub fn done(&self) -> bool {
        self.outcome.is_some()
    }
}

/// Why an environment could not reset.
pub type ResetError = SpawnError;

/// A navigation environment on a set of maps.
#[derive(Clone, Debug)]
pub struct Env {
    worlds: Arc<Vec<World>>,
    config: EpisodeConfig,
    rng: ChaCha8Rng,
    world: usize,
    pose: Pose,
    target: [f64; 2],
    steps: usize,
    path_length: f64,
    crashed: bool,
    field: Option<DistanceToTarget>,
    scan: Vec<f32>,
    imperfections: Imperfections,
    /// The command driven in the last period (after the speed limit), for the latency.
    last_command: (f64, f64),
    /// The command sent in the last period (after clipping, before the robot's limits): what
    /// the controller knows it sent, the observation's previous command.
    sent_command: Action,
}

impl Env {
    /// An environment drawing episodes on `worlds` (a uniform choice per episode) from `seed`.
    /// Call [`Env::reset`] or [`Env::reset_to`] before stepping.
    pub fn new(worlds: Arc<Vec<World>>, config: EpisodeConfig, seed: u64) -> Self {
        assert!(!worlds.is_empty(), "an environment needs at least one map");
        let beams = config.laser.beams;
        Env {
            worlds,
            config,
            rng: ChaCha8Rng::seed_from_u64(seed),
            world: 0,
            pose: [0.0; 3],
            target: [0.0; 2],
            steps: 0,
            path_length: 0.0,
            crashed: false,
            field: None,
            scan: vec![0.0; beams],
            imperfections: Imperfections::NONE,
            last_command: (0.0, 0.0),
            sent_command: Action::STOP,
        }
    }

    /// A new episode: a random map, then a random valid start and target on it.
    pub fn reset(&mut self) -> Result<(), ResetError> {
        let world = self.rng.random_range(0..self.worlds.len());
        let (start, target) = self.worlds[world].draw_pair(&mut self.rng)?;
        self.reset_to(world, start, target);
        Ok(())
    }

    /// A new episode from a given start pose to a given target on map `world`.
    pub fn reset_to(&mut self, world: usize, start: Pose, target: [f64; 2]) {
        self.world = world;
        self.pose = start;
        self.target = target;
        self.steps = 0;
        self.path_length = 0.0;
        self.crashed = false;
        self.last_command = (0.0, 0.0);
        self.sent_command = Action::STOP;
        // A range that does not vary draws no randomness: an evaluation's episodes use none.
        self.imperfections = self.config.domain.draw(&mut self.rng);
        self.field = match self.config.reward {
            RewardKind::ShortestPath => Some(DistanceToTarget::new(self.worlds[world].navigation(), target)),
            _ => None,
        };
    }

    /// The map of the current episode.
    pub fn world(&self) -> &World {
        &self.worlds[self.world]
    }

    /// Index of the current map.
    pub fn world_index(&self) -> usize {
        self.world
    }

    /// Robot centre pose, map frame.
    pub fn pose(&self) -> Pose {
        self.pose
    }

    /// Target, map frame.
    pub fn target(&self) -> [f64; 2] {
        self.target
    }

    /// Steps taken in this episode.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Distance driven in this episode, metres.
    pub fn path_length(&self) -> f64 {
        self.path_length
    }

    /// Whether the robot has stalled at least once in this episode.
    pub fn crashed(&self) -> bool {
        self.crashed
    }

    /// The episode configuration.
    pub fn config(&self) -> &EpisodeConfig {
        &self.config
    }

    /// The command sent in the last period ([`Action::STOP`] at the start of an episode).
    pub fn previous_command(&self) -> Action {
        self.sent_command
    }

    /// The target in the robot frame (x forward, y left).
    pub fn relative_target(&self) -> Target {
        target_in_robot_frame(self.pose, self.target)
    }

    /// Casts the current scan (with the configured noise) and returns it.
    pub fn scan(&mut self) -> &[f32] {
        let world = &self.worlds[self.world];
        let laser = self.config.laser;
        let noisy = self.imperfections.touches_scan();
        let pooled = self.config.observation.plan().ok().filter(|_| self.config.observation_only);
        let window = match pooled {
            Some(plan) if !noisy => {
                let cap = f64::from(self.config.observation.range_max);
                laser.scan_sector_minimums(world.caster(), self.pose, plan, cap, &mut self.scan);
                return &self.scan;
            }
            Some(plan) => plan.first_beam..plan.first_beam + plan.beams_per_sector * plan.sectors,
            None => 0..laser.beams,
        };
        laser.scan_beams(world.caster(), self.pose, window.clone(), &mut self.scan);
        if noisy {
            let max = laser.max_range as f32;
            let window = window.start.min(laser.beams)..window.end.min(laser.beams);
            self.imperfections.apply_to_scan(&mut self.scan[window], max, &mut self.rng);
        }
        &self.scan
    }

    /// The scan cast by the last [`Env::scan`] or [`Env::observe`].
    pub fn last_scan(&self) -> &[f32] {
        &self.scan
    }

    /// Writes the policy's observation of the current state into `out` (through
    /// `policy_core::obs::observe`, the firmware's own pipeline).
    pub fn observe(&mut self, out: &mut [f32]) -> Result<ObsReport, ObsError> {
        let target = self.relative_target();
        let config = self.config.observation;
        self.scan();
        observe(&config, &self.scan, target, self.sent_command, out)
    }

    fn distance_to_target(&self) -> f64 {
        (self.target[0] - self.pose[0]).hypot(self.target[1] - self.pose[1])
    }

    fn shaping_distance(&self) -> f64 {
        match (&self.config.reward, &self.field) {
            (RewardKind::ShortestPath, Some(field)) => {
                field.at(self.worlds[self.world].navigation(), self.pose[0], self.pose[1])
            }
            _ => self.distance_to_target(),
        }
    }

    /// The episode's imperfections (none unless the configuration randomises them).
    pub fn imperfections(&self) -> Imperfections {
        self.imperfections
    }

    /// Moves the robot by (v, omega) for one period, under the episode's speed limit and
    /// latency (the previous command drives the first sub-steps; with the exact-arc
    /// integrator only, Stage's has no sub-steps).
    fn drive(&mut self, v: f64, omega: f64) -> robot::Motion {
        let caster = self.worlds[self.world].caster();
        let v = v.min(self.imperfections.speed_limit);
        let late = self.imperfections.latency_substeps.min(robot::SUBSTEPS);
        let (previous_v, previous_omega) = std::mem::replace(&mut self.last_command, (v, omega));
        if late == 0 || self.config.integrator != robot::Integrator::Arc {
            return self.config.integrator.drive(caster, self.pose, v, omega);
        }
        let sub = robot::PERIOD / robot::SUBSTEPS as f64;
        let first = robot::drive_for(caster, self.pose, previous_v, previous_omega, sub * late as f64, late);
        if first.stalled || late == robot::SUBSTEPS {
            return first;
        }
        let rest = robot::SUBSTEPS - late;
        let second = robot::drive_for(caster, first.pose, v, omega, sub * rest as f64, rest);
        robot::Motion {
            pose: second.pose,
            stalled: second.stalled,
            distance: first.distance + second.distance,
        }
    }

    /// Drives (v, omega) for one 0.2 s period and scores the step.
    pub fn step(&mut self, v: f64, omega: f64) -> Transition {
        let (v, omega) = match self.config.observation.previous_command {
            Some([rv, rw]) if self.config.clip_commands => (
                v.max(f64::from(rv.lo)).min(f64::from(rv.hi)),
                omega.max(f64::from(rw.lo)).min(f64::from(rw.hi)),
            ),
            _ => (v, omega),
        };
        self.sent_command = Action { v: v as f32, omega: omega as f32 };
        let before = self.shaping_distance();
        let motion = self.drive(v, omega);
        self.pose = motion.pose;
        self.path_length += motion.distance;
        self.steps += 1;
        self.crashed |= motion.stalled;
        let after = self.shaping_distance();
        let shaping = match self.config.reward {
            RewardKind::Sparse => 0.0,
            _ if before.is_finite() && after.is_finite() => -(after - before),
            _ => 0.0,
        };
        let cost = if motion.stalled { 1.0 } else { 0.0 };
        let mut reward = shaping - self.config.collision_penalty * cost;
        let outcome = if self.distance_to_target() < GOAL_TOLERANCE {
            reward += GOAL_REWARD;
            Some(Outcome::Success)
        } else if motion.stalled && self.config.end_on_crash {
            Some(Outcome::Crash)
        } else if self.steps >= self.config.timeout {
            Some(Outcome::Timeout)
        } else {
            None
        };
        Transition { reward, cost, outcome }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::grid::{Cell, Grid};

    /// A 6 m x 4 m room with a border wall.
    fn room() -> Arc<Vec<World>> {
        let mut grid = Grid::free(120, 80, 0.05, [0.0, 0.0]);
        for i in 0..120 {
            grid.set(i, 0, Cell::Occupied);
            grid.set(i, 79, Cell::Occupied);
        }
        for j in 0..80 {
            grid.set(0, j, Cell::Occupied);
            grid.set(119, j, Cell::Occupied);
        }
        Arc::new(vec![World::new("room", grid)])
    }

    #[test]
    fn driving_straight_to_the_target_succeeds_with_the_euclidean_progress_as_reward() {
        let mut env = Env::new(room(), EpisodeConfig::training(RewardKind::Euclidean), 1);
        env.reset_to(0, [1.0, 2.0, 0.0], [2.05, 2.0]);
        let mut total = 0.0;
        let mut last = None;
        for _ in 0..10 {
            let t = env.step(0.5, 0.0); // 0.1 m per step
            total += t.reward;
            last = t.outcome;
            if t.done() {
                break;
            }
        }
        assert_eq!(last, Some(Outcome::Success));
        // After 9 steps 0.15 m remain, after 10 steps 0.05 m < 0.1 m.
        assert_eq!(env.steps(), 10);
        // Progress telescopes: 1.05 m to the final 0.05 m, plus the goal reward.
        assert!((total - (1.0 + GOAL_REWARD)).abs() < 1e-9, "{total}");
    }

    #[test]
    fn stalls_cost_one_and_end_only_evaluation_episodes() {
        let target = [3.0, 2.0];
        let start = [5.95 - 0.05 - robot::RADIUS - 0.01, 2.0, 0.0]; // near the east wall
        let mut train = Env::new(
            room(),
            EpisodeConfig { collision_penalty: 0.1, ..EpisodeConfig::training(RewardKind::Sparse) },
            1,
        );
        train.reset_to(0, start, target);
        let t = train.step(0.7, 0.0);
        assert_eq!((t.cost, t.outcome), (1.0, None));
        assert!((t.reward + 0.1).abs() < 1e-12, "collision penalty");
        let mut eval = Env::new(room(), EpisodeConfig::evaluation(), 1);
        eval.reset_to(0, start, target);
        assert_eq!(eval.step(0.7, 0.0).outcome, Some(Outcome::Crash));
    }

    #[test]
    fn the_previous_command_is_what_was_sent_clipped_to_the_policys_ranges_when_asked() {
        use policy_core::obs::ActionRange;
        let ranges = [ActionRange { lo: 0.0, hi: 0.7 }, ActionRange { lo: -1.5, hi: 1.5 }];
        let observation = ObsConfig::PAPER.with_previous_command(ranges);
        for clip in [false, true] {
            let config = EpisodeConfig {
                observation,
                clip_commands: clip,
                ..EpisodeConfig::training(RewardKind::Sparse)
            };
            let mut env = Env::new(room(), config, 1);
            env.reset_to(0, [3.0, 2.0, 0.0], [5.0, 3.0]);
            assert_eq!(env.previous_command(), Action::STOP);
            env.step(-0.15, 2.0);
            let sent = if clip { Action { v: 0.0, omega: 1.5 } } else { Action { v: -0.15, omega: 2.0 } };
            assert_eq!(env.previous_command(), sent, "clip {clip}");
            // Clipped, the robot did not back off: it only turned in place, at 1.5 rad/s.
            let moved = (env.pose()[0] - 3.0).abs();
            assert_eq!(moved < 1e-9, clip, "moved {moved}");
            if clip {
                assert!((env.pose()[2] - 0.3).abs() < 1e-9, "{:?}", env.pose());
            }
            // The observation reads it back over the ranges: v -0.15 and 0 both read -1.
            let mut obs = [0.0f32; 40];
            env.observe(&mut obs).unwrap();
            // (omega 2.0 unclipped clamps to the top of its range as well.)
            assert_eq!((obs[38], obs[39]), (-1.0, 1.0));
            env.reset_to(0, [3.0, 2.0, 0.0], [5.0, 3.0]);
            assert_eq!(env.previous_command(), Action::STOP);
        }
        // Without the ranges nothing is clipped, whatever the flag says.
        let config = EpisodeConfig { clip_commands: true, ..EpisodeConfig::training(RewardKind::Sparse) };
        let mut env = Env::new(room(), config, 1);
        env.reset_to(0, [3.0, 2.0, 0.0], [5.0, 3.0]);
        env.step(-0.15, 2.0);
        assert_eq!(env.previous_command(), Action { v: -0.15, omega: 2.0 });
    }

    #[test]
    fn timeout_after_the_configured_steps() {
        let mut env =
            Env::new(room(), EpisodeConfig { timeout: 3, ..EpisodeConfig::training(RewardKind::Sparse) }, 1);
        env.reset_to(0, [1.0, 1.0, 0.0], [5.0, 3.0]);
        assert_eq!(env.step(0.0, 0.5).outcome, None);
        assert_eq!(env.step(0.0, 0.5).outcome, None);
        assert_eq!(env.step(0.0, 0.5).outcome, Some(Outcome::Timeout));
    }

    #[test]
    fn relative_target_is_in_the_robot_frame() {
        let mut env = Env::new(room(), EpisodeConfig::evaluation(), 1);
        env.reset_to(0, [1.0, 1.0, std::f64::consts::FRAC_PI_2], [1.0, 3.0]);
        let t = env.relative_target();
        assert!((t.x - 2.0).abs() < 1e-6 && t.y.abs() < 1e-6, "ahead: {t:?}");
        env.reset_to(0, [1.0, 1.0, std::f64::consts::FRAC_PI_2], [0.0, 1.0]);
        let t = env.relative_target();
        assert!(t.x.abs() < 1e-6 && (t.y - 1.0).abs() < 1e-6, "left: {t:?}");
        let mut obs = [0.0f32; 38];
        env.observe(&mut obs).unwrap();
        assert!((obs[36] - 0.5).abs() < 1e-6, "bearing +90 deg");
    }

    #[test]
    fn shortest_path_progress_follows_the_dijkstra_field() {
        let mut env = Env::new(room(), EpisodeConfig::training(RewardKind::ShortestPath), 1);
        env.reset_to(0, [1.05, 2.05, 0.0], [4.05, 2.05]);
        let t = env.step(0.5, 0.0);
        // Straight along a row of 0.1 m cells: the field drops by 0.1 per cell crossed.
        assert!((t.reward - 0.1).abs() < 1e-9, "{}", t.reward);
    }

    #[test]
    fn randomised_episodes_get_noise_errors_and_a_speed_limit_and_evaluation_gets_none() {
        let start = [3.0, 2.0, 0.0];
        let clean = {
            let mut env = Env::new(room(), EpisodeConfig::evaluation(), 1);
            env.reset_to(0, start, [1.0, 1.0]);
            env.scan().to_vec()
        };
        assert_eq!(clean.iter().filter(|r| !r.is_finite()).count(), 0, "off by default");
        let fixed = |range_std: f64, error_rate: f64, speed: f64| Domain {
            range_std: [range_std; 2],
            error_rate: [error_rate; 2],
            speed_limit: [speed; 2],
            ..Domain::OFF
        };
        let config = |domain| EpisodeConfig { domain, ..EpisodeConfig::evaluation() };
        let mut env = Env::new(room(), config(fixed(0.05, 0.0, robot::MAX_LINEAR)), 1);
        env.reset_to(0, start, [1.0, 1.0]);
        let errors: Vec<f64> = env.scan().iter().zip(&clean).map(|(a, b)| f64::from(a - b)).collect();
        let mean = errors.iter().sum::<f64>() / errors.len() as f64;
        let std = (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / errors.len() as f64).sqrt();
        assert!(mean.abs() < 0.01 && (std - 0.05).abs() < 0.005, "mean {mean} std {std}");
        let mut env = Env::new(room(), config(fixed(0.0, 0.25, 0.3)), 1);
        env.reset_to(0, start, [1.0, 1.0]);
        let dropped = env.scan().iter().filter(|r| r.is_nan()).count();
        assert!((230..310).contains(&dropped), "{dropped} of 1080 dropped at p = 0.25");
        // At a 0.3 m/s limit a 0.7 m/s command covers 0.06 m in 0.2 s.
        env.step(0.7, 0.0);
        assert!((env.pose()[0] - 3.06).abs() < 1e-9, "{:?}", env.pose());
    }

    #[test]
    fn latency_lets_the_previous_command_drive_the_first_sub_steps() {
        let late = Domain { latency_substeps: [4, 4], ..Domain::OFF };
        let mut env = Env::new(room(), EpisodeConfig { domain: late, ..EpisodeConfig::evaluation() }, 1);
        env.reset_to(0, [1.0, 2.0, 0.0], [5.0, 2.0]);
        // Step 1: stopped for 4 of 10 sub-steps (the previous command of a new episode is
        // zero), then 0.5 m/s for 0.12 s.
        env.step(0.5, 0.0);
        assert!((env.pose()[0] - 1.06).abs() < 1e-9, "{:?}", env.pose());
        // Step 2: 0.5 m/s throughout (the previous command is the same): 0.1 m more; then a
        // stop still moves 4 sub-steps (0.04 m).
        env.step(0.5, 0.0);
        env.step(0.0, 0.0);
        assert!((env.pose()[0] - 1.2).abs() < 1e-9, "{:?}", env.pose());
    }

    #[test]
    fn resets_are_reproducible_from_the_seed() {
        let mut a = Env::new(room(), EpisodeConfig::evaluation(), 7);
        let mut b = Env::new(room(), EpisodeConfig::evaluation(), 7);
        for _ in 0..5 {
            a.reset().unwrap();
            b.reset().unwrap();
            assert_eq!((a.pose(), a.target()), (b.pose(), b.target()));
        }
    }

    #[test]
    fn observation_only_scans_give_bit_identical_observations_on_real_training_maps() {
        // Random driving (stalls included) on a seed room, the clutter map and a warehouse
        // with racks and SLAM speckle, the paper's training settings with and without the cut.
        let worlds: Vec<World> = ["tm123", "clutter", "warehouse-9001"]
            .iter()
            .map(|name| crate::maps::resolve_world(name).unwrap())
            .collect();
        let worlds = Arc::new(worlds);
        let full = EpisodeConfig::training(RewardKind::ShortestPath);
        let cut = EpisodeConfig { observation_only: true, ..full };
        let (mut a, mut b) = (Env::new(worlds.clone(), full, 5), Env::new(worlds, cut, 5));
        let len = full.observation.observation_len();
        let (mut oa, mut ob) = (vec![0.0f32; len], vec![0.0f32; len]);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for step in 0..3000 {
            if step % 150 == 0 {
                a.reset().unwrap();
                b.reset().unwrap();
            }
            let (v, w) = (rng.random_range(0.0..0.7), rng.random_range(-1.0..1.0));
            a.step(v, w);
            b.step(v, w);
            let (ra, rb) = (a.observe(&mut oa).unwrap(), b.observe(&mut ob).unwrap());
            assert_eq!(ra, rb, "step {step}: bad-reading counts");
            let bits = |o: &[f32]| o.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&oa), bits(&ob), "step {step} on {}", a.world().name());
        }
    }
}
