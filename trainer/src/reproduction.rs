//! The paper's comparisons at equal budget, collected from `trainer zoo` run folders named
//! `MODEL-sSEED` (what `scripts/reproduction.sh` trains): every model evaluated on the fixed
//! pairs of the test maps (maze, clutter) and of the training rooms (tm1-tm3), the IL stages
//! as models of their own (`IL_c1000` from a `c1000+...` folder's `il.postcard`), and the
//! iterations each RL run needs to reach CPO123's final training success (the paper's
//! sample-efficiency claim, Sec. V-B and Fig. 4).

use crate::eval::{Driver, evaluate_map};
use crate::plot::{Curve, DEFAULT_WINDOW, MetricsRow, curves, read_metrics, rolling_mean};
use crate::rl::checkpoint::Checkpoint;
use crate::rl::export::export_checkpoint;
use crate::zoo;
use navsim::evaluation::Summary;
use navsim::pairs;
use navsim::sim::env::EpisodeConfig;
use navsim::sim::world::World;
use policy_core::Policy;
use policy_core::weights::NumericKind;
use serde::Serialize;
use std::error::Error;
use std::path::{Path, PathBuf};

/// The test maps of Table II.
pub const TEST_MAPS: [&str; 2] = ["maze", "clutter"];
/// The seed's training rooms.
pub const TRAINING_ROOMS: [&str; 3] = ["tm1", "tm2", "tm3"];
/// The reference for the sample-efficiency claim: RL from scratch on the training rooms.
pub const FROM_SCRATCH: &str = "CPO123";

/// One model of `reproduction.json`.
#[derive(Clone, Debug, Serialize)]
pub struct ModelResult {
    /// The paper's name (Table II).
    pub model: String,
    /// Training seed.
    pub seed: u64,
    /// RL iterations done (0 for IL alone).
    pub iterations: usize,
    /// On maze and clutter, 100 fixed pairs each.
    pub maze_clutter: Summary,
    /// On tm1, tm2, tm3, 100 fixed pairs each.
    pub train_rooms: Summary,
    /// The paper's success / timeout / crash % on its test maps.
    pub paper: String,
    /// Mean training success (stochastic policy, stalls do not end episodes) over the last
    /// `DEFAULT_WINDOW` iterations; RL models only.
    pub final_training_success: Option<f64>,
    /// First iteration whose `DEFAULT_WINDOW`-iteration mean training success reaches
    /// CPO123's (seed-mean) final training success; RL models that get there.
    pub iterations_to_from_scratch_final: Option<u64>,
}

/// `reproduction.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Reproduction {
    /// Every model found.
    pub models: Vec<ModelResult>,
}

/// A run folder: `MODEL-sSEED`.
struct RunFolder {
    recipe: &'static zoo::Recipe,
    seed: u64,
    dir: PathBuf,
}

fn run_folders(runs: &Path) -> Result<Vec<RunFolder>, Box<dyn Error>> {
    let mut folders = Vec::new();
    for entry in std::fs::read_dir(runs).map_err(|e| format!("{}: {e}", runs.display()))? {
        let dir = entry?.path();
        let Some(name) = dir.file_name().and_then(|n| n.to_str()).map(str::to_string) else { continue };
        let Some((model, seed)) = name.rsplit_once("-s") else { continue };
        let recipe = zoo::find(model).ok_or_else(|| format!("{}: no zoo recipe {model}", dir.display()))?;
        let seed =
            seed.parse().map_err(|_| format!("{}: the seed after -s is not a number", dir.display()))?;
        folders.push(RunFolder { recipe, seed, dir });
    }
    folders.sort_by(|a, b| (a.recipe.name, a.seed).cmp(&(b.recipe.name, b.seed)));
    Ok(folders)
}

/// Success / timeout / crash of the weights file `policy` over the first `episodes` fixed
/// pairs of each of `maps`.
pub fn evaluate(policy: &[u8], maps: &[&str], episodes: usize) -> Result<Summary, Box<dyn Error>> {
    let policy = Policy::from_bytes(policy).map_err(|e| format!("{e}"))?;
    let mut evaluated = Vec::new();
    for &name in maps {
        let map = navsim::maps::resolve_map(name)?;
        let world = World::new(map.name, map.grid);
        let pairs = pairs::evaluation_set(name, &world)?;
        let pairs = &pairs[..episodes.min(pairs.len())];
        evaluated.extend(evaluate_map(
            Driver::Policy { policy: &policy, layers: None },
            world,
            pairs,
            EpisodeConfig::evaluation(),
            None,
        ));
    }
    Ok(Summary::of(&evaluated))
}

fn result(
    model: &str,
    seed: u64,
    iterations: usize,
    policy: &[u8],
    paper: &str,
) -> Result<ModelResult, Box<dyn Error>> {
    Ok(ModelResult {
        model: model.to_string(),
        seed,
        iterations,
        maze_clutter: evaluate(policy, &TEST_MAPS, pairs::EVALUATION_PAIRS)?,
        train_rooms: evaluate(policy, &TRAINING_ROOMS, pairs::EVALUATION_PAIRS)?,
        paper: paper.to_string(),
        final_training_success: None,
        iterations_to_from_scratch_final: None,
    })
}

