//! Export of host parameters to a `policy-core` weights file, f32 or int8 (int8 weights
//! rounded by [`gptq`] when calibration observations are given).

mod gptq;

use crate::params::{Dense, MlpParams};
use heapless::Vec as FixedVec;
use policy_core::obs::ObsConfig;
use policy_core::quant::{Int8LayerBuffers, OutputQuant, quantize_layer, weight_scale};
use policy_core::weights::{
    ActionRange, Activation, EncodeError, Header, LayerRecord, MAX_LAYERS, NumericKind, Provenance, encode,
    encoded_len,
};
use std::fmt;

/// Scale of the quantised observation: values lie in [-1, 1], and 1/127 represents +/-1 exactly.
pub const OBSERVATION_SCALE: f32 = 1.0 / 127.0;

/// The RL policy's action ranges: v in [0, 1] m/s, omega in [-1, 1] rad/s (seed `options.py`
/// l.36-41, `trans_vel_low/high`, `rot_vel_low/high`). The simulator and the base clamp to
/// |v| <= 0.7 m/s.
pub const SEED_RL_ACTIONS: [ActionRange; 2] =
    [ActionRange { lo: 0.0, hi: 1.0 }, ActionRange { lo: -1.0, hi: 1.0 }];

/// An int8 weights file where an f32 one is needed: its int8 weights are not the network's
/// parameters (quantisation lost the rest), so they are not read as if they were.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NotF32;

impl std::fmt::Display for NotF32 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "an int8 weights file: give the f32 export of the network")
    }
}

impl std::error::Error for NotF32 {}

/// The parameters of an f32 weights file (the inverse of an f32 [`export`]).
pub fn import_f32(model: &policy_core::weights::Model<'_>) -> Result<MlpParams, NotF32> {
    if model.header().numeric != NumericKind::F32 {
        return Err(NotF32);
    }
    let le_f32 = |bytes: &[u8]| -> Vec<f32> {
        bytes.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
    };
    let layers = model
        .header()
        .layer_sizes
        .windows(2)
        .zip(model.layers())
        .map(|(w, l)| Dense { inputs: usize::from(w[0]), weights: le_f32(l.weights), bias: le_f32(l.bias) })
        .collect();
    Ok(MlpParams { layers })
}

/// Everything about an export except the parameters.
#[derive(Clone, Debug)]
pub struct ExportSpec<'a> {
    /// f32 or int8.
    pub numeric: NumericKind,
    /// Hidden activation.
    pub hidden_activation: Activation,
    /// Observation pipeline configuration.
    pub observation: ObsConfig,
    /// Action ranges (v, omega).
    pub actions: [ActionRange; 2],
    /// Where the model came from.
    pub provenance: Provenance<'a>,
    /// Observations recorded in the simulator, from which the int8 export takes the activation
    /// scales of ReLU layers (tanh layers need none: their range is [-1, 1]) and the inputs
    /// on which [`gptq`] rounds every layer's weights (none: nearest rounding).
    pub calibration: &'a [Vec<f32>],
}

/// Why an export failed.
#[derive(Debug)]
pub enum ExportError {
    /// More layers than a weights file holds, or a width over 65535.
    Shape(String),
    /// int8 quantisation failed.
    Quantise { layer: usize, error: policy_core::quant::QuantError },
    /// ReLU layers need calibrated output scales for int8: no calibration observations, or
    /// none activates the layer.
    NeedsCalibration { layer: usize },
    /// The encoder rejected the model.
    Encode(EncodeError),
}

impl fmt::Display for ExportError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ExportError::Shape(why) => write!(f, "cannot export this network: {why}"),
            ExportError::Quantise { layer, error } => {
                write!(f, "layer {layer} cannot be quantised: {error:?}")
            }
            ExportError::NeedsCalibration { layer } => {
                write!(f, "int8 export of ReLU layer {layer} needs calibration observations that activate it")
            }
            ExportError::Encode(e) => write!(f, "the weights file would be invalid: {e}"),
        }
    }
}

impl std::error::Error for ExportError {}

/// The byte arrays of one layer, owned until they are encoded.
#[derive(Default)]
struct LayerBytes {
    weights: Vec<u8>,
    bias: Vec<u8>,
    weight_scales: Vec<u8>,
    requant: Vec<u8>,
    output_scale: f32,
}

fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// Fraction of calibration activations that the int8 range of a ReLU layer must cover; the
/// rest saturate at 127. Clipping the rare largest activations buys resolution for the rest
/// (the usual percentile calibration of post-training quantisation).
pub const RELU_CALIBRATION_PERCENTILE: f64 = 0.9999;

/// Scale of every hidden ReLU layer: the `RELU_CALIBRATION_PERCENTILE` quantile of its
/// positive activations over the calibration observations, / 127.
fn relu_scales(params: &MlpParams, calibration: &[Vec<f32>]) -> Vec<f32> {
    let hidden = params.layers.len().saturating_sub(1);
    let mut seen: Vec<Vec<f64>> = vec![Vec::new(); hidden];
    for observation in calibration {
        for (values, layer) in seen.iter_mut().zip(params.forward_f64(observation, true)) {
            values.extend(layer.into_iter().filter(|&a| a > 0.0));
        }
    }
    seen.into_iter()
        .map(|mut values| {
            values.sort_by(f64::total_cmp);
            let rank = ((values.len() as f64 - 1.0) * RELU_CALIBRATION_PERCENTILE).round() as usize;
            (values.get(rank).copied().unwrap_or(0.0) / 127.0) as f32
        })
        .collect()
}

/// `value` as the int8 path stores it at `scale`: the nearest step in [lo, 127] steps.
fn on_grid(value: f64, scale: f32, lo: f64) -> f64 {
    let scale = f64::from(scale);
    (value / scale).round().clamp(lo, 127.0) * scale
}

/// The layer's outputs on each of `inputs` as the int8 network computes them (up to its
/// integer roundings): weights `codes` times their row's scale, the activation, the output grid.
fn quantised_outputs(
    layer: &Dense,
    codes: &[i8],
    row_scales: &[f32],
    quant: OutputQuant,
    inputs: &[Vec<f64>],
) -> Vec<Vec<f64>> {
    let rows: Vec<(Vec<f64>, f64)> = codes
        .chunks_exact(layer.inputs)
        .zip(row_scales)
        .zip(&layer.bias)
        .map(|((c, &scale), &b)| (c.iter().map(|&q| f64::from(q) * f64::from(scale)).collect(), f64::from(b)))
        .collect();
    inputs
        .iter()
        .map(|x| {
            rows.iter()
                .map(|(w, b)| {
                    let z = b + w.iter().zip(x).map(|(w, x)| w * x).sum::<f64>();
                    match quant {
                        OutputQuant::Relu { scale } => on_grid(z.max(0.0), scale, 0.0),
                        _ => on_grid(z.tanh(), quant.output_scale(), -127.0),
                    }
                })
                .collect()
        })
        .collect()
}

