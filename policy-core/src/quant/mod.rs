//! The int8 numeric path, bit-exact on every target (integer arithmetic only, from the
//! quantised input to the output layer's Q15 tanh).
//!
//! Scheme (TFLite Micro / CMSIS-NN "int8 fully connected", symmetric, zero points 0):
//!
//! - observation x in [-1, 1] -> `q = clamp(round(x / s_in), -127, 127)`, s_in = 1/127;
//! - layer: int8 weights with one scale per output channel, `s_w[c] = max_i |W[c][i]| / 127`;
//!   int32 bias at scale `s_in * s_w[c]`; `acc_c = bias_c + sum_i q_i * w_ci` in int32
//!   (|acc| <= 1024 * 127 * 127 < 2^24 without the bias, so it cannot overflow);
//! - requantisation by a Q31 multiplier and a power-of-two shift ([`Requant`], gemmlowp's
//!   `SaturatingRoundingDoublingHighMul` + `RoundingDivideByPOT`, as TFLite's
//!   `MultiplyByQuantizedMultiplier`):
//!   - tanh layers: to Q3.12 in an i16 ([`TANH_INPUT_FRAC_BITS`]), then tanh by
//!     a 257-entry Q15 table with linear interpolation ([`tanh`]); hidden outputs are rounded
//!     to int8 at scale 1/127 ([`hidden_tanh_steps`]), the output layer keeps Q15;
//!   - ReLU layers: straight to int8 at a calibrated output scale, clamped to [0, 127].
//!
//! Why Q3.12 and an interpolated table rather than TFLite's 256-entry int8 LUT: the network's
//! output feeds the motors, and the goal is a mean error below 0.5% of each output's
//! range; an int8-indexed table alone quantises the last pre-activation to 1/32 of its range.

/// Why hidden tanh outputs are int8 at 1/127 and not TFLite's 1/128: a trained network drives
/// many hidden units into saturation, and at 1/128 each saturated unit passes on 127/128
/// instead of 1. Measured on the default policy's own states on maze and clutter (12,956 steps),
/// that bias alone took the int8 outputs from a mean error of 0.97% to 1.51% of v's range and
/// from 1.66% to 2.51% of omega's (`weights/MANIFEST.md`). At 1/127, +/-1 is exactly +/-127.
///
/// int8 steps per unit of a hidden tanh layer's output in a weights file of format `version`:
/// 127 from version 2 on, 128 in version 1 (whose files still run as they were quantised).
pub const fn hidden_tanh_steps(version: u16) -> i32 {
    if version < 2 { 128 } else { HIDDEN_TANH_STEPS }
}

/// int8 steps per unit of the hidden tanh outputs of the files this build writes (format
/// version 2 on: [`hidden_tanh_steps`]).
pub const HIDDEN_TANH_STEPS: i32 = 127;

/// Fractional bits of the int8 path's tanh input: pre-activations are requantised to Q3.12 in
/// an `i16`, i.e. to [-8, 8) in steps of 1/4096, where tanh is within 2.3e-7 of +/-1.
pub const TANH_INPUT_FRAC_BITS: u32 = 12;

/// The scale of a hidden tanh layer's int8 output in a file of format `version`.
pub fn hidden_tanh_scale(version: u16) -> f32 {
    1.0 / hidden_tanh_steps(version) as f32
}

mod dot;
mod quantize;
pub mod tanh;

pub use dot::kernel_self_test;
pub(crate) use dot::{LANE_BYTES, Lanes, dot_pair, spread};
pub use quantize::{Int8LayerBuffers, OutputQuant, QuantError, quantize_input, quantize_layer, weight_scale};

/// A real multiplier M > 0 as `multiplier * 2^(shift - 31)`, `multiplier` in [2^30, 2^31).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Requant {
    /// Q31 mantissa, in [2^30, 2^31), or 0 for M = 0.
    pub multiplier: i32,
    /// Power-of-two exponent, in [-31, 30]: positive shifts left, negative right.
    pub shift: i32,
}

impl Requant {
    /// Bytes of one `Requant` in a weights file: multiplier then shift, i32 little-endian.
    pub const BYTES: usize = 8;

    /// TFLite's `QuantizeMultiplier`: the nearest representable multiplier, or `None` when M
    /// is negative, not finite, or too large (>= 2^30).
    pub fn from_real(m: f64) -> Option<Self> {
        if !m.is_finite() || m < 0.0 {
            return None;
        }
        if m == 0.0 {
            return Some(Requant { multiplier: 0, shift: 0 });
        }
        let (fraction, mut exponent) = libm::frexp(m);
        let mut q = libm::round(fraction * 2_147_483_648.0) as i64;
        if q == 1 << 31 {
            q /= 2;
            exponent += 1;
        }
        if exponent < -31 {
            return Some(Requant { multiplier: 0, shift: 0 });
        }
        if exponent > 30 {
            return None;
        }
        Some(Requant { multiplier: q as i32, shift: exponent })
    }

    /// Decodes and validates the file representation.
    pub fn from_bytes(bytes: &[u8; Self::BYTES]) -> Option<Self> {
        let Requant { multiplier, shift } = Self::from_checked_bytes(bytes);
        let mantissa_ok = multiplier == 0 || multiplier >= 1 << 30;
        (mantissa_ok && (-31..=30).contains(&shift)).then_some(Requant { multiplier, shift })
    }

