//! Deadlock escape: when the policy's commands stop moving the robot, add noise to them for a
//! while, as the policy was trained with.
//!
//! The robot runs the mean of the trained Gaussian policy, a memoryless function of the scan
//! and the target. In front of a wall between it and the target, or a doorway it could pass
//! on either side, that mean can sit on the boundary between two ways out, and the closed
//! loop then holds the robot there: it either stands still (v and omega near 0) or chatters,
//! the command flipping to its opposite every 0.2 s period so that each step undoes the last
//! (the failure study's oscillation timeouts, `results/failure-study/`). The policy never
//! learnt to leave such a state because in training its actions were sampled, and the noise
//! took it out. This layer gives that noise back, only where it is missing: it watches the
//! commands the controller sends (after the safety field, so that a robot the field holds in
//! front of an obstacle while the policy pushes on is caught too), and when the distance and
//! the angle they command over the last [`EscapeConfig::window`] periods both net to almost
//! nothing, it adds zero-mean Gaussian noise to the next [`EscapeConfig::duration`] policy
//! commands.
//!
//! Everything is deterministic: the noise comes from a SplitMix64 stream (Steele, Lea and
//! Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014; the constants of
//! Vigna's reference `splitmix64.c`) seeded by [`EscapeConfig::seed`] and restarted by
//! [`Escape::reset`] at each new goal, so a run repeats exactly. The safety field comes after
//! this layer in the controller, so no noise can drive the robot closer to an obstacle than
//! the field allows.

/// Longest window, periods: the command history is a fixed array of this length.
pub const MAX_WINDOW: usize = 32;

/// The escape's parameters; [`EscapeConfig::KOBUKI`] is the one measured (`weights/MANIFEST.md`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EscapeConfig {
    /// Control periods looked back over, 1..=[`MAX_WINDOW`].
    pub window: usize,
    /// Net distance the window's commands must drive for the robot not to be stuck, m.
    pub min_travel: f32,
    /// Net angle the window's commands must turn for the robot not to be stuck, rad.
    pub min_turn: f32,
    /// Control periods an escape lasts.
    pub duration: usize,
    /// Standard deviations of the noise added to v (m/s) and omega (rad/s) during an escape.
    pub noise_std: [f32; 2],
    /// Seed of the noise stream.
    pub seed: u64,
    /// The control period, s.
    pub period: f32,
}

impl EscapeConfig {
    /// For the Kobuki at 5 Hz: stuck when 2 s of commands (10 periods) net less than 5 cm
    /// and 0.2 rad (11 deg), then 2 s of noise of 0.1 m/s and 0.2 rad/s. The deadlocks it is
    /// for move the robot by a few centimetres at most (chatter of 0.03-0.19 m/s for one
    /// 0.2 s period, then the same back); the noise is about a fifth of the trained policy's
    /// std (0.5 m/s, 0.75 rad/s), the order of the chatter itself. Measured with the
    /// default's policy against stds of half and double this (`weights/MANIFEST.md`).
    pub const KOBUKI: EscapeConfig = EscapeConfig {
        window: 10,
        min_travel: 0.05,
        min_turn: 0.2,
        duration: 10,
        noise_std: [0.1, 0.2],
        seed: 0x5EED,
        period: 0.2,
    };

    /// Checks the parameters.
    pub fn check(&self) -> Result<(), EscapeConfigError> {
        if !(1..=MAX_WINDOW).contains(&self.window) {
            return Err(EscapeConfigError::Window);
        }
        let thresholds = [self.min_travel, self.min_turn, self.period];
        if !thresholds.iter().all(|t| t.is_finite() && *t > 0.0) {
            return Err(EscapeConfigError::Threshold);
        }
        if !self.noise_std.iter().all(|s| s.is_finite() && *s >= 0.0) {
            return Err(EscapeConfigError::NoiseStd);
        }
        Ok(())
    }
}

