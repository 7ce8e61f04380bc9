//! Adam (Kingma & Ba 2015) over an [`Mlp`]'s parameters.

use crate::nn::{Gradients, Mlp};

/// Adam's hyper-parameters; the defaults are the seed IL graph's (`beta1 0.9, beta2 0.999,
/// eps 1e-8`, docs/seed-code-facts.md §6).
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

    /// One descent step along the sum of `parts` (e.g. the gradients of a batch's two
    /// halves), added in order inside the update.
    pub fn step(&mut self, net: &mut Mlp, parts: &[&Gradients]) {
        use rayon::prelude::*;
        /// Parameters per task.
        const CHUNK: usize = 16_384;
        let c = self.config;
        self.steps += 1;
        let correction1 = 1.0 - c.beta1.powi(self.steps);
        let correction2 = 1.0 - c.beta2.powi(self.steps);
        // Every tensor's parameters in chunks, all in one parallel pass: parameters are
        // independent, so the result is the same for any thread count.
        let grads: Vec<Vec<&[f32]>> = parts.iter().map(|g| g.tensors().collect()).collect();
        let mut tasks = Vec::new();
        for (t, (p, (m, v))) in
            net.tensors_mut().zip(self.m.tensors_mut().zip(self.v.tensors_mut())).enumerate()
        {
            for (k, (p, (m, v))) in
                p.chunks_mut(CHUNK).zip(m.chunks_mut(CHUNK).zip(v.chunks_mut(CHUNK))).enumerate()
            {
                let range = k * CHUNK..k * CHUNK + p.len();
                tasks.push((p, m, v, grads.iter().map(|g| &g[t][range.clone()]).collect::<Vec<_>>()));
            }
        }
        tasks.into_par_iter().for_each(|(p, m, v, grads)| {
            let mut g = grads.first().map_or_else(|| vec![0.0; p.len()], |first| first.to_vec());
            for part in grads.iter().skip(1) {
                g.iter_mut().zip(part.iter()).for_each(|(g, x)| *g += x);
            }
            for (((p, &g), m), v) in p.iter_mut().zip(&g).zip(m.iter_mut()).zip(v.iter_mut()) {
                *m = c.beta1 * *m + (1.0 - c.beta1) * g;
                *v = c.beta2 * *v + (1.0 - c.beta2) * g * g;
                *p -= c.learning_rate * (*m / correction1) / ((*v / correction2).sqrt() + c.epsilon);
            }
        });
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
        adam.step(&mut net, &[&g]);
        for (k, &gk) in g.weights[0].iter().enumerate() {
            let expected = if gk == 0.0 { 0.0 } else { -0.01 * gk.signum() };
            assert!((net.weights[0][k] - before.weights[0][k] - expected).abs() < 1e-6, "{k}");
        }
        assert!((net.biases[0][1] - before.biases[0][1] + 0.01).abs() < 1e-6);
    }

    #[test]
    fn a_step_on_parts_is_the_step_on_their_sum() {
        let start =
            Mlp::from_params(&MlpParams::he_init(&[40, 500, 2], 2), Activation::Tanh, Activation::Linear);
        let flat = |k: usize| -> Vec<f64> {
            (0..start.parameter_count()).map(|i| ((i * k) % 7) as f64 - 3.0).collect()
        };
        let (a, b) = (
            Gradients::from_flat(&start, &flat(3)).unwrap(),
            Gradients::from_flat(&start, &flat(5)).unwrap(),
        );
        let mut sum = a.clone();
        sum.add_assign(&b);
        let (mut parts_net, mut sum_net) = (start.clone(), start.clone());
        let (mut parts_adam, mut sum_adam) =
            (Adam::new(&start, AdamConfig::default()), Adam::new(&start, AdamConfig::default()));
        for _ in 0..3 {
            parts_adam.step(&mut parts_net, &[&a, &b]);
            sum_adam.step(&mut sum_net, &[&sum]);
        }
        // Small integers: the two sums are exact, so the steps agree bit for bit.
        assert_eq!(parts_net, sum_net);
        assert_ne!(parts_net, start);
    }
}
