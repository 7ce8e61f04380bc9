//! The map_server YAML schema: which fields a map file must have, their types and their ranges.
//!
//! Fields (ROS `map_server` documentation, "YAML format"): `image` (path, relative to the YAML
//! file's folder unless absolute), `resolution` (metres per pixel), `origin` (`[x, y, yaw]`, the
//! pose of the image's lower-left pixel), `negate` (0 or 1), `occupied_thresh`, `free_thresh`,
//! and the optional `mode` (`trinary`, the default, `scale` or `raw`). Other keys are ignored,
//! as map_server ignores them. map_server checks none of the ranges; we do, because a map with
//! `free_thresh >= occupied_thresh` or a non-positive resolution is always a mistake.

use super::error::MapError;
use super::occupancy::{Interpretation, Mode};
use super::yaml::{self, Entry, Value};
use std::path::{Path, PathBuf};

/// A parsed and validated map_server YAML file.
#[derive(Clone, Debug, PartialEq)]
pub struct MapMeta {
    /// The image path as written in the file.
    pub image: PathBuf,
    /// Metres per pixel.
    pub resolution: f64,
    /// Map-frame position of the lower-left corner of the image's lower-left pixel.
    pub origin: [f64; 2],
    /// How pixel values become occupancy.
    pub interpretation: Interpretation,
}

impl MapMeta {
    /// Parses and validates the YAML text of `path` (used only to name the file in errors).
    pub fn parse(path: &Path, text: &str) -> Result<MapMeta, MapError> {
        let fields = Fields { path, entries: yaml::parse(path, text)? };
        let image = fields.scalar("image")?;
        if image.1.is_empty() {
            return Err(fields.value_error("image", image.0, "empty path".into()));
        }
        let resolution = fields.number("resolution")?;
        if resolution.1 <= 0.0 {
            return Err(fields.value_error(
                "resolution",
                resolution.0,
                format!("{} is not positive", resolution.1),
            ));
        }
        let origin = fields.origin()?;
        let negate = fields.negate()?;
        let occupied = fields.threshold("occupied_thresh")?;
        let free = fields.threshold("free_thresh")?;
        if free.1 >= occupied.1 {
            let message = format!("{} must be below occupied_thresh {}", free.1, occupied.1);
            return Err(fields.value_error("free_thresh", free.0, message));
        }
        let mode = fields.mode()?;
        Ok(MapMeta {
            image: PathBuf::from(image.1),
            resolution: resolution.1,
            origin,
            interpretation: Interpretation { mode, negate, occupied_thresh: occupied.1, free_thresh: free.1 },
        })
    }

    /// The image file: `image` relative to the YAML file's folder, as map_server resolves it.
    pub fn image_path(&self, yaml_path: &Path) -> PathBuf {
        yaml_path.parent().unwrap_or(Path::new("")).join(&self.image)
    }
}

/// The entries of one file, with typed accessors whose errors name the file, line and field.
struct Fields<'a> {
    path: &'a Path,
    entries: Vec<Entry>,
}

