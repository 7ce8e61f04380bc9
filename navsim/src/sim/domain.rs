//! Domain randomisation: where the real robot differs from the simulator, drawn anew for every
//! training episode so that the policy cannot rely on the simulator's perfection. Evaluation
//! uses [`Domain::OFF`] and stays deterministic.
//!
//! What varies, and why:
//! - **range noise**: the UTM-30LX is accurate to +-30 mm within 10 m (Hokuyo UTM-30LX
//!   specification); Stage's ranger is exact;
//! - **error readings**: a Hokuyo reports error codes (1-5 mm, docs/scip2.md) on edges, dark
//!   or shiny surfaces; the observation pipeline pools them as obstacles at 0 m
//!   (`policy_core::obs`), here as NaN (REP 117 "erroneous measurement"), which it treats the
//!   same;
//! - **no return**: glass and black surfaces return nothing (+inf, pooled as the maximum
//!   range, i.e. free);
//! - **latency**: the command reaches the base up to a few 20 ms sub-steps late (scan age, the
//!   serial link); meanwhile the previous command goes on;
//! - **speed limit**: bases run with speed limits below the Kobuki's 0.7 m/s.

use super::robot::MAX_LINEAR;
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

/// Ranges (low, high) from which each episode draws its imperfections uniformly.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Domain {
    /// Standard deviation of additive Gaussian range noise, metres.
    pub range_std: [f64; 2],
    /// Probability that a beam reads an error (NaN).
    pub error_rate: [f64; 2],
    /// Probability that a beam returns nothing (+inf).
    pub no_return_rate: [f64; 2],
    /// Sub-steps of 20 ms for which the previous command still drives the base.
    pub latency_substeps: [usize; 2],
    /// The base's speed limit, m/s.
    pub speed_limit: [f64; 2],
}

impl Domain {
    /// No randomisation: the simulator as it is (the seed's Stage setting, and every evaluation).
    pub const OFF: Domain = Domain {
        range_std: [0.0; 2],
        error_rate: [0.0; 2],
        no_return_rate: [0.0; 2],
        latency_substeps: [0; 2],
        speed_limit: [MAX_LINEAR; 2],
    };

    /// A real TurtleBot2 with a UTM-30LX, as the building recipe trains for: noise up to the
    /// sensor's 30 mm accuracy read as 2 sigma, up to 0.1% error beams (each pools its whole
    /// 5 deg sector to 0 m, so at most about 0.7 sectors of 36 per scan read a phantom
    /// obstacle), up to 0.5% missing beams, up to 60 ms of latency (three 20 ms sub-steps),
    /// speed limits from 0.5 m/s up.
    pub const REAL_ROBOT: Domain = Domain {
        range_std: [0.0, 0.015],
        error_rate: [0.0, 0.001],
        no_return_rate: [0.0, 0.005],
        latency_substeps: [0, 3],
        speed_limit: [0.5, MAX_LINEAR],
    };

    /// Whether anything varies or differs from the simulator.
    pub fn is_off(&self) -> bool {
        *self == Domain::OFF
    }

    /// One episode's imperfections. Only ranges that vary consume randomness, so
    /// [`Domain::OFF`] draws [`Imperfections::NONE`] without touching `rng`.
    pub fn draw(&self, rng: &mut impl Rng) -> Imperfections {
        let mut uniform = |[lo, hi]: [f64; 2]| if hi > lo { rng.random_range(lo..=hi) } else { lo };
        let range_std = uniform(self.range_std);
        let error_rate = uniform(self.error_rate);
        let no_return_rate = uniform(self.no_return_rate);
        let speed_limit = uniform(self.speed_limit);
        let [lo, hi] = self.latency_substeps;
        let latency_substeps = if hi > lo { rng.random_range(lo..=hi) } else { lo };
        Imperfections { range_std, error_rate, no_return_rate, latency_substeps, speed_limit }
    }
}

impl Default for Domain {
    fn default() -> Self {
        Domain::OFF
    }
}

