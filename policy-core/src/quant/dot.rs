//! The int8 dot products, the inner loop of the whole policy (368,200 multiply-accumulates per
//! step for the paper's network, over 99% of the work).
//!
//! On Cortex-M4/M7 (`target_feature = "dsp"`) they use the DSP extension as CMSIS-NN's
//! `arm_nn_mat_mult_kernel_s8` does: `SXTB16` (and `SXTB16 ... ROR #8`) sign-extends the even
//! and odd bytes of a 32-bit word into two halfword lanes, and `SMLAD` multiplies both lanes
//! and adds them to an accumulator. Two things keep the instruction count down:
//!
//! - the layer input is sign-extended once per layer ([`spread`]), not once per row: each
//!   group of four inputs becomes two words in lane order, `[x0, x2]` and `[x1, x3]`;
//! - two output rows share each load of those words ([`dot_pair`]): per 8 MACs, two weight
//!   loads, two input loads, four `SXTB16` and four `SMLAD` (12 instructions, 14 with the
//!   loop's counter and branch), against 16 and the loop for the one-row kernel that
//!   extended the input every time.
//!
//! Everywhere else [`dot_pair`] is a plain loop the compiler vectorises. Both compute the same
//! exact integer sums (|sum| < 2^31 by construction, see `super`), and the DSP kernel is also
//! run on the host with the instructions' architectural definitions ([`Emulated`]) and checked
//! against the plain loop on random data.

/// The three DSP instructions the kernel is written in.
#[cfg_attr(not(any(test, all(target_arch = "arm", target_feature = "dsp"))), allow(dead_code))]
trait Dsp {
    /// `SXTB16 Rd, Rm`: bytes 0 and 2 of `x`, sign-extended into the low and high halfword.
    fn sxtb16(x: u32) -> u32;
    /// `SXTB16 Rd, Rm, ROR #8`: bytes 1 and 3 of `x`, sign-extended likewise.
    fn sxtb16_ror8(x: u32) -> u32;
    /// `SMLAD Rd, Rn, Rm, Ra`: `acc + a.lo * b.lo + a.hi * b.hi` on signed halfwords, modulo
    /// 2^32.
    fn smlad(a: u32, b: u32, acc: i32) -> i32;
}

/// The instructions as the Armv7-M Architecture Reference Manual defines them (A7.7.182
/// SXTB16, A7.7.135 SMLAD), in plain Rust: the reference the kernel is tested with.
#[cfg(test)]
struct Emulated;

#[cfg(test)]
impl Dsp for Emulated {
    fn sxtb16(x: u32) -> u32 {
        let lo = x as u8 as i8 as i16 as u16 as u32;
        let hi = (x >> 16) as u8 as i8 as i16 as u16 as u32;
        lo | (hi << 16)
    }

    fn sxtb16_ror8(x: u32) -> u32 {
        Self::sxtb16(x.rotate_right(8))
    }

    fn smlad(a: u32, b: u32, acc: i32) -> i32 {
        let lanes = |v: u32| (v as u16 as i16 as i32, (v >> 16) as u16 as i16 as i32);
        let ((a0, a1), (b0, b1)) = (lanes(a), lanes(b));
        acc.wrapping_add(a0 * b0).wrapping_add(a1 * b1)
    }
}

/// Bytes of [`spread`]'s output per input value: two halfwords per input.
pub(crate) const LANE_BYTES: usize = 2;

/// One little-endian word of a 4-byte chunk.
#[cfg_attr(not(any(test, all(target_arch = "arm", target_feature = "dsp"))), allow(dead_code))]
fn word(chunk: &[u8; 4]) -> u32 {
    u32::from_le_bytes(*chunk)
}

