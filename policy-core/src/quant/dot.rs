//! The int8 dot product, the inner loop of the whole policy (368,200 multiply-accumulates per
//! step for the paper's network, over 99% of the work).
//!
//! On Cortex-M4/M7 (`target_feature = "dsp"`) it uses the DSP extension the way CMSIS-NN's
//! `arm_nn_mat_mult_kernel_s8` does: each 32-bit load brings four int8 values, `SXTB16` (and
//! `SXTB16 ... ROR #8`) sign-extends the even and odd bytes into two halfword lanes, and
//! `SMLAD` multiplies both lanes and adds them to the accumulator: 8 instructions per 4 MACs
//! instead of about 5 per MAC. Everywhere else it is a plain loop the compiler vectorises.
//! Both compute the same exact integer sum (|sum| < 2^31 by construction, see `super`).

/// `sum_i row[i] as i8 * x[i]`, over the shorter of the two.
#[cfg(not(all(target_arch = "arm", target_feature = "dsp")))]
#[inline]
pub(crate) fn dot_i8(row: &[u8], x: &[i8]) -> i32 {
    row.iter().zip(x).fold(0i32, |acc, (&w, &x)| acc.wrapping_add(i32::from(w as i8) * i32::from(x)))
}

/// `sum_i row[i] as i8 * x[i]`, over the shorter of the two, with SXTB16 + SMLAD.
#[cfg(all(target_arch = "arm", target_feature = "dsp"))]
#[inline]
pub(crate) fn dot_i8(row: &[u8], x: &[i8]) -> i32 {
    let n = row.len().min(x.len());
    let (row, x) = (row.get(..n).unwrap_or(&[]), x.get(..n).unwrap_or(&[]));
    let (w_words, w_tail) = row.as_chunks::<4>();
    let (x_words, x_tail) = x.as_chunks::<4>();
    let mut acc = 0i32;
    for (w, x) in w_words.iter().zip(x_words) {
        let w = u32::from_le_bytes(*w);
        let x = u32::from_le_bytes(x.map(|b| b as u8));
        acc = dsp::smlad(dsp::sxtb16(w), dsp::sxtb16(x), acc);
        acc = dsp::smlad(dsp::sxtb16_ror8(w), dsp::sxtb16_ror8(x), acc);
    }
    w_tail.iter().zip(x_tail).fold(acc, |acc, (&w, &x)| acc.wrapping_add(i32::from(w as i8) * i32::from(x)))
}

/// The three DSP instructions, as inline assembly (`core::arch::arm`'s intrinsics are not
/// stable). Each is pure register arithmetic: no memory, no stack, no flags but Q.
#[cfg(all(target_arch = "arm", target_feature = "dsp"))]
#[allow(unsafe_code)]
mod dsp {
    use core::arch::asm;

    /// Sign-extends bytes 0 and 2 of `x` into two halfwords.
    #[inline(always)]
    pub(super) fn sxtb16(x: u32) -> u32 {
        let r: u32;
        // SAFETY: register-only arithmetic.
        unsafe { asm!("sxtb16 {r}, {x}", r = lateout(reg) r, x = in(reg) x, options(pure, nomem, nostack)) };
        r
    }

    /// Sign-extends bytes 1 and 3 of `x` into two halfwords.
    #[inline(always)]
    pub(super) fn sxtb16_ror8(x: u32) -> u32 {
        let r: u32;
        // SAFETY: register-only arithmetic.
        unsafe {
            asm!("sxtb16 {r}, {x}, ror #8", r = lateout(reg) r, x = in(reg) x, options(pure, nomem, nostack))
        };
        r
    }

    /// `acc + a.lo * b.lo + a.hi * b.hi` on signed halfwords.
    #[inline(always)]
    pub(super) fn smlad(a: u32, b: u32, acc: i32) -> i32 {
        let r: i32;
        // SAFETY: register-only arithmetic (sets the sticky Q flag on overflow, read by no one).
        unsafe {
            asm!("smlad {r}, {a}, {b}, {acc}", r = lateout(reg) r, a = in(reg) a, b = in(reg) b, acc = in(reg) acc,
                options(pure, nomem, nostack))
        };
        r
    }
}
