//! Zero-copy decoding and validation of a weights file.

use super::legacy::HeaderV2;
use super::{
    ACTIONS, Activation, FORMAT_VERSION, Header, LayerRecord, MAGIC, MAX_LAYERS, Malformation, NumericKind,
    OLDEST_FORMAT_VERSION,
};
use crate::frame::{self, Field, FrameError};
use crate::obs::ObsConfigError;
use crate::quant::{Requant, hidden_tanh_scale};

/// A decoded, validated model whose weight arrays borrow the file's bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct Model<'a> {
    version: u16,
    header: Header<'a>,
    layers: [LayerRecord<'a>; MAX_LAYERS],
}

/// The part of a file that failed to parse.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// The version varint after the magic.
    Version,
    /// The body-length varint.
    BodyLength,
    /// The postcard header.
    Header,
    /// The postcard record of the layer with this index (0 = first hidden layer).
    Layer(usize),
}

/// A field of a [`LayerRecord`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LayerField {
    /// `weights`.
    Weights,
    /// `bias`.
    Bias,
    /// `weight_scales`.
    WeightScales,
    /// `requant`.
    Requant,
}

/// A header whose values are out of range or contradict each other.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum HeaderError {
    /// Fewer than 2 layer sizes (an input and an output).
    TooFewLayers,
    /// A layer of width 0.
    ZeroWidth {
        /// Index into `layer_sizes`.
        index: usize,
    },
    /// The input width is not the observation length (sectors + 2).
    InputWidth {
        /// sectors + 2.
        expected: usize,
        /// `layer_sizes[0]`.
        found: usize,
    },
    /// The output width is not 2 (v, omega).
    OutputWidth {
        /// The last layer size.
        found: usize,
    },
    /// The observation configuration cannot be pooled.
    Observation(ObsConfigError),
    /// An action range with a non-finite bound or lo >= hi.
    ActionRange {
        /// 0 = v, 1 = omega.
        index: usize,
    },
    /// `input_scale` is not 1.0 for f32, or not positive and finite for int8.
    InputScale,
}

/// Why a weights file was rejected. Each defect has its own variant; none panics.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum DecodeError {
    /// The file ends before the framing says it should.
    Truncated {
        /// Bytes the framing requires (at least this many when the file ends inside a varint).
        needed: usize,
        /// Bytes present.
        available: usize,
    },
    /// The first four bytes are not `RIPW`: not a weights file.
    BadMagic {
        /// The bytes found.
        found: [u8; 4],
    },
    /// A format version this decoder does not read.
    UnsupportedVersion {
        /// The version in the file.
        found: u16,
        /// The newest version this decoder reads (it reads every one from
        /// [`super::OLDEST_FORMAT_VERSION`] on).
        supported: u16,
    },
    /// The CRC-32 trailer does not match the content: the file is corrupted.
    ChecksumMismatch {
        /// CRC stored in the file.
        stored: u32,
        /// CRC of the content.
        computed: u32,
    },
    /// A part of the file is not valid postcard for its type (checksum correct, so the
    /// writer was wrong, not the medium).
    Malformed {
        /// Where.
        part: Part,
        /// What is wrong with it.
        error: Malformation,
    },
    /// Bytes follow the last layer inside the body, or follow the CRC.
    TrailingBytes {
        /// How many.
        count: usize,
    },
    /// The header is inconsistent.
    Header(HeaderError),
    /// A layer array has the wrong length for the header's sizes and numeric kind.
    InconsistentSize {
        /// Layer index (0 = first hidden layer).
        layer: usize,
        /// Which array.
        field: LayerField,
        /// Bytes the header implies.
        expected: usize,
        /// Bytes present.
        found: usize,
    },
    /// An int8 layer has an impossible requantisation multiplier or shift, or a non-positive
    /// scale.
    InvalidQuantisation {
        /// Layer index.
        layer: usize,
        /// Output channel (`usize::MAX` for the layer's output scale).
        channel: usize,
    },
}

impl From<HeaderError> for DecodeError {
    fn from(e: HeaderError) -> Self {
        DecodeError::Header(e)
    }
}

impl From<FrameError> for DecodeError {
    /// The weights decoder's own names for the framing's defects.
    fn from(e: FrameError) -> Self {
        match e {
            FrameError::Truncated { needed, available } => DecodeError::Truncated { needed, available },
            FrameError::BadMagic { found, .. } => DecodeError::BadMagic { found },
            FrameError::BadVarint { field } => DecodeError::Malformed {
                part: match field {
                    Field::Version => Part::Version,
                    Field::BodyLength => Part::BodyLength,
                },
                error: Malformation::BadVarint,
            },
            FrameError::TrailingBytes { count } => DecodeError::TrailingBytes { count },
            FrameError::ChecksumMismatch { stored, computed } => {
                DecodeError::ChecksumMismatch { stored, computed }
            }
        }
    }
}

