//! The frozen header layout of format versions 1 and 2, kept only to read their files:
//! postcard encodes fields in order without names, so the old layout must be spelt out.
//! Never change it; a new version gets a layout of its own.

use super::{ActionRange, Activation, Header, MAX_LAYERS, NumericKind, Provenance};
use crate::obs::ObsConfigV2;
use serde::Deserialize;

/// [`Header`] as versions 1 and 2 stored it.
#[derive(Deserialize)]
pub(super) struct HeaderV2<'a> {
    numeric: NumericKind,
    layer_sizes: heapless::Vec<u16, { MAX_LAYERS + 1 }>,
    hidden_activation: Activation,
    observation: ObsConfigV2,
    actions: [ActionRange; 2],
    input_scale: f32,
    #[serde(borrow)]
    provenance: Provenance<'a>,
}

impl<'a> From<HeaderV2<'a>> for Header<'a> {
    fn from(old: HeaderV2<'a>) -> Self {
        Header {
            numeric: old.numeric,
            layer_sizes: old.layer_sizes,
            hidden_activation: old.hidden_activation,
            observation: old.observation.into(),
            actions: old.actions,
            input_scale: old.input_scale,
            provenance: old.provenance,
        }
    }
}
