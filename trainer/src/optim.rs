//! Adam (Kingma & Ba 2015) over an [`Mlp`]'s parameters.

use crate::nn::{Gradients, Mlp};

/// Adam's hyper-parameters; the defaults are the seed IL graph's (`beta1 0.9, beta2 0.999,
/// eps 1e-8`, seed-code-facts §6).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdamConfig {
    /// Step size.
    pub learning_rate: f32,
    /// First-moment decay.
    pub beta1: f32,
    /// Second-moment decay.
    pub beta2: f32,
    /// Denominator guard.
    pub epsilon: f32,
}

impl Default for AdamConfig {
    fn default() -> Self {
        AdamConfig { learning_rate: 1e-4, beta1: 0.9, beta2: 0.999, epsilon: 1e-8 }
    }
}

/// Adam's state: moments per parameter and the step count.
#[derive(Clone, Debug)]
pub struct Adam {
    config: AdamConfig,
    m: Gradients,
    v: Gradients,
    steps: i32,
}

impl Adam {
    /// Fresh moments for `net`.
    pub fn new(net: &Mlp, config: AdamConfig) -> Self {
        Adam { config, m: Gradients::zeros(net), v: Gradients::zeros(net), steps: 0 }
    }

    /// One descent step along `gradients`.
    pub fn step(&mut self, net: &mut Mlp, gradients: &Gradients) {
        let c = self.config;
        self.steps += 1;
        let correction1 = 1.0 - c.beta1.powi(self.steps);
        let correction2 = 1.0 - c.beta2.powi(self.steps);
        // Parameters are independent: chunks of 16k update in parallel, the same result for
        // any thread count.
        let update = |p: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32]| {
            use rayon::prelude::*;
            const CHUNK: usize = 16_384;
            p.par_chunks_mut(CHUNK)
                .zip(g.par_chunks(CHUNK))
                .zip(m.par_chunks_mut(CHUNK).zip(v.par_chunks_mut(CHUNK)))
                .for_each(|((p, g), (m, v))| {
                    for (((p, &g), m), v) in p.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
                        *m = c.beta1 * *m + (1.0 - c.beta1) * g;
                        *v = c.beta2 * *v + (1.0 - c.beta2) * g * g;
                        *p -= c.learning_rate * (*m / correction1) / ((*v / correction2).sqrt() + c.epsilon);
                    }
                });
        };
        for (l, w) in net.weights.iter_mut().enumerate() {
            update(
                w.as_mut_slice(),
                gradients.weights[l].as_slice(),
                self.m.weights[l].as_mut_slice(),
                self.v.weights[l].as_mut_slice(),
            );
        }
        for (l, b) in net.biases.iter_mut().enumerate() {
            update(
                b.as_mut_slice(),
                gradients.biases[l].as_slice(),
                self.m.biases[l].as_mut_slice(),
                self.v.biases[l].as_mut_slice(),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::Activation;
    use crate::params::MlpParams;
    use nalgebra::{DMatrix, DVector};

    #[test]
    fn the_first_step_moves_every_parameter_by_the_learning_rate_against_its_gradient() {
        // With bias correction, step 1 is -lr * g / (|g| + eps): a step of lr along -sign(g).
        let mut net = Mlp::from_params(&MlpParams::he_init(&[3, 2], 1), Activation::Tanh, Activation::Linear);
        let before = net.clone();
        let mut adam = Adam::new(&net, AdamConfig { learning_rate: 0.01, ..AdamConfig::default() });
        let g = Gradients {
            weights: vec![DMatrix::from_row_slice(2, 3, &[1.0, -2.0, 0.5, -0.1, 3.0, 0.0])],
            biases: vec![DVector::from_column_slice(&[-1.0, 4.0])],
        };
        adam.step(&mut net, &g);
        for (k, &gk) in g.weights[0].iter().enumerate() {
            let expected = if gk == 0.0 { 0.0 } else { -0.01 * gk.signum() };
            assert!((net.weights[0][k] - before.weights[0][k] - expected).abs() < 1e-6, "{k}");
        }
        assert!((net.biases[0][1] - before.biases[0][1] + 0.01).abs() < 1e-6);
    }
}
