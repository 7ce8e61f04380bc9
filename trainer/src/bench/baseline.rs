//! `trainer bench baseline`: what the classical map-less stack costs per control period, on
//! this host and, estimated from its operation counts, on the firmware's Cortex-M4F; the
//! learned policy's step is timed on the same scans beside it.
//!
//! The estimate counts, per period, the four kinds of work the stack does and charges each
//! the instructions an f32 implementation of it would take on a Cortex-M4F (single-precision
//! FPU, no double): the constants below, each with its reasoning. They are estimates, not a
//! measurement on the board.

use crate::baseline::{Checked, MoveBase, MoveBaseCounts};
use navsim::pairs::Pair;
use navsim::sim::env::{Env, EpisodeConfig};
use navsim::sim::world::World;
use navsim::stats::percentile;
use policy_core::Policy;
use policy_core::mlp::DefaultWorkspace;
use serde::Serialize;
use std::sync::Arc;
use std::time::Instant;

/// Instructions per ray cell: a Bresenham step (two compares, two adds), the window bounds
/// check and the store.
const INSTRUCTIONS_PER_RAY_CELL: f64 = 10.0;
/// Instructions per cell and pass of the distance transform: Felzenszwalb-Huttenlocher's
/// lower envelope, about two parabola intersections per cell, each a VDIV.F32 (14 cycles)
/// and a few multiply-adds, then the envelope read-out.
const INSTRUCTIONS_PER_TRANSFORM_CELL_PASS: f64 = 40.0;
/// Instructions per cell the global planner settles: a binary-heap pop and about two pushes
/// on a heap of some 10^4 entries (15 levels of compare-and-swap each), and eight neighbour
/// relaxations.
const INSTRUCTIONS_PER_PLANNER_CELL: f64 = 460.0;
/// Instructions per roll-out point: an arc step (sinf and cosf, about 50 each in libm) and
/// the scan, costmap and plan lookups with their bounds checks.
const INSTRUCTIONS_PER_ROLLOUT_POINT: f64 = 165.0;
/// Passes of the distance transform over a grid (columns, then rows).
const TRANSFORM_PASSES: f64 = 2.0;
/// The firmware's whole-cycle budget on the Cortex-M4F, instructions (the PIL budget).
const CYCLE_BUDGET: f64 = 1.5e6;
/// The board's RAM, bytes (the STM32F405's 64 KiB budget of the board image).
const RAM_BUDGET: usize = 64 * 1024;

/// Percentiles of per-period times, ms.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Times {
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
    /// Mean.
    pub mean: f64,
}

impl Times {
    fn of(seconds: &mut [f64]) -> Times {
        if seconds.is_empty() {
            return Times::default();
        }
        seconds.sort_by(f64::total_cmp);
        let at = |q: f64| 1e3 * percentile(seconds, q);
        let mean = 1e3 * seconds.iter().sum::<f64>() / seconds.len() as f64;
        Times { p50: at(0.5), p99: at(0.99), max: at(1.0), mean }
    }
}

/// The work of one control period, mean over the measured periods.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Work {
    /// Costmap cells crossed by the scan's rays.
    pub ray_cells: f64,
    /// Cells of the distance transforms (the inflation every period, the plan's path
    /// distances at each replan), each transformed in two passes.
    pub transform_cells: f64,
    /// Cells the global planner settles.
    pub planner_cells: f64,
    /// Roll-out points of the local planner.
    pub rollout_points: f64,
}

impl Work {
    /// The estimated Cortex-M4F instructions for this work.
    pub fn instructions(&self) -> f64 {
        self.ray_cells * INSTRUCTIONS_PER_RAY_CELL
            + self.transform_cells * TRANSFORM_PASSES * INSTRUCTIONS_PER_TRANSFORM_CELL_PASS
            + self.planner_cells * INSTRUCTIONS_PER_PLANNER_CELL
            + self.rollout_points * INSTRUCTIONS_PER_ROLLOUT_POINT
    }
}