/// An [`EscapeConfig`] that cannot be used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum EscapeConfigError {
    /// `window` is 0 or more than [`MAX_WINDOW`].
    Window,
    /// `min_travel`, `min_turn` or `period` is not a positive finite number.
    Threshold,
    /// A noise std is negative or not finite.
    NoiseStd,
}

impl core::fmt::Display for EscapeConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            EscapeConfigError::Window => write!(f, "escape window must be 1 to {MAX_WINDOW} periods"),
            EscapeConfigError::Threshold => {
                write!(f, "escape travel, turn and period must be positive finite numbers")
            }
            EscapeConfigError::NoiseStd => write!(f, "escape noise stds must be finite and not negative"),
        }
    }
}

impl core::error::Error for EscapeConfigError {}

/// SplitMix64: one 64-bit state, one output per step (Vigna's reference constants).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform number in (0, 1]: the top 24 bits, plus one, over 2^24 (exact in f32).
    fn unit(&mut self) -> f32 {
        ((self.next_u64() >> 40) as f32 + 1.0) / 16_777_216.0
    }

    /// Two independent standard normal numbers (Box and Muller 1958).
    fn normal_pair(&mut self) -> [f32; 2] {
        let (u1, u2) = (self.unit(), self.unit());
        let r = libm::sqrtf(-2.0 * libm::logf(u1));
        let a = 2.0 * core::f32::consts::PI * u2;
        [r * libm::cosf(a), r * libm::sinf(a)]
    }
}

/// What the escape did to a command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Escaped {
    /// Linear speed passed on, m/s.
    pub v: f32,
    /// Angular speed passed on, rad/s.
    pub omega: f32,
    /// Whether noise was added.
    pub escaping: bool,
}

/// The escape's state: the last commands it passed on and the noise stream.
#[derive(Clone, Debug, PartialEq)]
pub struct Escape {
    config: EscapeConfig,
    /// Ring buffer of the last `window` commands passed on.
    history: [[f32; 2]; MAX_WINDOW],
    /// Commands in `history` (at most `window`).
    filled: usize,
    /// Where the next command goes in `history`.
    next: usize,
    /// Periods of the current escape still to come.
    remaining: usize,
    noise: SplitMix64,
}

impl Escape {
    /// An escape with no history.
    pub fn new(config: EscapeConfig) -> Result<Self, EscapeConfigError> {
        config.check()?;
        Ok(Escape::fresh(config))
    }

    fn fresh(config: EscapeConfig) -> Self {
        Escape {
            config,
            history: [[0.0; 2]; MAX_WINDOW],
            filled: 0,
            next: 0,
            remaining: 0,
            noise: SplitMix64(config.seed),
        }
    }

    /// The parameters.
    pub fn config(&self) -> &EscapeConfig {
        &self.config
    }

    /// Forgets the history, ends any escape and restarts the noise stream: for a new goal.
    pub fn reset(&mut self) {
        *self = Escape::fresh(self.config);
    }

    /// Whether the window is full and its commands net less than both thresholds.
    fn stuck(&self) -> bool {
        if self.filled < self.config.window {
            return false;
        }
        let [travel, turn] = self
            .history
            .iter()
            .take(self.config.window)
            .fold([0.0f32; 2], |[d, a], [v, w]| [d + v * self.config.period, a + w * self.config.period]);
        libm::fabsf(travel) < self.config.min_travel && libm::fabsf(turn) < self.config.min_turn
    }

    /// The command to pass on for the policy's (v, omega): with noise while an escape runs
    /// (one starts when the last `window` commands [recorded](Escape::record) were stuck),
    /// unchanged otherwise. Non-finite input is passed on unchanged: the caller stops on it.
    pub fn perturb(&mut self, v: f32, omega: f32) -> Escaped {
        if !(v.is_finite() && omega.is_finite()) {
            return Escaped { v, omega, escaping: false };
        }
        if self.remaining == 0 && self.stuck() {
            self.remaining = self.config.duration;
        }
        if self.remaining == 0 {
            return Escaped { v, omega, escaping: false };
        }
        self.remaining = self.remaining.saturating_sub(1);
        let [zv, zw] = self.noise.normal_pair();
        let [sv, sw] = self.config.noise_std;
        Escaped { v: v + sv * zv, omega: omega + sw * zw, escaping: true }
    }