/// The imperfections of one episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Imperfections {
    /// Range noise standard deviation, metres.
    pub range_std: f64,
    /// Probability of an error reading per beam.
    pub error_rate: f64,
    /// Probability of no return per beam.
    pub no_return_rate: f64,
    /// Sub-steps of latency.
    pub latency_substeps: usize,
    /// Speed limit, m/s.
    pub speed_limit: f64,
}

impl Imperfections {
    /// None at all.
    pub const NONE: Imperfections = Imperfections {
        range_std: 0.0,
        error_rate: 0.0,
        no_return_rate: 0.0,
        latency_substeps: 0,
        speed_limit: MAX_LINEAR,
    };

    /// Whether any beam may change.
    pub fn touches_scan(&self) -> bool {
        self.range_std > 0.0 || self.error_rate > 0.0 || self.no_return_rate > 0.0
    }

    /// Applies the scan imperfections to `ranges` (readings at or beyond `max_range` are
    /// no-returns already and get no noise).
    pub fn apply_to_scan(&self, ranges: &mut [f32], max_range: f32, rng: &mut impl Rng) {
        for r in ranges {
            let u: f64 = rng.random();
            if u < self.error_rate {
                *r = f32::NAN;
            } else if u < self.error_rate + self.no_return_rate {
                *r = f32::INFINITY;
            } else if self.range_std > 0.0 && *r < max_range {
                let noise = self.range_std * crate::rng::standard_normal(rng);
                *r = (f64::from(*r) + noise).max(0.0) as f32;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn draws_stay_in_their_ranges_and_off_draws_nothing() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let d = Domain::REAL_ROBOT;
        let draws: Vec<Imperfections> = (0..2000).map(|_| d.draw(&mut rng)).collect();
        for i in &draws {
            assert!((0.0..=0.015).contains(&i.range_std) && (0.5..=MAX_LINEAR).contains(&i.speed_limit));
            assert!(i.error_rate <= 0.001 && i.no_return_rate <= 0.005 && i.latency_substeps <= 3);
        }
        // Uniform: every latency from 0 to 3 about a quarter of the time.
        for k in 0..=3 {
            let share = draws.iter().filter(|i| i.latency_substeps == k).count() as f64 / 2000.0;
            assert!((share - 0.25).abs() < 0.04, "latency {k}: {share}");
        }
        assert_eq!(Domain::OFF.draw(&mut rng), Imperfections::NONE);
        assert!(Domain::OFF.is_off() && !Domain::REAL_ROBOT.is_off());
    }

    #[test]
    fn scan_imperfections_have_the_asked_rates_and_spread() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let n = 100_000;
        let mut ranges = vec![2.0f32; n];
        let i =
            Imperfections { range_std: 0.02, error_rate: 0.01, no_return_rate: 0.02, ..Imperfections::NONE };
        i.apply_to_scan(&mut ranges, 30.0, &mut rng);
        let errors = ranges.iter().filter(|r| r.is_nan()).count() as f64 / n as f64;
        let missing = ranges.iter().filter(|r| r.is_infinite()).count() as f64 / n as f64;
        // Binomial standard deviations: 0.0003 and 0.00044.
        assert!((errors - 0.01).abs() < 0.0015 && (missing - 0.02).abs() < 0.002, "{errors} {missing}");
        let noisy: Vec<f64> = ranges.iter().filter(|r| r.is_finite()).map(|&r| f64::from(r) - 2.0).collect();
        let mean = noisy.iter().sum::<f64>() / noisy.len() as f64;
        let std = (noisy.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / noisy.len() as f64).sqrt();
        assert!(mean.abs() < 0.0005 && (std - 0.02).abs() < 0.0005, "mean {mean} std {std}");
        // Beyond the maximum range nothing is added.
        let mut far = vec![30.0f32; 100];
        Imperfections { range_std: 0.5, ..Imperfections::NONE }.apply_to_scan(&mut far, 30.0, &mut rng);
        assert!(far.iter().all(|&r| r == 30.0));
    }
}
