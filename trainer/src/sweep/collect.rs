//! `trainer sweep collect DIR`: every finished task evaluated on the fixed pairs of the test
//! maps, one table by recipe and setting with the mean and spread over seeds, as JSON and
//! Markdown, and the training curves and evaluation bars as PNG.

use super::status::{Status, status};
use super::{SweepError, Task};
use crate::plot::{Curve, DEFAULT_WINDOW, curves, eval_bars, read_metrics};
use crate::reproduction::{TEST_MAPS, evaluate};
use navsim::evaluation::{Report, Summary};
use serde::Serialize;
use std::collections::BTreeMap;
use std::error::Error;
use std::path::Path;

/// Mean and sample standard deviation over seeds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Spread {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (0 for one seed).
    pub std: f64,
}

impl Spread {
    fn of(values: &[f64]) -> Spread {
        let n = values.len().max(1) as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = if values.len() > 1 {
            values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)
        } else {
            0.0
        };
        Spread { mean, std: var.sqrt() }
    }
}

/// One finished task's evaluation.
#[derive(Clone, Debug, Serialize)]
pub struct TaskResult {
    /// Array index.
    pub index: usize,
    /// Seed.
    pub seed: u64,
    /// On the test maps.
    pub test_maps: Summary,
}

/// A recipe and setting over its seeds.
#[derive(Clone, Debug, Serialize)]
pub struct GroupResult {
    /// Recipe and settings.
    pub group: String,
    /// Success rate over seeds.
    pub success: Spread,
    /// Timeout rate over seeds.
    pub timeout: Spread,
    /// Crash rate over seeds.
    pub crash: Spread,
    /// The seeds' results.
    pub tasks: Vec<TaskResult>,
}

/// A task left out, and why.
#[derive(Clone, Debug, Serialize)]
pub struct Skipped {
    /// Array index.
    pub index: usize,
    /// Its standing.
    pub status: String,
}

/// `results.json`.
#[derive(Clone, Debug, Serialize)]
pub struct SweepResults {
    /// Maps evaluated on, and the pairs per map.
    pub maps: Vec<String>,
    /// Fixed pairs per map.
    pub episodes_per_map: usize,
    /// By group, in task order.
    pub groups: Vec<GroupResult>,
    /// Tasks not finished or failed: nothing else is lost for them.
    pub skipped: Vec<Skipped>,
}

/// The Markdown table of `results`.
pub fn table(results: &SweepResults) -> String {
    let pct = |s: &Spread| format!("{:.1} ± {:.1}", 100.0 * s.mean, 100.0 * s.std);
    let mut text = format!(
        "Evaluation on {} ({} fixed pairs each): mean ± standard deviation over seeds, %.\n\n\
         | recipe and settings | seeds | success | timeout | crash |\n| --- | --- | --- | --- | --- |\n",
        results.maps.join(", "),
        results.episodes_per_map
    );
    for g in &results.groups {
        let seeds: Vec<String> = g.tasks.iter().map(|t| t.seed.to_string()).collect();
        text += &format!(
            "| {} | {} | {} | {} | {} |\n",
            g.group,
            seeds.join(", "),
            pct(&g.success),
            pct(&g.timeout),
            pct(&g.crash)
        );
    }
    for s in &results.skipped {
        text += &format!("\nTask {} left out: {}.", s.index, s.status);
    }
    text + "\n"
}

/// Evaluates and writes `results.json`, `results.md`, `curves.png` and `bars.png` into
/// `dir`; `episodes` fixed pairs per test map.
pub fn collect(dir: &Path, episodes: usize) -> Result<SweepResults, Box<dyn Error>> {
    let mut groups: BTreeMap<(usize, String), Vec<(Task, Summary)>> = BTreeMap::new();
    let mut first_index: BTreeMap<String, usize> = BTreeMap::new();
    let mut skipped = Vec::new();
    let mut runs: Vec<Curve> = Vec::new();
    for row in status(dir)? {
        if row.status != Status::Done {
            skipped.push(Skipped { index: row.task.index, status: row.status.to_string() });
            continue;
        }
        let task_dir = dir.join(&row.task.dir);
        let policy_path = task_dir.join("policy-f32.postcard");
        let evaluated = std::fs::read(&policy_path)
            .map_err(|e| e.to_string())
            .and_then(|bytes| evaluate(&bytes, &TEST_MAPS, episodes).map_err(|e| e.to_string()));
        let result = match evaluated {
            Ok(result) => result,
            Err(e) => {
                skipped.push(Skipped {
                    index: row.task.index,
                    status: format!("{}: {e}", policy_path.display()),
                });
                continue;
            }
        };
        let metrics = task_dir.join("rl").join(crate::rl::run::METRICS);
        if let Ok(rows) = read_metrics(&metrics) {
            runs.push(Curve::training(format!("{} s{}", row.task.group(), row.task.seed), rows));
        }
        let group = row.task.group();
        let order = *first_index.entry(group.clone()).or_insert(row.task.index);
        groups.entry((order, group)).or_default().push((row.task, result));
    }
    let groups: Vec<GroupResult> = groups
        .into_iter()
        .map(|((_, group), members)| {
            let rates = |f: fn(&Summary) -> f64| members.iter().map(|(_, r)| f(r)).collect::<Vec<f64>>();
            GroupResult {
                group,
                success: Spread::of(&rates(|r| r.success)),
                timeout: Spread::of(&rates(|r| r.timeout)),
                crash: Spread::of(&rates(|r| r.crash)),
                tasks: members
                    .iter()
                    .map(|(t, r)| TaskResult { index: t.index, seed: t.seed, test_maps: r.clone() })
                    .collect(),
            }
        })
        .collect();
    let results = SweepResults {
        maps: TEST_MAPS.iter().map(|m| m.to_string()).collect(),
        episodes_per_map: episodes,
        groups,
        skipped,
    };
    let write = |name: &str, bytes: &[u8]| {
        let path = dir.join(name);
        navsim::files::write_atomically(&path, bytes).map_err(|source| SweepError::Io { path, source })
    };
    write("results.json", serde_json::to_string_pretty(&results)?.as_bytes())?;
    write("results.md", table(&results).as_bytes())?;
    if !runs.is_empty() {
        curves(&runs, DEFAULT_WINDOW, &dir.join("curves.png"))?;
    }
    let bars: Vec<(String, Report)> = results
        .groups
        .iter()
        .map(|g| {
            let mean = Summary {
                episodes: g.tasks.iter().map(|t| t.test_maps.episodes).sum(),
                success: g.success.mean,
                timeout: g.timeout.mean,
                crash: g.crash.mean,
                lambda_d: None,
                lambda_t: None,
                ..Summary::default()
            };
            (g.group.clone(), Report { overall: mean, maps: BTreeMap::new(), families: BTreeMap::new() })
        })
        .collect();
    if !bars.is_empty() {
        eval_bars(&bars, &dir.join("bars.png"))?;
    }
    Ok(results)
}

#[cfg(test)]
mod tests {
    use super::Spread;

    #[test]
    fn the_spread_is_the_sample_standard_deviation() {
        let s = Spread::of(&[0.5, 0.7, 0.9]);
        assert!((s.mean - 0.7).abs() < 1e-12 && (s.std - 0.2).abs() < 1e-12);
        assert_eq!(Spread::of(&[0.4]), Spread { mean: 0.4, std: 0.0 });
    }
}
