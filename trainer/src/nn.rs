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

/// tanh by the odd rational minimax approximation x P(x^2) / Q(x^2) (degrees 13 / 6) that
/// Eigen uses for float tanh (`generic_fast_tanh_float`), clamped where tanh rounds to +/-1 in
/// f32. Branch-free, so loops over it vectorise; the libm call it replaces took most of a
/// forward pass. Largest error against f64 tanh: 4e-7 (a test measures it).
pub fn fast_tanh(x: f32) -> f32 {
    const CLAMP: f32 = 7.905_311;
    const ALPHA: [f32; 7] = [
        4.893_524_6e-3,
        6.372_619_3e-4,
        1.485_722_4e-5,
        5.122_297e-8,
        -8.604_672e-11,
        2.000_188e-13,
        -2.760_768_5e-16,
    ];
    const BETA: [f32; 4] = [4.893_525e-3, 2.268_434_6e-3, 1.185_347e-4, 1.198_258_4e-6];
    let x = x.clamp(-CLAMP, CLAMP);
    let x2 = x * x;
    let mut p = ALPHA[6];
    for &a in ALPHA[..6].iter().rev() {
        p = p * x2 + a;
    }
    let mut q = BETA[3];
    for &b in BETA[..3].iter().rev() {
        q = q * x2 + b;
    }
    x * p / q
}

impl Activation {
    /// Applies the activation to every value, in place.
    fn apply_in_place(self, values: &mut [f32]) {
        match self {
            Activation::Tanh => values.iter_mut().for_each(|v| *v = fast_tanh(*v)),
            Activation::Relu => values.iter_mut().for_each(|v| *v = v.max(0.0)),
            Activation::Linear => {}
        }
    }

