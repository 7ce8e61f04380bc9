//! `key=value` overrides of [`RlConfig`] fields by name (`trainer zoo --set`, sweeps): the
//! value is read as JSON (numbers, booleans, arrays such as `[0.5,0.75]`), or else as a
//! string, and must have the field's type. The budget's own fields (`iterations`,
//! `steps_per_iteration`, `seed`) are set by their flags, not here, so that a run's budget
//! has one source.

use super::config::RlConfig;
use serde::{Deserialize, Serialize};
use std::fmt;

/// One override.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Setting {
    /// An [`RlConfig`] field name, e.g. `max_kl`.
    pub key: String,
    /// Its value as written, e.g. `0.01`.
    pub value: String,
}

/// Fields the budget flags own.
const BUDGET_FIELDS: [&str; 3] = ["iterations", "steps_per_iteration", "seed"];

/// Why a setting cannot be applied.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum SettingError {
    /// Not of the form `key=value`.
    Syntax(String),
    /// No field of that name.
    UnknownKey {
        /// The key.
        key: String,
        /// The fields there are.
        known: Vec<String>,
    },
    /// A budget field, set by its own flag.
    BudgetField(String),
    /// The value does not have the field's type.
    BadValue {
        /// The key.
        key: String,
        /// The value.
        value: String,
        /// What serde said.
        message: String,
    },
}

impl fmt::Display for SettingError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SettingError::Syntax(text) => write!(f, "setting `{text}` is not KEY=VALUE"),
            SettingError::UnknownKey { key, known } => {
                write!(f, "unknown setting `{key}`; the settings are {}", known.join(", "))
            }
            SettingError::BudgetField(key) => {
                write!(
                    f,
                    "`{key}` is set by its own flag (--iterations, --steps-per-iteration, --seed), not --set"
                )
            }
            SettingError::BadValue { key, value, message } => write!(f, "setting {key}={value}: {message}"),
        }
    }
}

impl std::error::Error for SettingError {}

impl Setting {
    /// Parses `key=value`.
    pub fn parse(text: &str) -> Result<Setting, SettingError> {
        let (key, value) = text.split_once('=').ok_or_else(|| SettingError::Syntax(text.to_string()))?;
        if key.trim().is_empty() || value.trim().is_empty() {
            return Err(SettingError::Syntax(text.to_string()));
        }
        Ok(Setting { key: key.trim().to_string(), value: value.trim().to_string() })
    }
}

impl fmt::Display for Setting {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}={}", self.key, self.value)
    }
}

/// `config` with `settings` applied in order.
pub fn apply(config: &RlConfig, settings: &[Setting]) -> Result<RlConfig, SettingError> {
    let mut fields = config_fields(config);
    let mut changed = config.clone();
    for Setting { key, value } in settings {
        if BUDGET_FIELDS.contains(&key.as_str()) {
            return Err(SettingError::BudgetField(key.clone()));
        }
        let slot = fields
            .get_mut(key)
            .ok_or_else(|| SettingError::UnknownKey { key: key.clone(), known: known_keys(config) })?;
        *slot = serde_json::from_str(value).unwrap_or_else(|_| serde_json::Value::String(value.clone()));
        // Decoded after each setting, so an error names the setting at fault.
        changed = serde_json::from_value(serde_json::Value::Object(fields.clone())).map_err(|e| {
            SettingError::BadValue { key: key.clone(), value: value.clone(), message: e.to_string() }
        })?;
    }
    Ok(changed)
}

/// The fields of `config` by name. RlConfig is a struct of named fields of plain types, so
/// it serialises to a JSON object.
fn config_fields(config: &RlConfig) -> serde_json::Map<String, serde_json::Value> {
    match serde_json::to_value(config) {
        Ok(serde_json::Value::Object(fields)) => fields,
        _ => serde_json::Map::new(),
    }
}

/// The field names a setting may name.
pub fn known_keys(config: &RlConfig) -> Vec<String> {
    config_fields(config).keys().filter(|k| !BUDGET_FIELDS.contains(&k.as_str())).cloned().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(text: &str) -> Setting {
        Setting::parse(text).unwrap()
    }

    #[test]
    fn settings_change_the_named_fields_with_their_types() {
        let base = RlConfig::default();
        let changed = apply(
            &base,
            &[set("max_kl=0.01"), set("initial_std=[0.3, 0.6]"), set("center_advantages=false")],
        )
        .unwrap();
        assert_eq!(changed.max_kl, 0.01);
        assert_eq!(changed.initial_std, [0.3, 0.6]);
        assert!(!changed.center_advantages);
        assert_eq!(
            RlConfig {
                max_kl: base.max_kl,
                initial_std: base.initial_std,
                center_advantages: true,
                ..changed
            },
            base
        );
        // Strings need no quotes.
        assert_eq!(apply(&base, &[set("maps=[\"maze\"]")]).unwrap().maps, vec!["maze".to_string()]);
        assert_eq!(
            apply(&base, &[set("reward=Sparse")]).unwrap().reward,
            super::super::config::Reward::Sparse
        );
    }

    #[test]
    fn bad_settings_are_named() {
        let base = RlConfig::default();
        assert_eq!(Setting::parse("max_kl"), Err(SettingError::Syntax("max_kl".into())));
        assert!(
            matches!(apply(&base, &[set("max_kll=1")]), Err(SettingError::UnknownKey { key, known }) if key == "max_kll" && known.contains(&"max_kl".to_string()))
        );
        assert_eq!(apply(&base, &[set("seed=3")]), Err(SettingError::BudgetField("seed".into())));
        let err = apply(&base, &[set("max_kl=0.01"), set("cg_iterations=many")]).unwrap_err();
        assert!(matches!(err, SettingError::BadValue { ref key, .. } if key == "cg_iterations"), "{err:?}");
    }
}
