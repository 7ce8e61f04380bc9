//! Host-side networks on nalgebra: batched forward and backward passes of a dense MLP, for
//! the policy (tanh output) and value functions (linear output).
//!
//! Batches are matrices with one sample per column (`inputs x batch`), so each layer is one
//! matrix product `Z = W X + b 1^T` (nalgebra hands it to matrixmultiply's SIMD kernels).
//! The layout of `W` (`outputs x inputs`) is the weights file's row-major one, so export is a
//! copy.

use crate::params::{Dense, MlpParams};
use nalgebra::{DMatrix, DVector};

/// Activation of a layer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Activation {
    /// tanh.
    Tanh,
    /// max(0, x).
    Relu,
    /// Identity (value-function outputs).
    Linear,
}

impl Activation {
    fn apply(self, z: f32) -> f32 {
        match self {
            Activation::Tanh => z.tanh(),
            Activation::Relu => z.max(0.0),
            Activation::Linear => z,
        }
    }

    /// The derivative, from the pre-activation `z` and the activation `a`.
    fn derivative(self, z: f32, a: f32) -> f32 {
        match self {
            Activation::Tanh => 1.0 - a * a,
            Activation::Relu => {
                if z > 0.0 {
                    1.0
                } else {
                    0.0
                }
            }
            Activation::Linear => 1.0,
        }
    }
}

/// A dense network.
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp {
    /// `outputs x inputs` per layer.
    pub weights: Vec<DMatrix<f32>>,
    /// Per layer.
    pub biases: Vec<DVector<f32>>,
    /// Hidden activation.
    pub hidden: Activation,
    /// Output activation.
    pub output: Activation,
}

/// What the backward pass needs from the forward pass.
#[derive(Clone, Debug)]
pub struct Forward {
    /// The input and every layer's activation (after dropout), `width x batch`.
    pub activations: Vec<DMatrix<f32>>,
    /// Every layer's pre-activation.
    pub pre_activations: Vec<DMatrix<f32>>,
    /// For a layer with dropout: the scaled mask (0 or 1/keep) and the activation before it.
    pub dropout: Vec<Option<(DMatrix<f32>, DMatrix<f32>)>>,
}

impl Forward {
    /// The network's output, `outputs x batch`.
    pub fn output(&self) -> &DMatrix<f32> {
        self.activations.last().expect("a forward pass has an output")
    }
}

/// Gradients of a scalar loss with respect to every parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct Gradients {
    /// Per layer, the shape of the weights.
    pub weights: Vec<DMatrix<f32>>,
    /// Per layer.
    pub biases: Vec<DVector<f32>>,
}

impl Mlp {
    /// From host parameters.
    pub fn from_params(params: &MlpParams, hidden: Activation, output: Activation) -> Self {
        let weights = params
            .layers
            .iter()
            .map(|l| DMatrix::from_row_slice(l.bias.len(), l.inputs, &l.weights))
            .collect();
        let biases = params.layers.iter().map(|l| DVector::from_column_slice(&l.bias)).collect();
        Mlp { weights, biases, hidden, output }
    }

    /// To host parameters (row-major weights, as exported).
    pub fn to_params(&self) -> MlpParams {
        let layers = self
            .weights
            .iter()
            .zip(&self.biases)
            .map(|(w, b)| Dense {
                inputs: w.ncols(),
                weights: w.transpose().as_slice().to_vec(),
                bias: b.as_slice().to_vec(),
            })
            .collect();
        MlpParams { layers }
    }

    /// Number of parameters.
    pub fn parameter_count(&self) -> usize {
        self.weights.iter().map(|w| w.len()).sum::<usize>()
            + self.biases.iter().map(|b| b.len()).sum::<usize>()
    }

    /// The forward pass of a batch (`inputs x batch`).
    pub fn forward(&self, input: &DMatrix<f32>) -> Forward {
        self.forward_with_dropout(input, None)
    }

    /// The forward pass with inverted dropout after hidden layer `layer`: each activation is
    /// kept with probability `keep` (by `uniform`, one number in [0, 1) per activation) and
    /// scaled by 1/keep, so that inference needs no rescaling.
    pub fn forward_with_dropout(
        &self,
        input: &DMatrix<f32>,
        dropout: Option<(usize, f32, &mut dyn FnMut() -> f32)>,
    ) -> Forward {
        let mut activations = vec![input.clone()];
        let mut pre_activations = Vec::with_capacity(self.weights.len());
        let mut masks = vec![None; self.weights.len()];
        let last = self.weights.len() - 1;
        let mut dropout = dropout;
        for (l, (w, b)) in self.weights.iter().zip(&self.biases).enumerate() {
            let mut z = w * activations.last().expect("the input is there");
            for mut column in z.column_iter_mut() {
                column += b;
            }
            let act = if l == last { self.output } else { self.hidden };
            let mut a = z.map(|v| act.apply(v));
            if let Some((layer, keep, uniform)) = dropout.as_mut()
                && *layer == l
                && l != last
            {
                let mask =
                    DMatrix::from_fn(
                        a.nrows(),
                        a.ncols(),
                        |_, _| if uniform() < *keep { 1.0 / *keep } else { 0.0 },
                    );
                let kept = a.component_mul(&mask);
                masks[l] = Some((mask, a));
                a = kept;
            }
            activations.push(a);
            pre_activations.push(z);
        }
        Forward { activations, pre_activations, dropout: masks }
    }