    /// Multiplies `grad` in place by the derivative, from the pre-activations `z` and the
    /// activations `a` (the match is outside the loops, so they vectorise).
    fn chain_in_place(self, grad: &mut [f32], z: &[f32], a: &[f32]) {
        match self {
            Activation::Tanh => grad.iter_mut().zip(a).for_each(|(g, a)| *g *= 1.0 - a * a),
            Activation::Relu => grad.iter_mut().zip(z).for_each(|(g, &z)| {
                if z <= 0.0 {
                    *g = 0.0;
                }
            }),
            Activation::Linear => {}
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

    /// The forward pass with inverted dropout after hidden layer `layer`: its activations are
    /// multiplied by `mask` (see [`dropout_mask`]: 0 for a dropped unit, 1/keep for a kept one,
    /// so that inference needs no rescaling).
    pub fn forward_with_dropout(
        &self,
        input: &DMatrix<f32>,
        dropout: Option<(usize, &DMatrix<f32>)>,
    ) -> Forward {
        let mut activations = vec![input.clone()];
        let mut pre_activations = Vec::with_capacity(self.weights.len());
        let mut masks = vec![None; self.weights.len()];
        let last = self.weights.len() - 1;
        for (l, (w, b)) in self.weights.iter().zip(&self.biases).enumerate() {
            let mut z = w * activations.last().expect("the input is there");
            for mut column in z.column_iter_mut() {
                column += b;
            }
            let act = if l == last { self.output } else { self.hidden };
            let mut a = z.clone();
            act.apply_in_place(a.as_mut_slice());
            if let Some((layer, mask)) = dropout
                && layer == l
                && l != last
            {
                let kept = a.component_mul(mask);
                masks[l] = Some((mask.clone(), a));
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
            let upstream = std::mem::replace(&mut grad, DMatrix::zeros(0, 0));
            let (a, mut dz) = match &forward.dropout[l] {
                Some((mask, unmasked)) => (unmasked, upstream.component_mul(mask)),
                None => (&forward.activations[l + 1], upstream),
            };
            act.chain_in_place(dz.as_mut_slice(), z.as_slice(), a.as_slice());
            weights[l] = &dz * forward.activations[l].transpose();
            biases[l] = dz.column_sum();
            if l > 0 {
                grad = self.weights[l].transpose() * &dz;
            }
        }
        Gradients { weights, biases }
    }
}

impl Gradients {
    /// Zero gradients shaped like `net`.
    pub fn zeros(net: &Mlp) -> Self {
        Gradients {
            weights: net.weights.iter().map(|w| DMatrix::zeros(w.nrows(), w.ncols())).collect(),
            biases: net.biases.iter().map(|b| DVector::zeros(b.len())).collect(),
        }
    }

    /// Adds `other` to `self`.
    pub fn add_assign(&mut self, other: &Gradients) {
        for (a, b) in self.weights.iter_mut().zip(&other.weights) {
            *a += b;
        }
        for (a, b) in self.biases.iter_mut().zip(&other.biases) {
            *a += b;
        }
    }

    /// The flat vector, in [`Mlp::flat`]'s order.
    pub fn to_flat(&self) -> Vec<f64> {
        flatten(&self.weights, &self.biases)
    }

    /// Gradients shaped like `net` from a flat vector in [`Mlp::flat`]'s order.
    pub fn from_flat(net: &Mlp, flat: &[f64]) -> Self {
        let mut g = Gradients::zeros(net);
        unflatten(&mut g.weights, &mut g.biases, flat);
        g
    }
}

/// Every weight matrix (column-major storage order), then every bias vector.
fn flatten(weights: &[DMatrix<f32>], biases: &[DVector<f32>]) -> Vec<f64> {
    weights
        .iter()
        .flat_map(|w| w.iter())
        .chain(biases.iter().flat_map(|b| b.iter()))
        .map(|&v| f64::from(v))
        .collect()
}

fn unflatten(weights: &mut [DMatrix<f32>], biases: &mut [DVector<f32>], flat: &[f64]) {
    let mut values = flat.iter();
    for v in weights.iter_mut().flat_map(|w| w.iter_mut()).chain(biases.iter_mut().flat_map(|b| b.iter_mut()))
    {
        *v = values.next().copied().unwrap_or(0.0) as f32;
    }
}

/// An inverted-dropout mask: each entry is 1/keep with probability `keep` (by `uniform`, one
/// number in [0, 1) per entry, column by column) and 0 otherwise.
pub fn dropout_mask(rows: usize, cols: usize, keep: f32, uniform: &mut dyn FnMut() -> f32) -> DMatrix<f32> {
    DMatrix::from_fn(rows, cols, |_, _| if uniform() < keep { 1.0 / keep } else { 0.0 })
}

/// Columns per chunk of the parallel passes. Fixed, so that the chunks, and the order in
/// which their gradients are summed, do not depend on the thread count: results are
/// reproducible on any machine with the same inputs.
pub const CHUNK: usize = 512;

impl Mlp {
    /// All parameters as one vector: every weight matrix in nalgebra's column-major order,
    /// then every bias.
    pub fn flat(&self) -> Vec<f64> {
        flatten(&self.weights, &self.biases)
    }

    /// Sets all parameters from a vector in [`Mlp::flat`]'s order.
    pub fn set_flat(&mut self, flat: &[f64]) {
        unflatten(&mut self.weights, &mut self.biases, flat);
    }

    /// The directional derivative of the output along the parameter direction `direction`
    /// (forward-mode differentiation, Pearlmutter's R-operator), `outputs x batch`. With
    /// [`Mlp::backward`] it gives exact Gauss-Newton / Fisher-vector products, J^T M J v.
    pub fn jvp(&self, forward: &Forward, direction: &Gradients) -> DMatrix<f32> {
        let last = self.weights.len() - 1;
        let mut tangent: Option<DMatrix<f32>> = None;
        for l in 0..self.weights.len() {
            let mut dz = &direction.weights[l] * &forward.activations[l];
            if let Some(t) = &tangent {
                dz += &self.weights[l] * t;
            }
            for mut column in dz.column_iter_mut() {
                column += &direction.biases[l];
            }
            let act = if l == last { self.output } else { self.hidden };
            let (z, a) = (&forward.pre_activations[l], &forward.activations[l + 1]);
            act.chain_in_place(dz.as_mut_slice(), z.as_slice(), a.as_slice());
            tangent = Some(dz);
        }
        tangent.unwrap_or_else(|| DMatrix::zeros(0, 0))
    }

    /// [`Mlp::forward`] over fixed column chunks of `input` ([`CHUNK`]), in parallel.
    pub fn forward_chunks(&self, input: &DMatrix<f32>) -> Vec<Forward> {
        use rayon::prelude::*;
        let n = input.ncols();
        (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let start = c * CHUNK;
                self.forward(&input.columns(start, CHUNK.min(n - start)).into_owned())
            })
            .collect()
    }

    /// The sum over chunks of [`Mlp::backward`], summed in chunk order. The output gradient
    /// of a chunk is `output_gradient(first, forward)`, `first` being the batch column where
    /// the chunk starts.
    pub fn backward_chunks<F>(&self, forwards: &[Forward], output_gradient: F) -> Gradients
    where
        F: Fn(usize, &Forward) -> DMatrix<f32> + Sync,
    {
        use rayon::prelude::*;
        let mut first = 0;
        let firsts: Vec<usize> = forwards
            .iter()
            .map(|f| {
                first += f.output().ncols();
                first - f.output().ncols()
            })
            .collect();
        let parts: Vec<Gradients> = forwards
            .par_iter()
            .zip(&firsts)
            .map(|(f, &first)| self.backward(f, &output_gradient(first, f)))
            .collect();
        let mut total = Gradients::zeros(self);
        for part in &parts {
            total.add_assign(part);
        }
        total
    }

    /// The outputs of chunked forward passes, as one `outputs x batch` matrix.
    pub fn outputs(forwards: &[Forward]) -> DMatrix<f32> {
        let n: usize = forwards.iter().map(|f| f.output().ncols()).sum();
        let rows = forwards.first().map_or(0, |f| f.output().nrows());
        let mut out = DMatrix::zeros(rows, n);
        let mut start = 0;
        for f in forwards {
            let o = f.output();
            out.columns_mut(start, o.ncols()).copy_from(o);
            start += o.ncols();
        }
        out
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
            let mask = dropout_mask(6, x.ncols(), 0.7, &mut next);
            net.forward_with_dropout(&x, Some((0, &mask)))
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

    #[test]
    fn fast_tanh_is_within_4e_7_of_tanh() {
        let mut worst = 0.0f64;
        for k in -200_000..=200_000 {
            let x = k as f32 * 5e-5;
            worst = worst.max((f64::from(fast_tanh(x)) - f64::from(x).tanh()).abs());
        }
        for x in [f32::MAX, 1e6, 20.0, -20.0, f32::MIN] {
            worst = worst.max((f64::from(fast_tanh(x)) - f64::from(x).tanh()).abs());
        }
        println!("largest error {worst:e}");
        assert!(worst < 4.5e-7, "{worst}");
    }

    #[test]
    fn jvp_matches_a_central_finite_difference_of_the_output() {
        for (hidden, output) in [(Activation::Tanh, Activation::Tanh), (Activation::Relu, Activation::Linear)]
        {
            let net = Mlp::from_params(&MlpParams::he_init(&[5, 7, 4, 2], 11), hidden, output);
            let x = batch(5, 6);
            let direction: Vec<f64> =
                (0..net.parameter_count()).map(|k| ((k * 31 % 17) as f64 / 17.0) - 0.5).collect();
            let jvp = net.jvp(&net.forward(&x), &Gradients::from_flat(&net, &direction));
            let eps = 1e-3;
            let shifted = |sign: f64| {
                let mut n = net.clone();
                let p: Vec<f64> =
                    net.flat().iter().zip(&direction).map(|(p, d)| p + sign * eps * d).collect();
                n.set_flat(&p);
                n.forward(&x).output().clone()
            };
            let (plus, minus) = (shifted(1.0), shifted(-1.0));
            for k in 0..jvp.len() {
                let numeric = (f64::from(plus[k]) - f64::from(minus[k])) / (2.0 * eps);
                assert!(
                    (numeric - f64::from(jvp[k])).abs() <= 2e-3 * (1.0 + numeric.abs()),
                    "{hidden:?} {k}"
                );
            }
        }
    }

    #[test]
    fn chunked_passes_equal_one_pass_and_flat_parameters_round_trip() {
        let net = Mlp::from_params(&MlpParams::he_init(&[6, 9, 2], 3), Activation::Tanh, Activation::Tanh);
        let mut copy = net.clone();
        copy.set_flat(&net.flat());
        assert_eq!(copy, net);
        let x = batch(6, 2 * CHUNK + 37);
        let c = DMatrix::from_fn(2, x.ncols(), |i, j| ((i + j) % 3) as f32 - 1.0);
        let whole = net.forward(&x);
        let chunks = net.forward_chunks(&x);
        assert_eq!(chunks.len(), 3);
        assert_eq!(&Mlp::outputs(&chunks), whole.output());
        let g = net.backward(&whole, &c).to_flat();
        let gc = net
            .backward_chunks(&chunks, |first, f| c.columns(first, f.output().ncols()).into_owned())
            .to_flat();
        for (a, b) in g.iter().zip(&gc) {
            assert!((a - b).abs() <= 1e-4 * (1.0 + a.abs()));
        }
    }
}