/// The first iteration whose rolling mean success reaches `threshold`.
pub fn iterations_to(rows: &[MetricsRow], threshold: f64) -> Option<u64> {
    let success: Vec<f64> = rows.iter().map(|r| r.success_rate).collect();
    rolling_mean(&success, DEFAULT_WINDOW)
        .iter()
        .zip(rows)
        .find(|(m, _)| **m >= threshold)
        .map(|(_, r)| r.iteration)
}

fn final_success(rows: &[MetricsRow]) -> Option<f64> {
    let tail = &rows[rows.len().saturating_sub(DEFAULT_WINDOW)..];
    (!tail.is_empty()).then(|| tail.iter().map(|r| r.success_rate).sum::<f64>() / tail.len() as f64)
}

/// Evaluates every run folder in `runs`; writes `out/reproduction.json`,
/// `out/reproduction-table.md` ([`table`]), `out/reproduction-curves.png` (training success
/// and crash against iteration, Fig. 4) and returns the results.
pub fn collect(runs: &Path, out: &Path) -> Result<Reproduction, Box<dyn Error>> {
    let mut models = Vec::new();
    let mut curves_of = Vec::new();
    let mut il_done: Vec<(String, u64)> = Vec::new();
    for folder in run_folders(runs)? {
        let (recipe, seed) = (folder.recipe, folder.seed);
        if let Some(set) = recipe.demos {
            let il_name = format!("IL_{set}");
            let il = folder.dir.join("il.postcard");
            if il.exists() && !il_done.contains(&(il_name.clone(), seed)) {
                let paper = zoo::find(&il_name).map_or("", |r| r.paper);
                eprintln!("evaluating {il_name} seed {seed}");
                models.push(result(&il_name, seed, 0, &std::fs::read(&il)?, paper)?);
                il_done.push((il_name, seed));
            }
        }
        let checkpoint_path = folder.dir.join("rl").join("checkpoint.bin");
        if recipe.rl.is_none() || !checkpoint_path.exists() {
            continue;
        }
        let checkpoint = Checkpoint::load(&checkpoint_path)?;
        let policy = export_checkpoint(&checkpoint, NumericKind::F32, recipe.name, "unknown")?;
        eprintln!("evaluating {} seed {seed} at iteration {}", recipe.name, checkpoint.iteration);
        let mut model = result(recipe.name, seed, checkpoint.iteration, &policy, recipe.paper)?;
        let rows: Vec<MetricsRow> = read_metrics(&folder.dir.join("rl").join("metrics.csv"))?
            .into_iter()
            .filter(|r| r.iteration as usize <= checkpoint.iteration)
            .collect();
        model.final_training_success = final_success(&rows);
        curves_of.push((models.len(), format!("{} s{seed}", recipe.name), rows));
        models.push(model);
    }
    let scratch: Vec<f64> =
        models.iter().filter(|m| m.model == FROM_SCRATCH).filter_map(|m| m.final_training_success).collect();
    if !scratch.is_empty() {
        let threshold = scratch.iter().sum::<f64>() / scratch.len() as f64;
        for (index, _, rows) in &curves_of {
            models[*index].iterations_to_from_scratch_final = iterations_to(rows, threshold);
        }
    }
    let report = Reproduction { models };
    navsim::files::write_atomically(
        &out.join("reproduction.json"),
        serde_json::to_string_pretty(&report)?.as_bytes(),
    )?;
    navsim::files::write_atomically(&out.join("reproduction-table.md"), table(&report).as_bytes())?;
    if !curves_of.is_empty() {
        let runs: Vec<Curve> =
            curves_of.into_iter().map(|(_, name, rows)| Curve::training(name, rows)).collect();
        curves(&runs, DEFAULT_WINDOW, &out.join("reproduction-curves.png"))?;
    }
    Ok(report)
}

/// The Markdown table of `report`: the paper's Table II beside ours.
pub fn table(report: &Reproduction) -> String {
    let pct =
        |r: &Summary| format!("{:.1} / {:.1} / {:.1}", 100.0 * r.success, 100.0 * r.timeout, 100.0 * r.crash);
    let mut text = String::from(
        "| model | seed | RL iterations | paper, test maps | ours, maze + clutter | ours, tm1-tm3 | final training success | iterations to CPO123's final |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for m in &report.models {
        text += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} |\n",
            m.model,
            m.seed,
            m.iterations,
            m.paper,
            pct(&m.maze_clutter),
            pct(&m.train_rooms),
            m.final_training_success.map_or("-".into(), |s| format!("{:.1}%", 100.0 * s)),
            m.iterations_to_from_scratch_final.map_or("-".into(), |i| i.to_string()),
        );
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(success: &[f64]) -> Vec<MetricsRow> {
        success
            .iter()
            .enumerate()
            .map(|(i, &s)| MetricsRow { iteration: i as u64 + 1, success_rate: s, crash_rate: 0.0 })
            .collect()
    }

    #[test]
    fn the_threshold_is_met_where_the_rolling_mean_first_reaches_it() {
        // Success climbs 0.01 per iteration: the 20-iteration mean at iteration n (n >= 20)
        // is (n - 9.5) / 100, which first reaches 0.5 at n = 59.5, so iteration 60.
        let climbing: Vec<f64> = (1..=100).map(|i| f64::from(i) / 100.0).collect();
        assert_eq!(iterations_to(&rows(&climbing), 0.5), Some(60));
        assert_eq!(iterations_to(&rows(&climbing), 0.95), None);
        assert!((final_success(&rows(&climbing)).unwrap() - 0.905).abs() < 1e-12);
    }
}
