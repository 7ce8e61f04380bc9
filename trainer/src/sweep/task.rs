//! `trainer sweep task DIR INDEX`: one task of a sweep, what each array element runs.

use super::{Manifest, TaskState, write_state};
use crate::rl::run::Progress;
use crate::zoo;
use std::error::Error;
use std::path::Path;
use std::sync::atomic::AtomicBool;

/// The host this process runs on (so that `sweep status` on the same host can tell a task
/// whose process died from one that runs).
pub fn node_name() -> String {
    let mut name = [0u8; 256];
    // SAFETY: the buffer is writable for its length; gethostname NUL-terminates within it
    // or fails.
    let ok = unsafe { libc::gethostname(name.as_mut_ptr().cast(), name.len()) } == 0;
    let end = name.iter().position(|&b| b == 0).unwrap_or(0);
    if ok && end > 0 { String::from_utf8_lossy(&name[..end]).into_owned() } else { "unknown-host".into() }
}

/// Runs task `index` of the sweep in `dir` into its folder, resuming what is there; stops
/// after the current iteration, with a checkpoint, once `stop` is set. The task's
/// `state.json` says how it ended.
pub fn run_task(dir: &Path, index: usize, stop: &AtomicBool) -> Result<Progress, Box<dyn Error>> {
    let manifest = Manifest::load(dir)?;
    let task = manifest.task(index)?;
    let recipe =
        zoo::find(&task.recipe).ok_or_else(|| format!("task {index}: unknown recipe {}", task.recipe))?;
    let task_dir = dir.join(&task.dir);
    std::fs::create_dir_all(&task_dir).map_err(|e| format!("{}: {e}", task_dir.display()))?;
    write_state(&task_dir, &TaskState::Running { node: node_name(), pid: std::process::id() })?;
    let result = recipe.train(&task_dir, manifest.budget.for_seed(task.seed), &task.settings, stop);
    let state = match &result {
        Ok(Progress::Finished) => TaskState::Done,
        Ok(Progress::Stopped { iteration }) => TaskState::Stopped { iteration: *iteration },
        Err(e) => TaskState::Failed { error: e.to_string() },
    };
    write_state(&task_dir, &state)?;
    result
}