impl<'a> Model<'a> {
    /// Decodes and validates a weights file without copying its arrays.
    pub fn from_bytes(file: &'a [u8]) -> Result<Self, DecodeError> {
        let opened = frame::open(file, MAGIC)?;
        let version = opened.version();
        if !(OLDEST_FORMAT_VERSION..=FORMAT_VERSION).contains(&version) {
            return Err(DecodeError::UnsupportedVersion { found: version, supported: FORMAT_VERSION });
        }
        Self::from_body(opened.body()?, version)
    }

    /// Parses and validates the postcard body (header and layers) of a file of `version`.
    fn from_body(body: &'a [u8], version: u16) -> Result<Self, DecodeError> {
        let malformed = |error| DecodeError::Malformed { part: Part::Header, error: Malformation::of(error) };
        let (header, mut rest) = if version < 3 {
            postcard::take_from_bytes::<HeaderV2<'a>>(body).map(|(h, rest)| (Header::from(h), rest))
        } else {
            postcard::take_from_bytes::<Header<'a>>(body)
        }
        .map_err(malformed)?;
        validate_header(&header)?;
        let mut layers = [LayerRecord::EMPTY; MAX_LAYERS];
        let widths = header.layer_sizes.windows(2);
        for (index, (slot, pair)) in layers.iter_mut().zip(widths).enumerate() {
            let (record, after) = postcard::take_from_bytes::<LayerRecord<'a>>(rest).map_err(|error| {
                DecodeError::Malformed { part: Part::Layer(index), error: Malformation::of(error) }
            })?;
            if let [inputs, outputs] = *pair {
                let shape = LayerShape {
                    index,
                    inputs: usize::from(inputs),
                    outputs: usize::from(outputs),
                    hidden_tanh: index + 2 < header.layer_sizes.len()
                        && header.hidden_activation == Activation::Tanh,
                };
                validate_layer(&record, shape, header.numeric, version)?;
            }
            *slot = record;
            rest = after;
        }
        if !rest.is_empty() {
            return Err(DecodeError::TrailingBytes { count: rest.len() });
        }
        Ok(Model { version, header, layers })
    }

    /// The file's format version ([`super::OLDEST_FORMAT_VERSION`] to [`FORMAT_VERSION`]).
    pub fn version(&self) -> u16 {
        self.version
    }

    /// The header.
    pub fn header(&self) -> &Header<'a> {
        &self.header
    }

    /// The weight layers, first hidden layer first.
    pub fn layers(&self) -> &[LayerRecord<'a>] {
        let count = self.header.layer_sizes.len().saturating_sub(1);
        self.layers.get(..count).unwrap_or(&[])
    }

    /// Width of the widest layer (input included): the [`crate::Workspace`] capacity it needs.
    pub fn max_width(&self) -> usize {
        self.header.layer_sizes.iter().map(|&w| usize::from(w)).max().unwrap_or(0)
    }

    /// Multiply-accumulates per inference: the sum of inputs x outputs over the layers.
    pub fn macs(&self) -> usize {
        self.header
            .layer_sizes
            .windows(2)
            .map(|p| p.iter().fold(1usize, |n, &w| n.saturating_mul(usize::from(w))))
            .fold(0, usize::saturating_add)
    }
}

fn validate_header(header: &Header<'_>) -> Result<(), HeaderError> {
    let sizes = &header.layer_sizes;
    if sizes.len() < 2 {
        return Err(HeaderError::TooFewLayers);
    }
    if let Some(index) = sizes.iter().position(|&w| w == 0) {
        return Err(HeaderError::ZeroWidth { index });
    }
    header.observation.plan().map_err(HeaderError::Observation)?;
    let input = sizes.first().map_or(0, |&w| usize::from(w));
    if input != header.observation.observation_len() {
        return Err(HeaderError::InputWidth { expected: header.observation.observation_len(), found: input });
    }
    let output = sizes.last().map_or(0, |&w| usize::from(w));
    if output != ACTIONS {
        return Err(HeaderError::OutputWidth { found: output });
    }
    for (index, range) in header.actions.iter().enumerate() {
        if !range.is_valid() {
            return Err(HeaderError::ActionRange { index });
        }
    }
    let scale_ok = match header.numeric {
        NumericKind::F32 => header.input_scale == 1.0,
        NumericKind::Int8 => header.input_scale.is_finite() && header.input_scale > 0.0,
    };
    if !scale_ok {
        return Err(HeaderError::InputScale);
    }
    Ok(())
}

fn check_len(layer: usize, field: LayerField, bytes: &[u8], expected: usize) -> Result<(), DecodeError> {
    if bytes.len() == expected {
        Ok(())
    } else {
        Err(DecodeError::InconsistentSize { layer, field, expected, found: bytes.len() })
    }
}

