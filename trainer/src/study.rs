//! The failure study: why a policy crashes or times out, classified from its trajectories, with
//! counts per map family and one example per class to draw.
//!
//! A crash is classified at the pose where the robot stalled, from the obstacle cell nearest
//! to the robot's centre (the contact) and the last command, in this order:
//! - `reversing`: the last command drove backwards (v < 0);
//! - `thin obstacle`: the contact belongs to an obstacle at most 0.25 m across (a pillar, a
//!   chair leg, speckle): the kind a min-pooled sector shows as one short reading;
//! - `outside view`: the contact lies more than 90 deg off the heading, outside the frontal
//!   180 deg the policy observes (paper Sec. III-A);
//! - `side swipe`: the contact lies 35-90 deg off the heading (the robot's side met something
//!   while passing or turning);
//! - `head-on`: within 35 deg of the heading.
//!
//! A timeout is `oscillating` when the robot stayed within 0.5 m for the last 20 s with its
//! turn command changing sign at least 10 times (stuck, hesitating between two ways), and
//! `wandering` otherwise (it kept moving and never got there).

use crate::eval::Driver;
use navsim::maps::episodes::EpisodeTrace;
use navsim::maps::generate::family_of;
use navsim::pairs::Pair;
use navsim::rollout::EpisodeRun;
use navsim::sim::env::{Env, EpisodeConfig, Outcome};
use navsim::sim::world::World;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::sync::Arc;

/// Why an episode failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Failure {
    /// Crashed into something ahead.
    HeadOn,
    /// Crashed with its side.
    SideSwipe,
    /// Crashed into something outside the observed frontal 180 deg.
    OutsideView,
    /// Crashed into a thin obstacle.
    ThinObstacle,
    /// Crashed while driving backwards.
    Reversing,
    /// Timed out stuck in place, hesitating.
    Oscillating,
    /// Timed out while moving.
    Wandering,
}

impl Failure {
    /// Every class, in report order.
    pub const ALL: [Failure; 7] = [
        Failure::HeadOn,
        Failure::SideSwipe,
        Failure::OutsideView,
        Failure::ThinObstacle,
        Failure::Reversing,
        Failure::Oscillating,
        Failure::Wandering,
    ];

    /// The class's name in reports and file names.
    pub fn name(self) -> &'static str {
        match self {
            Failure::HeadOn => "head-on",
            Failure::SideSwipe => "side-swipe",
            Failure::OutsideView => "outside-view",
            Failure::ThinObstacle => "thin-obstacle",
            Failure::Reversing => "reversing",
            Failure::Oscillating => "oscillating",
            Failure::Wandering => "wandering",
        }
    }
}

/// Widest obstacle still called thin, metres.
const THIN: f64 = 0.25;
/// Contact bearings: within this of the heading a crash is head-on, radians (35 deg).
const HEAD_ON: f64 = 35.0 * PI / 180.0;
/// Timeouts: the window looked at, steps (20 s at 5 Hz), and the radius it must stay within.
const STUCK_STEPS: usize = 100;
const STUCK_RADIUS: f64 = 0.5;
/// Sign changes of the turn command in that window that make it oscillating.
const STUCK_TURNS: usize = 10;

/// The blocked cell nearest to `p` within `reach` metres, as (i, j).
fn nearest_blocked(world: &World, p: [f64; 2], reach: f64) -> Option<(i64, i64)> {
    let grid = world.grid();
    let (ci, cj) = grid.cell_of(p[0], p[1]);
    let r = (reach / grid.resolution()).ceil() as i64;
    let mut best: Option<((i64, i64), f64)> = None;
    for j in cj - r..=cj + r {
        for i in ci - r..=ci + r {
            if grid.is_blocked(i, j) {
                let c = grid.centre_of(i, j);
                let d = (c[0] - p[0]).hypot(c[1] - p[1]);
                if best.is_none_or(|(_, b)| d < b) {
                    best = Some(((i, j), d));
                }
            }
        }
    }
    best.map(|(cell, _)| cell)
}

