//! GPTQ rounding of a layer's int8 weights (Frantar et al., "GPTQ: Accurate Post-Training
//! Quantization for Generative Pre-trained Transformers", ICLR 2023, Algorithm 1): instead of
//! rounding each weight to its nearest step, the weights of a row are rounded one after the
//! other, and each rounding error is compensated on the row's weights not yet rounded, so as to
//! keep the layer's pre-activations on calibration inputs X where they were. The measure is
//! (w - q)^T H (w - q) with H = X^T X / n, the error of one output over the calibration set.
//!
//! Why: per-channel nearest rounding of the default policy's weights alone moved its outputs by
//! a mean 0.60% of v's range and 1.65% of omega's on its own states; GPTQ's codes, 0.14% and
//! 0.16% (`weights/MANIFEST.md`). Same scales, same file, same runtime: only the codes differ.

use nalgebra::{Cholesky, DMatrix};

/// Damping added to H's diagonal, as a share of its mean diagonal: GPTQ's λ = 1% (Sec. 4,
/// "Cholesky reformulation"), which keeps H invertible when calibration inputs are collinear.
pub const DAMPING: f64 = 0.01;

/// Largest int8 code (symmetric: -128 unused, as in `policy_core::quant`).
const CODE_MAX: f64 = 127.0;

/// The weights of each row as multiples of the row's `scale` (row-major `codes`, like
/// `weights`), chosen by GPTQ on `inputs` (one calibration input of the layer each, as the
/// quantised network computes it). `None` when the inputs carry no information (none given,
/// or all zero): then every rounding gives the same error and nearest rounding is kept.
pub fn codes(weights: &[f32], width: usize, scales: &[f32], inputs: &[Vec<f64>]) -> Option<Vec<i8>> {
    let hinv_factor = inverse_hessian_factor(width, inputs)?;
    let mut codes = Vec::with_capacity(weights.len());
    for (row, &scale) in weights.chunks_exact(width).zip(scales) {
        let scale = f64::from(scale);
        let mut w: Vec<f64> = row.iter().map(|&x| f64::from(x)).collect();
        for i in 0..width {
            let q = (w[i] / scale).round().clamp(-CODE_MAX, CODE_MAX);
            codes.push(q as i8);
            // Algorithm 1: err = (w_i - q_i) / [U]_ii; w_j -= err [U]_ij for the j after i,
            // U being the upper Cholesky factor of H^-1 (here the transpose of its lower one).
            let err = (w[i] - q * scale) / hinv_factor[(i, i)];
            for j in i + 1..width {
                w[j] -= err * hinv_factor[(j, i)];
            }
        }
    }
    Some(codes)
}

