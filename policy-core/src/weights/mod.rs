//! The weights file: a postcard-encoded header and layers, framed with a magic number, a
//! format version, a length and a CRC-32. `weights/FORMAT.md` documents every byte.
//!
//! ```text
//! file  = magic "RIPW" (4 bytes) | version (varint u16) | body length (varint u32)
//!         | body | CRC-32 of everything before it (4 bytes, little-endian)
//! body  = Header | LayerRecord x (layer_sizes.len() - 1)        (postcard)
//! ```
//!
//! Decoding ([`Model::from_bytes`]) is zero-copy: the weight arrays stay where they are (flash on
//! the controller) and are read in place, little-endian, by the runtimes. The decoder checks,
//! in this order, length, magic, version, framing, CRC, the postcard structure, then every size
//! and quantisation parameter against the header, so that each defect has its own
//! [`DecodeError`] and a model that decodes can be run without further checks.

mod decode;
mod encode;
mod legacy;
mod malformation;

pub use decode::{DecodeError, HeaderError, LayerField, Model, Part};
pub use encode::{EncodeError, encode, encoded_len};
pub use malformation::Malformation;

pub use crate::action::ActionRange;
use crate::obs::ObsConfig;
use serde::{Deserialize, Serialize};

/// First four bytes of every weights file: "RIPW", Reinforced-Imitation Policy Weights.
pub const MAGIC: [u8; 4] = *b"RIPW";

/// The format version this crate writes. Version 3 adds the observation's
/// `previous_command` (an option after `target_cap`); version 2 stores the int8 outputs of
/// hidden tanh layers at scale 1/127, so that tanh's +/-1 is exactly +/-127.
pub const FORMAT_VERSION: u16 = 3;
// The int8 export writes hidden tanh outputs at the current version's steps.
const _: () = assert!(crate::quant::hidden_tanh_steps(FORMAT_VERSION) == crate::quant::HIDDEN_TANH_STEPS);

/// The oldest format version this crate reads. Version 1 differs from 2 in one thing: hidden
/// tanh layers of int8 files give their output at scale 1/128 (TFLite's tanh output scale),
/// where +1 saturates at 127/128; such files still run as they were quantised.
pub const OLDEST_FORMAT_VERSION: u16 = 1;

/// Most weight layers a model may have (the paper's network has 4: three hidden and the output).
pub const MAX_LAYERS: usize = 8;

/// Number of actions: (v, omega).
pub const ACTIONS: usize = 2;

pub use crate::quant::TANH_INPUT_FRAC_BITS;

/// How the network's numbers are stored and computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum NumericKind {
    /// IEEE-754 binary32 weights and biases, computed in f32.
    F32,
    /// Symmetric per-output-channel int8 weights, int32 biases and accumulators.
    Int8,
}

/// Activation of the hidden layers. The output layer is always tanh, de-normalised to the
/// action ranges.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Activation {
    /// Hyperbolic tangent (the paper's network).
    Tanh,
    /// max(0, x) (the V2R-style variant's 3x512 ReLU trunk).
    Relu,
}

/// Where a model came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Provenance<'a> {
    /// Model name, e.g. "c1000+CPO".
    pub model: &'a str,
    /// Recipe that produced it (the trainer's zoo name and options).
    pub recipe: &'a str,
    /// Training iterations (0 for an untrained network).
    pub iterations: u32,
    /// Seed of the run.
    pub seed: u64,
    /// Git commit of the code that trained it ("unknown" outside a checkout).
    pub git_commit: &'a str,
}

/// Everything about a model except its weights.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header<'a> {
    /// f32 or int8.
    pub numeric: NumericKind,
    /// Width of every layer, input first: `[38, 1000, 300, 100, 2]` for the paper's network.
    pub layer_sizes: heapless::Vec<u16, { MAX_LAYERS + 1 }>,
    /// Activation of every hidden layer.
    pub hidden_activation: Activation,
    /// How scans and targets become the input.
    pub observation: ObsConfig,
    /// Ranges of v (m/s) and omega (rad/s), in that order.
    pub actions: [ActionRange; ACTIONS],
    /// int8: real value of one step of the quantised observation (1/127, so +/-1 is exact).
    /// f32: 1.0.
    pub input_scale: f32,
    /// Where the model came from.
    #[serde(borrow)]
    pub provenance: Provenance<'a>,
}

/// One dense layer `y = act(W x + b)`, `W` stored row-major (`outputs` rows of `inputs`).
///
/// | field | f32 | int8 |
/// | --- | --- | --- |
/// | `weights` | outputs x inputs f32 LE | outputs x inputs i8 |
/// | `bias` | outputs f32 LE | outputs i32 LE, scale input_scale x weight_scale |
/// | `weight_scales` | empty | outputs f32 LE |
/// | `requant` | empty | outputs x (i32 multiplier LE, i32 shift LE) |
/// | `output_scale` | 1.0 | scale of the layer's quantised output |
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LayerRecord<'a> {
    /// Weight matrix, row-major.
    #[serde(borrow)]
    pub weights: &'a [u8],
    /// Biases.
    #[serde(borrow)]
    pub bias: &'a [u8],
    /// int8: per-output-channel weight scales.
    #[serde(borrow)]
    pub weight_scales: &'a [u8],
    /// int8: per-output-channel fixed-point requantisation (see [`crate::quant`]).
    #[serde(borrow)]
    pub requant: &'a [u8],
    /// int8: scale of the quantised output (hidden tanh 1/127, 1/128 in format version 1;
    /// 1/32768 for the output layer; calibrated for ReLU). f32: 1.0.
    pub output_scale: f32,
}

impl LayerRecord<'_> {
    /// A layer with no data, used to fill unused slots of [`Model`].
    pub const EMPTY: LayerRecord<'static> =
        LayerRecord { weights: &[], bias: &[], weight_scales: &[], requant: &[], output_scale: 1.0 };
}
