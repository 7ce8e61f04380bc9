//! A training run on disk: a folder with `config.json` (the settings, for people),
//! `metrics.csv` (one row per iteration) and `checkpoint.bin` (the latest checkpoint); with
//! a selection ([`Run::select_every`]), also `selection.csv` (the mean action's score every
//! few iterations, [`super::selection`]) and `best.bin` (the checkpoint of the best score).
//!
//! A killed run resumes from its checkpoint: the rows after it are dropped from the CSV and
//! recomputed, and since every iteration's randomness depends only on the run seed and the
//! iteration number, the resumed run reaches exactly the state of an uninterrupted one (same
//! thread count or not: no result depends on it).

use super::checkpoint::{Checkpoint, NetState};
use super::config::RlConfig;
use super::learner::{IterationStats, Learner};
use super::selection::{Score, SelectionSet};
use super::setup::{Start, initial_networks, training_worlds};
use crate::nn::Activation;
use navsim::files::write_atomically;
use serde::Serialize;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// File names inside a run folder.
pub const CHECKPOINT: &str = "checkpoint.bin";
/// Metrics file name.
pub const METRICS: &str = "metrics.csv";
/// The selection's scores.
pub const SELECTION: &str = "selection.csv";
/// The checkpoint of the best selection score.
pub const BEST: &str = "best.bin";

/// Scoring the mean action every `every` iterations on `set`, keeping the best.
struct Selection {
    every: usize,
    set: SelectionSet,
    best: Option<Score>,
}

type Error = Box<dyn std::error::Error>;

/// A run in progress.
pub struct Run {
    dir: PathBuf,
    /// The learner.
    pub learner: Learner,
    /// Iterations done.
    pub iteration: usize,
    elapsed: f64,
    init: String,
    selection: Option<Selection>,
}

/// How [`Run::train`] ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// Every iteration of the configuration is done.
    Finished,
    /// Stopped on request after this many iterations, with a checkpoint of them.
    Stopped {
        /// Iterations done.
        iteration: usize,
    },
}

impl Run {
    /// Starts a new run in `dir` (which must not hold a checkpoint already).
    pub fn start(dir: &Path, config: RlConfig, init: Option<&Path>) -> Result<Self, Error> {
        if dir.join(CHECKPOINT).exists() {
            return Err(format!("{} already holds a run: use --resume", dir.display()).into());
        }
        std::fs::create_dir_all(dir)?;
        let Start { policy, value, init } = initial_networks(&config, init)?;
        let worlds = training_worlds(&config)?;
        write_atomically(&dir.join("config.json"), serde_json::to_string_pretty(&config)?.as_bytes())?;
        // Empty until the first row, which brings the header (MetricsRow's field names).
        write_atomically(&dir.join(METRICS), b"")?;
        let learner = Learner::new(config, policy, value, worlds);
        Ok(Run { dir: dir.into(), learner, iteration: 0, elapsed: 0.0, init, selection: None })
    }

    /// Resumes the run in `dir` from its checkpoint.
    pub fn resume(dir: &Path) -> Result<Self, Error> {
        let c = Checkpoint::load(&dir.join(CHECKPOINT))?;
        let worlds = training_worlds(&c.config)?;
        let learner =
            Learner::new(c.config.clone(), c.gaussian_policy()?, c.value.to_mlp(Activation::Linear)?, worlds);
        // Drop the rows of iterations after the checkpoint: they are recomputed.
        let metrics = dir.join(METRICS);
        let text = std::fs::read_to_string(&metrics).map_err(|e| format!("{}: {e}", metrics.display()))?;
        let kept: Vec<&str> = text
            .lines()
            .enumerate()
            .filter(|(k, line)| {
                *k == 0
                    || line
                        .split(',')
                        .next()
                        .and_then(|i| i.parse::<usize>().ok())
                        .is_some_and(|i| i <= c.iteration)
            })
            .map(|(_, l)| l)
            .collect();
        let kept = if kept.is_empty() { String::new() } else { kept.join("\n") + "\n" };
        write_atomically(&metrics, kept.as_bytes())?;
        Ok(Run {
            dir: dir.into(),
            learner,
            iteration: c.iteration,
            elapsed: c.elapsed_seconds,
            init: c.init,
            selection: None,
        })
    }

