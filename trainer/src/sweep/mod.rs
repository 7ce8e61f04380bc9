//! Sweeps: many `trainer zoo` runs (recipes x seeds x settings) as one folder, run as a Slurm
//! array job or locally, then summarised.
//!
//! A sweep folder holds
//! - `sweep.json`, the [`Manifest`]: the format version, the budget, and one [`Task`] per
//!   (recipe, seed, setting), each with its run folder;
//! - `sweep.sbatch`, the array job (`sbatch sweep.sbatch`; [`plan::sbatch_script`]);
//! - `tasks/NNN-RECIPE-sSEED[-k]/`, one `trainer zoo` folder per task (demos, IL, `rl/`,
//!   `policy-f32.postcard`) plus `state.json` ([`TaskState`]), so a requeued or resubmitted
//!   task resumes from its checkpoint;
//! - `logs/`, Slurm's output per task.
//!
//! The folder is on a filesystem that every node sees (as `$HOME` or a project share is on a
//! cluster): a task reads `sweep.json` and the built-in maps compiled into `trainer`, and
//! writes only inside its own folder, so tasks never touch each other's files.

pub mod collect;
pub mod local;
pub mod plan;
pub mod status;
pub mod task;

use crate::rl::settings::Setting;
use crate::zoo::Budget;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// `sweep.json`'s `format`.
pub const FORMAT: &str = "rinav-sweep";
/// The manifest version this code writes and reads. Version 1: this layout.
pub const VERSION: u32 = 1;
/// The manifest's file name.
pub const MANIFEST: &str = "sweep.json";
/// A task's state file.
pub const STATE: &str = "state.json";

/// One training run of the sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Task {
    /// Position in the array (`SLURM_ARRAY_TASK_ID`).
    pub index: usize,
    /// A `trainer zoo` recipe.
    pub recipe: String,
    /// Seed of every stage.
    pub seed: u64,
    /// RL settings (`trainer zoo --set`).
    pub settings: Vec<Setting>,
    /// Run folder, relative to the sweep folder.
    pub dir: PathBuf,
}

impl Task {
    /// Recipe and settings, the key tasks are grouped by over seeds.
    pub fn group(&self) -> String {
        let settings: Vec<String> = self.settings.iter().map(ToString::to_string).collect();
        if settings.is_empty() {
            self.recipe.clone()
        } else {
            format!("{} {}", self.recipe, settings.join(" "))
        }
    }
}

/// The budget of every task (as `trainer zoo`'s flags).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepBudget {
    /// Behaviour-cloning steps.
    pub il_steps: usize,
    /// RL iterations.
    pub iterations: usize,
    /// Environment steps per RL iteration.
    pub steps: usize,
}

impl SweepBudget {
    /// The zoo budget of a task of seed `seed`.
    pub fn for_seed(self, seed: u64) -> Budget {
        Budget { il_steps: self.il_steps, iterations: self.iterations, steps_per_iteration: self.steps, seed }
    }
}

/// `sweep.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Always [`FORMAT`].
    pub format: String,
    /// [`VERSION`] when written by this code.
    pub version: u32,
    /// Budget of every task.
    pub budget: SweepBudget,
    /// Every task, by index.
    pub tasks: Vec<Task>,
}

/// What a task's `state.json` says.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "state", rename_all = "snake_case")]
pub enum TaskState {
    /// Training, on `node`, as process `pid`.
    Running {
        /// Host name.
        node: String,
        /// Process id.
        pid: u32,
    },
    /// Stopped by a signal after a checkpoint (Slurm's time-limit warning, `scancel
    /// --signal=TERM --full`, Ctrl-C): resumable.
    Stopped {
        /// RL iterations in the checkpoint.
        iteration: usize,
    },
    /// Finished: `policy-f32.postcard` is written.
    Done,
    /// Ended with an error.
    Failed {
        /// The error.
        error: String,
    },
}

/// Why a sweep operation failed.
#[derive(Debug)]
#[non_exhaustive]
pub enum SweepError {
    /// A file could not be read or written.
    Io {
        /// The file.
        path: PathBuf,
        /// What the system said.
        source: std::io::Error,
    },
    /// `sweep.json` is not a sweep manifest.
    NotASweep {
        /// The file.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// `sweep.json` was written by another version of this format.
    Version {
        /// The file.
        path: PathBuf,
        /// Its version.
        found: u32,
    },
    /// A bad plan: unknown recipe or setting, empty lists, an existing sweep folder.
    Plan(String),
    /// No task of that index.
    NoTask(usize),
}

impl fmt::Display for SweepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SweepError::Io { path, source } => write!(f, "{}: {source}", path.display()),
            SweepError::NotASweep { path, message } => {
                write!(f, "{}: not a sweep manifest: {message}", path.display())
            }
            SweepError::Version { path, found } => write!(
                f,
                "{}: written by sweep format version {found}; this trainer reads version {VERSION}",
                path.display()
            ),
            SweepError::Plan(message) => write!(f, "{message}"),
            SweepError::NoTask(index) => write!(f, "the sweep has no task {index}"),
        }
    }
}