/// Whether the obstacle containing cell `start` (its 8-connected blocked cells) fits in a
/// [`THIN`] box; cells beyond that box are not explored.
fn is_thin(world: &World, start: (i64, i64)) -> bool {
    let grid = world.grid();
    let limit = (THIN / grid.resolution()).round() as i64;
    let mut seen = vec![start];
    let mut stack = vec![start];
    let (mut lo, mut hi) = (start, start);
    while let Some((i, j)) = stack.pop() {
        for dj in -1..=1 {
            for di in -1..=1 {
                let n = (i + di, j + dj);
                if grid.is_blocked(n.0, n.1) && !seen.contains(&n) {
                    lo = (lo.0.min(n.0), lo.1.min(n.1));
                    hi = (hi.0.max(n.0), hi.1.max(n.1));
                    if hi.0 - lo.0 >= limit || hi.1 - lo.1 >= limit {
                        return false;
                    }
                    seen.push(n);
                    stack.push(n);
                }
            }
        }
    }
    true
}

/// The class of a failed episode on `world`; `None` for a success.
pub fn classify(world: &World, run: &EpisodeRun) -> Option<Failure> {
    match run.outcome {
        Outcome::Success => None,
        Outcome::Crash => {
            let pose = *run.poses.last()?;
            let (v, _) = run.commands.last().copied().unwrap_or((0.0, 0.0));
            if v < 0.0 {
                return Some(Failure::Reversing);
            }
            let Some(contact) = nearest_blocked(world, [pose[0], pose[1]], 0.5) else {
                return Some(Failure::HeadOn);
            };
            if is_thin(world, contact) {
                return Some(Failure::ThinObstacle);
            }
            let c = world.grid().centre_of(contact.0, contact.1);
            let bearing = ((c[1] - pose[1]).atan2(c[0] - pose[0]) - pose[2] + PI).rem_euclid(2.0 * PI) - PI;
            Some(if bearing.abs() > PI / 2.0 {
                Failure::OutsideView
            } else if bearing.abs() > HEAD_ON {
                Failure::SideSwipe
            } else {
                Failure::HeadOn
            })
        }
        Outcome::Timeout => {
            let window = &run.poses[run.poses.len().saturating_sub(STUCK_STEPS + 1)..];
            let n = window.len().max(1) as f64;
            let centre =
                [window.iter().map(|p| p[0]).sum::<f64>() / n, window.iter().map(|p| p[1]).sum::<f64>() / n];
            let stayed = window.iter().all(|p| (p[0] - centre[0]).hypot(p[1] - centre[1]) <= STUCK_RADIUS);
            let turns = &run.commands[run.commands.len().saturating_sub(STUCK_STEPS)..];
            let flips = turns.windows(2).filter(|w| w[0].1 * w[1].1 < 0.0).count();
            Some(if stayed && flips >= STUCK_TURNS { Failure::Oscillating } else { Failure::Wandering })
        }
    }
}

/// An example of a class: the map and the episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Example {
    /// The map's name.
    pub map: String,
    /// The episode.
    pub trace: EpisodeTrace,
}

/// The study of one policy.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Study {
    /// Episodes per family.
    pub episodes: BTreeMap<String, usize>,
    /// Failures per family and class.
    pub failures: BTreeMap<String, BTreeMap<Failure, usize>>,
    /// The first failure of each class met (written as their own files, not in the JSON).
    #[serde(skip)]
    pub examples: BTreeMap<Failure, Example>,
}

/// Runs `driver` (a policy through the controller's layers when given, or the baseline) on
/// every map's pairs under `config` and classifies each failure.
pub fn study(driver: Driver<'_>, maps: Vec<(String, World, Vec<Pair>)>, config: EpisodeConfig) -> Study {
    let mut out = Study::default();
    for (name, world, pairs) in maps {
        let family = family_of(&name).to_string();
        let worlds = Arc::new(vec![world]);
        let mut env = Env::new(worlds.clone(), config, 0);
        *out.episodes.entry(family.clone()).or_default() += pairs.len();
        let counts = out.failures.entry(family).or_default();
        for pair in pairs {
            let (run, _) = driver.run(&mut env, pair, None);
            let Some(failure) = classify(&worlds[0], &run) else { continue };
            *counts.entry(failure).or_default() += 1;
            out.examples
                .entry(failure)
                .or_insert_with(|| Example { map: name.clone(), trace: run.trace(pair) });
        }
    }
    out
}

