//! Host-side parameters of a dense network, row-major like the weights file.

use navsim::rng::standard_normal;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The paper's policy: 38 inputs (36 sectors + target), 1000-300-100 tanh, 2 outputs
/// (seed `scripts/algo/cpo.py` l.37-40, `train_cpo.py` l.69-72).
pub const PAPER_LAYER_SIZES: [usize; 5] = [38, 1000, 300, 100, 2];

/// One dense layer: `outputs` x `inputs` weights, row-major, and `outputs` biases.
#[derive(Clone, Debug, PartialEq)]
pub struct Dense {
    /// Input width.
    pub inputs: usize,
    /// Row-major weights.
    pub weights: Vec<f32>,
    /// Biases.
    pub bias: Vec<f32>,
}

/// A multi-layer perceptron's parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct MlpParams {
    /// Layers, first hidden layer first.
    pub layers: Vec<Dense>,
}

impl MlpParams {
    /// He initialisation, W ~ N(0, 2 / fan_in), b = 0, as the seed initialises RL from scratch
    /// (`cpo.py` l.49-53). ChaCha8 keeps a seed's weights the same across platforms and
    /// `rand` versions.
    pub fn he_init(sizes: &[usize], seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let layers = sizes
            .windows(2)
            .map(|pair| {
                let (inputs, outputs) = (pair[0], pair[1]);
                let std = (2.0 / inputs as f64).sqrt();
                let weights =
                    (0..inputs * outputs).map(|_| (std * standard_normal(&mut rng)) as f32).collect();
                Dense { inputs, weights, bias: vec![0.0; outputs] }
            })
            .collect();
        MlpParams { layers }
    }

    /// Layer widths, input first.
    pub fn sizes(&self) -> Vec<usize> {
        let mut sizes: Vec<usize> = self.layers.iter().map(|l| l.inputs).take(1).collect();
        sizes.extend(self.layers.iter().map(|l| l.bias.len()));
        sizes
    }
}

impl MlpParams {
    /// A hand-made "go to the target" baseline on the paper's 38 inputs, blind to the laser:
    /// hidden unit 0 reads the target bearing (input 36), unit 1 the target distance (input
    /// 37); omega = tanh(2 tanh(3 bearing/pi)) rad/s, and v falls from 0.3 m/s far away to
    /// about 0.05 m/s at the target (with the seed's ranges v in [0, 1], omega in [-1, 1]).
    /// It reaches targets in open space and hits whatever is in the way: a reference point
    /// for the SIL harness and the evaluation, not a navigation policy.
    pub fn homing_baseline() -> Self {
        let mut w0 = vec![0.0f32; 2 * 38];
        w0[36] = 3.0;
        w0[38 + 37] = 1.0;
        MlpParams {
            layers: vec![
                Dense { inputs: 38, weights: w0, bias: vec![0.0, 0.0] },
                // v: tanh(-1.375 h1 - 0.424) is -0.4 (0.3 m/s) at h1 = 0 and -0.9 (0.05 m/s)
                // at h1 = tanh(1); omega: tanh(2 h0).
                Dense { inputs: 2, weights: vec![0.0, -1.375, 2.0, 0.0], bias: vec![-0.424, 0.0] },
            ],
        }
    }

    /// Forward pass in f64: the activations of every layer, the output layer's tanh values last.
    /// `relu` selects the hidden activation (tanh otherwise). A reference for the runtimes and
    /// the source of int8 calibration statistics.
    pub fn forward_f64(&self, input: &[f32], relu: bool) -> Vec<Vec<f64>> {
        let mut x: Vec<f64> = input.iter().map(|&v| f64::from(v)).collect();
        let mut activations = Vec::with_capacity(self.layers.len());
        for (index, layer) in self.layers.iter().enumerate() {
            let hidden = index + 1 < self.layers.len();
            let y: Vec<f64> = layer
                .weights
                .chunks_exact(layer.inputs)
                .zip(&layer.bias)
                .map(|(row, &b)| {
                    let z = f64::from(b) + row.iter().zip(&x).map(|(&w, &xi)| f64::from(w) * xi).sum::<f64>();
                    if hidden && relu { z.max(0.0) } else { z.tanh() }
                })
                .collect();
            activations.push(y.clone());
            x = y;
        }
        activations
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn he_init_has_the_right_shapes_and_variance() {
        let params = MlpParams::he_init(&PAPER_LAYER_SIZES, 3);
        assert_eq!(params.sizes(), PAPER_LAYER_SIZES);
        let w = &params.layers[1].weights; // 1000 -> 300: 300,000 samples of N(0, 0.002)
        let mean = w.iter().map(|&x| f64::from(x)).sum::<f64>() / w.len() as f64;
        let var = w.iter().map(|&x| (f64::from(x) - mean).powi(2)).sum::<f64>() / w.len() as f64;
        assert!(mean.abs() < 3.0 * (0.002f64 / 300_000.0).sqrt(), "mean {mean}");
        assert!((var / 0.002 - 1.0).abs() < 0.01, "variance {var}");
        assert_eq!(MlpParams::he_init(&PAPER_LAYER_SIZES, 3), params);
        assert_ne!(MlpParams::he_init(&PAPER_LAYER_SIZES, 4), params);
    }
}
