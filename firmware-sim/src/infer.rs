//! `firmware-sim infer`: one JSON line `{"scan": [...], "target": [x, y]}` in, one JSON line
//! `{"v": ..., "w": ..., "obs": [...]}` out, through exactly the code the firmware runs. A
//! policy that reads its previous command (`policy_core::obs::ObsConfig::previous_command`)
//! needs it in the line as `"previous": [v, w]`; for the others the key may be left out.
//!
//! Scan values are numbers in metres; since JSON has no NaN or infinities, `null` stands for
//! NaN and the strings `"inf"`, `"-inf"` and `"nan"` for themselves, so that scans recorded
//! from a ROS driver (REP 117) survive the trip. A line that cannot be used gets
//! `{"line": N, "error": "..."}` (N counted from 1) and the run goes on.

use policy_core::mlp::DefaultWorkspace;
use policy_core::{Action, Policy, Target};
use serde_json::{Value, json};
use std::io::{self, BufRead, Write};

/// One parsed input line.
#[derive(Debug, PartialEq)]
pub struct Request {
    /// Laser ranges, metres.
    pub scan: Vec<f32>,
    /// Target in the robot frame.
    pub target: Target,
    /// The command sent in the previous period, when the line gives one.
    pub previous: Option<Action>,
}

fn range_value(v: &Value, index: usize) -> Result<f32, String> {
    match v {
        Value::Number(n) => {
            n.as_f64().map(|x| x as f32).ok_or_else(|| format!("scan[{index}] is not a number"))
        }
        Value::Null => Ok(f32::NAN),
        Value::String(s) => match s.to_ascii_lowercase().as_str() {
            "inf" | "+inf" | "infinity" => Ok(f32::INFINITY),
            "-inf" | "-infinity" => Ok(f32::NEG_INFINITY),
            "nan" => Ok(f32::NAN),
            _ => Err(format!("scan[{index}] is the string {s:?}, not a range")),
        },
        _ => Err(format!("scan[{index}] is not a number")),
    }
}

/// Parses one input line.
pub fn parse_request(line: &str, expected_beams: usize) -> Result<Request, String> {
    let value: Value = serde_json::from_str(line).map_err(|e| format!("not JSON: {e}"))?;
    let scan = value.get("scan").ok_or("missing \"scan\"")?.as_array().ok_or("\"scan\" is not an array")?;
    if scan.len() != expected_beams {
        return Err(format!("scan has {} values, expected {expected_beams}", scan.len()));
    }
    let scan = scan.iter().enumerate().map(|(i, v)| range_value(v, i)).collect::<Result<Vec<_>, _>>()?;
    let target =
        value.get("target").ok_or("missing \"target\"")?.as_array().ok_or("\"target\" is not an array")?;
    let [x, y] = target.as_slice() else {
        return Err(format!("target has {} values, expected 2 (x forward, y left)", target.len()));
    };
    let number =
        |v: &Value, name: &str| v.as_f64().map(|c| c as f32).ok_or_else(|| format!("{name} is not a number"));
    let previous = match value.get("previous") {
        None => None,
        Some(previous) => {
            let list = previous.as_array().ok_or("\"previous\" is not an array")?;
            let [v, w] = list.as_slice() else {
                return Err(format!("previous has {} values, expected 2 (v, w)", list.len()));
            };
            Some(Action { v: number(v, "previous v")?, omega: number(w, "previous w")? })
        }
    };
    Ok(Request { scan, target: Target { x: number(x, "target x")?, y: number(y, "target y")? }, previous })
}

/// The JSON answer for one request.
pub fn answer(
    policy: &Policy<'_>,
    request: &Request,
    workspace: &mut DefaultWorkspace,
) -> Result<Value, String> {
    let reads_previous = policy.model().header().observation.previous_command.is_some();
    let previous = match request.previous {
        Some(previous) => previous,
        None if reads_previous => {
            return Err("this policy reads its previous command: give \"previous\": [v, w]".into());
        }
        // Not read by this policy's observation.
        None => Action::STOP,
    };
    let (action, _report) = policy
        .step(&request.scan, request.target, previous, workspace)
        .map_err(|e| format!("no action: {e}"))?;
    let len = policy.model().header().observation.observation_len();
    Ok(
        json!({ "v": action.v, "w": action.omega, "obs": workspace.observation(len).ok_or("the observation is longer than the workspace")? }),
    )
}

/// Counts of a finished run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RunSummary {
    /// Lines answered with an action.
    pub answered: usize,
    /// Lines answered with an error.
    pub rejected: usize,
}

/// Answers every line of `input` on `output`. Blank lines are skipped.
pub fn run(policy: &Policy<'_>, input: impl BufRead, mut output: impl Write) -> io::Result<RunSummary> {
    let beams = usize::from(policy.model().header().observation.scan_beams);
    let mut workspace = DefaultWorkspace::new();
    let mut summary = RunSummary::default();
    for (index, line) in input.lines().enumerate() {
        let line = line?;
        if line.trim().is_empty() {
            continue;
        }
        let result = parse_request(&line, beams).and_then(|r| answer(policy, &r, &mut workspace));
        let out = match result {
            Ok(value) => {
                summary.answered += 1;
                value
            }
            Err(error) => {
                summary.rejected += 1;
                json!({ "line": index + 1, "error": error })
            }
        };
        writeln!(output, "{out}")?;
    }
    output.flush()?;
    Ok(summary)
}
