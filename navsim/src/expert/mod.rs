//! An expert in the style of ROS move_base that knows the map: a global planner on an
//! inflated costmap ([`global`]) and a dynamic-window local planner that respects the robot's
//! limits and the laser ([`local`]). It produces the demonstrations for imitation learning and
//! the reference path length and time for the "relative to move_base" metrics.

pub mod global;
pub mod local;

use crate::sim::env::{Env, Outcome};
use crate::sim::robot;
use global::NavigationFunction;
use local::{DwaConfig, LocalPlanner};

/// The result of one expert episode.
#[derive(Clone, Debug, PartialEq)]
pub struct ExpertEpisode {
    /// How it ended.
    pub outcome: Outcome,
    /// Steps taken (0.2 s each).
    pub steps: usize,
    /// Distance driven, m.
    pub path_length: f64,
    /// Robot centre after every step, map frame.
    pub path: Vec<[f64; 2]>,
}

/// The expert: plans once per episode on the known map, then drives with the local planner.
#[derive(Clone, Debug, Default)]
pub struct Expert {
    /// Local planner configuration.
    pub config: DwaConfig,
}

impl Expert {
    /// Drives the episode `env` is reset to until it ends. `on_step` sees the observation
    /// before each step and the command chosen (for recording demonstrations).
    pub fn run(&self, env: &mut Env, mut on_step: impl FnMut(&[f32], (f64, f64))) -> ExpertEpisode {
        let navigation = NavigationFunction::new(env.world(), env.target());
        let mut planner = LocalPlanner::new(self.config);
        let laser = env.config().laser;
        let mut observation = vec![0.0f32; env.config().observation.observation_len()];
        let mut path = vec![[env.pose()[0], env.pose()[1]]];
        loop {
            // The observation comes from the same scan the planner sees.
            let report = env.observe(&mut observation);
            let scan = env.last_scan();
            let pose = env.pose();
            let caster = env.world().caster();
            let behind_is_clear = |v: f64| !robot::drive(caster, pose, v, 0.0).stalled;
            let command = planner.command(pose, env.target(), scan, &laser, &navigation, behind_is_clear);
            if report.is_ok() {
                on_step(&observation, command);
            }
            let t = env.step(command.0, command.1);
            path.push([env.pose()[0], env.pose()[1]]);
            if let Some(outcome) = t.outcome {
                return ExpertEpisode { outcome, steps: env.steps(), path_length: env.path_length(), path };
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::env::EpisodeConfig;
    use crate::sim::grid::{Cell, Grid};
    use crate::sim::world::World;
    use std::sync::Arc;

    /// An 8 m x 6 m room split by a wall with a 1 m door, with a pillar and a box.
    fn small_map() -> Arc<Vec<World>> {
        let (w, h) = (160, 120);
        let mut grid = Grid::free(w, h, 0.05, [0.0, 0.0]);
        let mut block = |i0: usize, i1: usize, j0: usize, j1: usize| {
            for j in j0..j1 {
                for i in i0..i1 {
                    grid.set(i, j, Cell::Occupied);
                }
            }
        };
        block(0, w, 0, 2);
        block(0, w, h - 2, h);
        block(0, 2, 0, h);
        block(w - 2, w, 0, h);
        block(78, 82, 0, 70); // the dividing wall, door from y = 3.5 m to 4.5 m
        block(78, 82, 90, h);
        block(30, 36, 30, 36); // a pillar
        block(110, 130, 70, 80); // a box
        Arc::new(vec![World::new("door", grid)])
    }

    #[test]
    fn expert_reaches_random_targets_without_crashing() {
        let worlds = small_map();
        let mut env = Env::new(worlds, EpisodeConfig::evaluation(), 5);
        let expert = Expert::default();
        let (mut success, mut crash) = (0, 0);
        for _ in 0..40 {
            env.reset().unwrap();
            let episode = expert.run(&mut env, |_, _| {});
            match episode.outcome {
                Outcome::Success => success += 1,
                Outcome::Crash => crash += 1,
                _ => {}
            }
        }
        assert_eq!(crash, 0);
        assert!(success >= 39, "{success} of 40");
    }
}