    /// Decodes bytes that [`Requant::from_bytes`] accepted when the file was decoded: the
    /// per-row read of the int8 forward pass, which need not check again (and whose
    /// [`Requant::apply`] clamps any shift, so even unchecked bytes give a defined result).
    pub(crate) fn from_checked_bytes(bytes: &[u8; Self::BYTES]) -> Self {
        let [m0, m1, m2, m3, s0, s1, s2, s3] = *bytes;
        Requant {
            multiplier: i32::from_le_bytes([m0, m1, m2, m3]),
            shift: i32::from_le_bytes([s0, s1, s2, s3]),
        }
    }

    /// The file representation.
    pub fn to_bytes(self) -> [u8; Self::BYTES] {
        let [m0, m1, m2, m3] = self.multiplier.to_le_bytes();
        let [s0, s1, s2, s3] = self.shift.to_le_bytes();
        [m0, m1, m2, m3, s0, s1, s2, s3]
    }

    /// `round(x * M)`, as TFLite's `MultiplyByQuantizedMultiplier` computes it (the left shift
    /// saturates instead of overflowing).
    pub fn apply(self, x: i32) -> i32 {
        let left = self.shift.clamp(0, 30) as u32;
        let right = (-self.shift).clamp(0, 31) as u32;
        let shifted = x.saturating_mul(1 << left);
        rounding_divide_by_pot(saturating_rounding_doubling_high_mul(shifted, self.multiplier), right)
    }
}

/// gemmlowp `SaturatingRoundingDoublingHighMul`: `a * b / 2^31` rounded to nearest (ties
/// towards +inf), saturating the one
/// overflowing case a = b = i32::MIN.
fn saturating_rounding_doubling_high_mul(a: i32, b: i32) -> i32 {
    if a == i32::MIN && b == i32::MIN {
        return i32::MAX;
    }
    let ab = i64::from(a) * i64::from(b);
    let nudge: i64 = if ab >= 0 { 1 << 30 } else { 1 - (1 << 30) };
    ((ab + nudge) / (1i64 << 31)) as i32
}

/// gemmlowp `RoundingDivideByPOT`: `x / 2^exponent` rounded to nearest, ties away from zero.
fn rounding_divide_by_pot(x: i32, exponent: u32) -> i32 {
    let exponent = exponent.min(31);
    let mask = ((1u32 << exponent) - 1) as i32;
    let remainder = x & mask;
    let threshold = (mask >> 1) + i32::from(x < 0);
    (x >> exponent) + i32::from(remainder > threshold)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `round(x * m)` in f64, ties away from zero: the value requantisation approximates.
    fn reference(x: i32, m: f64) -> f64 {
        libm::round(f64::from(x) * m)
    }

    #[test]
    fn multiplier_round_trips_and_rounds_like_f64() {
        for &m in &[0.0314, 0.5, 0.999_999, 1.0, 3.75, 4096.0 / 127.0 * 0.0014, 1e-9, 123.456] {
            let r = Requant::from_real(m).unwrap();
            assert_eq!(Requant::from_bytes(&r.to_bytes()), Some(r));
            let represented = f64::from(r.multiplier) * libm::pow(2.0, f64::from(r.shift - 31));
            assert!((represented - m).abs() <= m * 1e-9, "m {m} represented {represented}");
            for x in [-1_000_000, -12345, -7, -1, 0, 1, 2, 99, 4097, 777_777, 16_000_000] {
                let got = f64::from(r.apply(x));
                // Two roundings (Q31 product, then shift) may differ from one by at most 1.
                assert!((got - reference(x, m)).abs() <= 1.0, "x {x} m {m}: {got} vs {}", reference(x, m));
            }
        }
    }

    #[test]
    fn gemmlowp_edge_cases() {
        assert_eq!(saturating_rounding_doubling_high_mul(i32::MIN, i32::MIN), i32::MAX);
        // 2^30 is 0.5 in Q31. gemmlowp's nudge rounds ties up (towards +inf) on both sides:
        // 2.5 -> 3 and -2.5 -> -2, while -2.7 -> -3.
        assert_eq!(saturating_rounding_doubling_high_mul(5, 1 << 30), 3);
        assert_eq!(saturating_rounding_doubling_high_mul(-5, 1 << 30), -2);
        assert_eq!(saturating_rounding_doubling_high_mul(-27, 214_748_365), -3);
        assert_eq!(rounding_divide_by_pot(5, 1), 3);
        assert_eq!(rounding_divide_by_pot(-5, 1), -3);
        assert_eq!(rounding_divide_by_pot(-6, 2), -2);
        assert_eq!(rounding_divide_by_pot(i32::MIN, 31), -1);
    }

    #[test]
    fn rejects_out_of_range_parameters() {
        assert_eq!(Requant::from_real(-1.0), None);
        assert_eq!(Requant::from_real(f64::NAN), None);
        assert_eq!(Requant::from_real(2e9), None);
        assert_eq!(Requant::from_bytes(&Requant { multiplier: 5, shift: 0 }.to_bytes()), None);
        assert_eq!(Requant::from_bytes(&Requant { multiplier: 1 << 30, shift: 31 }.to_bytes()), None);
    }
}
