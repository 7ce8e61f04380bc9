//! Evaluation sets: fixed start/target pairs per map, as JSON lines
//! `{"start": [x, y, theta], "target": [x, y]}` (map frame, metres, radians), so that every
//! model is judged on the same episodes.

use crate::sim::robot::Pose;
use crate::sim::world::{SpawnError, World};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Pairs per map in the shipped evaluation sets.
pub const EVALUATION_PAIRS: usize = 100;
/// Seed of the shipped evaluation sets.
pub const EVALUATION_SEED: u64 = 2018;

/// One evaluation episode.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pair {
    /// Robot centre pose at the start.
    pub start: Pose,
    /// Target.
    pub target: [f64; 2],
}

/// Why a pairs file could not be used.
#[derive(Debug)]
pub enum PairsError {
    /// Reading failed.
    Io(String, std::io::Error),
    /// A line is not a pair.
    Parse {
        /// File.
        path: String,
        /// Line number, from 1.
        line: usize,
        /// What is wrong.
        error: String,
    },
}

impl std::fmt::Display for PairsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PairsError::Io(path, e) => write!(f, "{path}: {e}"),
            PairsError::Parse { path, line, error } => write!(f, "{path}:{line}: {error}"),
        }
    }
}

impl std::error::Error for PairsError {}

/// `count` pairs drawn on `world` from `seed` with the episode sampler.
pub fn generate(world: &World, count: usize, seed: u64) -> Result<Vec<Pair>, SpawnError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count).map(|_| world.draw_pair(&mut rng).map(|(start, target)| Pair { start, target })).collect()
}

/// Clearance of the building validation pairs: the rule of the project's independent
/// real-building evaluation (issue 12), which draws its pairs with 0.35 m of clearance.
pub const BUILDING_CLEARANCE: f64 = 0.35;
/// Least distance between start and target of a building validation pair, metres (same rule).
pub const BUILDING_MIN_DISTANCE: f64 = 1.0;
/// Pairs per map in the shipped building validation sets (as the real-building evaluation).
pub const BUILDING_PAIRS: usize = 20;

/// `count` pairs drawn on `world` from `seed` by the building rule: start and target uniform
/// over the largest region with [`BUILDING_CLEARANCE`], at least [`BUILDING_MIN_DISTANCE`]
/// apart, so that in a large building most targets lie far away and out of sight.
pub fn building_pairs(world: &World, count: usize, seed: u64) -> Result<Vec<Pair>, SpawnError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let pairs = world.pairs_in_largest_region(count, BUILDING_CLEARANCE, BUILDING_MIN_DISTANCE, &mut rng)?;
    Ok(pairs.into_iter().map(|(start, target)| Pair { start, target }).collect())
}

/// `count` pairs on a `posts` course ([`crate::maps::posts`]) drawn from `seed`: the start on
/// the start line ([`crate::maps::posts::START_X`]), facing the field, the target on the
/// target line 10 m ahead, each at a spawnable y within 1.8 m of the corridor's axis.
pub fn course_pairs(world: &World, count: usize, seed: u64) -> Result<Vec<Pair>, SpawnError> {
    use crate::maps::posts::{START_X, TARGET_X};
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let no_pair = || SpawnError::NoValidPair { map: world.name().to_string() };
    let mut on_line = |x: f64| {
        (0..1000).map(|_| rng.random_range(-1.8..1.8)).find(|&y| world.is_spawnable(x, y)).ok_or_else(no_pair)
    };
    (0..count)
        .map(|_| {
            Ok(Pair { start: [START_X, on_line(START_X)?, 0.0], target: [TARGET_X, on_line(TARGET_X)?] })
        })
        .collect()
}

/// The shipped evaluation sets, `maps/pairs/NAME.jsonl`, compiled in so that a tool installed
/// anywhere judges every model on the same episodes: one per built-in map, one per building
/// validation map and one per held-out post field ([`crate::maps::validation`]).
macro_rules! shipped {
    ($($name:literal),* $(,)?) => {
        &[$(($name, include_str!(concat!("../../maps/pairs/", $name, ".jsonl")))),*]
    };
}

/// Name and JSON lines of every shipped evaluation set.
pub const SHIPPED: &[(&str, &str)] = shipped![
    "clutter",
    "complex",
    "maze",
    "simple",
    "tm1",
    "tm1-npy",
    "tm123",
    "tm123-npy",
    "tm2",
    "tm2-npy",
    "tm3",
    "tm3-npy",
    "hall-9001",
    "hall-9002",
    "hall-9003",
    "hall-9004",
    "hall-9005",
    "house-9001",
    "house-9002",
    "house-9003",
    "house-9004",
    "house-9005",
    "shop-9001",
    "shop-9002",
    "shop-9003",
    "shop-9004",
    "shop-9005",
    "warehouse-9001",
    "warehouse-9002",
    "warehouse-9003",
    "warehouse-9004",
    "warehouse-9005",
    "posts-9001",
    "posts-9002",
    "posts-9003",
    "posts-9004",
    "posts-9005",
    "posts-9006",
    "posts-9007",
    "posts-9008",
    "posts-9009",
    "posts-9010",
];

/// The evaluation pairs of map `name`: the shipped set for a built-in or validation map,
/// otherwise `EVALUATION_PAIRS` drawn on `world` with `EVALUATION_SEED`.
pub fn evaluation_set(name: &str, world: &World) -> Result<Vec<Pair>, Box<dyn std::error::Error>> {
    match SHIPPED.iter().find(|(shipped, _)| *shipped == name) {
        Some((_, text)) => Ok(parse(text, &format!("maps/pairs/{name}.jsonl"))?),
        None => Ok(generate(world, EVALUATION_PAIRS, EVALUATION_SEED)?),
    }
}

/// JSON lines, one pair per line.
pub fn to_json_lines(pairs: &[Pair]) -> String {
    pairs.iter().map(|p| serde_json::to_string(p).expect("pairs serialise") + "\n").collect()
}

/// Reads a pairs file; blank lines are skipped, a bad line is an error naming its number.
pub fn read(path: &Path) -> Result<Vec<Pair>, PairsError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| PairsError::Io(name.clone(), e))?;
    parse(&text, &name)
}

/// Parses pairs from JSON lines.
pub fn parse(text: &str, name: &str) -> Result<Vec<Pair>, PairsError> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            let pair: Pair = serde_json::from_str(l).map_err(|e| PairsError::Parse {
                path: name.into(),
                line: i + 1,
                error: e.to_string(),
            })?;
            let finite = pair.start.iter().chain(&pair.target).all(|v| v.is_finite());
            if finite {
                Ok(pair)
            } else {
                Err(PairsError::Parse {
                    path: name.into(),
                    line: i + 1,
                    error: "non-finite coordinate".into(),
                })
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_round_trip_and_errors_name_the_line() {
        let pairs = vec![
            Pair { start: [1.0, 2.0, 0.5], target: [3.0, -4.0] },
            Pair { start: [0.0; 3], target: [1.0, 1.0] },
        ];
        assert_eq!(parse(&to_json_lines(&pairs), "p").unwrap(), pairs);
        let text = "{\"start\": [1, 2, 0], \"target\": [3, 4]}\n\n{\"start\": [1, 2], \"target\": [3, 4]}\n";
        let err = parse(text, "pairs.jsonl").unwrap_err().to_string();
        assert!(err.starts_with("pairs.jsonl:3:"), "{err}");
    }
}