/// Writes `x`'s whole groups of four in SMLAD lane order into `lanes` (8 bytes per group:
/// the word of `[x0, x2]`, then that of `[x1, x3]`), as far as `lanes` holds them.
#[cfg_attr(not(any(test, all(target_arch = "arm", target_feature = "dsp"))), allow(dead_code))]
fn spread_with<D: Dsp>(x: &[i8], lanes: &mut [u8]) {
    let (groups, _) = x.as_chunks::<4>();
    let (words, _) = lanes.as_chunks_mut::<8>();
    for (group, out) in groups.iter().zip(words) {
        let packed = word(&group.map(|b| b as u8));
        let (even, odd) = out.split_at_mut(4);
        even.copy_from_slice(&D::sxtb16(packed).to_le_bytes());
        odd.copy_from_slice(&D::sxtb16_ror8(packed).to_le_bytes());
    }
}

/// `(row0 · x, row1 · x)` with the DSP kernel; `lanes` is `x` through [`spread_with`]. The
/// rows' whole groups of four go through SMLAD, the rest (x.len() % 4 values) a plain loop.
/// (Four rows per pass, tried, ran out of registers: the accumulators spilled to the stack
/// and a step took 1.22 M instructions instead of 0.84 M.)
#[cfg_attr(not(any(test, all(target_arch = "arm", target_feature = "dsp"))), allow(dead_code))]
#[inline(always)]
fn dot_pair_with<D: Dsp>(row0: &[u8], row1: &[u8], x: &[i8], lanes: &[u8]) -> (i32, i32) {
    let (w0, tail0) = row0.as_chunks::<4>();
    let (w1, tail1) = row1.as_chunks::<4>();
    // Words of four bytes, taken two at a time: whole-word loads of the lane pairs.
    let (spread_words, _) = lanes.as_chunks::<4>();
    let (spread_pairs, _) = spread_words.as_chunks::<2>();
    let (mut acc0, mut acc1) = (0i32, 0i32);
    for ((w0, w1), [even, odd]) in w0.iter().zip(w1).zip(spread_pairs) {
        let (even, odd) = (word(even), word(odd));
        let (w0, w1) = (word(w0), word(w1));
        acc0 = D::smlad(D::sxtb16(w0), even, acc0);
        acc1 = D::smlad(D::sxtb16(w1), even, acc1);
        acc0 = D::smlad(D::sxtb16_ror8(w0), odd, acc0);
        acc1 = D::smlad(D::sxtb16_ror8(w1), odd, acc1);
    }
    let x_tail = x.get(x.len() - x.len() % 4..).unwrap_or(&[]);
    (plain(tail0, x_tail, acc0), plain(tail1, x_tail, acc1))
}

/// `acc + sum_i row[i] as i8 * x[i]`, over the shorter of the two.
fn plain(row: &[u8], x: &[i8], acc: i32) -> i32 {
    row.iter().zip(x).fold(acc, |acc, (&w, &x)| acc.wrapping_add(i32::from(w as i8) * i32::from(x)))
}

/// Prepares a layer input for [`dot_pair`]: on the DSP target its lane order (`lanes` holds
/// [`LANE_BYTES`] per input); elsewhere nothing.
#[inline]
pub(crate) fn spread(x: &[i8], lanes: &mut [u8]) {
    #[cfg(all(target_arch = "arm", target_feature = "dsp"))]
    spread_with::<dsp::Native>(x, lanes);
    #[cfg(not(all(target_arch = "arm", target_feature = "dsp")))]
    let _ = (x, lanes);
}

/// `(row0 · x, row1 · x)` for two rows of the same length as `x`; `lanes` is what
/// [`spread`] made of `x`. Always inlined: as a call, its arguments went through the stack.
#[inline(always)]
pub(crate) fn dot_pair(row0: &[u8], row1: &[u8], x: &[i8], lanes: &[u8]) -> (i32, i32) {
    #[cfg(all(target_arch = "arm", target_feature = "dsp"))]
    return dot_pair_with::<dsp::Native>(row0, row1, x, lanes);
    #[cfg(not(all(target_arch = "arm", target_feature = "dsp")))]
    {
        let _ = lanes;
        (plain(row0, x, 0), plain(row1, x, 0))
    }
}