impl Fields<'_> {
    fn entry(&self, field: &'static str) -> Result<&Entry, MapError> {
        self.entries
            .iter()
            .find(|e| e.key == field)
            .ok_or(MapError::MissingField { path: self.path.to_path_buf(), field })
    }

    fn type_error(
        &self,
        field: &'static str,
        line: usize,
        expected: &'static str,
        found: &Value,
    ) -> MapError {
        let found = match found {
            Value::Scalar(s) => s.clone(),
            Value::List(items) => format!("[{}]", items.join(", ")),
        };
        MapError::FieldType { path: self.path.to_path_buf(), line, field, expected, found }
    }

    fn value_error(&self, field: &'static str, line: usize, message: String) -> MapError {
        MapError::FieldValue { path: self.path.to_path_buf(), line, field, message }
    }

    /// A scalar field and its line.
    fn scalar(&self, field: &'static str) -> Result<(usize, &str), MapError> {
        let entry = self.entry(field)?;
        match &entry.value {
            Value::Scalar(s) => Ok((entry.line, s)),
            list => Err(self.type_error(field, entry.line, "a single value", list)),
        }
    }

    /// A finite number. Quoted numbers are accepted, as yaml-cpp (map_server's parser) converts
    /// any scalar.
    fn number(&self, field: &'static str) -> Result<(usize, f64), MapError> {
        let (line, text) = self.scalar(field)?;
        let value = parse_number(text)
            .ok_or_else(|| self.type_error(field, line, "a number", &Value::Scalar(text.into())))?;
        if !value.is_finite() {
            return Err(self.value_error(field, line, format!("{text} is not finite")));
        }
        Ok((line, value))
    }

    fn threshold(&self, field: &'static str) -> Result<(usize, f64), MapError> {
        let (line, value) = self.number(field)?;
        if !(0.0..=1.0).contains(&value) {
            return Err(self.value_error(field, line, format!("{value} is outside [0, 1]")));
        }
        Ok((line, value))
    }

    /// `origin: [x, y, yaw]`. A nonzero yaw is refused: map_server passes it on, but most of ROS
    /// ignores it, and silently dropping it would put every obstacle in the wrong place.
    fn origin(&self) -> Result<[f64; 2], MapError> {
        const FIELD: &str = "origin";
        const EXPECTED: &str = "a list [x, y, yaw] of three numbers";
        let entry = self.entry(FIELD)?;
        let Value::List(items) = &entry.value else {
            return Err(self.type_error(FIELD, entry.line, EXPECTED, &entry.value));
        };
        let numbers: Option<Vec<f64>> = items.iter().map(|s| parse_number(s)).collect();
        let Some(&[x, y, yaw]) = numbers.as_deref() else {
            return Err(self.type_error(FIELD, entry.line, EXPECTED, &entry.value));
        };
        if ![x, y, yaw].iter().all(|v| v.is_finite()) {
            return Err(self.value_error(FIELD, entry.line, "values must be finite".into()));
        }
        if yaw != 0.0 {
            let message = format!("yaw {yaw} rad: rotated maps are not supported (use yaw 0)");
            return Err(self.value_error(FIELD, entry.line, message));
        }
        Ok([x, y])
    }

    /// `negate`: map_server reads it as an integer and treats it as a flag; only 0 and 1 make
    /// sense.
    fn negate(&self) -> Result<bool, MapError> {
        let (line, text) = self.scalar("negate")?;
        match text.parse::<i64>() {
            Ok(0) => Ok(false),
            Ok(1) => Ok(true),
            Ok(other) => Err(self.value_error("negate", line, format!("{other} is neither 0 nor 1"))),
            Err(_) => Err(self.type_error("negate", line, "the integer 0 or 1", &Value::Scalar(text.into()))),
        }
    }

    /// `mode`, optional: trinary when absent (map_server's default). Case-sensitive, as in
    /// map_server.
    fn mode(&self) -> Result<Mode, MapError> {
        if !self.entries.iter().any(|e| e.key == "mode") {
            return Ok(Mode::Trinary);
        }
        let (line, text) = self.scalar("mode")?;
        match text {
            "trinary" => Ok(Mode::Trinary),
            "scale" => Ok(Mode::Scale),
            "raw" => Ok(Mode::Raw),
            other => Err(self.value_error("mode", line, format!("`{other}` is not trinary, scale or raw"))),
        }
    }
}

/// A YAML number: Rust's float syntax without its words (`inf`, `nan`), which YAML spells
/// differently.
fn parse_number(text: &str) -> Option<f64> {
    let numeric = text.bytes().all(|b| b.is_ascii_digit() || matches!(b, b'.' | b'-' | b'+' | b'e' | b'E'));
    if numeric { text.parse().ok() } else { None }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_yaml_numbers() {
        assert_eq!(parse_number("0.05"), Some(0.05));
        assert_eq!(parse_number("-10"), Some(-10.0));
        assert_eq!(parse_number("+1e-2"), Some(0.01));
        assert_eq!(parse_number(".5"), Some(0.5));
        assert_eq!(parse_number("inf"), None);
        assert_eq!(parse_number("NaN"), None);
        assert_eq!(parse_number("0x10"), None);
        assert_eq!(parse_number("1.2.3"), None);
        assert_eq!(parse_number(""), None);
    }
}
