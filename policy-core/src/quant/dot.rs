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
//!   loads, one `LDRD` of the two input words (the workspace keeps them word-aligned), four
//!   `SXTB16` and four `SMLAD`: 11 instructions, against 16 for the one-row kernel that
//!   extended the input every time;
//! - the loop (`dsp::whole_groups`, assembly) takes two groups per pass, so its counter and
//!   branch add 2 instructions per 16 MACs: 24 per 16. Written in Rust, the same loop came out
//!   at 26 in one caller and spilled registers in another, as LLVM allocated it differently
//!   wherever it was inlined; the assembly is the same everywhere.
//!
//! Everywhere else [`dot_pair`] is a plain loop the compiler vectorises. Both compute the same
//! exact integer sums (|sum| < 2^31 by construction, see `super`). The kernel's instruction
//! sequence is run on the host with the instructions' architectural definitions ([`Emulated`])
//! and checked against the plain loop on random data; the assembly itself is checked on the
//! target by [`kernel_self_test`], which `firmware-sim pil` runs in QEMU on 3,965 random row
//! pairs of every length up to 60.

/// The DSP instructions of the kernel as Rust functions: `spread` runs the two SXTB16 forms on
/// the target (`dsp::Native`); the host tests run all three, with the manual's definitions,
/// over the kernel's instruction sequence (on the target that sequence is the assembly loop,
/// so SMLAD has no Rust form there).
#[cfg_attr(not(any(test, all(target_arch = "arm", target_feature = "dsp"))), allow(dead_code))]
trait Dsp {
    /// `SXTB16 Rd, Rm`: bytes 0 and 2 of `x`, sign-extended into the low and high halfword.
    fn sxtb16(x: u32) -> u32;
    /// `SXTB16 Rd, Rm, ROR #8`: bytes 1 and 3 of `x`, sign-extended likewise.
    fn sxtb16_ror8(x: u32) -> u32;
    /// `SMLAD Rd, Rn, Rm, Ra`: `acc + a.lo * b.lo + a.hi * b.hi` on signed halfwords, modulo
    /// 2^32.
    #[cfg(test)]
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

/// `(row0 · x, row1 · x)` by the DSP kernel's instruction sequence, in Rust over the
/// instructions `D`: per group of four, `SXTB16` of each row word and one `SMLAD` per lane
/// word, as the assembly loop (`dsp::whole_groups`) runs it; the rest (x.len() % 4 values) a
/// plain loop. The host test runs it with the manual's definitions of the instructions; the
/// target runs the assembly, checked by [`kernel_self_test`] in `firmware-sim pil`. (Four
/// rows per pass, tried, ran out of registers.)
#[cfg(test)]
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

/// The int8 kernel's sign-extended layer input, word-aligned because the Cortex-M4 kernel
/// loads it with LDRD, which faults on unaligned addresses.
#[derive(Clone, Debug)]
#[repr(C, align(4))]
pub(crate) struct Lanes<const WIDTH: usize>(pub(crate) [[u8; LANE_BYTES]; WIDTH]);

/// Checks this build's int8 dot kernel (the assembly loop on the Cortex-M4, the plain loop
/// elsewhere) against the definition of the dot product on `trials` random row pairs of every
/// length up to 60 (xorshift32 from `seed`); returns how many pairs disagreed. The PIL image
/// runs it on the target, so that the assembly is tested beyond the policy's own layers.
pub fn kernel_self_test(trials: u32, seed: u32) -> u32 {
    let mut state = seed | 1;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        state as u8
    };
    let mut lanes = Lanes([[0u8; LANE_BYTES]; 64]);
    let mut mismatches = 0;
    for trial in 0..trials {
        let n = (trial % 61) as usize;
        let (mut x, mut row0, mut row1) = ([0i8; 64], [0u8; 64], [0u8; 64]);
        for k in 0..n {
            if let (Some(xk), Some(r0), Some(r1)) = (x.get_mut(k), row0.get_mut(k), row1.get_mut(k)) {
                (*xk, *r0, *r1) = (next() as i8, next(), next());
            }
        }
        let (x, row0, row1) =
            (x.get(..n).unwrap_or(&[]), row0.get(..n).unwrap_or(&[]), row1.get(..n).unwrap_or(&[]));
        let lanes = lanes.0.as_flattened_mut();
        spread(x, lanes);
        let got = dot_pair(row0, row1, x, lanes);
        // The definition, in i64: no wrapping to hide an error.
        let exact =
            |row: &[u8]| -> i64 { row.iter().zip(x).map(|(&w, &v)| i64::from(w as i8) * i64::from(v)).sum() };
        if (i64::from(got.0), i64::from(got.1)) != (exact(row0), exact(row1)) {
            mismatches += 1;
        }
    }
    mismatches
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
    {
        // The whole groups of four in the assembly loop, the rest (x.len() % 4 values) plainly.
        let (done, (acc0, acc1)) = dsp::whole_groups(row0, row1, lanes);
        let x = x.get(done..).unwrap_or(&[]);
        let (rest0, rest1) = (row0.get(done..).unwrap_or(&[]), row1.get(done..).unwrap_or(&[]));
        return (plain(rest0, x, acc0), plain(rest1, x, acc1));
    }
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

