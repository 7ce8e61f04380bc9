//! The quantiser: an f32 layer -> the int8 arrays of a weights file. It lives here, beside the
//! runtime that reads its output, so the two cannot drift apart; it needs no allocation (the
//! caller provides the output arrays) and runs on the host at export time.

use super::Requant;
use super::{HIDDEN_TANH_STEPS, TANH_INPUT_FRAC_BITS};

/// Largest int8 magnitude used: symmetric quantisation keeps -128 unused (TFLite's rule).
const Q_MAX: f32 = 127.0;

/// What a layer's output is quantised to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OutputQuant {
    /// A hidden tanh layer: Q3.12 into the tanh table, int8 out at scale 1/127 (what this
    /// crate's format version gives it, [`super::hidden_tanh_scale`]).
    HiddenTanh,
    /// The output layer: Q3.12 into the tanh table, Q15 out.
    OutputTanh,
    /// A hidden ReLU layer: int8 out at this calibrated scale (the largest activation seen on
    /// calibration data divided by 127).
    Relu {
        /// Real value of one int8 step.
        scale: f32,
    },
}

impl OutputQuant {
    /// Scale of the layer's quantised output.
    pub fn output_scale(self) -> f32 {
        match self {
            OutputQuant::HiddenTanh => 1.0 / HIDDEN_TANH_STEPS as f32,
            OutputQuant::OutputTanh => 1.0 / 32768.0,
            OutputQuant::Relu { scale } => scale,
        }
    }
}

/// The int8 arrays of one layer, to be filled by [`quantize_layer`], laid out as in a
/// [`crate::weights::LayerRecord`].
#[derive(Debug)]
pub struct Int8LayerBuffers<'o> {
    /// outputs x inputs bytes.
    pub weights: &'o mut [u8],
    /// 4 x outputs bytes (i32 LE).
    pub bias: &'o mut [u8],
    /// 4 x outputs bytes (f32 LE).
    pub weight_scales: &'o mut [u8],
    /// 8 x outputs bytes ([`Requant`]).
    pub requant: &'o mut [u8],
}

/// Why a layer could not be quantised.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum QuantError {
    /// The input or output arrays do not have the sizes the layer needs.
    Shape,
    /// A weight or bias is NaN or infinite.
    NonFinite,
    /// A scale is not positive and finite.
    Scale,
    /// The requantisation multiplier of this channel is not representable (>= 2^30).
    Multiplier {
        /// Output channel.
        channel: usize,
    },
    /// A given code of this channel is -128, outside the symmetric range [-127, 127].
    Code {
        /// Output channel.
        channel: usize,
    },
}

/// f32 observation value -> int8 at `scale`: `clamp(round(x / scale), -127, 127)`.
pub fn quantize_input(x: f32, scale: f32) -> i8 {
    libm::roundf(x / scale).clamp(-Q_MAX, Q_MAX) as i8
}

/// The int8 step of a weight row: its largest magnitude / 127 (1 for an all-zero row, so that
/// every stored scale is positive).
pub fn weight_scale(row: &[f32]) -> f32 {
    let largest = row.iter().fold(0.0f32, |m, w| m.max(w.abs()));
    if largest > 0.0 { largest / Q_MAX } else { 1.0 }
}

/// Quantises the layer `y = act(W x + b)` (`weights` row-major, `outputs` x `inputs`) whose
/// input has scale `input_scale`, writing the arrays into `out`.
///
/// Each weight becomes the nearest multiple of its row's [`weight_scale`], unless `codes` gives
/// the multiples (in [-127, 127], laid out as `weights`): a rounding chosen on the host with
/// calibration data, such as GPTQ's, which the scales, bias and requantisation then follow.
pub fn quantize_layer(
    weights: &[f32],
    bias: &[f32],
    inputs: usize,
    input_scale: f32,
    output: OutputQuant,
    codes: Option<&[i8]>,
    out: Int8LayerBuffers<'_>,
) -> Result<(), QuantError> {
    let outputs = bias.len();
    let shapes_ok = inputs > 0
        && weights.len() == inputs * outputs
        && codes.is_none_or(|c| c.len() == weights.len())
        && out.weights.len() == weights.len()
        && out.bias.len() == 4 * outputs
        && out.weight_scales.len() == 4 * outputs
        && out.requant.len() == Requant::BYTES * outputs;
    if !shapes_ok {
        return Err(QuantError::Shape);
    }
    if weights.iter().chain(bias).any(|w| !w.is_finite()) {
        return Err(QuantError::NonFinite);
    }
    let output_scale = output.output_scale();
    if !(input_scale.is_finite() && input_scale > 0.0 && output_scale.is_finite() && output_scale > 0.0) {
        return Err(QuantError::Scale);
    }
    // Requantisation target: Q3.12 for tanh (one unit = 2^-12), the output scale for ReLU.
    let target_step = match output {
        OutputQuant::HiddenTanh | OutputQuant::OutputTanh => 1.0 / f64::from(1u32 << TANH_INPUT_FRAC_BITS),
        OutputQuant::Relu { scale } => f64::from(scale),
    };
    let channels = weights
        .chunks_exact(inputs)
        .zip(bias)
        .zip(out.weights.chunks_exact_mut(inputs))
        .zip(out.bias.as_chunks_mut::<4>().0)
        .zip(out.weight_scales.as_chunks_mut::<4>().0)
        .zip(out.requant.as_chunks_mut::<{ Requant::BYTES }>().0);
    for (channel, (((((row, &b), q_row), q_bias), q_scale), q_requant)) in channels.enumerate() {
        let scale = weight_scale(row);
        match codes.and_then(|c| c.get(channel * inputs..(channel + 1) * inputs)) {
            Some(given) => {
                if given.contains(&i8::MIN) {
                    return Err(QuantError::Code { channel });
                }
                for (q, &c) in q_row.iter_mut().zip(given) {
                    *q = c as u8;
                }
            }
            None => {
                for (q, &w) in q_row.iter_mut().zip(row) {
                    *q = libm::roundf(w / scale).clamp(-Q_MAX, Q_MAX) as i8 as u8;
                }
            }
        }
        let accumulator_step = f64::from(input_scale) * f64::from(scale);
        let b_q = libm::round(f64::from(b) / accumulator_step).clamp(f64::from(i32::MIN), f64::from(i32::MAX))
            as i32;
        *q_bias = b_q.to_le_bytes();
        *q_scale = scale.to_le_bytes();
        let requant =
            Requant::from_real(accumulator_step / target_step).ok_or(QuantError::Multiplier { channel })?;
        *q_requant = requant.to_bytes();
    }
    Ok(())
}

impl core::fmt::Display for QuantError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            QuantError::Shape => write!(f, "the arrays do not have the sizes the layer needs"),
            QuantError::NonFinite => write!(f, "a weight or bias is NaN or infinite"),
            QuantError::Scale => write!(f, "a scale is not positive and finite"),
            QuantError::Multiplier { channel } => {
                write!(f, "the requantisation multiplier of channel {channel} is not representable (>= 2^30)")
            }
            QuantError::Code { channel } => {
                write!(f, "a given weight code of channel {channel} is -128, outside [-127, 127]")
            }
        }
    }
}

impl core::error::Error for QuantError {}
