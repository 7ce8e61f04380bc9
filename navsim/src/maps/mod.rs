//! Maps: loading ROS map_server files, the built-in maps, procedural map families, rendering.
//!
//! Everywhere a map is asked for by the user (`MAP` on the command line), it is a built-in
//! name or the path of a map_server YAML file: [`resolve_map`].

mod buildings;
pub mod builtin;
pub mod connectivity;
mod designed;
pub mod draw;
pub mod episodes;
pub mod error;
pub mod generate;
pub mod image;
mod load;
mod meta;
pub mod occupancy;
pub mod posts;
mod procedural;
pub mod render;
pub mod save;
mod seed_world;
mod slam;
pub mod stage_floorplan;
pub mod validation;
mod yaml;

pub use error::MapError;
pub use load::load_map_yaml;

use crate::sim::Grid;
use crate::sim::world::World;
use std::path::Path;

/// A map: its grid and, for maps loaded from files, map_server's occupancy values.
#[derive(Clone, Debug, PartialEq)]
pub struct Map {
    /// The built-in name, the generated family and seed, or the YAML file's stem.
    pub name: String,
    /// The simulator's grid.
    pub grid: Grid,
    /// The `nav_msgs/OccupancyGrid` values map_server would publish, row-major with row 0 at
    /// the bottom like `grid` (0 free, 100 occupied, -1 unknown, scale and raw values as read).
    pub occupancy: Vec<i8>,
}

impl Map {
    /// A map made from a grid: its occupancy values are 0, 100 and -1.
    pub fn from_grid(name: impl Into<String>, grid: Grid) -> Map {
        let occupancy = grid.cells().iter().map(|&c| occupancy::value_of(c)).collect();
        Map { name: name.into(), grid, occupancy }
    }
}

/// A built-in map by name, a generated map by its name `FAMILY-SEED` (`rooms-3`, `maze-12`,
/// `house-9001`: what `maps generate` names it), otherwise the map_server YAML file at that
/// path.
/// The simulator's world for a map named as [`resolve_map`] takes it.
pub fn resolve_world(name_or_path: &str) -> Result<World, MapError> {
    let map = resolve_map(name_or_path)?;
    Ok(World::new(map.name, map.grid))
}

pub fn resolve_map(name_or_path: &str) -> Result<Map, MapError> {
    if let Some(builtin) = builtin::find(name_or_path) {
        return builtin.load();
    }
    if let Some((family, seed)) = name_or_path.rsplit_once('-') {
        let family = generate::Family::named(family);
        if let (Some(family), Ok(seed)) = (family, seed.parse::<u64>()) {
            return Ok(generate::generate(family, seed));
        }
    }
    let path = Path::new(name_or_path);
    // A bare word that is not a file was most likely meant as a built-in name.
    let bare = path.components().count() == 1 && path.extension().is_none();
    if bare && !path.exists() {
        return Err(MapError::UnknownMap {
            name: name_or_path.to_string(),
            builtins: builtin::BUILTINS.iter().map(|b| b.name).collect(),
            families: generate::Family::ALL.map(generate::Family::name).to_vec(),
        });
    }
    load_map_yaml(path)
}

#[cfg(test)]
mod tests {
    #[test]
    fn generated_maps_resolve_by_family_and_seed() {
        let map = super::resolve_map("rooms-3").unwrap();
        assert_eq!(map, super::generate::generate(super::generate::Family::Rooms, 3));
        assert!(super::resolve_map("rooms-x").is_err());
        assert!(super::resolve_map("lounge-3").is_err());
    }
}
