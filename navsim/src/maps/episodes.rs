//! Episode traces: what an evaluation records of each episode for drawing it on the map, one
//! JSON object per line, positions in map-frame metres:
//!
//! ```json
//! {"start":[1.0,2.0,0.5],"target":[4.0,2.5],"path":[[1.0,2.0],[1.1,2.0]],"outcome":"success","crashes":[]}
//! ```
//!
//! `start` is (x, y, heading in rad), `path` the robot centre at each control step (the start
//! first; it may be empty), `outcome` one of `success`, `timeout`, `crash`, and `crashes` the
//! positions where the robot stalled (optional, default none). Other keys are ignored, so an
//! evaluation may record more about an episode.

use crate::sim::env::Outcome;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// One episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeTrace {
    /// Start pose: x, y (m), heading (rad).
    pub start: [f64; 3],
    /// Target position (m).
    pub target: [f64; 2],
    /// Robot centre at each step (m), start first.
    #[serde(default)]
    pub path: Vec<[f64; 2]>,
    /// How it ended.
    pub outcome: Outcome,
    /// Where the robot crashed (m).
    #[serde(default)]
    pub crashes: Vec<[f64; 2]>,
}

impl EpisodeTrace {
    /// The trace of an episode from `start` to `target` along `path` (start first, the end
    /// last) that ended as `outcome`: a crash at the path's last point.
    pub fn ended(start: [f64; 3], target: [f64; 2], path: Vec<[f64; 2]>, outcome: Outcome) -> Self {
        let crashes = match (outcome, path.last()) {
            (Outcome::Crash, Some(&at)) => vec![at],
            _ => Vec::new(),
        };
        EpisodeTrace { start, target, path, outcome, crashes }
    }

    /// Where the episode ended: the last path point, or the start if the path is empty.
    pub fn end(&self) -> [f64; 2] {
        self.path.last().copied().unwrap_or([self.start[0], self.start[1]])
    }
}

/// An episodes file that could not be read.
#[derive(Debug)]
pub enum TraceError {
    /// The file could not be read.
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// A line is not an episode.
    Line {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What serde_json said.
        message: String,
    },
}

impl fmt::Display for TraceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TraceError::Io { path, source } => write!(f, "{}: {source}", path.display()),
            TraceError::Line { path, line, column, message } => {
                write!(f, "{}:{line}:{column}: not an episode trace: {message}", path.display())
            }
        }
    }
}

impl std::error::Error for TraceError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            TraceError::Io { source, .. } => Some(source),
            TraceError::Line { .. } => None,
        }
    }
}

/// Reads an episodes file (JSON lines; blank lines are skipped).
pub fn read_traces(path: &Path) -> Result<Vec<EpisodeTrace>, TraceError> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| TraceError::Io { path: path.to_path_buf(), source })?;
    text.lines()
        .enumerate()
        .filter(|(_, line)| !line.trim().is_empty())
        .map(|(index, line)| {
            serde_json::from_str(line).map_err(|e| {
                // serde_json appends its own position ("at line 1 column 7"), which counts
                // within this one line; the file's line number replaces it.
                let message = e.to_string();
                let message = message.rfind(" at line ").map_or(message.as_str(), |at| &message[..at]);
                TraceError::Line {
                    path: path.to_path_buf(),
                    line: index + 1,
                    column: e.column(),
                    message: message.to_string(),
                }
            })
        })
        .collect()
}

/// Episodes as the text of an episodes file.
pub fn to_json_lines(traces: &[EpisodeTrace]) -> String {
    traces
        .iter()
        .map(|t| serde_json::to_string(t).expect("a trace of numbers always serialises") + "\n")
        .collect()
}