/// The measured cost.
#[derive(Clone, Debug, Serialize)]
pub struct BaselineBench {
    /// Maps measured on.
    pub maps: Vec<String>,
    /// Episodes run.
    pub episodes: usize,
    /// Control periods measured.
    pub steps: usize,
    /// The baseline's compute per period on this host.
    pub baseline_ms: Times,
    /// The learned policy's step (policy-core, the file measured) on the same scans.
    pub policy_ms: Times,
    /// Work per period, mean.
    pub mean_work: Work,
    /// Work of a period that replans (every planner period does).
    pub replanning_work: Work,
    /// Estimated Cortex-M4F instructions of a mean period.
    pub m4f_mean_instructions: f64,
    /// Estimated Cortex-M4F instructions of a replanning period.
    pub m4f_replanning_instructions: f64,
    /// The firmware's cycle budget, instructions.
    pub m4f_cycle_budget: f64,
    /// RAM the stack's grids take at the least (one byte per mark and cost, four per
    /// distance, planner potential and path distance), bytes.
    pub ram_bytes: usize,
    /// The board's RAM budget, bytes.
    pub ram_budget: usize,
}

/// Runs the baseline on `pairs` of each world, timing each period and the policy's step on
/// the same scan.
pub fn bench_baseline(params: &Checked, policy: &Policy<'_>, maps: Vec<(World, Vec<Pair>)>) -> BaselineBench {
    let p = *params.params();
    let (mut baseline_s, mut policy_s) = (Vec::new(), Vec::new());
    let (mut totals, mut episodes) = (MoveBaseCounts::default(), 0);
    let mut ws = DefaultWorkspace::new();
    let names = maps.iter().map(|(w, _)| w.name().to_string()).collect();
    let dwa = p.dwa();
    for (world, pairs) in maps {
        let mut env = Env::new(Arc::new(vec![world]), EpisodeConfig::evaluation(), 0);
        let laser = env.config().laser;
        for pair in pairs {
            env.reset_to(0, pair.start, pair.target);
            let mut move_base = MoveBase::new(params, pair.start);
            loop {
                let (pose, target, relative) = (env.pose(), env.target(), env.relative_target());
                let scan = env.scan();
                let started = Instant::now();
                let (v, omega) = move_base.command(pose, target, scan, &laser);
                baseline_s.push(started.elapsed().as_secs_f64());
                let started = Instant::now();
                let _ = std::hint::black_box(policy.step(scan, relative, policy_core::Action::STOP, &mut ws));
                policy_s.push(started.elapsed().as_secs_f64());
                if env.step(v, omega).outcome.is_some() {
                    break;
                }
            }
            let counts = move_base.counts();
            totals.ray_cells += counts.ray_cells;
            totals.plans += counts.plans + counts.failed_plans;
            episodes += 1;
        }
    }
    let steps = baseline_s.len().max(1);
    let costmap = crate::baseline::costmap::RollingCostmap::new(&p);
    let (w, h) = costmap.size();
    let cells = (w * h) as f64;
    let inflation = costmap.inflation_transform_cells() as f64;
    let path_transform = crate::baseline::plan::GlobalPlan::transform_cells(&costmap) as f64;
    let rollout = (dwa.samples.0 * dwa.samples.1) as f64 * (dwa.horizon / dwa.dt).round();
    let plans_per_step = totals.plans as f64 / steps as f64;
    let mean_work = Work {
        ray_cells: totals.ray_cells as f64 / steps as f64,
        transform_cells: inflation + plans_per_step * path_transform,
        planner_cells: plans_per_step * cells,
        rollout_points: rollout,
    };
    let replanning_work =
        Work { transform_cells: inflation + path_transform, planner_cells: cells, ..mean_work };
    BaselineBench {
        maps: names,
        episodes,
        steps: baseline_s.len(),
        baseline_ms: Times::of(&mut baseline_s),
        policy_ms: Times::of(&mut policy_s),
        m4f_mean_instructions: mean_work.instructions(),
        m4f_replanning_instructions: replanning_work.instructions(),
        mean_work,
        replanning_work,
        m4f_cycle_budget: CYCLE_BUDGET,
        ram_bytes: w * h * (1 + 1 + 4 + 4 + 4),
        ram_budget: RAM_BUDGET,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_known_times() {
        // 100 ms down to 1 ms: sorted, the nearest ranks are 51, 99 and 100 ms.
        let mut seconds: Vec<f64> = (1..=100).rev().map(|k| k as f64 * 1e-3).collect();
        let t = Times::of(&mut seconds);
        for (got, want) in [(t.p50, 51.0), (t.p99, 99.0), (t.max, 100.0), (t.mean, 50.5)] {
            assert!((got - want).abs() < 1e-9, "{got} against {want}");
        }
    }

    #[test]
    fn the_estimate_adds_up_the_work() {
        let work = Work { ray_cells: 1e4, transform_cells: 1e3, planner_cells: 10.0, rollout_points: 100.0 };
        assert_eq!(work.instructions(), 1e5 + 8e4 + 4600.0 + 16500.0);
    }
}
