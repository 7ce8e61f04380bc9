//! The forward passes, f32 here and int8 in [`int8`] (on the kernels of [`crate::quant`]),
//! and the static buffers both run in.
//!
//! A dense layer is `y_c = act(b_c + sum_i W[c][i] x_i)` with `W` row-major in the weights
//! file, read in place as little-endian f32. The dot product keeps 8 partial sums so that the
//! compiler can use SIMD lanes (and the Cortex-M4F can pipeline `vmla.f32`); the summation
//! order therefore differs from a naive loop, by a few ulp, which the f64 reference tests bound.

mod int8;

pub(crate) use int8::forward_int8;

use crate::obs::MAX_OBSERVATION;
use crate::quant::{LANE_BYTES, Lanes};
use crate::weights::{ACTIONS, Activation, Model};

/// Buffers for one inference with layers at most `WIDTH` wide, allocated by the caller
/// (typically as a `static` on the controller). Its size is fixed at compile time:
/// `size_of::<Workspace<WIDTH>>() = 4 * 64 + 2 * 4 * WIDTH + 2 * WIDTH + 2 * WIDTH` bytes (the
/// last term: the int8 kernel's sign-extended copy of a layer input, `quant::dot`).
#[derive(Clone, Debug)]
pub struct Workspace<const WIDTH: usize> {
    pub(crate) observation: [f32; MAX_OBSERVATION],
    pub(crate) real: [[f32; WIDTH]; 2],
    pub(crate) quantised: [[i8; WIDTH]; 2],
    pub(crate) lanes: Lanes<WIDTH>,
}

/// Capacity of [`DefaultWorkspace`]: the paper's widest layer (1000) rounded up.
pub const DEFAULT_WIDTH: usize = 1024;

/// A workspace for the paper's network (widest layer 1000): 12,544 bytes.
pub type DefaultWorkspace = Workspace<DEFAULT_WIDTH>;

impl<const WIDTH: usize> Workspace<WIDTH> {
    /// Zeroed buffers; `const`, so it can initialise a `static`.
    pub const fn new() -> Self {
        Workspace {
            observation: [0.0; MAX_OBSERVATION],
            real: [[0.0; WIDTH]; 2],
            quantised: [[0; WIDTH]; 2],
            lanes: Lanes([[0; LANE_BYTES]; WIDTH]),
        }
    }

    /// The first `len` values of the observation written by the last [`crate::Policy::step`]
    /// (`sectors + 2` of them); `None` if `len` exceeds the buffer.
    pub fn observation(&self, len: usize) -> Option<&[f32]> {
        self.observation.get(..len)
    }
}

impl<const WIDTH: usize> Default for Workspace<WIDTH> {
    fn default() -> Self {
        Self::new()
    }
}

/// Why an inference produced no action.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum InferError {
    /// The model has a layer wider than the workspace.
    WorkspaceTooSmall {
        /// Widest layer of the model.
        needed: usize,
        /// `WIDTH` of the workspace.
        capacity: usize,
    },
    /// The input is not the model's input width.
    InputLength {
        /// Input width of the model.
        expected: usize,
        /// Values given.
        found: usize,
    },
    /// The input holds NaN or an infinity.
    NonFiniteInput,
    /// The network produced NaN or an infinity (possible only for f32 weights that overflow).
    NonFiniteOutput,
    /// A layer's input or output does not fit the workspace buffers (cannot happen after
    /// the workspace check; reported rather than run on a truncated layer).
    LayerOutsideWorkspace {
        /// Layer index, from 0.
        layer: usize,
    },
}

impl core::fmt::Display for InferError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            InferError::WorkspaceTooSmall { needed, capacity } => {
                write!(f, "the model needs a workspace of width {needed}, this one has {capacity}")
            }
            InferError::InputLength { expected, found } => {
                write!(f, "input has {found} values, expected {expected}")
            }
            InferError::NonFiniteInput => write!(f, "input is not finite"),
            InferError::NonFiniteOutput => write!(f, "network output is not finite"),
            InferError::LayerOutsideWorkspace { layer } => {
                write!(f, "layer {layer} does not fit the workspace buffers")
            }
        }
    }
}

