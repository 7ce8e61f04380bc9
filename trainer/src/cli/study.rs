//! `trainer study`.

use super::eval::{DriverArgs, map_pairs};
use crate::study::{Failure, study};
use navsim::maps::episodes::to_json_lines;
use navsim::maps::render::{default_scale, render};
use navsim::maps::resolve_world;
use navsim::pairs::EVALUATION_PAIRS;
use navsim::sim::env::EpisodeConfig;
use std::path::PathBuf;

/// `trainer study`.
#[derive(clap::Args)]
pub struct StudyArgs {
    /// The policy (and its layers) or planner, as for `trainer eval`.
    #[command(flatten)]
    pub driver: DriverArgs,
    /// Maps, as for `trainer eval` (`validation` for the 20 building validation maps).
    #[arg(long, value_delimiter = ',', default_value = "maze,clutter,validation")]
    pub maps: Vec<String>,
    /// Episodes per map: the first N of its fixed pairs.
    #[arg(long, default_value_t = EVALUATION_PAIRS)]
    pub episodes: usize,
    /// Output folder: study.json, study.md, and for each class met CLASS.png (its first
    /// example drawn on its map) and CLASS.jsonl (that episode).
    #[arg(long, short)]
    pub out: PathBuf,
    /// Print study.json instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Runs the study and writes its files.
pub fn run(args: &StudyArgs) -> Result<(), Box<dyn std::error::Error>> {
    let mut maps = Vec::new();
    for name in navsim::maps::validation::expand(&args.maps) {
        let world = resolve_world(&name)?;
        let mut pairs = map_pairs(&name, &world, None).map_err(|e| format!("{name}: {e}"))?;
        pairs.truncate(args.episodes);
        maps.push((name, world, pairs));
    }
    let config = EpisodeConfig::evaluation();
    let result = args.driver.with_driver(&config.laser, |driver| study(driver, maps, config))?;
    std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let write = |name: &str, bytes: &[u8]| {
        let path = args.out.join(name);
        navsim::files::write_atomically(&path, bytes).map_err(|e| format!("{}: {e}", path.display()))
    };
    let json = serde_json::to_string_pretty(&result)?;
    write("study.json", json.as_bytes())?;
    let mut md = format!("# Failures of `{}`\n\n", args.driver.name());
    md += &result.table();
    md += "\nClasses: docs in `trainer/src/study.rs`. One example each:\n\n";
    for failure in Failure::ALL {
        let Some(example) = result.examples.get(&failure) else { continue };
        let grid = resolve_world(&example.map)?.grid().clone();
        let image = render(&grid, std::slice::from_ref(&example.trace), default_scale(&grid));
        write(&format!("{}.png", failure.name()), &image.to_png()?)?;
        write(
            &format!("{}.jsonl", failure.name()),
            to_json_lines(std::slice::from_ref(&example.trace)).as_bytes(),
        )?;
        md += &format!("- {} on `{}`: ![{0}]({0}.png)\n", failure.name(), example.map);
    }
    write("study.md", md.as_bytes())?;
    if args.json {
        println!("{json}");
    } else {
        println!("{}", result.table());
    }
    eprintln!("wrote {}", args.out.display());
    Ok(())
}