/// L, lower triangular with H^-1 = L L^T, for H = X^T X / n + DAMPING * mean(diag) * I.
fn inverse_hessian_factor(width: usize, inputs: &[Vec<f64>]) -> Option<DMatrix<f64>> {
    if inputs.is_empty() || width == 0 {
        return None;
    }
    let x = DMatrix::from_fn(inputs.len(), width, |r, c| inputs[r].get(c).copied().unwrap_or(0.0));
    let mut h = x.tr_mul(&x) / inputs.len() as f64;
    let mean_diagonal = h.diagonal().mean();
    if !(mean_diagonal.is_finite() && mean_diagonal > 0.0) {
        return None;
    }
    for i in 0..width {
        h[(i, i)] += DAMPING * mean_diagonal;
    }
    // Damped, H is positive definite; a failure would mean non-finite inputs.
    let inverse = Cholesky::new(h)?.inverse();
    Some(Cholesky::new(inverse)?.unpack())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn damped_hessian(width: usize, inputs: &[Vec<f64>]) -> DMatrix<f64> {
        let mut h = DMatrix::zeros(width, width);
        for x in inputs {
            let x = DVector::from_column_slice(x);
            h += &x * x.transpose();
        }
        h /= inputs.len() as f64;
        let mean = h.diagonal().mean();
        for i in 0..width {
            h[(i, i)] += DAMPING * mean;
        }
        h
    }

    /// The definition GPTQ computes quickly: weights rounded in order, and after each rounding
    /// the weights not yet rounded set to the minimiser of (w - w0)^T H (w - w0) with the
    /// rounded ones held at their codes, by a direct linear solve of
    /// H_FF (w_F - w0_F) = -H_FQ (q_Q - w0_Q) (no Cholesky factor of H^-1 involved).
    fn sequential_least_squares(row: &[f64], scale: f64, h: &DMatrix<f64>) -> Vec<i8> {
        let d = row.len();
        let mut fixed: Vec<f64> = Vec::new();
        let mut codes = Vec::new();
        for i in 0..d {
            let free: Vec<usize> = (i..d).collect();
            let h_ff = DMatrix::from_fn(free.len(), free.len(), |a, b| h[(free[a], free[b])]);
            let rhs = DVector::from_fn(free.len(), |a, _| {
                -(0..i).map(|q| h[(free[a], q)] * (fixed[q] - row[q])).sum::<f64>()
            });
            let delta = h_ff.lu().solve(&rhs).expect("H is positive definite");
            let wi = row[i] + delta[0];
            let q = (wi / scale).round().clamp(-CODE_MAX, CODE_MAX);
            codes.push(q as i8);
            fixed.push(q * scale);
        }
        codes
    }

    fn correlated_inputs(n: usize, d: usize, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
        let mix: Vec<Vec<f64>> =
            (0..d).map(|_| (0..3).map(|_| rng.random_range(-1.0..1.0)).collect()).collect();
        (0..n)
            .map(|_| {
                let z: Vec<f64> = (0..3).map(|_| rng.random_range(-1.0..1.0)).collect();
                mix.iter().map(|m| m.iter().zip(&z).map(|(a, b)| a * b).sum::<f64>().tanh()).collect()
            })
            .collect()
    }

    #[test]
    fn codes_equal_the_sequential_least_squares_definition() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let (rows, d) = (4, 9);
        let inputs = correlated_inputs(60, d, &mut rng);
        let weights: Vec<f32> = (0..rows * d).map(|_| rng.random_range(-0.8f32..0.8)).collect();
        // Coarse steps, so that compensation changes many codes away from nearest rounding.
        let scales: Vec<f32> =
            weights.chunks_exact(d).map(|r| policy_core::quant::weight_scale(r) * 20.0).collect();
        let got = codes(&weights, d, &scales, &inputs).unwrap();
        let h = damped_hessian(d, &inputs);
        let mut differ_from_nearest = 0;
        for (r, row) in weights.chunks_exact(d).enumerate() {
            let row: Vec<f64> = row.iter().map(|&w| f64::from(w)).collect();
            let want = sequential_least_squares(&row, f64::from(scales[r]), &h);
            assert_eq!(&got[r * d..(r + 1) * d], want.as_slice(), "row {r}");
            differ_from_nearest += row
                .iter()
                .zip(&want)
                .filter(|(w, q)| (*w / f64::from(scales[r])).round() as i8 != **q)
                .count();
        }
        assert!(differ_from_nearest > 0, "the case must exercise the compensation");
    }

    #[test]
    fn codes_lower_the_pre_activation_error_of_nearest_rounding() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let (rows, d) = (6, 40);
        let inputs = correlated_inputs(400, d, &mut rng);
        let weights: Vec<f32> = (0..rows * d).map(|_| rng.random_range(-0.5f32..0.5)).collect();
        let scales: Vec<f32> = weights.chunks_exact(d).map(policy_core::quant::weight_scale).collect();
        let gptq = codes(&weights, d, &scales, &inputs).unwrap();
        let error = |codes: &dyn Fn(usize) -> f64| {
            let mut sum = 0.0;
            for x in &inputs {
                for r in 0..rows {
                    let e: f64 = (0..d)
                        .map(|i| {
                            (f64::from(weights[r * d + i]) - codes(r * d + i) * f64::from(scales[r])) * x[i]
                        })
                        .sum();
                    sum += e * e;
                }
            }
            sum
        };
        let nearest = error(&|k| (f64::from(weights[k]) / f64::from(scales[k / d])).round());
        let ours = error(&|k| f64::from(gptq[k]));
        assert!(ours < 0.5 * nearest, "GPTQ {ours} against nearest {nearest}");
    }

    #[test]
    fn no_information_keeps_nearest_rounding() {
        assert_eq!(codes(&[0.5, -0.25], 2, &[0.5 / 127.0], &[]), None);
        assert_eq!(codes(&[0.5, -0.25], 2, &[0.5 / 127.0], &[vec![0.0, 0.0]]), None);
    }
}
