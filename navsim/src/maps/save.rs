//! Writing a map as map_server files, in the form ROS's `map_saver` writes them: a binary PGM
//! with 0 = occupied, 254 = free, 205 = unknown, and a YAML file with thresholds 0.65 / 0.196,
//! which read those three grey levels back as the same cells.

use super::Map;
use super::error::MapError;
use super::image::encode_pgm;
use crate::sim::Cell;
use std::path::{Path, PathBuf};

/// The two files of a map.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MapFiles {
    /// The YAML text; its `image` is `<stem>.pgm`, in the same folder.
    pub yaml: String,
    /// The PGM bytes.
    pub pgm: Vec<u8>,
}

/// The files of `map`'s grid (graded occupancy values of a scale-mode map are written as
/// unknown, as the grid holds them).
pub fn map_files(map: &Map, stem: &str) -> MapFiles {
    let grid = &map.grid;
    let (width, height) = (grid.width(), grid.height());
    // Image rows run top first, grid rows bottom first.
    let grey: Vec<u8> = grid
        .cells()
        .chunks_exact(width)
        .rev()
        .flatten()
        .map(|cell| match cell {
            Cell::Free => 254,
            Cell::Occupied => 0,
            Cell::Unknown => 205,
        })
        .collect();
    let [x, y] = grid.origin();
    let yaml = format!(
        "# {name}: written by `trainer maps`, ROS map_server format\nimage: {stem}.pgm\n\
         resolution: {resolution:?}\norigin: [{x:?}, {y:?}, 0.0]\nnegate: 0\n\
         occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n",
        name = map.name,
        resolution = grid.resolution(),
    );
    MapFiles { yaml, pgm: encode_pgm(width, height, &grey, &format!("{}, {width}x{height}", map.name)) }
}

/// Writes `<dir>/<stem>.yaml` and `<dir>/<stem>.pgm`; returns the YAML file's path.
pub fn write_map(map: &Map, dir: &Path, stem: &str) -> Result<PathBuf, MapError> {
    let files = map_files(map, stem);
    let write = |path: PathBuf, bytes: &[u8]| match crate::files::write_atomically(&path, bytes) {
        Ok(()) => Ok(path),
        Err(source) => Err(MapError::Io { path, source }),
    };
    write(dir.join(format!("{stem}.pgm")), &files.pgm)?;
    write(dir.join(format!("{stem}.yaml")), files.yaml.as_bytes())
}
