//! The int8 forward pass.

use super::InferError;
use crate::quant::tanh::tanh_q12_to_q15;
use crate::quant::{LANE_BYTES, Requant, dot_pair, hidden_tanh_steps, quantize_input, spread};
use crate::weights::{ACTIONS, Activation, LayerRecord, Model};

/// Requantised tanh layers produce Q3.12 in an i16.
const Q12_MIN: i32 = i16::MIN as i32;
const Q12_MAX: i32 = i16::MAX as i32;

/// Calls `emit(c, acc_c, requant_c)` for each output channel c, `acc_c = bias_c + sum_i x_i
/// w_ci`. The rows go two at a time through [`dot_pair`] (an odd last row is paired with
/// itself); `lanes` is `x` through [`spread`]. A plain loop rather than an iterator chain: on
/// the Cortex-M4 the chain cost as much per row as a 38-wide dot product. Never inlined: inside
/// a large caller (the controller's cycle) the kernel's accumulators spilled to the stack.
#[inline(never)]
fn for_each_accumulator(
    layer: &LayerRecord<'_>,
    x: &[i8],
    lanes: &[u8],
    mut emit: impl FnMut(usize, i32, Requant),
) {
    let (bias, _) = layer.bias.as_chunks::<4>();
    let (requant, _) = layer.requant.as_chunks::<{ Requant::BYTES }>();
    let channel = |c: usize, dot: i32| {
        let (b, r) = (bias.get(c)?, requant.get(c)?);
        // Validated at decode (`weights::decode`), not again per row.
        Some((i32::from_le_bytes(*b).saturating_add(dot), Requant::from_checked_bytes(r)))
    };
    let mut rows = layer.weights.chunks_exact(x.len().max(1));
    let mut c = 0;
    while let Some(row0) = rows.next() {
        let row1 = rows.next();
        let (d0, d1) = dot_pair(row0, row1.unwrap_or(row0), x, lanes);
        if let Some((acc, r)) = channel(c, d0) {
            emit(c, acc, r);
        }
        if let Some((acc, r)) = row1.and_then(|_| channel(c + 1, d1)) {
            emit(c + 1, acc, r);
        }
        c += 2;
    }
}

/// Q3.12 pre-activation -> tanh in Q15.
fn tanh_q15(acc: i32, requant: Requant) -> i32 {
    tanh_q12_to_q15(requant.apply(acc).clamp(Q12_MIN, Q12_MAX))
}

/// Q15 tanh -> int8 at scale 1/`steps` ([`crate::quant::hidden_tanh_steps`]): `round(t * steps /
/// 2^15)`, halves rounded up. |t| <= 2^15, so `t * steps` cannot overflow.
fn q15_to_int8(t: i32, steps: i32) -> i8 {
    ((t * steps + (1 << 14)) >> 15).clamp(-127, 127) as i8
}

/// int8 forward pass: `input` (already checked) -> the output layer's tanh values in [-1, 1].
/// `on_layer(l)` runs when layer l is done (for per-stage timing on the controller). `lanes`
/// holds each layer's input in the DSP kernel's order.
pub(crate) fn forward_int8<const WIDTH: usize>(
    model: &Model<'_>,
    input: &[f32],
    buffers: &mut [[i8; WIDTH]; 2],
    lanes: &mut [[u8; LANE_BYTES]; WIDTH],
    on_layer: &mut impl FnMut(usize),
) -> Result<[f32; ACTIONS], InferError> {
    let header = model.header();
    let tanh_steps = hidden_tanh_steps(model.version());
    let [front, back] = buffers;
    let (mut src, mut dst) = (front, back);
    for (slot, &x) in src.iter_mut().zip(input) {
        *slot = quantize_input(x, header.input_scale);
    }
    let layers = model.layers();
    let mut width = input.len();
    let mut out = [0.0f32; ACTIONS];
    for (index, (layer, &outputs)) in layers.iter().zip(header.layer_sizes.iter().skip(1)).enumerate() {
        let outputs = usize::from(outputs);
        let outside = InferError::LayerOutsideWorkspace { layer: index };
        let x = src.get(..width).ok_or(outside)?;
        let lanes = lanes.as_flattened_mut();
        spread(x, lanes);
        let lanes = &*lanes;
        if index + 1 == layers.len() {
            for_each_accumulator(layer, x, lanes, |c, acc, r| {
                if let Some(y) = out.get_mut(c) {
                    *y = tanh_q15(acc, r) as f32 / 32768.0;
                }
            });
        } else {
            let y = dst.get_mut(..outputs).ok_or(outside)?;
            let activation = header.hidden_activation;
            for_each_accumulator(layer, x, lanes, |c, acc, r| {
                if let Some(y) = y.get_mut(c) {
                    *y = match activation {
                        Activation::Tanh => q15_to_int8(tanh_q15(acc, r), tanh_steps),
                        Activation::Relu => r.apply(acc).clamp(0, 127) as i8,
                    };
                }
            });
        }
        on_layer(index);
        core::mem::swap(&mut src, &mut dst);
        width = outputs;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::q15_to_int8;

    /// Against `round(t * steps / 32768)` in f64 (halves up), over every Q15 value.
    #[test]
    fn q15_rounds_to_nearest_int8_step() {
        for steps in [127, 128] {
            for t in -32768..=32767 {
                let want = libm::floor(f64::from(t) * f64::from(steps) / 32768.0 + 0.5).clamp(-127.0, 127.0);
                assert_eq!(f64::from(q15_to_int8(t, steps)), want, "t {t} steps {steps}");
            }
        }
        // Version 1's rule, (t + 128) >> 8, by hand; and +1 is 127 at either scale.
        assert_eq!(q15_to_int8(127, 128), 0);
        assert_eq!(q15_to_int8(128, 128), 1);
        assert_eq!(q15_to_int8(-129, 128), -1);
        assert_eq!(q15_to_int8(32767, 127), 127);
        assert_eq!(q15_to_int8(16384, 127), 64);
        assert_eq!(q15_to_int8(16384 - 129, 127), 63);
    }
}