/// Where a layer sits in the network, for [`validate_layer`].
#[derive(Clone, Copy)]
struct LayerShape {
    index: usize,
    inputs: usize,
    outputs: usize,
    /// A hidden layer of a tanh network (its int8 output scale is fixed by the version).
    hidden_tanh: bool,
}

fn validate_layer(
    record: &LayerRecord<'_>,
    shape: LayerShape,
    numeric: NumericKind,
    version: u16,
) -> Result<(), DecodeError> {
    let LayerShape { index: layer, inputs, outputs, hidden_tanh } = shape;
    // Saturating: on a 32-bit controller 65535 x 65535 x 4 would overflow usize.
    let weights = inputs.saturating_mul(outputs);
    let bytes = |per: usize, n: usize| per.saturating_mul(n);
    match numeric {
        NumericKind::F32 => {
            check_len(layer, LayerField::Weights, record.weights, bytes(4, weights))?;
            check_len(layer, LayerField::Bias, record.bias, bytes(4, outputs))?;
            check_len(layer, LayerField::WeightScales, record.weight_scales, 0)?;
            check_len(layer, LayerField::Requant, record.requant, 0)?;
            if record.output_scale != 1.0 {
                return Err(DecodeError::InvalidQuantisation { layer, channel: usize::MAX });
            }
        }
        NumericKind::Int8 => {
            check_len(layer, LayerField::Weights, record.weights, weights)?;
            check_len(layer, LayerField::Bias, record.bias, bytes(4, outputs))?;
            check_len(layer, LayerField::WeightScales, record.weight_scales, bytes(4, outputs))?;
            check_len(layer, LayerField::Requant, record.requant, bytes(Requant::BYTES, outputs))?;
            let scale_ok = if hidden_tanh {
                record.output_scale == hidden_tanh_scale(version)
            } else {
                record.output_scale.is_finite() && record.output_scale > 0.0
            };
            if !scale_ok {
                return Err(DecodeError::InvalidQuantisation { layer, channel: usize::MAX });
            }
            let (scales, _) = record.weight_scales.as_chunks::<4>();
            let (requants, _) = record.requant.as_chunks::<{ Requant::BYTES }>();
            for (channel, (scale, requant)) in scales.iter().zip(requants).enumerate() {
                let scale = f32::from_le_bytes(*scale);
                if !(scale.is_finite() && scale > 0.0) || Requant::from_bytes(requant).is_none() {
                    return Err(DecodeError::InvalidQuantisation { layer, channel });
                }
            }
        }
    }
    Ok(())
}

impl core::fmt::Display for HeaderError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            HeaderError::TooFewLayers => write!(f, "fewer than two layer sizes"),
            HeaderError::ZeroWidth { index } => write!(f, "layer size {index} is 0"),
            HeaderError::InputWidth { expected, found } => {
                write!(f, "input width {found}, but the observation has {expected} values")
            }
            HeaderError::OutputWidth { found } => write!(f, "output width {found}, expected 2 (v, omega)"),
            HeaderError::Observation(e) => write!(f, "observation configuration: {e}"),
            HeaderError::ActionRange { index } => {
                write!(f, "action range {index} is not finite with lo < hi")
            }
            HeaderError::InputScale => write!(f, "input scale out of range for the numeric kind"),
        }
    }
}

impl core::error::Error for HeaderError {}

impl core::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            DecodeError::Truncated { needed, available } => {
                write!(f, "truncated: {available} bytes, the framing needs {needed}")
            }
            DecodeError::BadMagic { found } => {
                write!(f, "not a weights file (magic {found:02X?}, expected \"RIPW\")")
            }
            DecodeError::UnsupportedVersion { found, supported } => {
                write!(
                    f,
                    "format version {found}, this decoder reads versions {OLDEST_FORMAT_VERSION} to {supported}"
                )
            }
            DecodeError::ChecksumMismatch { stored, computed } => {
                write!(f, "corrupted: CRC-32 is {computed:08X}, the file says {stored:08X}")
            }
            DecodeError::Malformed { part, error } => write!(f, "malformed {part:?}: {error}"),
            DecodeError::TrailingBytes { count } => write!(f, "{count} unexpected trailing bytes"),
            DecodeError::Header(e) => write!(f, "invalid header: {e}"),
            DecodeError::InconsistentSize { layer, field, expected, found } => {
                write!(f, "layer {layer} {field:?} has {found} bytes, the header implies {expected}")
            }
            DecodeError::InvalidQuantisation { layer, channel } => {
                write!(f, "layer {layer} channel {channel}: quantisation parameters out of range")
            }
        }
    }
}

impl core::error::Error for DecodeError {}