/// The three DSP instructions, as inline assembly (`core::arch::arm`'s intrinsics are not
/// stable). Each is pure register arithmetic: no memory, no stack, no flags but Q.
#[cfg(all(target_arch = "arm", target_feature = "dsp"))]
#[allow(unsafe_code)]
mod dsp {
    use core::arch::asm;

    /// The instructions themselves.
    pub(super) struct Native;

    impl super::Dsp for Native {
        #[inline(always)]
        fn sxtb16(x: u32) -> u32 {
            let r: u32;
            // SAFETY: register-only arithmetic.
            unsafe {
                asm!("sxtb16 {r}, {x}", r = lateout(reg) r, x = in(reg) x, options(pure, nomem, nostack))
            };
            r
        }

        #[inline(always)]
        fn sxtb16_ror8(x: u32) -> u32 {
            let r: u32;
            // SAFETY: register-only arithmetic.
            unsafe {
                asm!("sxtb16 {r}, {x}, ror #8", r = lateout(reg) r, x = in(reg) x, options(pure, nomem, nostack))
            };
            r
        }

        #[inline(always)]
        fn smlad(a: u32, b: u32, acc: i32) -> i32 {
            let r: i32;
            // SAFETY: register-only arithmetic (sets the sticky Q flag on overflow, read by no one).
            unsafe {
                asm!("smlad {r}, {a}, {b}, {acc}", r = lateout(reg) r, a = in(reg) a, b = in(reg) b, acc = in(reg) acc,
                    options(pure, nomem, nostack))
            };
            r
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (xorshift32), so the test needs no dependency.
    fn random_bytes(state: &mut u32, n: usize) -> [u8; 64] {
        let mut out = [0u8; 64];
        for b in out.iter_mut().take(n) {
            *state ^= *state << 13;
            *state ^= *state >> 17;
            *state ^= *state << 5;
            *b = *state as u8;
        }
        out
    }

    #[test]
    fn the_emulated_instructions_follow_the_architecture_manual_on_hand_computed_words() {
        // Bytes (from low): 0x80 = -128, 0x7F = 127, 0xFF = -1, 0x01 = 1.
        let x = 0x01FF_7F80;
        assert_eq!(Emulated::sxtb16(x), 0xFFFF_FF80, "[-128, -1] as halfwords");
        assert_eq!(Emulated::sxtb16_ror8(x), 0x0001_007F, "[127, 1]");
        // (-128)(127) + (-1)(1) + 5 = -16,252.
        assert_eq!(Emulated::smlad(0xFFFF_FF80, 0x0001_007F, 5), -16_252);
        // Wraps modulo 2^32 as the instruction does: 2 * (-32768)^2 + i32::MAX.
        assert_eq!(Emulated::smlad(0x8000_8000, 0x8000_8000, i32::MAX), i32::MAX.wrapping_add(1 << 31));
    }

    #[test]
    fn the_dsp_kernel_equals_the_plain_loop_on_random_rows_of_every_length() {
        let mut state = 0x1234_5678;
        for trial in 0..4000 {
            let n = trial % 61;
            let x: [i8; 64] = random_bytes(&mut state, n).map(|b| b as i8);
            let (row0, row1) = (random_bytes(&mut state, n), random_bytes(&mut state, n));
            let (row0, row1, x) = (&row0[..n], &row1[..n], &x[..n]);
            let mut lanes = [0u8; 64 * LANE_BYTES];
            spread_with::<Emulated>(x, &mut lanes);
            let got = dot_pair_with::<Emulated>(row0, row1, x, &lanes[..n * LANE_BYTES]);
            // The reference in i64, the definition of the dot product.
            let reference = |row: &[u8]| -> i64 {
                row.iter().zip(x).map(|(&w, &v)| i64::from(w as i8) * i64::from(v)).sum()
            };
            assert_eq!(
                (i64::from(got.0), i64::from(got.1)),
                (reference(row0), reference(row1)),
                "length {n}"
            );
            assert_eq!(got, dot_pair(row0, row1, x, &lanes), "the target-independent entry");
        }
    }
}