fn layer_bytes(params: &MlpParams, spec: &ExportSpec<'_>) -> Result<Vec<LayerBytes>, ExportError> {
    let last = params.layers.len().saturating_sub(1);
    let relu = spec.numeric == NumericKind::Int8 && spec.hidden_activation == Activation::Relu;
    let scales = if relu { relu_scales(params, spec.calibration) } else { Vec::new() };
    let mut input_scale = OBSERVATION_SCALE;
    // Each layer's calibration inputs as the quantised layers before it compute them: GPTQ
    // compensates the error the network actually feeds each layer (Frantar et al., Sec. 3).
    let mut calibration: Vec<Vec<f64>> = match spec.numeric {
        NumericKind::Int8 => spec
            .calibration
            .iter()
            .map(|o| o.iter().map(|&v| on_grid(f64::from(v), OBSERVATION_SCALE, -127.0)).collect())
            .collect(),
        NumericKind::F32 => Vec::new(),
    };
    let mut out = Vec::with_capacity(params.layers.len());
    for (index, layer) in params.layers.iter().enumerate() {
        let bytes = match spec.numeric {
            NumericKind::F32 => LayerBytes {
                weights: f32_bytes(&layer.weights),
                bias: f32_bytes(&layer.bias),
                output_scale: 1.0,
                ..LayerBytes::default()
            },
            NumericKind::Int8 => {
                let quant = match (index == last, spec.hidden_activation) {
                    (true, _) => OutputQuant::OutputTanh,
                    (false, Activation::Tanh) => OutputQuant::HiddenTanh,
                    (false, Activation::Relu) => match scales.get(index) {
                        Some(&scale) if scale > 0.0 => OutputQuant::Relu { scale },
                        _ => return Err(ExportError::NeedsCalibration { layer: index }),
                    },
                };
                let outputs = layer.bias.len();
                let mut b = LayerBytes {
                    weights: vec![0; layer.weights.len()],
                    bias: vec![0; 4 * outputs],
                    weight_scales: vec![0; 4 * outputs],
                    requant: vec![0; policy_core::quant::Requant::BYTES * outputs],
                    output_scale: quant.output_scale(),
                };
                let buffers = Int8LayerBuffers {
                    weights: &mut b.weights,
                    bias: &mut b.bias,
                    weight_scales: &mut b.weight_scales,
                    requant: &mut b.requant,
                };
                let row_scales: Vec<f32> =
                    layer.weights.chunks_exact(layer.inputs).map(weight_scale).collect();
                let codes = gptq::codes(&layer.weights, layer.inputs, &row_scales, &calibration);
                quantize_layer(
                    &layer.weights,
                    &layer.bias,
                    layer.inputs,
                    input_scale,
                    quant,
                    codes.as_deref(),
                    buffers,
                )
                .map_err(|error| ExportError::Quantise { layer: index, error })?;
                if index < last {
                    let codes: Vec<i8> = b.weights.iter().map(|&q| q as i8).collect();
                    calibration = quantised_outputs(layer, &codes, &row_scales, quant, &calibration);
                }
                input_scale = quant.output_scale();
                b
            }
        };
        out.push(bytes);
    }
    Ok(out)
}

/// Encodes `params` as a weights file.
pub fn export(params: &MlpParams, spec: &ExportSpec<'_>) -> Result<Vec<u8>, ExportError> {
    if params.layers.len() > MAX_LAYERS {
        return Err(ExportError::Shape(format!("{} layers, at most {MAX_LAYERS}", params.layers.len())));
    }
    let mut layer_sizes = FixedVec::new();
    for size in params.sizes() {
        let size = u16::try_from(size).map_err(|_| ExportError::Shape(format!("layer width {size}")))?;
        layer_sizes.push(size).map_err(|_| ExportError::Shape("too many layers".into()))?;
    }
    let header = Header {
        numeric: spec.numeric,
        layer_sizes,
        hidden_activation: spec.hidden_activation,
        observation: spec.observation,
        actions: spec.actions,
        input_scale: match spec.numeric {
            NumericKind::F32 => 1.0,
            NumericKind::Int8 => OBSERVATION_SCALE,
        },
        provenance: spec.provenance,
    };
    let bytes = layer_bytes(params, spec)?;
    let records: Vec<LayerRecord<'_>> = bytes
        .iter()
        .map(|b| LayerRecord {
            weights: &b.weights,
            bias: &b.bias,
            weight_scales: &b.weight_scales,
            requant: &b.requant,
            output_scale: b.output_scale,
        })
        .collect();
    let mut file = vec![0; encoded_len(&header, &records).map_err(ExportError::Encode)?];
    encode(&header, &records, &mut file).map_err(ExportError::Encode)?;
    Ok(file)
}

/// The laser-blind homing baseline ([`MlpParams::homing_baseline`]) as an f32 weights file:
/// the reference policy of the SIL and evaluation tests.
pub fn homing_weights() -> Result<Vec<u8>, ExportError> {
    let spec = ExportSpec {
        numeric: NumericKind::F32,
        hidden_activation: Activation::Tanh,
        observation: ObsConfig::PAPER,
        actions: SEED_RL_ACTIONS,
        provenance: Provenance {
            model: "homing",
            recipe: "homing-baseline",
            iterations: 0,
            seed: 0,
            git_commit: "unknown",
        },
        calibration: &[],
    };
    export(&MlpParams::homing_baseline(), &spec)
}

/// The checkout's commit, with "-dirty" when the work tree has changes; "unknown" outside git.
pub fn current_commit() -> String {
    let git = |args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    match (git(&["rev-parse", "HEAD"]), git(&["status", "--porcelain", "--untracked-files=no"])) {
        (Some(head), Some(status)) if status.is_empty() => head,
        (Some(head), Some(_)) => format!("{head}-dirty"),
        _ => "unknown".to_string(),
    }
}
