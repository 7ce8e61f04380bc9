//! The `trainer` subcommands: argument definitions (clap) and what they run.

pub mod eval;
pub mod expert;
pub mod export;
pub mod il;
pub mod import;
pub mod plot;
pub mod reproduction;
pub mod rl;
pub mod sim;
pub mod study;
pub mod sweep;
pub mod zoo;

use crate::maps::resolve_map;
use crate::sim::world::World;

/// The world for a `MAP` argument: a built-in name or a map_server YAML path.
pub fn world(map: &str) -> Result<World, Box<dyn std::error::Error>> {
    let map = resolve_map(map)?;
    Ok(World::new(map.name, map.grid))
}
