//! Fixed-point tanh: Q3.12 in, Q15 out, by a 257-entry table over [0, 8] with linear
//! interpolation and odd symmetry.
//!
//! The table step is h = 1/32; linear interpolation of tanh errs by at most
//! h^2/8 * max|tanh''| = 0.77/8192 < 1e-4, below the Q15 output step (3.1e-5) times 4, and
//! far below the int8 hidden-activation step (1/128). The table is built at compile time by a
//! `const fn` from IEEE-754 basic operations only, so every build on every host produces the
//! same bits.

/// Table entries per unit of input: step 1/32.
const STEPS_PER_UNIT: i32 = 32;
/// Input Q3.12 units per table step: 4096 / 32.
const FRAC_BITS_PER_STEP: u32 = 7;
/// Largest Q15 value (tanh < 1 is stored at most as 32767).
pub const Q15_MAX: i32 = 32767;

/// `round(32768 * tanh(k / 32))`, k = 0..=256, clamped to [`Q15_MAX`].
pub const TANH_Q15: [i16; 257] = build_table();

/// e^x for x >= 0, by x = k ln 2 + r with |r| <= ln 2 / 2 and a 24-term Taylor series of e^r
/// (relative error below 1e-15 on [0, 20]).
const fn exp_nonnegative(x: f64) -> f64 {
    let k = (x / core::f64::consts::LN_2 + 0.5) as i32;
    let r = x - k as f64 * core::f64::consts::LN_2;
    let mut term = 1.0;
    let mut sum = 1.0;
    let mut n = 1;
    while n < 24 {
        term = term * r / n as f64;
        sum += term;
        n += 1;
    }
    let mut power = 1.0;
    let mut i = 0;
    while i < k {
        power *= 2.0;
        i += 1;
    }
    sum * power
}

// Evaluated at compile time only: an out-of-bounds index would be a build error, not a panic.
#[allow(clippy::indexing_slicing)]
const fn build_table() -> [i16; 257] {
    let mut table = [0i16; 257];
    let mut k = 0;
    while k < 257 {
        let x = k as f64 / STEPS_PER_UNIT as f64;
        let e = exp_nonnegative(2.0 * x);
        let t = (e - 1.0) / (e + 1.0);
        let q = (t * 32768.0 + 0.5) as i32;
        table[k] = if q > Q15_MAX { Q15_MAX as i16 } else { q as i16 };
        k += 1;
    }
    table
}

fn entry(k: usize) -> i32 {
    // k <= 256 by construction below; the fallback is the table's last value.
    TANH_Q15.get(k).map_or(Q15_MAX, |&t| i32::from(t))
}

/// tanh of a Q3.12 value (`x / 4096`), in Q15 (`y / 32768`), |y| <= 32767.
pub fn tanh_q12_to_q15(x: i32) -> i32 {
    let magnitude = x.unsigned_abs().min(Q15_MAX as u32);
    let k = (magnitude >> FRAC_BITS_PER_STEP) as usize;
    let frac = (magnitude & ((1 << FRAC_BITS_PER_STEP) - 1)) as i32;
    let (lo, hi) = (entry(k), entry(k + 1));
    let y = lo + (((hi - lo) * frac + (1 << (FRAC_BITS_PER_STEP - 1))) >> FRAC_BITS_PER_STEP);
    if x < 0 { -y } else { y }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_matches_std_tanh() {
        for (k, &t) in TANH_Q15.iter().enumerate() {
            let exact = (k as f64 / 32.0).tanh() * 32768.0;
            assert!((f64::from(t) - exact.min(32767.0)).abs() <= 0.5 + 1e-9, "k {k}: {t} vs {exact}");
        }
    }

    #[test]
    fn interpolated_tanh_is_within_four_q15_steps_everywhere() {
        let mut worst = 0.0f64;
        for x in -40000..=40000 {
            let got = f64::from(tanh_q12_to_q15(x)) / 32768.0;
            let exact = (f64::from(x.clamp(-32768, 32767)) / 4096.0).tanh();
            worst = worst.max((got - exact).abs());
        }
        assert!(worst < 4.0 / 32768.0, "worst error {worst}");
    }

    #[test]
    fn odd_and_monotonic() {
        let mut previous = i32::MIN;
        for x in -33000..33000 {
            let y = tanh_q12_to_q15(x);
            assert_eq!(y, -tanh_q12_to_q15(-x));
            assert!(y >= previous);
            previous = y;
        }
    }
}
