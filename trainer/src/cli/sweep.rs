//! `trainer sweep`: plan, run (Slurm or local), follow and summarise many zoo runs.

use crate::sweep::SweepBudget;
use crate::sweep::collect::{collect, table};
use crate::sweep::local::run_local;
use crate::sweep::plan::{PlanRequest, Resources, plan};
use crate::sweep::status::status;
use crate::sweep::task::run_task;
use crate::zoo::Budget;
use std::path::PathBuf;

/// `trainer sweep`.
#[derive(clap::Subcommand)]
pub enum SweepCommand {
    /// Write a sweep folder: one task per (recipe, seed, setting), sweep.json, and the Slurm
    /// array script sweep.sbatch (submit it with `sbatch DIR/sweep.sbatch`).
    Plan(Box<PlanArgs>),
    /// Per task: index, RL iterations in its checkpoint, done / running / stopped /
    /// interrupted / failed / not-started, recipe and seed; from the run folders alone.
    Status {
        /// The sweep folder.
        dir: PathBuf,
        /// Print JSON: one object per task.
        #[arg(long)]
        json: bool,
    },
    /// Evaluate every finished task on the fixed pairs of maze and clutter: results.json,
    /// results.md (mean and spread over seeds), curves.png, bars.png in the sweep folder.
    Collect {
        /// The sweep folder.
        dir: PathBuf,
        /// Fixed pairs per map.
        #[arg(long, default_value_t = navsim::pairs::EVALUATION_PAIRS)]
        episodes: usize,
    },
    /// Run the sweep on this machine without Slurm, N tasks at a time (resumes what is there).
    Run {
        /// The sweep folder.
        dir: PathBuf,
        /// Tasks at once; each gets its share of the cores.
        #[arg(long, default_value_t = 1)]
        jobs: usize,
    },
    /// Run one task (what each Slurm array element runs).
    Task {
        /// The sweep folder.
        dir: PathBuf,
        /// The task's index (`SLURM_ARRAY_TASK_ID`).
        index: usize,
    },
}

/// `trainer sweep plan`.
#[derive(clap::Args)]
pub struct PlanArgs {
    /// Recipes, comma-separated (`trainer zoo --list`).
    #[arg(long, value_delimiter = ',', required = true)]
    pub recipes: Vec<String>,
    /// Seeds, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1")]
    pub seeds: Vec<u64>,
    /// RL iterations per task.
    #[arg(long, default_value_t = Budget::default().iterations)]
    pub iterations: usize,
    /// Environment steps per RL iteration.
    #[arg(long, default_value_t = Budget::default().steps_per_iteration)]
    pub steps_per_iteration: usize,
    /// Behaviour-cloning steps.
    #[arg(long, default_value_t = Budget::default().il_steps)]
    pub il_steps: usize,
    /// A setting to sweep, KEY=V1,V2,... (an RL config field); repeatable, all combinations.
    #[arg(long = "set", value_name = "KEY=V1,V2", value_parser = parse_axis)]
    pub settings: Vec<(String, Vec<String>)>,
    /// The sweep folder to create (on a filesystem every node sees).
    #[arg(long, short)]
    pub out: PathBuf,
    /// Cores per task.
    #[arg(long, default_value_t = 2)]
    pub cpus_per_task: usize,
    /// Memory per task (Slurm syntax).
    #[arg(long, default_value = "4G")]
    pub mem: String,
    /// Time limit per task allocation, HH:MM:SS; a task that needs longer is requeued and
    /// resumes from its checkpoint. Default: what --iterations take here, with margin.
    #[arg(long)]
    pub time: Option<String>,
    /// Tasks running at once (the %K of --array).
    #[arg(long, default_value_t = 4)]
    pub max_running: usize,
    /// Seconds before the time limit when a task checkpoints and requeues itself.
    #[arg(long, default_value_t = 300)]
    pub grace_seconds: u64,
    /// Slurm partition.
    #[arg(long)]
    pub partition: Option<String>,
    /// Slurm account.
    #[arg(long)]
    pub account: Option<String>,
    /// The trainer binary the tasks run (default: this one).
    #[arg(long)]
    pub trainer: Option<PathBuf>,
}

/// Seconds per RL iteration of 60,000 steps measured on the 2-core development machine
/// (docs/cluster.md, "Resources per task"), with margin: the default time limit is this times the iterations, plus
/// 30 minutes for demonstrations and behaviour cloning.
const SECONDS_PER_ITERATION: f64 = 15.0;

fn default_time(iterations: usize, steps: usize) -> String {
    let seconds = (SECONDS_PER_ITERATION * iterations as f64 * steps as f64 / 60_000.0) as u64 + 1800;
    format!("{:02}:{:02}:{:02}", seconds / 3600, seconds / 60 % 60, seconds % 60)
}