    /// Scores the mean action on the fixed selection set ([`SelectionSet::fixed`]) every
    /// `every` iterations and after the last, into `selection.csv`, and keeps the checkpoint
    /// of the best score as `best.bin`. A resumed run reads back the scores up to its
    /// checkpoint (later rows are recomputed) and the best among them.
    pub fn select_every(mut self, every: usize) -> Result<Self, Error> {
        let path = self.dir.join(SELECTION);
        let mut kept = Vec::new();
        if path.exists() {
            for row in csv::Reader::from_path(&path)?.deserialize::<Score>() {
                let row = row.map_err(|e| format!("{}: {e}", path.display()))?;
                if row.iteration <= self.iteration {
                    kept.push(row);
                }
            }
        }
        let mut csv = csv::Writer::from_writer(Vec::new());
        for row in &kept {
            csv.serialize(row)?;
        }
        write_atomically(&path, &csv.into_inner().map_err(|e| e.to_string())?)?;
        // Without best.bin (a run copied without it), the best starts over at the next score,
        // so that the file is written again.
        let best =
            kept.iter().filter(|_| self.dir.join(BEST).exists()).fold(
                None::<Score>,
                |best, row| match best {
                    Some(b) if !row.beats(&b) => Some(b),
                    _ => Some(*row),
                },
            );
        self.selection = Some(Selection { every: every.max(1), set: SelectionSet::fixed()?, best });
        Ok(self)
    }

    /// Scores the current state if the selection asks for it now; keeps it if it is the best.
    fn select(&mut self, last: bool) -> Result<Option<Score>, Error> {
        let checkpoint = self.checkpoint();
        let Some(selection) = self.selection.as_mut() else { return Ok(None) };
        if !(self.iteration.is_multiple_of(selection.every) || last) {
            return Ok(None);
        }
        let score = selection.set.score(&checkpoint)?;
        let path = self.dir.join(SELECTION);
        let file = std::fs::OpenOptions::new().append(true).create(true).open(&path)?;
        let mut csv = csv::WriterBuilder::new().has_headers(file.metadata()?.len() == 0).from_writer(file);
        csv.serialize(score)?;
        csv.flush()?;
        if selection.best.is_none_or(|best| score.beats(&best)) {
            checkpoint.save(&self.dir.join(BEST))?;
            selection.best = Some(score);
        }
        Ok(Some(score))
    }