    /// Gradients of a loss whose gradient with respect to the output is `output_gradient`
    /// (`outputs x batch`), by backpropagation.
    pub fn backward(&self, forward: &Forward, output_gradient: &DMatrix<f32>) -> Gradients {
        let layers = self.weights.len();
        let mut weights = vec![DMatrix::zeros(0, 0); layers];
        let mut biases = vec![DVector::zeros(0); layers];
        let mut grad = output_gradient.clone();
        for l in (0..layers).rev() {
            let act = if l == layers - 1 { self.output } else { self.hidden };
            let z = &forward.pre_activations[l];
            // Through dropout: the gradient reaches only kept units, scaled like them, and the
            // derivative needs the activation before the mask.
            let (a, upstream) = match &forward.dropout[l] {
                Some((mask, unmasked)) => (unmasked, grad.component_mul(mask)),
                None => (&forward.activations[l + 1], grad.clone()),
            };
            let dz = upstream.zip_zip_map(z, a, |g, z, a| g * act.derivative(z, a));
            weights[l] = &dz * forward.activations[l].transpose();
            biases[l] = dz.column_sum();
            if l > 0 {
                grad = self.weights[l].transpose() * &dz;
            }
        }
        Gradients { weights, biases }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn batch(inputs: usize, n: usize) -> DMatrix<f32> {
        DMatrix::from_fn(inputs, n, |i, j| ((i * 7 + j * 13) as f32 * 0.37).sin())
    }

    /// L = sum(c . output) with fixed weights c, so dL/doutput = c.
    fn loss(net: &Mlp, x: &DMatrix<f32>, c: &DMatrix<f32>) -> f64 {
        net.forward(x).output().zip_map(c, |o, c| f64::from(o) * f64::from(c)).sum()
    }

    #[test]
    fn gradients_match_central_finite_differences() {
        for (hidden, output) in [(Activation::Tanh, Activation::Tanh), (Activation::Relu, Activation::Linear)]
        {
            let net = Mlp::from_params(&MlpParams::he_init(&[5, 7, 4, 2], 9), hidden, output);
            let x = batch(5, 6);
            let c = DMatrix::from_fn(2, 6, |i, j| 0.5 + (i + 2 * j) as f32 * 0.1);
            let g = net.backward(&net.forward(&x), &c);
            let eps = 1e-3f32;
            for l in 0..net.weights.len() {
                for k in 0..net.weights[l].len() {
                    let mut plus = net.clone();
                    plus.weights[l][k] += eps;
                    let mut minus = net.clone();
                    minus.weights[l][k] -= eps;
                    let numeric = (loss(&plus, &x, &c) - loss(&minus, &x, &c)) / (2.0 * f64::from(eps));
                    let analytic = f64::from(g.weights[l][k]);
                    assert!(
                        (numeric - analytic).abs() <= 2e-3 * (1.0 + numeric.abs()),
                        "{hidden:?} W{l}[{k}]: {numeric} vs {analytic}"
                    );
                }
                for k in 0..net.biases[l].len() {
                    let mut plus = net.clone();
                    plus.biases[l][k] += eps;
                    let mut minus = net.clone();
                    minus.biases[l][k] -= eps;
                    let numeric = (loss(&plus, &x, &c) - loss(&minus, &x, &c)) / (2.0 * f64::from(eps));
                    assert!((numeric - f64::from(g.biases[l][k])).abs() <= 2e-3 * (1.0 + numeric.abs()));
                }
            }
        }
    }

    #[test]
    fn dropout_gradients_match_finite_differences_with_the_mask_fixed() {
        let net = Mlp::from_params(&MlpParams::he_init(&[4, 6, 3, 2], 2), Activation::Tanh, Activation::Tanh);
        let x = batch(4, 5);
        let c = DMatrix::from_fn(2, 5, |i, j| 1.0 - (i * j) as f32 * 0.2);
        // A fixed pseudo-random stream of uniforms, replayed identically for every pass.
        let stream = |k: &mut usize| {
            *k += 1;
            ((*k as f32 * 0.618_034) % 1.0 + 1.0) % 1.0
        };
        let run = |net: &Mlp| {
            let mut k = 0;
            let mut next = || stream(&mut k);
            net.forward_with_dropout(&x, Some((0, 0.7, &mut next)))
        };
        let forward = run(&net);
        let (mask, _) = forward.dropout[0].as_ref().unwrap();
        assert!(
            mask.iter().any(|&m| m == 0.0) && mask.iter().any(|&m| m > 1.0),
            "some units dropped, some kept"
        );
        let g = net.backward(&forward, &c);
        let eps = 1e-3f32;
        for k in 0..net.weights[0].len() {
            let (mut plus, mut minus) = (net.clone(), net.clone());
            plus.weights[0][k] += eps;
            minus.weights[0][k] -= eps;
            let l = |n: &Mlp| run(n).output().zip_map(&c, |o, c| f64::from(o) * f64::from(c)).sum();
            let numeric = (l(&plus) - l(&minus)) / (2.0 * f64::from(eps));
            assert!((numeric - f64::from(g.weights[0][k])).abs() <= 2e-3 * (1.0 + numeric.abs()), "W0[{k}]");
        }
    }

    #[test]
    fn parameters_round_trip_and_forward_matches_the_f64_reference() {
        let params = MlpParams::he_init(&[38, 30, 20, 2], 4);
        let net = Mlp::from_params(&params, Activation::Tanh, Activation::Tanh);
        assert_eq!(net.to_params(), params);
        assert_eq!(net.parameter_count(), 38 * 30 + 30 + 30 * 20 + 20 + 20 * 2 + 2);
        let x = batch(38, 4);
        let out = net.forward(&x);
        for j in 0..4 {
            let column: Vec<f32> = x.column(j).iter().copied().collect();
            let reference = params.forward_f64(&column, false).pop().unwrap();
            for (k, r) in reference.iter().enumerate() {
                assert!((f64::from(out.output()[(k, j)]) - r).abs() < 1e-5);
            }
        }
    }
}
