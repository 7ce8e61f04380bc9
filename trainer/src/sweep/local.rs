//! `trainer sweep run DIR --jobs N`: the sweep on this machine without Slurm, N tasks at a
//! time, each a `trainer sweep task` process of its own (as an array element would be) with
//! its share of the cores, its output appended to `logs/task-N.out`.

use super::SweepError;
use super::status::{Status, status};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// How often finished children are looked for.
const POLL: Duration = Duration::from_millis(200);

/// What a local run did.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LocalRun {
    /// Tasks that ended successfully (finished or stopped by a signal).
    pub succeeded: Vec<usize>,
    /// Tasks whose process failed.
    pub failed: Vec<usize>,
    /// Tasks already done, not run again.
    pub already_done: Vec<usize>,
}

fn start(trainer: &Path, dir: &Path, index: usize, threads: usize) -> Result<Child, SweepError> {
    let log_path = dir.join("logs").join(format!("task-{index}.out"));
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| SweepError::Io { path, source }
    };
    let log = std::fs::OpenOptions::new().create(true).append(true).open(&log_path).map_err(io(&log_path))?;
    let err = log.try_clone().map_err(io(&log_path))?;
    Command::new(trainer)
        .args(["sweep", "task"])
        .arg(dir)
        .arg(index.to_string())
        .env("RAYON_NUM_THREADS", threads.to_string())
        .stdin(Stdio::null())
        .stdout(log)
        .stderr(err)
        .spawn()
        .map_err(io(trainer))
}

/// Runs every task of `dir` that is not done, `jobs` at a time, with `trainer` (normally
/// this executable).
pub fn run_local(dir: &Path, jobs: usize, trainer: &Path) -> Result<LocalRun, SweepError> {
    let jobs = jobs.max(1);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = (cores / jobs).max(1);
    let mut report = LocalRun::default();
    let mut pending = Vec::new();
    for row in status(dir)? {
        match row.status {
            Status::Done => report.already_done.push(row.task.index),
            Status::Running => {
                return Err(SweepError::Plan(format!("task {} is running already", row.task.index)));
            }
            _ => pending.push(row.task.index),
        }
    }
    pending.reverse();
    let mut running: Vec<(usize, Child)> = Vec::new();
    while !pending.is_empty() || !running.is_empty() {
        while running.len() < jobs {
            let Some(index) = pending.pop() else { break };
            running.push((index, start(trainer, dir, index, threads)?));
        }
        std::thread::sleep(POLL);
        let mut still = Vec::new();
        for (index, mut child) in running {
            match child.try_wait() {
                Ok(Some(exit)) if exit.success() => report.succeeded.push(index),
                Ok(Some(_)) | Err(_) => report.failed.push(index),
                Ok(None) => still.push((index, child)),
            }
        }
        running = still;
    }
    Ok(report)
}
