//! The built-in maps, shipped as map_server files in the repository's `maps/` folder and
//! embedded in the binary, so that `trainer` finds them from any directory.
//!
//! Each map is drawn by a function of this crate; `trainer maps build-builtin --out maps/`
//! rewrites the files from those functions, and a test checks that the shipped files are
//! byte-identical to what the functions draw, so the two can never drift apart.

use super::error::MapError;
use super::load::load_from_text;
use super::save::{MapFiles, write_map};
use super::{Map, designed, seed_world};
use crate::sim::Grid;
use std::path::{Path, PathBuf};

/// A built-in map.
pub struct Builtin {
    /// Its name, as given for `MAP`.
    pub name: &'static str,
    /// One line on what it is.
    pub description: &'static str,
    draw: fn() -> Grid,
    yaml: &'static str,
    pgm: &'static [u8],
}

macro_rules! builtin {
    ($name:literal, $draw:path, $description:literal) => {
        Builtin {
            name: $name,
            description: $description,
            draw: $draw,
            yaml: include_str!(concat!("../../../maps/", $name, ".yaml")),
            pgm: include_bytes!(concat!("../../../maps/", $name, ".pgm")),
        }
    };
}

/// Every built-in map.
pub const BUILTINS: &[Builtin] = &[
    builtin!("tm1", seed_world::tm1, "seed training map 1 (top-left room), as Stage places the seed bitmap"),
    builtin!(
        "tm2",
        seed_world::tm2,
        "seed training map 2 (top-right room), walls and pillars, as Stage places it"
    ),
    builtin!(
        "tm3",
        seed_world::tm3,
        "seed training map 3 (bottom-right room), the hardest, as Stage places it"
    ),
    builtin!(
        "tm123",
        seed_world::tm123,
        "the whole 20 m seed world as Stage places it: maps 1-3 and an empty room"
    ),
    builtin!(
        "tm1-npy",
        seed_world::tm1_npy,
        "tm1 redrawn from the seed's npy (0.1 m walls): the shipped default's"
    ),
    builtin!(
        "tm2-npy",
        seed_world::tm2_npy,
        "tm2 redrawn from the seed's npy (0.1 m walls): the shipped default's"
    ),
    builtin!(
        "tm3-npy",
        seed_world::tm3_npy,
        "tm3 redrawn from the seed's npy (0.1 m walls): the shipped default's"
    ),
    builtin!("tm123-npy", seed_world::tm123_npy, "tm123 redrawn from the seed's npy: the shipped default's"),
    builtin!("simple", designed::simple, "IL demonstrations: a room with isolated boxes, discs, short walls"),
    builtin!(
        "complex",
        designed::complex,
        "IL demonstrations: an office of rooms, doors, a corridor, furniture"
    ),
    builtin!("maze", designed::maze, "test map: a field of discs, squares, a thick bar and diagonal bars"),
    builtin!("clutter", designed::clutter, "test map: thin walls and noisy blob clutter"),
];

/// The built-in map called `name`.
pub fn find(name: &str) -> Option<&'static Builtin> {
    BUILTINS.iter().find(|b| b.name == name)
}

impl Builtin {
    /// The map, read from its embedded files.
    pub fn load(&self) -> Result<Map, MapError> {
        let yaml_path = PathBuf::from(format!("maps/{}.yaml", self.name));
        let image_name = format!("{}.pgm", self.name);
        load_from_text(self.name, &yaml_path, self.yaml, |path| {
            if path.file_name().is_some_and(|f| *f == *image_name) {
                Ok(self.pgm.to_vec())
            } else {
                Err(MapError::Io { path: path.to_path_buf(), source: std::io::ErrorKind::NotFound.into() })
            }
        })
    }

    /// The map as its function draws it.
    pub fn draw(&self) -> Map {
        Map::from_grid(self.name, (self.draw)())
    }

    /// The embedded files.
    pub fn shipped_files(&self) -> MapFiles {
        MapFiles { yaml: self.yaml.to_string(), pgm: self.pgm.to_vec() }
    }
}

/// Draws every built-in map and writes its files into `dir`; returns the YAML paths.
pub fn write_builtins(dir: &Path) -> Result<Vec<PathBuf>, MapError> {
    BUILTINS.iter().map(|b| write_map(&b.draw(), dir, b.name)).collect()
}