    /// One group of four inputs for both rows: 8 MACs.
    macro_rules! one_group {
        () => {
            "ldr {a}, [{w0}], #4
            ldr {b}, [{w1}], #4
            ldrd {e}, {o}, [{l}], #8
            sxtb16 {t}, {a}
            smlad {acc0}, {t}, {e}, {acc0}
            sxtb16 {a}, {a}, ror #8
            smlad {acc0}, {a}, {o}, {acc0}
            sxtb16 {t}, {b}
            smlad {acc1}, {t}, {e}, {acc1}
            sxtb16 {b}, {b}, ror #8
            smlad {acc1}, {b}, {o}, {acc1}"
        };
    }

    /// The dot products of two rows with the spread input over all their whole groups of
    /// four inputs (as far as the lanes hold them); returns the inputs done and the two sums.
    /// A group costs one LDR per row, one LDRD for its two lane words, four SXTB16 and four
    /// SMLAD; the loop takes two groups per pass (24 instructions per 16 MACs with the
    /// counter and branch), after an odd first group. One assembly loop because the
    /// compiler's version, inlined into different callers, was register-allocated
    /// differently in each and sometimes spilled. LDRD needs word alignment: the workspace
    /// aligns the lanes ([`Lanes`]); unaligned lanes (never the case) would give nothing
    /// done here and leave the rows to the caller's plain loop.
    #[inline(always)]
    pub(super) fn whole_groups(row0: &[u8], row1: &[u8], lanes: &[u8]) -> (usize, (i32, i32)) {
        let groups = (row0.len().min(row1.len()) / 4).min(lanes.len() / (4 * super::LANE_BYTES));
        if groups == 0 || !(lanes.as_ptr() as usize).is_multiple_of(4) {
            return (0, (0, 0));
        }
        let (mut acc0, mut acc1) = (0i32, 0i32);
        // SAFETY: `groups` groups read 4 bytes of each row and 8 of the lanes each, within the
        // three slices (bounded above); the lanes start word-aligned (checked), as LDRD
        // requires, and stay so in steps of 8; the rows are read with LDR, which the
        // Cortex-M4 allows at any alignment. Only the registers named here are written; the
        // flags are clobbered.
        unsafe {
            asm!(
                // An odd group first, then pairs of groups.
                "tst {n}, #1",
                "beq 1f",
                one_group!(),
                "1:",
                "lsrs {n}, {n}, #1",
                "beq 3f",
                "2:",
                one_group!(),
                one_group!(),
                "subs {n}, {n}, #1",
                "bne 2b",
                "3:",
                w0 = inout(reg) row0.as_ptr() => _,
                w1 = inout(reg) row1.as_ptr() => _,
                l = inout(reg) lanes.as_ptr() => _,
                n = inout(reg) groups => _,
                acc0 = inout(reg) acc0,
                acc1 = inout(reg) acc1,
                a = out(reg) _,
                b = out(reg) _,
                e = out(reg) _,
                o = out(reg) _,
                t = out(reg) _,
                options(nostack, readonly),
            );
        }
        (groups * 4, (acc0, acc1))
    }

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

    #[test]
    fn the_kernel_self_test_finds_no_mismatch_on_the_host() {
        assert_eq!(kernel_self_test(4000, 7), 0);
    }
}
