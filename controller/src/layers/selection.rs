//! Layers chosen by name, as every tool's `--layers` takes them: `all` (the firmware's default,
//! [`LayerConfig::KOBUKI`]), `none` (the policy alone), or a comma-separated list of
//! [`NAMES`].

use super::LayerConfig;
use core::fmt;
use core::str::FromStr;

/// The layers' names, in the order the controller runs them.
pub const NAMES: [&str; 4] = ["detour", "escape", "field", "rear-limit"];

/// The tools' help text of `--layers`.
pub const HELP: &str = "The controller's layers, with the Kobuki's parameters: all (as the firmware runs them), \
    none (the policy alone), or a comma-separated list of detour, escape, field, rear-limit";

/// Which of the Kobuki's layers run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LayerSelection {
    /// The detour (`detour`).
    pub detour: bool,
    /// The deadlock escape (`escape`).
    pub escape: bool,
    /// The laser safety field (`field`).
    pub field: bool,
    /// The rear limit (`rear-limit`).
    pub rear_limit: bool,
}

impl LayerSelection {
    /// Every layer, as the firmware runs them.
    pub const ALL: LayerSelection =
        LayerSelection { detour: true, escape: true, field: true, rear_limit: true };
    /// No layer: the policy alone.
    pub const NONE: LayerSelection =
        LayerSelection { detour: false, escape: false, field: false, rear_limit: false };

    /// The chosen layers with the Kobuki's parameters ([`LayerConfig::KOBUKI`]).
    pub fn config(self) -> LayerConfig {
        let kobuki = LayerConfig::KOBUKI;
        LayerConfig {
            detour: kobuki.detour.filter(|_| self.detour),
            escape: kobuki.escape.filter(|_| self.escape),
            safety_field: kobuki.safety_field.filter(|_| self.field),
            rear_limit: kobuki.rear_limit && self.rear_limit,
        }
    }

    /// Whether the layer `name` (one of [`NAMES`]) is chosen.
    fn get(self, name: &str) -> bool {
        match name {
            "detour" => self.detour,
            "escape" => self.escape,
            "field" => self.field,
            _ => self.rear_limit,
        }
    }
}

impl Default for LayerSelection {
    /// Every layer: the deployed configuration.
    fn default() -> Self {
        LayerSelection::ALL
    }
}

/// A `--layers` value that names no selection.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum LayerSelectionError {
    /// A name that is none of `all`, `none` and [`NAMES`] (or an empty item).
    UnknownName,
    /// A layer named twice.
    Repeated,
    /// `all` or `none` with other names.
    NotAlone,
}

impl fmt::Display for LayerSelectionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            LayerSelectionError::UnknownName => "unknown layer name",
            LayerSelectionError::Repeated => "a layer is named twice",
            LayerSelectionError::NotAlone => "`all` and `none` stand alone",
        })?;
        f.write_str("; give all, none, or a comma-separated list of detour, escape, field, rear-limit")
    }
}

impl core::error::Error for LayerSelectionError {}

impl FromStr for LayerSelection {
    type Err = LayerSelectionError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let text = text.trim();
        match text {
            "all" => return Ok(LayerSelection::ALL),
            "none" => return Ok(LayerSelection::NONE),
            _ => {}
        }
        let mut chosen = LayerSelection::NONE;
        for name in text.split(',').map(str::trim) {
            let flag = match name {
                "detour" => &mut chosen.detour,
                "escape" => &mut chosen.escape,
                "field" => &mut chosen.field,
                "rear-limit" => &mut chosen.rear_limit,
                "all" | "none" => return Err(LayerSelectionError::NotAlone),
                _ => return Err(LayerSelectionError::UnknownName),
            };
            if core::mem::replace(flag, true) {
                return Err(LayerSelectionError::Repeated);
            }
        }
        Ok(chosen)
    }
}

impl fmt::Display for LayerSelection {
    /// The canonical form: `all`, `none`, or the chosen names in [`NAMES`]' order.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            LayerSelection::ALL => f.write_str("all"),
            LayerSelection::NONE => f.write_str("none"),
            chosen => {
                let mut names = NAMES.iter().filter(|name| chosen.get(name));
                if let Some(first) = names.next() {
                    f.write_str(first)?;
                }
                names.try_for_each(|name| write!(f, ",{name}"))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    extern crate std;
    use std::string::ToString;

    #[test]
    fn names_parse_to_the_layers_they_name() {
        let parse = |s: &str| s.parse::<LayerSelection>();
        assert_eq!(parse("all"), Ok(LayerSelection::ALL));
        assert_eq!(parse("none"), Ok(LayerSelection::NONE));
        let field_escape = LayerSelection { escape: true, field: true, ..LayerSelection::NONE };
        assert_eq!(parse("field,escape"), Ok(field_escape));
        assert_eq!(parse(" escape , field "), Ok(field_escape));
        assert_eq!(parse("rear-limit"), Ok(LayerSelection { rear_limit: true, ..LayerSelection::NONE }));
        assert_eq!(parse("detour,escape,field,rear-limit"), Ok(LayerSelection::ALL));
    }

    #[test]
    fn bad_values_are_refused_with_their_reason() {
        let parse = |s: &str| s.parse::<LayerSelection>();
        assert_eq!(parse("safety"), Err(LayerSelectionError::UnknownName));
        assert_eq!(parse(""), Err(LayerSelectionError::UnknownName));
        assert_eq!(parse("field,"), Err(LayerSelectionError::UnknownName));
        assert_eq!(parse("field,field"), Err(LayerSelectionError::Repeated));
        assert_eq!(parse("all,field"), Err(LayerSelectionError::NotAlone));
        assert_eq!(parse("field,none"), Err(LayerSelectionError::NotAlone));
    }

    #[test]
    fn the_canonical_form_reads_back() {
        let mut every = std::vec::Vec::new();
        for bits in 0..16u8 {
            let chosen = LayerSelection {
                detour: bits & 1 != 0,
                escape: bits & 2 != 0,
                field: bits & 4 != 0,
                rear_limit: bits & 8 != 0,
            };
            let text = chosen.to_string();
            assert_eq!(text.parse::<LayerSelection>(), Ok(chosen), "{text}");
            every.push(text);
        }
        assert_eq!(every[0], "none");
        assert_eq!(every[5], "detour,field");
        assert_eq!(every[15], "all");
    }

    #[test]
    fn the_config_keeps_the_kobuki_parameters_of_the_chosen_layers() {
        let kobuki = LayerConfig::KOBUKI;
        assert_eq!(LayerSelection::ALL.config(), kobuki);
        assert_eq!(LayerSelection::NONE.config(), LayerConfig::OFF);
        let field = LayerSelection { field: true, ..LayerSelection::NONE }.config();
        assert_eq!(field, LayerConfig { safety_field: kobuki.safety_field, ..LayerConfig::OFF });
    }
}
