//! `trainer sweep plan`: the tasks of a sweep and its Slurm array script.

use super::{Manifest, SweepBudget, SweepError, Task, VERSION};
use crate::rl::settings::{Setting, apply};
use crate::zoo;
use std::path::{Path, PathBuf};

/// Slurm resources of each array task.
#[derive(Clone, Debug, PartialEq)]
pub struct Resources {
    /// `--cpus-per-task`: the trainer uses every core it is given (rayon).
    pub cpus_per_task: usize,
    /// `--mem`, e.g. `4G`.
    pub mem: String,
    /// `--time`, `HH:MM:SS`.
    pub time: String,
    /// `%K` of `--array`: tasks running at once.
    pub max_running: usize,
    /// Seconds before the time limit at which Slurm signals the task to checkpoint and
    /// requeue itself (`--signal=B:USR1@N`); one iteration must fit in it.
    pub grace_seconds: u64,
    /// `--partition`, if the cluster wants one.
    pub partition: Option<String>,
    /// `--account`, if the cluster wants one.
    pub account: Option<String>,
}

/// What `trainer sweep plan` is asked for.
#[derive(Clone, Debug)]
pub struct PlanRequest {
    /// Recipes (`trainer zoo --list`).
    pub recipes: Vec<String>,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// Settings: each key with the values to sweep; the tasks take every combination.
    pub settings: Vec<(String, Vec<String>)>,
    /// The budget of every task.
    pub budget: SweepBudget,
    /// Slurm resources.
    pub resources: Resources,
    /// The `trainer` binary the tasks run (on a shared filesystem).
    pub trainer: PathBuf,
}

/// Every combination of the settings' values, in order (the first key varies slowest).
fn combinations(settings: &[(String, Vec<String>)]) -> Vec<Vec<Setting>> {
    settings.iter().fold(vec![Vec::new()], |done, (key, values)| {
        done.iter()
            .flat_map(|prefix| {
                values.iter().map(move |value| {
                    let mut next = prefix.clone();
                    next.push(Setting { key: key.clone(), value: value.clone() });
                    next
                })
            })
            .collect()
    })
}

/// The tasks of a request, checked: every recipe exists, every setting applies to it.
pub fn tasks(request: &PlanRequest) -> Result<Vec<Task>, SweepError> {
    if request.recipes.is_empty() || request.seeds.is_empty() {
        return Err(SweepError::Plan("give at least one recipe and one seed".into()));
    }
    if request.settings.iter().any(|(_, values)| values.is_empty()) {
        return Err(SweepError::Plan("a --set key has no value".into()));
    }
    let settings = combinations(&request.settings);
    let mut tasks = Vec::new();
    for name in &request.recipes {
        let recipe = zoo::find(name)
            .ok_or_else(|| SweepError::Plan(format!("unknown recipe {name} (see trainer zoo --list)")))?;
        for &seed in &request.seeds {
            for (k, setting) in settings.iter().enumerate() {
                if !setting.is_empty() {
                    let Some(stage) = recipe.rl else {
                        return Err(SweepError::Plan(format!("{name} has no RL stage for --set to change")));
                    };
                    apply(&recipe.rl_config(stage, request.budget.for_seed(seed)), setting)
                        .map_err(|e| SweepError::Plan(format!("{name}: {e}")))?;
                }
                let index = tasks.len();
                let suffix = if settings.len() > 1 { format!("-{k}") } else { String::new() };
                let dir = PathBuf::from("tasks").join(format!("{index:03}-{name}-s{seed}{suffix}"));
                tasks.push(Task { index, recipe: name.clone(), seed, settings: setting.clone(), dir });
            }
        }
    }
    Ok(tasks)
}

/// Quotes a path for bash (single quotes; a single quote inside becomes `'\''`).
fn quoted(path: &Path) -> String {
    format!("'{}'", path.display().to_string().replace('\'', r"'\''"))
}

/// The array job: one task per index, resources per task, output per task, and on Slurm's
/// warning signal before the time limit a clean checkpoint followed by a requeue, so the
/// task continues where it stopped in its next allocation.
pub fn sbatch_script(dir: &Path, tasks: usize, resources: &Resources, trainer: &Path) -> String {
    let mut head = format!(
        "#!/bin/bash\n\
         #SBATCH --job-name=rinav-sweep\n\
         #SBATCH --array=0-{last}%{max}\n\
         #SBATCH --cpus-per-task={cpus}\n\
         #SBATCH --mem={mem}\n\
         #SBATCH --time={time}\n\
         #SBATCH --requeue\n\
         #SBATCH --open-mode=append\n\
         #SBATCH --signal=B:USR1@{grace}\n\
         #SBATCH --output={logs}/task-%a.out\n",
        last = tasks.saturating_sub(1),
        max = resources.max_running.max(1),
        cpus = resources.cpus_per_task,
        mem = resources.mem,
        time = resources.time,
        grace = resources.grace_seconds,
        logs = dir.join("logs").display(),
    );
    if let Some(partition) = &resources.partition {
        head += &format!("#SBATCH --partition={partition}\n");
    }
    if let Some(account) = &resources.account {
        head += &format!("#SBATCH --account={account}\n");
    }
    head + &format!(
        "# Written by `trainer sweep plan`. Submit with `sbatch {script}`.\n\
         set -u\n\
         export RAYON_NUM_THREADS=\"${{SLURM_CPUS_PER_TASK:-1}}\"\n\
         {trainer} sweep task {dir} \"$SLURM_ARRAY_TASK_ID\" &\n\
         child=$!\n\
         # Before the time limit: the trainer checkpoints after its current iteration and exits;\n\
         # then the task goes back in the queue and resumes from that checkpoint.\n\
         trap 'kill -TERM \"$child\"; wait \"$child\"; scontrol requeue \"${{SLURM_ARRAY_JOB_ID}}_${{SLURM_ARRAY_TASK_ID}}\"; exit 0' USR1\n\
         # On scancel (SIGTERM to the job), wait for that checkpoint before the job ends.\n\
         trap 'kill -TERM \"$child\"; wait \"$child\"; exit 143' TERM\n\
         wait \"$child\"\n\
         status=$?\n\
         # `wait` returns early when the trap runs; the trap exits itself.\n\
         exit \"$status\"\n",
        script = quoted(&dir.join("sweep.sbatch")),
        trainer = quoted(trainer),
        dir = quoted(dir),
    )
}

