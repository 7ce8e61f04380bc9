//! `trainer maps ...`.

use navsim::maps::episodes::read_traces;
use navsim::maps::generate::{Family, generate};
use navsim::maps::{builtin, render, resolve_map, save};
use std::path::PathBuf;

/// `trainer maps` subcommands. `MAP` is a built-in name (see `trainer maps list`) or the path
/// of a ROS map_server YAML file.
#[derive(clap::Subcommand)]
pub enum MapsCommand {
    /// List the built-in maps.
    List,
    /// Draw a map, and optionally episodes on it, as a PNG.
    Render(RenderArgs),
    /// Write procedurally generated maps as map_server files (YAML + PGM).
    Generate(GenerateArgs),
    /// Rewrite the built-in maps' files from the code that draws them (for maintainers).
    #[command(hide = true)]
    BuildBuiltin {
        /// Output folder (the repository's `maps/`).
        #[arg(long, short)]
        out: PathBuf,
    },
}

/// `trainer maps render`.
#[derive(clap::Args)]
pub struct RenderArgs {
    /// The map: a built-in name or a map_server YAML file.
    #[arg(long)]
    map: String,
    /// Output PNG file.
    #[arg(short, long)]
    out: PathBuf,
    /// Episodes to draw: JSON lines of {start: [x, y, theta], target: [x, y], path: [[x, y], ...],
    /// outcome: "success" | "timeout" | "crash", crashes: [[x, y], ...]}, map-frame metres.
    #[arg(long)]
    trajectories: Option<PathBuf>,
    /// Pixels per map cell [default: enough for about 800 pixels on the long side].
    #[arg(long)]
    scale: Option<usize>,
}

/// A family by its name, or an error listing every family.
fn parse_family(name: &str) -> Result<Family, String> {
    Family::named(name).ok_or_else(|| {
        let names: Vec<&str> = Family::ALL.iter().map(|f| f.name()).collect();
        format!("no family `{name}`; the families are {}", names.join(", "))
    })
}

/// `trainer maps generate`.
#[derive(clap::Args)]
pub struct GenerateArgs {
    /// Map family: rooms, clutter, maze, house, shop, warehouse or hall.
    #[arg(long, value_parser = parse_family)]
    family: Family,
    /// Seed of the first map.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Number of maps, with seeds `seed`, `seed + 1`, ...
    #[arg(long, default_value_t = 1)]
    count: u64,
    /// Output folder; maps are written as `<family>-<seed>.yaml` and `.pgm`.
    #[arg(long, short)]
    out: PathBuf,
}

/// Runs a `trainer maps` subcommand.
pub fn run(command: &MapsCommand) -> Result<(), Box<dyn std::error::Error>> {
    match command {
        MapsCommand::List => list(),
        MapsCommand::Render(args) => {
            let map = resolve_map(&args.map)?;
            let traces = args.trajectories.as_deref().map(read_traces).transpose()?.unwrap_or_default();
            let scale = args.scale.unwrap_or_else(|| render::default_scale(&map.grid));
            if scale == 0 {
                return Err("--scale must be at least 1".into());
            }
            let image = render::render(&map.grid, &traces, scale);
            navsim::files::write_atomically(&args.out, &image.to_png()?)
                .map_err(|e| format!("{}: {e}", args.out.display()))?;
            eprintln!(
                "wrote {} ({}x{} px, {} episodes)",
                args.out.display(),
                image.width,
                image.height,
                traces.len()
            );
            Ok(())
        }
        MapsCommand::Generate(args) => {
            std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
            for seed in (0..args.count).map(|k| args.seed + k) {
                let map = generate(args.family, seed);
                let path = save::write_map(&map, &args.out, &map.name)?;
                eprintln!("wrote {}", path.display());
            }
            Ok(())
        }
        MapsCommand::BuildBuiltin { out } => {
            for path in builtin::write_builtins(out)? {
                eprintln!("wrote {}", path.display());
            }
            Ok(())
        }
    }
}

fn list() -> Result<(), Box<dyn std::error::Error>> {
    println!(
        "{:<8} {:>11} {:>9} {:>7} {:>16}  description",
        "name", "size (m)", "cells", "res (m)", "origin (m)"
    );
    for b in builtin::BUILTINS {
        let grid = b.load()?.grid;
        let [x0, y0, x1, y1] = grid.bounds();
        println!(
            "{:<8} {:>11} {:>9} {:>7} {:>16}  {}",
            b.name,
            format!("{} x {}", x1 - x0, y1 - y0),
            format!("{}x{}", grid.width(), grid.height()),
            grid.resolution(),
            format!("[{x0}, {y0}]"),
            b.description
        );
    }
    Ok(())
}