    /// Records the command sent this period, after every later layer: a robot that the
    /// safety field holds in front of an obstacle while the policy pushes on is stuck too.
    /// A non-finite command is not recorded.
    pub fn record(&mut self, v: f32, omega: f32) {
        if !(v.is_finite() && omega.is_finite()) {
            return;
        }
        // Indexing that cannot panic: `next` < `window` <= MAX_WINDOW by construction.
        if let Some(slot) = self.history.get_mut(self.next) {
            *slot = [v, omega];
        }
        self.next = if self.next + 1 >= self.config.window { 0 } else { self.next + 1 };
        self.filled = (self.filled + 1).min(self.config.window);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn escape() -> Escape {
        Escape::new(EscapeConfig::KOBUKI).unwrap()
    }

    /// One period with nothing after the escape: what it passes on is what is sent.
    fn apply(e: &mut Escape, v: f32, omega: f32) -> Escaped {
        let out = e.perturb(v, omega);
        e.record(out.v, out.omega);
        out
    }

    #[test]
    fn the_noise_stream_is_splitmix64() {
        // Computed with an independent big-integer implementation of Vigna's splitmix64.c;
        // seed 0's first output is the reference's published 0xE220A8397B1DCDAF.
        let mut s = SplitMix64(0);
        assert_eq!(
            [s.next_u64(), s.next_u64(), s.next_u64()],
            [0xE220_A839_7B1D_CDAF, 0x6E78_9E6A_A1B9_65F4, 0x06C4_5D18_8009_454F]
        );
        let mut s = SplitMix64(0x5EED);
        assert_eq!([s.next_u64(), s.next_u64()], [0x09F1_FD9D_03F0_A9B4, 0x5532_7416_1BBF_8475]);
    }

    #[test]
    fn the_noise_is_standard_normal() {
        let mut s = SplitMix64(7);
        let n = 20_000;
        let (mut sum, mut squares, mut beyond_two) = (0.0f64, 0.0f64, 0usize);
        for _ in 0..n / 2 {
            for z in s.normal_pair() {
                let z = f64::from(z);
                sum += z;
                squares += z * z;
                beyond_two += usize::from(z.abs() > 2.0);
            }
        }
        let mean = sum / n as f64;
        let var = squares / n as f64 - mean * mean;
        // Standard errors at n = 20,000: 0.007 for the mean, 0.01 for the variance; the
        // normal's P(|z| > 2) = 0.0455, standard error 0.0015.
        assert!(mean.abs() < 0.03, "{mean}");
        assert!((var - 1.0).abs() < 0.04, "{var}");
        assert!((beyond_two as f64 / n as f64 - 0.0455).abs() < 0.006, "{beyond_two}");
    }

    #[test]
    fn chatter_and_standstill_start_an_escape_of_the_configured_length() {
        // The failure study's chatter: (0.15, -0.3) then its opposite, every period.
        for (a, b) in [([0.15f32, -0.3f32], [-0.15f32, 0.3f32]), ([0.0, 0.0], [0.0, 0.0])] {
            let mut e = escape();
            for k in 0..10 {
                let [v, w] = if k % 2 == 0 { a } else { b };
                assert_eq!(apply(&mut e, v, w), Escaped { v, omega: w, escaping: false }, "period {k}");
            }
            // The 10 commands net 0 m and 0 rad: the next 10 are perturbed.
            let mut perturbed = 0;
            for k in 10..20 {
                let [v, w] = if k % 2 == 0 { a } else { b };
                let out = apply(&mut e, v, w);
                assert!(out.escaping, "period {k}");
                perturbed += usize::from(out.v != v || out.omega != w);
            }
            assert_eq!(perturbed, 10);
        }
    }

    #[test]
    fn driving_turning_in_place_and_slow_progress_are_left_alone() {
        // Per period 0.2 s: 0.03 m/s nets 0.06 m over 2 s (above 0.05 m); a turn in place at
        // 0.2 rad/s nets 0.4 rad (above 0.2 rad).
        for [v, w] in [[0.3f32, 0.0f32], [0.0, 0.2], [0.03, 0.0], [-0.1, 0.5], [0.0, -1.0]] {
            let mut e = escape();
            for k in 0..100 {
                assert_eq!(
                    apply(&mut e, v, w),
                    Escaped { v, omega: w, escaping: false },
                    "{v} {w} period {k}"
                );
            }
        }
        // Just below both thresholds: 0.024 m/s nets 0.048 m, 0.09 rad/s nets 0.18 rad.
        let mut e = escape();
        for _ in 0..10 {
            apply(&mut e, 0.024, 0.09);
        }
        assert!(apply(&mut e, 0.024, 0.09).escaping);
    }

    #[test]
    fn noise_has_the_configured_std_and_none_with_zero_std() {
        let mut e = Escape::new(EscapeConfig { duration: 1_000_000, ..EscapeConfig::KOBUKI }).unwrap();
        for _ in 0..10 {
            apply(&mut e, 0.0, 0.0);
        }
        let n = 20_000;
        let mut squares = [0.0f64; 2];
        for _ in 0..n {
            let out = apply(&mut e, 0.0, 0.0);
            assert!(out.escaping);
            squares[0] += f64::from(out.v).powi(2);
            squares[1] += f64::from(out.omega).powi(2);
        }
        let std = squares.map(|s| (s / n as f64).sqrt());
        assert!((std[0] - 0.1).abs() < 0.003 && (std[1] - 0.2).abs() < 0.006, "{std:?}");
        let mut quiet = Escape::new(EscapeConfig { noise_std: [0.0; 2], ..EscapeConfig::KOBUKI }).unwrap();
        for _ in 0..30 {
            let out = apply(&mut quiet, 0.0, 0.0);
            assert_eq!((out.v, out.omega), (0.0, 0.0));
        }
    }

    #[test]
    fn reset_forgets_the_history_and_repeats_the_noise() {
        let mut e = escape();
        let run = |e: &mut Escape| -> [Escaped; 20] { core::array::from_fn(|_| apply(e, 0.0, 0.0)) };
        let first = run(&mut e);
        e.reset();
        assert_eq!(run(&mut e), first);
        // Half a stuck window, a reset, half again: no escape, the window starts over.
        let mut e = escape();
        for _ in 0..9 {
            apply(&mut e, 0.0, 0.0);
        }
        e.reset();
        for _ in 0..9 {
            assert!(!apply(&mut e, 0.0, 0.0).escaping);
        }
    }

    #[test]
    fn bad_parameters_and_non_finite_commands_are_refused() {
        let k = EscapeConfig::KOBUKI;
        assert_eq!(Escape::new(EscapeConfig { window: 0, ..k }).unwrap_err(), EscapeConfigError::Window);
        assert_eq!(Escape::new(EscapeConfig { window: 33, ..k }).unwrap_err(), EscapeConfigError::Window);
        for bad in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            assert_eq!(
                Escape::new(EscapeConfig { min_travel: bad, ..k }).unwrap_err(),
                EscapeConfigError::Threshold
            );
            assert_eq!(
                Escape::new(EscapeConfig { period: bad, ..k }).unwrap_err(),
                EscapeConfigError::Threshold
            );
        }
        for bad in [-0.1, f32::NAN] {
            let config = EscapeConfig { noise_std: [0.1, bad], ..k };
            assert_eq!(Escape::new(config).unwrap_err(), EscapeConfigError::NoiseStd);
        }
        let mut e = escape();
        for _ in 0..10 {
            apply(&mut e, 0.0, 0.0);
        }
        // NaN is passed on for the caller to stop on, not recorded, and does not use up the
        // escape.
        let out = apply(&mut e, f32::NAN, 0.0);
        assert!(out.v.is_nan() && !out.escaping);
        assert!(apply(&mut e, 0.0, 0.0).escaping);
    }
}
