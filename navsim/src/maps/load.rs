//! Loading a map_server map: the YAML file, then the image it names.

use super::Map;
use super::error::MapError;
use super::image;
use super::meta::MapMeta;
use super::occupancy::{self, occupancy};
use crate::sim::Grid;
use std::path::Path;

/// Loads a map_server YAML file and its image. The map is named after the YAML file's stem.
pub fn load_map_yaml(path: &Path) -> Result<Map, MapError> {
    let io = |path: &Path, source| MapError::Io { path: path.to_path_buf(), source };
    let text = std::fs::read_to_string(path).map_err(|e| io(path, e))?;
    let name = path.file_stem().map_or_else(|| "map".into(), |s| s.to_string_lossy().into_owned());
    load_from_text(&name, path, &text, |image| std::fs::read(image).map_err(|e| io(image, e)))
}

/// Builds a map from YAML text; `read_image` fetches the image file's bytes given its path
/// (relative to the folder of `yaml_path`), so that embedded maps share this code.
pub(crate) fn load_from_text(
    name: &str,
    yaml_path: &Path,
    text: &str,
    read_image: impl FnOnce(&Path) -> Result<Vec<u8>, MapError>,
) -> Result<Map, MapError> {
    let meta = MapMeta::parse(yaml_path, text)?;
    let image_path = meta.image_path(yaml_path);
    let raster = image::decode_file(&image_path, &read_image(&image_path)?)?;
    let values = occupancy(&raster, &meta.interpretation);
    let cells = values.iter().map(|&v| occupancy::cell(v)).collect();
    let grid = Grid::new(raster.width, raster.height, meta.resolution, meta.origin, cells);
    Ok(Map { name: name.to_string(), grid, occupancy: values })
}