/// Writes the sweep folder `dir` (which must not exist yet): `sweep.json`, `sweep.sbatch`,
/// `tasks/`, `logs/`. Returns the manifest.
pub fn plan(dir: &Path, request: &PlanRequest) -> Result<Manifest, SweepError> {
    let tasks = tasks(request)?;
    if dir.join(super::MANIFEST).exists() {
        return Err(SweepError::Plan(format!("{} already holds a sweep", dir.display())));
    }
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| SweepError::Io { path, source }
    };
    for sub in ["tasks", "logs"] {
        std::fs::create_dir_all(dir.join(sub)).map_err(io(&dir.join(sub)))?;
    }
    // Slurm runs the script from elsewhere: absolute paths.
    let dir = std::fs::canonicalize(dir).map_err(io(dir))?;
    let manifest = Manifest { format: super::FORMAT.into(), version: VERSION, budget: request.budget, tasks };
    manifest.save(&dir)?;
    let script = sbatch_script(&dir, manifest.tasks.len(), &request.resources, &request.trainer);
    let path = dir.join("sweep.sbatch");
    navsim::files::write_atomically(&path, script.as_bytes()).map_err(io(&path))?;
    Ok(manifest)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request(recipes: &[&str], settings: Vec<(String, Vec<String>)>) -> PlanRequest {
        PlanRequest {
            recipes: recipes.iter().map(|s| s.to_string()).collect(),
            seeds: vec![1, 2],
            settings,
            budget: SweepBudget { il_steps: 10, iterations: 2, steps: 100 },
            resources: Resources {
                cpus_per_task: 2,
                mem: "4G".into(),
                time: "01:00:00".into(),
                max_running: 2,
                grace_seconds: 120,
                partition: Some("cpu".into()),
                account: None,
            },
            trainer: "/opt/rinav/trainer".into(),
        }
    }

    #[test]
    fn one_task_per_recipe_seed_and_setting_combination() {
        let settings = vec![
            ("max_kl".into(), vec!["0.001".into(), "0.002".into()]),
            ("cost_limit".into(), vec!["0.2".into()]),
        ];
        let tasks = tasks(&request(&["CPO123", "c1000+CPO"], settings)).unwrap();
        assert_eq!(tasks.len(), 2 * 2 * 2);
        assert_eq!(tasks[3].recipe, "CPO123");
        assert_eq!(tasks[3].seed, 2);
        assert_eq!(tasks[3].group(), "CPO123 max_kl=0.002 cost_limit=0.2");
        assert_eq!(tasks[3].dir, PathBuf::from("tasks/003-CPO123-s2-1"));
        assert!(tasks.iter().enumerate().all(|(i, t)| t.index == i));
    }

    #[test]
    fn unknown_recipes_and_settings_are_refused_before_anything_is_written() {
        let err = tasks(&request(&["CPO9"], vec![])).unwrap_err();
        assert_eq!(err.to_string(), "unknown recipe CPO9 (see trainer zoo --list)");
        let err = tasks(&request(&["CPO123"], vec![("max_kll".into(), vec!["1".into()])])).unwrap_err();
        assert!(err.to_string().starts_with("CPO123: unknown setting `max_kll`"), "{err}");
        let err = tasks(&request(&["IL_c1000"], vec![("max_kl".into(), vec!["1".into()])])).unwrap_err();
        assert!(err.to_string().contains("no RL stage"), "{err}");
    }

    #[test]
    fn the_array_script_asks_for_what_the_plan_says() {
        let r = request(&["CPO123"], vec![]);
        let script = sbatch_script(Path::new("/data/sweep"), 4, &r.resources, &r.trainer);
        for line in [
            "#SBATCH --array=0-3%2",
            "#SBATCH --cpus-per-task=2",
            "#SBATCH --mem=4G",
            "#SBATCH --time=01:00:00",
            "#SBATCH --requeue",
            "#SBATCH --signal=B:USR1@120",
            "#SBATCH --output=/data/sweep/logs/task-%a.out",
            "#SBATCH --partition=cpu",
            "'/opt/rinav/trainer' sweep task '/data/sweep' \"$SLURM_ARRAY_TASK_ID\" &",
        ] {
            assert!(script.lines().any(|l| l == line), "missing {line:?} in\n{script}");
        }
        assert!(!script.contains("--account"));
        assert_eq!(quoted(Path::new("/a b/it's")), r"'/a b/it'\''s'");
    }
}