impl std::error::Error for SweepError {}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> SweepError + '_ {
    move |source| SweepError::Io { path: path.to_path_buf(), source }
}

impl Manifest {
    /// Reads `DIR/sweep.json`, checking its format and version.
    pub fn load(dir: &Path) -> Result<Manifest, SweepError> {
        let path = dir.join(MANIFEST);
        let text = std::fs::read_to_string(&path).map_err(io(&path))?;
        let value: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| SweepError::NotASweep { path: path.clone(), message: e.to_string() })?;
        if value.get("format").and_then(|f| f.as_str()) != Some(FORMAT) {
            return Err(SweepError::NotASweep { path, message: format!("no \"format\": \"{FORMAT}\"") });
        }
        let found = value.get("version").and_then(|v| v.as_u64()).unwrap_or(0);
        if found != u64::from(VERSION) {
            return Err(SweepError::Version { path, found: u32::try_from(found).unwrap_or(u32::MAX) });
        }
        serde_json::from_value(value).map_err(|e| SweepError::NotASweep { path, message: e.to_string() })
    }

    /// Writes `DIR/sweep.json` atomically.
    pub fn save(&self, dir: &Path) -> Result<(), SweepError> {
        let path = dir.join(MANIFEST);
        let text = serde_json::to_string_pretty(self).map_err(|e| SweepError::Plan(e.to_string()))?;
        navsim::files::write_atomically(&path, text.as_bytes()).map_err(io(&path))
    }

    /// The task of `index`.
    pub fn task(&self, index: usize) -> Result<&Task, SweepError> {
        self.tasks.get(index).ok_or(SweepError::NoTask(index))
    }
}

/// A task's state, `None` when it never started. A state file that does not parse is
/// reported as a failure of that task alone.
pub fn read_state(task_dir: &Path) -> Option<TaskState> {
    let path = task_dir.join(STATE);
    let text = std::fs::read_to_string(&path).ok()?;
    Some(
        serde_json::from_str(&text)
            .unwrap_or_else(|e| TaskState::Failed { error: format!("{}: {e}", path.display()) }),
    )
}

/// Writes a task's state atomically.
pub fn write_state(task_dir: &Path, state: &TaskState) -> Result<(), SweepError> {
    let path = task_dir.join(STATE);
    let text = serde_json::to_string(state).map_err(|e| SweepError::Plan(e.to_string()))?;
    navsim::files::write_atomically(&path, text.as_bytes()).map_err(io(&path))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn manifest() -> Manifest {
        Manifest {
            format: FORMAT.into(),
            version: VERSION,
            budget: SweepBudget { il_steps: 10, iterations: 2, steps: 100 },
            tasks: vec![Task {
                index: 0,
                recipe: "CPO123".into(),
                seed: 1,
                settings: vec![Setting { key: "max_kl".into(), value: "0.01".into() }],
                dir: "tasks/000-CPO123-s1".into(),
            }],
        }
    }

    #[test]
    fn a_manifest_round_trips_and_other_versions_are_named() {
        let dir = tempfile::tempdir().unwrap();
        manifest().save(dir.path()).unwrap();
        assert_eq!(Manifest::load(dir.path()).unwrap(), manifest());
        let mut old = serde_json::to_value(manifest()).unwrap();
        old["version"] = 7.into();
        std::fs::write(dir.path().join(MANIFEST), old.to_string()).unwrap();
        let err = Manifest::load(dir.path()).unwrap_err();
        assert!(matches!(err, SweepError::Version { found: 7, .. }));
        assert!(
            err.to_string().ends_with("written by sweep format version 7; this trainer reads version 1"),
            "{err}"
        );
        std::fs::write(dir.path().join(MANIFEST), "{\"tasks\": []}").unwrap();
        assert!(matches!(Manifest::load(dir.path()), Err(SweepError::NotASweep { .. })));
        assert_eq!(manifest().tasks[0].group(), "CPO123 max_kl=0.01");
    }

    #[test]
    fn a_corrupt_state_file_is_a_failure_of_its_task() {
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(read_state(dir.path()), None);
        write_state(dir.path(), &TaskState::Stopped { iteration: 4 }).unwrap();
        assert_eq!(read_state(dir.path()), Some(TaskState::Stopped { iteration: 4 }));
        std::fs::write(dir.path().join(STATE), "{\"state\": \"sleeping\"}").unwrap();
        assert!(matches!(read_state(dir.path()), Some(TaskState::Failed { .. })));
    }
}
