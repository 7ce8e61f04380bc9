//! `trainer sweep status DIR`: where every task stands, from its run folder alone.

use super::task::node_name;
use super::{Manifest, SweepError, Task, TaskState, read_state};
use crate::rl::checkpoint::Checkpoint;
use std::fmt;
use std::path::Path;

/// A task's standing. Its display is one word, then the reason of a failure.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    /// No state file: never started.
    NotStarted,
    /// Training now.
    Running,
    /// Stopped by a signal after a checkpoint; `sweep run` or a resubmission resumes it.
    Stopped,
    /// Its process died without saying so (a local run killed with SIGKILL, say); it
    /// resumes from its last checkpoint.
    Interrupted,
    /// Finished.
    Done,
    /// Ended with an error, or its folder is corrupt.
    Failed(String),
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Status::NotStarted => write!(f, "not-started"),
            Status::Running => write!(f, "running"),
            Status::Stopped => write!(f, "stopped"),
            Status::Interrupted => write!(f, "interrupted"),
            Status::Done => write!(f, "done"),
            Status::Failed(why) => write!(f, "failed: {why}"),
        }
    }
}

/// One row of `sweep status`.
#[derive(Clone, Debug)]
pub struct TaskStatus {
    /// The task.
    pub task: Task,
    /// Its standing.
    pub status: Status,
    /// RL iterations in its checkpoint, if it has one.
    pub iteration: Option<usize>,
}

/// Whether process `pid` exists on this machine.
fn alive(pid: u32) -> bool {
    let Ok(pid) = libc::pid_t::try_from(pid) else { return false };
    // SAFETY: kill with signal 0 sends nothing; it only checks that the process exists.
    unsafe { libc::kill(pid, 0) == 0 }
}

/// The standing of every task of the sweep in `dir`.
pub fn status(dir: &Path) -> Result<Vec<TaskStatus>, SweepError> {
    let manifest = Manifest::load(dir)?;
    let here = node_name();
    Ok(manifest
        .tasks
        .into_iter()
        .map(|task| {
            let task_dir = dir.join(&task.dir);
            let checkpoint_path = task_dir.join("rl").join(crate::rl::run::CHECKPOINT);
            let checkpoint = checkpoint_path.exists().then(|| Checkpoint::load(&checkpoint_path));
            let iteration = checkpoint.as_ref().and_then(|c| c.as_ref().ok()).map(|c| c.iteration);
            let status = match (read_state(&task_dir), checkpoint) {
                (_, Some(Err(e))) => Status::Failed(format!("{}: {e}", checkpoint_path.display())),
                (None, _) => Status::NotStarted,
                (Some(TaskState::Running { node, pid }), _) if node == here && !alive(pid) => {
                    Status::Interrupted
                }
                (Some(TaskState::Running { .. }), _) => Status::Running,
                (Some(TaskState::Stopped { .. }), _) => Status::Stopped,
                (Some(TaskState::Done), _) if task_dir.join("policy-f32.postcard").exists() => Status::Done,
                (Some(TaskState::Done), _) => {
                    Status::Failed("done, but policy-f32.postcard is missing".into())
                }
                (Some(TaskState::Failed { error }), _) => Status::Failed(error),
            };
            TaskStatus { task, status, iteration }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::{FORMAT, SweepBudget, VERSION, write_state};

    #[test]
    fn each_task_is_judged_by_its_own_folder() {
        let dir = tempfile::tempdir().unwrap();
        let tasks: Vec<Task> = (0..5)
            .map(|index| Task {
                index,
                recipe: "CPO123".into(),
                seed: index as u64,
                settings: vec![],
                dir: format!("tasks/{index}").into(),
            })
            .collect();
        let manifest = Manifest {
            format: FORMAT.into(),
            version: VERSION,
            budget: SweepBudget { il_steps: 1, iterations: 1, steps: 1 },
            tasks,
        };
        manifest.save(dir.path()).unwrap();
        let task_dir = |i: usize| {
            let d = dir.path().join(format!("tasks/{i}"));
            std::fs::create_dir_all(d.join("rl")).unwrap();
            d
        };
        // 1: running as this very process; 2: running as a process that is gone;
        // 3: done with its policy; 4: a corrupt checkpoint.
        write_state(&task_dir(1), &TaskState::Running { node: node_name(), pid: std::process::id() })
            .unwrap();
        write_state(&task_dir(2), &TaskState::Running { node: node_name(), pid: u32::MAX - 1 }).unwrap();
        write_state(&task_dir(3), &TaskState::Done).unwrap();
        std::fs::write(task_dir(3).join("policy-f32.postcard"), b"x").unwrap();
        write_state(&task_dir(4), &TaskState::Stopped { iteration: 3 }).unwrap();
        std::fs::write(task_dir(4).join("rl").join(crate::rl::run::CHECKPOINT), b"RINAVCK2garbage").unwrap();
        let rows = status(dir.path()).unwrap();
        assert_eq!(rows[0].status, Status::NotStarted);
        assert_eq!(rows[1].status, Status::Running);
        assert_eq!(rows[2].status, Status::Interrupted);
        assert_eq!(rows[3].status, Status::Done);
        assert!(
            matches!(&rows[4].status, Status::Failed(why) if why.contains("checkpoint")),
            "{:?}",
            rows[4].status
        );
    }
}
