//! `trainer plot`.

use crate::plot::{self, DEFAULT_WINDOW};
use std::path::{Path, PathBuf};

/// `trainer plot`.
#[derive(clap::Subcommand)]
pub enum PlotCommand {
    /// Training curves (Pfeiffer et al. 2018, Fig. 4): success and crash rates against
    /// iteration, as rolling means, one colour per run.
    Curves(CurvesArgs),
    /// Evaluation bars (Pfeiffer et al. 2018, Fig. 6): success / timeout / crash per model,
    /// overall and, when the reports hold several maps, per map.
    Eval(EvalArgs),
}

/// `trainer plot curves`.
#[derive(clap::Args)]
pub struct CurvesArgs {
    /// Run folders, each holding a metrics.csv; a run's label is its folder name (the recipe
    /// name for a `trainer zoo` folder's `rl/`).
    #[arg(required = true)]
    pub runs: Vec<PathBuf>,
    /// Rolling-mean window, in iterations (the paper's Fig. 4 uses 20).
    #[arg(long, default_value_t = DEFAULT_WINDOW)]
    pub window: usize,
    /// Output PNG [default: RUN/curves.png with one run; required with several].
    #[arg(long, short)]
    pub out: Option<PathBuf>,
}

/// `trainer plot eval`.
#[derive(clap::Args)]
pub struct EvalArgs {
    /// Reports of `trainer eval --json`, one per model; a model's label is its file stem.
    #[arg(required = true)]
    pub results: Vec<PathBuf>,
    /// Output PNG [default: the first report with the extension .png].
    #[arg(long, short)]
    pub out: Option<PathBuf>,
}

/// Runs a `trainer plot` subcommand.
pub fn run(command: &PlotCommand) -> Result<(), Box<dyn std::error::Error>> {
    let out = match command {
        PlotCommand::Curves(args) => {
            let out = match (&args.out, &args.runs[..]) {
                (Some(out), _) => out.clone(),
                (None, [run]) => run.join("curves.png"),
                (None, _) => return Err("--out is required with several runs".into()),
            };
            let mut runs = Vec::new();
            for run in &args.runs {
                // A `trainer zoo` run lives in RECIPE/rl: label it by the recipe.
                let named = if run.file_name().is_some_and(|n| n == "rl") {
                    run.parent().unwrap_or(run)
                } else {
                    run
                };
                let selection = run.join(crate::rl::run::SELECTION);
                runs.push(plot::Curve {
                    label: label(named, Path::file_name),
                    metrics: plot::read_metrics(&run.join(crate::rl::run::METRICS))?,
                    mean_action: if selection.exists() {
                        plot::read_selection(&selection)?
                    } else {
                        Vec::new()
                    },
                });
            }
            plot::curves(&runs, args.window, &out)?;
            out
        }
        PlotCommand::Eval(args) => {
            let out = args.out.clone().unwrap_or_else(|| args.results[0].with_extension("png"));
            if args.results.contains(&out) {
                return Err(format!("{}: would overwrite an input; give --out", out.display()).into());
            }
            let mut results = Vec::new();
            for path in &args.results {
                results.push((label(path, Path::file_stem), plot::read_eval(path)?));
            }
            plot::eval_bars(&results, &out)?;
            out
        }
    };
    eprintln!("wrote {}", out.display());
    Ok(())
}

/// A label from a path's `name` (file name or stem); for `.` or `..`, from the absolute path.
fn label(path: &Path, name: fn(&Path) -> Option<&std::ffi::OsStr>) -> String {
    let absolute = std::fs::canonicalize(path).ok();
    let name = name(path).or_else(|| absolute.as_deref().and_then(name));
    name.map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned())
}