impl Study {
    /// A Markdown table: one row per family, episodes, then the count of each class.
    pub fn table(&self) -> String {
        let mut s = String::from("| family | episodes |");
        for f in Failure::ALL {
            s += &format!(" {} |", f.name());
        }
        s += "\n| --- | --- |";
        s += &" --- |".repeat(Failure::ALL.len());
        s.push('\n');
        let mut total = BTreeMap::new();
        let mut episodes = 0;
        for (family, n) in &self.episodes {
            episodes += n;
            s += &format!("| {family} | {n} |");
            for f in Failure::ALL {
                let count = self.failures.get(family).and_then(|c| c.get(&f)).copied().unwrap_or(0);
                *total.entry(f).or_insert(0) += count;
                s += &format!(" {count} |");
            }
            s.push('\n');
        }
        s += &format!("| **all** | {episodes} |");
        for f in Failure::ALL {
            s += &format!(" {} |", total.get(&f).copied().unwrap_or(0));
        }
        s.push('\n');
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use navsim::sim::{Cell, Grid};

    /// A 4 m room with a 2 m wall across x = 3 (y 1..3) and a 0.1 m post at (1, 3).
    fn world() -> World {
        let mut grid = Grid::free(80, 80, 0.05, [0.0, 0.0]);
        for j in 20..60 {
            grid.set(60, j, Cell::Occupied);
            grid.set(61, j, Cell::Occupied);
        }
        for (i, j) in [(20, 60), (19, 60), (20, 59), (19, 59)] {
            grid.set(i, j, Cell::Occupied);
        }
        World::new("test", grid)
    }

    fn crash_at(pose: [f64; 3], command: (f64, f64)) -> EpisodeRun {
        EpisodeRun {
            outcome: Outcome::Crash,
            poses: vec![[0.5, 0.5, 0.0], pose],
            commands: vec![command],
            layers: Default::default(),
        }
    }

    #[test]
    fn crashes_are_classified_by_where_the_contact_lies_and_what_was_hit() {
        let w = world();
        // The wall face is at x = 3.0; a robot at x = 2.8 facing +x touches it ahead.
        assert_eq!(classify(&w, &crash_at([2.8, 2.0, 0.0], (0.4, 0.0))), Some(Failure::HeadOn));
        // Facing +y (90 deg left of the wall): 60 deg off is a side swipe ...
        assert_eq!(
            classify(&w, &crash_at([2.8, 2.0, 60f64.to_radians()], (0.3, 0.8))),
            Some(Failure::SideSwipe)
        );
        // ... and facing away from it, the wall is behind: outside the observed 180 deg.
        assert_eq!(classify(&w, &crash_at([2.8, 2.0, PI], (0.0, 1.0))), Some(Failure::OutsideView));
        // Backwards into it.
        assert_eq!(classify(&w, &crash_at([2.8, 2.0, PI], (-0.1, 0.0))), Some(Failure::Reversing));
        // The post is 0.1 m across.
        assert_eq!(classify(&w, &crash_at([0.8, 2.95, 0.0], (0.4, 0.0))), Some(Failure::ThinObstacle));
        assert!(!is_thin(&w, (60, 40)), "the wall is 2 m long");
        let success = EpisodeRun { outcome: Outcome::Success, ..crash_at([1.0, 1.0, 0.0], (0.1, 0.0)) };
        assert_eq!(classify(&w, &success), None);
    }

    #[test]
    fn timeouts_are_oscillating_when_stuck_and_turning_back_and_forth() {
        let w = world();
        let stuck = EpisodeRun {
            outcome: Outcome::Timeout,
            poses: (0..=150).map(|k| [1.0 + 0.01 * (k % 2) as f64, 1.0, 0.0]).collect(),
            commands: (0..150).map(|k| (0.0, if k % 2 == 0 { 0.5 } else { -0.5 })).collect(),
            layers: Default::default(),
        };
        assert_eq!(classify(&w, &stuck), Some(Failure::Oscillating));
        let moving = EpisodeRun {
            poses: (0..=150).map(|k| [0.5 + 0.02 * k as f64, 1.0, 0.0]).collect(),
            ..stuck.clone()
        };
        assert_eq!(classify(&w, &moving), Some(Failure::Wandering));
    }
}
