//! The frozen configuration layout of checkpoint versions 2 and 3, kept only to read them.
//! Never change it; a new version gets a layout of its own.

use super::v1;
use crate::rl::config::RlConfig;
use navsim::sim::domain::Domain;
use serde::Deserialize;

/// [`RlConfig`] as versions 2 and 3 stored it: version 1's fields, then `domain`. Postcard
/// puts a nested struct's fields in line, so this is the same byte layout.
#[derive(Deserialize)]
pub(super) struct Config {
    version_1: v1::Config,
    domain: Domain,
}

impl From<Config> for RlConfig {
    /// These versions went on after stalls: the run goes on so.
    fn from(c: Config) -> Self {
        RlConfig { domain: c.domain, ..c.version_1.into() }
    }
}