    /// The checkpoint of the current state.
    pub fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            config: self.learner.config.clone(),
            iteration: self.iteration,
            elapsed_seconds: self.elapsed,
            policy: NetState::of(&self.learner.policy.net),
            log_std: self.learner.policy.log_std,
            actions: self.learner.policy.actions,
            value: NetState::of(&self.learner.value),
            init: self.init.clone(),
        }
    }

    /// Runs iterations until `config.iterations` are done, writing a CSV row per iteration and
    /// a checkpoint every `checkpoint_every` iterations and at the end, or until `stop` is set:
    /// then it ends after the current iteration, with a checkpoint. A progress bar with an
    /// ETA goes to a terminal; otherwise one line per iteration goes to stderr.
    pub fn train(&mut self, stop: &AtomicBool) -> Result<Progress, Error> {
        let total = self.learner.config.iterations;
        let bar = if std::io::stderr().is_terminal() {
            indicatif::ProgressBar::new(total as u64)
        } else {
            indicatif::ProgressBar::hidden()
        };
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:30}] {pos}/{len} ETA {eta} {msg}",
            )?
            .progress_chars("=> "),
        );
        bar.set_position(self.iteration as u64);
        let metrics = std::fs::OpenOptions::new().append(true).open(self.dir.join(METRICS))?;
        let mut csv =
            csv::WriterBuilder::new().has_headers(metrics.metadata()?.len() == 0).from_writer(metrics);
        while self.iteration < total {
            let clock = Instant::now();
            let stats = self.learner.iterate(self.iteration)?;
            let seconds = clock.elapsed().as_secs_f64();
            self.elapsed += seconds;
            self.iteration += 1;
            csv.serialize(MetricsRow::new(
                self.iteration,
                &stats,
                self.elapsed,
                stats.steps as f64 / seconds,
            ))?;
            csv.flush()?;
            let mut summary = format!(
                "success {:.2} crash {:.2} J_C {:.2} case {} kl {:.4} {:.1} s/it",
                stats.success_rate,
                stats.crash_rate,
                stats.discounted_cost,
                stats.case as u8,
                stats.kl,
                seconds
            );
            if let Some(score) = self.select(self.iteration == total)? {
                summary += &format!(
                    "; mean action: success {:.2} timeout {:.2} crash {:.2}",
                    score.success, score.timeout, score.crash
                );
            }
            if bar.is_hidden() {
                eprintln!("iteration {}/{total}: {summary}", self.iteration);
            }
            bar.set_message(summary);
            bar.set_position(self.iteration as u64);
            let every = self.learner.config.checkpoint_every.max(1);
            let stopping = stop.load(Ordering::Relaxed);
            if self.iteration.is_multiple_of(every) || self.iteration == total || stopping {
                self.checkpoint().save(&self.dir.join(CHECKPOINT))?;
            }
            if stopping && self.iteration < total {
                bar.abandon();
                eprintln!("stopped after iteration {} with a checkpoint", self.iteration);
                return Ok(Progress::Stopped { iteration: self.iteration });
            }
        }
        bar.finish();
        Ok(Progress::Finished)
    }
}

/// One row of `metrics.csv`; the header is these field names.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MetricsRow {
    /// Iterations done.
    pub iteration: usize,
    /// Episodes finished in the iteration.
    pub episodes: usize,
    /// Environment steps taken.
    pub steps: usize,
    /// Share of the episodes that reached the target.
    pub success_rate: f64,
    /// Share of the episodes with a stall.
    pub crash_rate: f64,
    /// Mean episode length, steps.
    pub episode_length: f64,
    /// Mean undiscounted return.
    #[serde(rename = "return")]
    pub mean_return: f64,
    /// Mean discounted return.
    pub discounted_return: f64,
    /// Mean discounted cost J_C, CPO's constrained quantity.
    pub discounted_cost: f64,
    /// Mean KL of the accepted step.
    pub kl: f64,
    /// Policy entropy.
    pub entropy: f64,
    /// CPO's case (0-4, `cpo::Case`).
    pub cpo_case: u8,
    /// Fraction of the full step the line search kept.
    pub line_search_fraction: f64,
    /// Value network's explained variance after its fit.
    pub value_explained_variance: f64,
    /// Wall time of the run so far, seconds.
    pub wall_time_s: f64,
    /// Environment steps per second in this iteration.
    pub steps_per_s: f64,
}

impl MetricsRow {
    /// The row of iteration `iteration`.
    pub fn new(iteration: usize, s: &IterationStats, wall_time_s: f64, steps_per_s: f64) -> Self {
        MetricsRow {
            iteration,
            episodes: s.episodes,
            steps: s.steps,
            success_rate: s.success_rate,
            crash_rate: s.crash_rate,
            episode_length: s.episode_length,
            mean_return: s.mean_return,
            discounted_return: s.discounted_return,
            discounted_cost: s.discounted_cost,
            kl: s.kl,
            entropy: s.entropy,
            cpo_case: s.case as u8,
            line_search_fraction: s.line_search_fraction,
            value_explained_variance: s.value_explained_variance,
            wall_time_s,
            steps_per_s,
        }
    }
}
