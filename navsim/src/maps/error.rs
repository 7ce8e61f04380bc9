//! Why a map could not be loaded or written. Every variant names the file at fault and, where
//! there is one, the YAML line and field, so a user can fix the file without reading our code.

use std::fmt;
use std::path::PathBuf;

/// A map file that could not be read, parsed or written.
#[derive(Debug)]
pub enum MapError {
    /// The file could not be read or written.
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// A line of the YAML file is not in the flat `key: value` form map_server files use.
    Syntax {
        /// The YAML file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong with the line.
        message: String,
    },
    /// A field map_server requires is absent.
    MissingField {
        /// The YAML file.
        path: PathBuf,
        /// The field's key.
        field: &'static str,
    },
    /// A field's value has the wrong type (e.g. a word where a number belongs).
    FieldType {
        /// The YAML file.
        path: PathBuf,
        /// 1-based line number of the field.
        line: usize,
        /// The field's key.
        field: &'static str,
        /// What the field must hold.
        expected: &'static str,
        /// The value as written.
        found: String,
    },
    /// A field's value has the right type but is out of range or unsupported.
    FieldValue {
        /// The YAML file.
        path: PathBuf,
        /// 1-based line number of the field.
        line: usize,
        /// The field's key.
        field: &'static str,
        /// Why the value is refused.
        message: String,
    },
    /// The image is truncated or malformed.
    Image {
        /// The image file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// The image is well-formed but in a format or colour type we do not read.
    UnsupportedImage {
        /// The image file.
        path: PathBuf,
        /// Which format, and what to use instead.
        message: String,
    },
    /// A name that is neither a built-in map nor an existing file.
    UnknownMap {
        /// The name as given.
        name: String,
        /// The built-in maps' names.
        builtins: Vec<&'static str>,
        /// The generated families' names.
        families: Vec<&'static str>,
    },
}

impl fmt::Display for MapError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MapError::Io { path, source } => write!(f, "{}: {source}", path.display()),
            MapError::Syntax { path, line, message } => write!(f, "{}:{line}: {message}", path.display()),
            MapError::MissingField { path, field } => {
                write!(f, "{}: missing field `{field}`", path.display())
            }
            MapError::FieldType { path, line, field, expected, found } => {
                write!(f, "{}:{line}: field `{field}`: expected {expected}, found `{found}`", path.display())
            }
            MapError::FieldValue { path, line, field, message } => {
                write!(f, "{}:{line}: field `{field}`: {message}", path.display())
            }
            MapError::Image { path, message } => write!(f, "{}: bad image: {message}", path.display()),
            MapError::UnsupportedImage { path, message } => {
                write!(f, "{}: unsupported image: {message}", path.display())
            }
            MapError::UnknownMap { name, builtins, families } => write!(
                f,
                "`{name}` is neither a built-in map ({}), a generated map ({}) nor a YAML file",
                builtins.join(", "),
                families.iter().map(|f| format!("{f}-SEED")).collect::<Vec<_>>().join(", ")
            ),
        }
    }
}

impl std::error::Error for MapError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            MapError::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}
