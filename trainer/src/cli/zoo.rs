//! `trainer zoo`: the paper's Table II models by name.

use crate::rl::run::Progress;
use crate::rl::settings::Setting;
use crate::zoo::{Budget, RECIPES, find};
use std::path::PathBuf;

/// `trainer zoo`.
#[derive(clap::Args)]
pub struct ZooArgs {
    /// The model, e.g. c1000+CPO (see --list).
    #[arg(required_unless_present = "list")]
    pub name: Option<String>,
    /// List the recipes and the paper's results.
    #[arg(long)]
    pub list: bool,
    /// With --list: print the recipes as JSON.
    #[arg(long, requires = "list")]
    pub json: bool,
    /// Folder of the model: demos.rids, il.postcard, rl/, policy-f32.postcard. An existing
    /// folder is resumed.
    #[arg(long, short, required_unless_present = "list")]
    pub out: Option<PathBuf>,
    /// Behaviour-cloning steps (seed: about 100,000).
    #[arg(long, default_value_t = Budget::default().il_steps)]
    pub il_steps: usize,
    /// RL iterations (seed: 1000).
    #[arg(long, default_value_t = Budget::default().iterations)]
    pub iterations: usize,
    /// Environment steps per RL iteration (seed: 60000).
    #[arg(long, default_value_t = Budget::default().steps_per_iteration)]
    pub steps_per_iteration: usize,
    /// Seed of every stage.
    #[arg(long, default_value_t = Budget::default().seed)]
    pub seed: u64,
    /// Change an RL setting (a field of the run's config.json, e.g. max_kl=0.01); repeatable.
    /// A resumed run keeps the settings it started with.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = Setting::parse)]
    pub settings: Vec<Setting>,
}

/// Lists or trains.
pub fn zoo(args: &ZooArgs) -> Result<(), Box<dyn std::error::Error>> {
    if args.list && args.json {
        let recipes: Vec<serde_json::Value> = RECIPES
            .iter()
            .map(|r| {
                let rl = r.rl.map(|s| {
                    serde_json::json!({
                        "algorithm": format!("{:?}", s.algorithm), "reward": format!("{:?}", s.reward),
                        "collision_penalty": s.collision_penalty, "maps": s.maps,
                        "randomised": !s.domain.is_off(), "end_on_crash": s.end_on_crash,
                        "cost_limit": s.cost_limit,
                    })
                });
                serde_json::json!({
                    "name": r.name, "demos": r.demos, "rl": rl,
                    "architecture": format!("{:?}", r.architecture), "paper": r.paper,
                })
            })
            .collect();
        println!("{}", serde_json::to_string(&recipes)?);
        return Ok(());
    }
    if args.list {
        println!(
            "{:<20} {:<10} {:<34} {:<6} paper success/timeout/crash %",
            "name", "IL demos", "RL", "arch"
        );
        for r in RECIPES {
            let rl = r.rl.map_or("-".to_string(), |s| {
                let domain = if s.domain.is_off() { "" } else { ", randomised" };
                format!(
                    "{:?} {:?} c={} on {}{domain}",
                    s.algorithm,
                    s.reward,
                    s.collision_penalty,
                    s.maps_summary()
                )
            });
            let arch = format!("{:?}", r.architecture);
            println!("{:<20} {:<10} {:<34} {:<6} {}", r.name, r.demos.unwrap_or("-"), rl, arch, r.paper);
        }
        return Ok(());
    }
    let name = args.name.as_deref().ok_or("give a recipe name (see --list)")?;
    let recipe = find(name).ok_or_else(|| format!("unknown recipe {name} (see trainer zoo --list)"))?;
    let out = args.out.as_ref().ok_or("give --out")?;
    let budget = Budget {
        il_steps: args.il_steps,
        iterations: args.iterations,
        steps_per_iteration: args.steps_per_iteration,
        seed: args.seed,
    };
    // Ctrl-C or SIGTERM: RL checkpoints after its current iteration; the same command resumes.
    let stop = crate::stop::on_signals()?;
    if let Progress::Stopped { iteration } = recipe.train(out, budget, &args.settings, &stop)? {
        eprintln!("{name}: stopped at RL iteration {iteration}; the same command resumes");
    }
    Ok(())
}