/// `--set KEY=V1,V2,...`: the key and its values; commas inside brackets belong to one value
/// (an array such as [0.5,0.75]).
fn parse_axis(text: &str) -> Result<(String, Vec<String>), String> {
    let (key, values) = text.split_once('=').ok_or_else(|| format!("{text:?}: expected KEY=V1,V2,..."))?;
    let (mut values_out, mut depth, mut current) = (Vec::new(), 0i32, String::new());
    for c in values.chars() {
        match c {
            '[' => depth += 1,
            ']' => depth -= 1,
            ',' if depth == 0 => {
                values_out.push(std::mem::take(&mut current));
                continue;
            }
            _ => {}
        }
        current.push(c);
    }
    values_out.push(current);
    let values: Vec<String> = values_out.into_iter().filter(|v| !v.is_empty()).collect();
    if key.trim().is_empty() || values.is_empty() {
        return Err(format!("{text:?}: expected KEY=V1,V2,..."));
    }
    Ok((key.trim().to_string(), values))
}

/// Runs a sweep subcommand.
pub fn run(command: &SweepCommand) -> Result<(), Box<dyn std::error::Error>> {
    match command {
        SweepCommand::Plan(args) => {
            let trainer = match &args.trainer {
                Some(path) => path.clone(),
                None => std::env::current_exe()?,
            };
            let request = PlanRequest {
                recipes: args.recipes.clone(),
                seeds: args.seeds.clone(),
                settings: args.settings.clone(),
                budget: SweepBudget {
                    il_steps: args.il_steps,
                    iterations: args.iterations,
                    steps: args.steps_per_iteration,
                },
                resources: Resources {
                    cpus_per_task: args.cpus_per_task,
                    mem: args.mem.clone(),
                    time: args
                        .time
                        .clone()
                        .unwrap_or_else(|| default_time(args.iterations, args.steps_per_iteration)),
                    max_running: args.max_running,
                    grace_seconds: args.grace_seconds,
                    partition: args.partition.clone(),
                    account: args.account.clone(),
                },
                trainer,
            };
            let manifest = plan(&args.out, &request)?;
            println!(
                "planned {} tasks in {}; submit with: sbatch {}",
                manifest.tasks.len(),
                args.out.display(),
                args.out.join("sweep.sbatch").display()
            );
        }
        SweepCommand::Status { dir, json: true } => {
            let rows: Vec<serde_json::Value> = status(dir)?
                .iter()
                .map(|row| {
                    let reason = match &row.status {
                        crate::sweep::status::Status::Failed(why) => Some(why.clone()),
                        _ => None,
                    };
                    let standing = match &row.status {
                        crate::sweep::status::Status::Failed(_) => "failed".to_string(),
                        other => other.to_string(),
                    };
                    serde_json::json!({
                        "index": row.task.index, "group": row.task.group(), "seed": row.task.seed,
                        "iteration": row.iteration, "status": standing, "reason": reason,
                    })
                })
                .collect();
            println!("{}", serde_json::to_string(&rows)?);
        }
        SweepCommand::Status { dir, json: false } => {
            // Columns: index, RL iterations in the checkpoint, standing (one word), task; then
            // the reason of a failure.
            for row in status(dir)? {
                let iteration = row.iteration.map_or("-".into(), |i| i.to_string());
                let (standing, reason) = match &row.status {
                    crate::sweep::status::Status::Failed(why) => ("failed".to_string(), format!("  {why}")),
                    other => (other.to_string(), String::new()),
                };
                println!(
                    "{:>4} {:>6} {:<12} {} s{}{reason}",
                    row.task.index,
                    iteration,
                    standing,
                    row.task.group(),
                    row.task.seed
                );
            }
        }
        SweepCommand::Collect { dir, episodes } => print!("{}", table(&collect(dir, *episodes)?)),
        SweepCommand::Run { dir, jobs } => {
            let report = run_local(dir, *jobs, &std::env::current_exe()?)?;
            println!(
                "{} tasks ran, {} failed (see {}/logs), {} were done already",
                report.succeeded.len(),
                report.failed.len(),
                dir.display(),
                report.already_done.len()
            );
            if !report.failed.is_empty() {
                return Err(format!("tasks {:?} failed", report.failed).into());
            }
        }
        SweepCommand::Task { dir, index } => {
            let stop = crate::stop::on_signals()?;
            run_task(dir, *index, &stop)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn setting_values_split_on_commas_outside_brackets() {
        let first = parse_axis("max_kl=0.001,0.002").unwrap();
        assert_eq!(first, ("max_kl".to_string(), vec!["0.001".to_string(), "0.002".to_string()]));
        let second = parse_axis("initial_std=[0.5,0.75],[0.3,0.6]").unwrap();
        assert_eq!(second.1, vec!["[0.5,0.75]".to_string(), "[0.3,0.6]".to_string()]);
        assert!(parse_axis("max_kl").is_err());
        assert!(parse_axis("max_kl=").is_err());
        assert_eq!(default_time(1000, 60_000), "04:40:00");
    }
}