impl core::error::Error for InferError {}

/// Checks the input against the model and the workspace.
pub(crate) fn check_input<const WIDTH: usize>(model: &Model<'_>, input: &[f32]) -> Result<(), InferError> {
    if model.max_width() > WIDTH {
        return Err(InferError::WorkspaceTooSmall { needed: model.max_width(), capacity: WIDTH });
    }
    let expected = model.header().layer_sizes.first().map_or(0, |&w| usize::from(w));
    if input.len() != expected {
        return Err(InferError::InputLength { expected, found: input.len() });
    }
    if input.iter().any(|x| !x.is_finite()) {
        return Err(InferError::NonFiniteInput);
    }
    Ok(())
}

/// Dot product of a row of little-endian f32 bytes with `x`, in 8 interleaved partial sums.
pub fn dot_f32(row: &[u8], x: &[f32]) -> f32 {
    const LANES: usize = 8;
    let (weights, _) = row.as_chunks::<4>();
    let (w_blocks, w_tail) = weights.as_chunks::<LANES>();
    let (x_blocks, x_tail) = x.as_chunks::<LANES>();
    let mut partial = [0.0f32; LANES];
    for (wb, xb) in w_blocks.iter().zip(x_blocks) {
        for ((p, w), x) in partial.iter_mut().zip(wb).zip(xb) {
            *p += f32::from_le_bytes(*w) * x;
        }
    }
    let tail: f32 = w_tail.iter().zip(x_tail).map(|(w, x)| f32::from_le_bytes(*w) * x).sum();
    // Pairwise reduction of the lanes: fixed order, so the result is deterministic.
    let [a, b, c, d, e, f, g, h] = partial;
    ((a + e) + (c + g)) + ((b + f) + (d + h)) + tail
}

fn activate(activation: Activation, x: f32) -> f32 {
    match activation {
        Activation::Tanh => libm::tanhf(x),
        Activation::Relu => x.max(0.0),
    }
}

/// f32 forward pass: `input` (already checked) -> the output layer's tanh values in [-1, 1].
/// `on_layer(l)` runs when layer l is done (for per-stage timing on the controller).
pub(crate) fn forward_f32<const WIDTH: usize>(
    model: &Model<'_>,
    input: &[f32],
    buffers: &mut [[f32; WIDTH]; 2],
    on_layer: &mut impl FnMut(usize),
) -> Result<[f32; ACTIONS], InferError> {
    let header = model.header();
    let [front, back] = buffers;
    let (mut src, mut dst) = (front, back);
    for (slot, x) in src.iter_mut().zip(input) {
        *slot = *x;
    }
    let layers = model.layers();
    let mut width = input.len();
    let mut out = [0.0f32; ACTIONS];
    for (index, (layer, &outputs)) in layers.iter().zip(header.layer_sizes.iter().skip(1)).enumerate() {
        let outputs = usize::from(outputs);
        let is_output = index + 1 == layers.len();
        let activation = if is_output { Activation::Tanh } else { header.hidden_activation };
        let outside = InferError::LayerOutsideWorkspace { layer: index };
        let x = src.get(..width).ok_or(outside)?;
        let rows = layer.weights.chunks_exact(4 * width.max(1));
        let (bias, _) = layer.bias.as_chunks::<4>();
        let y: &mut [f32] = if is_output { &mut out } else { dst.get_mut(..outputs).ok_or(outside)? };
        for ((y, row), b) in y.iter_mut().zip(rows).zip(bias) {
            *y = activate(activation, dot_f32(row, x) + f32::from_le_bytes(*b));
        }
        on_layer(index);
        core::mem::swap(&mut src, &mut dst);
        width = outputs;
    }
    Ok(out)
}
