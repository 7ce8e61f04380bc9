//! Random-number helpers shared by the simulator and the learner: one normal sampler and one
//! seed mixer, so that every stream of the project is drawn the same way.

use rand::{Rng, RngExt};

/// A standard normal sample by the Box-Muller transform (exact, two uniforms per sample).
pub fn standard_normal(rng: &mut impl Rng) -> f64 {
    // 1 - u lies in (0, 1], so the logarithm is finite.
    let u1 = 1.0 - rng.random::<f64>();
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// The seed of stream `k` of a run seeded with `seed` (environment k of a batch, say):
/// SplitMix64's finaliser (Steele, Lea and Flood, "Fast splittable pseudorandom number
/// generators", OOPSLA 2014) of the seed and k, so nearby seeds and indices give unrelated
/// streams.
pub fn stream_seed(seed: u64, k: usize) -> u64 {
    let mut z = seed ^ (k as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn normal_samples_have_the_moments_of_a_standard_normal() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| standard_normal(&mut rng)).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        let kurtosis = xs.iter().map(|x| (x - mean).powi(4)).sum::<f64>() / n as f64 / var.powi(2);
        // Standard errors: 1/sqrt(n) = 0.0022 for the mean, sqrt(2/n) = 0.0032 for the
        // variance, sqrt(24/n) = 0.011 for the kurtosis (3 for a normal); 4 of each allowed.
        assert!(mean.abs() < 0.009, "mean {mean}");
        assert!((var - 1.0).abs() < 0.013, "variance {var}");
        assert!((kurtosis - 3.0).abs() < 0.044, "kurtosis {kurtosis}");
    }

    #[test]
    fn stream_seeds_match_splitmix64() {
        // SplitMix64 seeded with 0 outputs 0xE220A8397B1DCDAF first: its state after one step
        // is the golden-ratio increment, which is what k = 1 and seed 0 mix here.
        assert_eq!(stream_seed(0, 1), 0xE220_A839_7B1D_CDAF);
        assert_ne!(stream_seed(1, 0), stream_seed(0, 1));
    }
}
