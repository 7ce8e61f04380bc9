//! Host-side networks: batched forward, backward and forward-mode passes of a dense MLP, for
//! the policy (tanh output) and value functions (linear output).
//!
//! Batches are matrices with one sample per column (`inputs x batch`), so each layer is one
//! matrix product `Z = W X + b 1^T` ([`kernel`]). The layout of `W` (`outputs x inputs`) is the
//! weights file's row-major one, so export is a copy. Large batches run as fixed chunks of
//! [`CHUNK`] columns in parallel; gradients are summed over fixed groups of [`GROUP`] chunks,
//! then over the groups in order, so every result is the same on any number of threads.

mod activation;
pub mod kernel;

pub use activation::{Activation, fast_tanh};

use crate::params::{Dense, MlpParams};
use kernel::{Operand, multiply, product};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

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

/// What the backward and forward-mode passes need from the forward pass.
#[derive(Clone, Debug)]
pub struct Forward {
    /// The input and every layer's activation (after dropout), `width x batch`. The
    /// derivatives of the activations are read from these ([`Activation`]), so no
    /// pre-activation is kept.
    pub activations: Vec<DMatrix<f32>>,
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

/// `n` copies of `bias` side by side: the start of a layer's `W X + b 1^T`.
fn broadcast(bias: &DVector<f32>, n: usize) -> DMatrix<f32> {
    let mut data = Vec::with_capacity(bias.len() * n);
    for _ in 0..n {
        data.extend_from_slice(bias.as_slice());
    }
    DMatrix::from_vec(bias.len(), n, data)
}

/// `sums += the row sums of m` (over slices, so the loop vectorises).
fn add_row_sums(sums: &mut DVector<f32>, m: &DMatrix<f32>) {
    let sums = sums.as_mut_slice();
    for column in m.as_slice().chunks_exact(m.nrows().max(1)) {
        sums.iter_mut().zip(column).for_each(|(s, v)| *s += v);
    }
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

    /// The activation of layer `l`.
    fn activation(&self, l: usize) -> Activation {
        if l + 1 == self.weights.len() { self.output } else { self.hidden }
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
        mut dropout: Option<(usize, DMatrix<f32>)>,
    ) -> Forward {
        let mut activations = Vec::with_capacity(self.weights.len() + 1);
        activations.push(input.clone());
        let mut masks = vec![None; self.weights.len()];
        let last = self.weights.len() - 1;
        for (l, (w, b)) in self.weights.iter().zip(&self.biases).enumerate() {
            let previous = activations.last().expect("the input is there");
            let mut a = broadcast(b, previous.ncols());
            product(a.as_mut_slice(), Operand::of(w), Operand::of(previous), true);
            self.activation(l).apply_in_place(a.as_mut_slice());
            if let Some((_, mask)) = dropout.take_if(|(layer, _)| *layer == l && l != last) {
                let kept = a.component_mul(&mask);
                masks[l] = Some((mask, a));
                a = kept;
            }
            activations.push(a);
        }
        Forward { activations, dropout: masks }
    }

    /// Adds to `gradients` the gradients of a loss whose gradient with respect to the output
    /// is `output_gradient` (`outputs x batch`), by backpropagation.
    pub fn backward_into(&self, forward: &Forward, output_gradient: DMatrix<f32>, gradients: &mut Gradients) {
        let mut grad = output_gradient;
        for l in (0..self.weights.len()).rev() {
            // Through dropout: the gradient reaches only kept units, scaled like them, and the
            // derivative needs the activation before the mask.
            let (a, mut dz) = match &forward.dropout[l] {
                Some((mask, unmasked)) => (unmasked, grad.component_mul(mask)),
                None => (&forward.activations[l + 1], grad),
            };
            self.activation(l).chain_in_place(dz.as_mut_slice(), a.as_slice());
            let input = Operand::of(&forward.activations[l]).t();
            product(gradients.weights[l].as_mut_slice(), Operand::of(&dz), input, true);
            add_row_sums(&mut gradients.biases[l], &dz);
            grad = if l > 0 { multiply(Operand::of(&self.weights[l]).t(), Operand::of(&dz)) } else { dz };
        }
    }

    /// Gradients of a loss whose gradient with respect to the output is `output_gradient`.
    pub fn backward(&self, forward: &Forward, output_gradient: &DMatrix<f32>) -> Gradients {
        let mut gradients = Gradients::zeros(self);
        self.backward_into(forward, output_gradient.clone(), &mut gradients);
        gradients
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

    /// Every tensor, in [`Mlp::flat`]'s order.
    pub fn tensors(&self) -> impl Iterator<Item = &[f32]> {
        tensors(&self.weights, &self.biases)
    }

    /// Every tensor, mutable, in [`Mlp::flat`]'s order.
    pub fn tensors_mut(&mut self) -> impl Iterator<Item = &mut [f32]> {
        tensors_mut(&mut self.weights, &mut self.biases)
    }

    /// The flat vector, in [`Mlp::flat`]'s order.
    pub fn to_flat(&self) -> Vec<f64> {
        flatten(&self.weights, &self.biases)
    }

    /// Gradients shaped like `net` from a flat vector in [`Mlp::flat`]'s order.
    pub fn from_flat(net: &Mlp, flat: &[f64]) -> Result<Self, ParameterCount> {
        let mut g = Gradients::zeros(net);
        unflatten(&mut g.weights, &mut g.biases, flat)?;
        Ok(g)
    }
}

/// Every weight matrix (column-major storage order), then every bias vector: the tensors of
/// the flat order.
fn tensors<'a>(weights: &'a [DMatrix<f32>], biases: &'a [DVector<f32>]) -> impl Iterator<Item = &'a [f32]> {
    weights.iter().map(|w| w.as_slice()).chain(biases.iter().map(|b| b.as_slice()))
}

/// [`tensors`], mutable.
fn tensors_mut<'a>(
    weights: &'a mut [DMatrix<f32>],
    biases: &'a mut [DVector<f32>],
) -> impl Iterator<Item = &'a mut [f32]> {
    weights.iter_mut().map(|w| w.as_mut_slice()).chain(biases.iter_mut().map(|b| b.as_mut_slice()))
}

fn flatten(weights: &[DMatrix<f32>], biases: &[DVector<f32>]) -> Vec<f64> {
    tensors(weights, biases).flatten().map(|&v| f64::from(v)).collect()
}

/// A flat parameter vector whose length is not the network's parameter count.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ParameterCount {
    /// The network's parameter count.
    pub expected: usize,
    /// Values given.
    pub found: usize,
}

impl std::fmt::Display for ParameterCount {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} parameter values for a network of {}", self.found, self.expected)
    }
}

impl std::error::Error for ParameterCount {}

fn unflatten(
    weights: &mut [DMatrix<f32>],
    biases: &mut [DVector<f32>],
    flat: &[f64],
) -> Result<(), ParameterCount> {
    let expected: usize = tensors(weights, biases).map(<[f32]>::len).sum();
    if flat.len() != expected {
        return Err(ParameterCount { expected, found: flat.len() });
    }
    for (v, &x) in tensors_mut(weights, biases).flatten().zip(flat) {
        *v = x as f32;
    }
    Ok(())
}

/// An inverted-dropout mask: each entry is 1/keep with probability `keep` and 0 otherwise,
/// one 32-bit draw of `rng` per entry (its next four bytes, little-endian, as `next_u32`
/// reads them; kept when below keep x 2^32), column by column.
pub fn dropout_mask(rows: usize, cols: usize, keep: f32, rng: &mut impl rand::Rng) -> DMatrix<f32> {
    // keep in [0, 1] maps to [0, 2^32]; u64 so that keep = 1 keeps every draw.
    let threshold = (f64::from(keep.clamp(0.0, 1.0)) * 4_294_967_296.0) as u64;
    let scale = 1.0 / keep;
    // The draws in one block fill, then one branch-free pass over them.
    let mut bytes = vec![0u8; 4 * rows * cols];
    rng.fill_bytes(&mut bytes);
    let data = bytes
        .chunks_exact(4)
        .map(|b| {
            let draw = u64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
            if draw < threshold { scale } else { 0.0 }
        })
        .collect();
    DMatrix::from_vec(rows, cols, data)
}

/// Columns per chunk of the parallel passes. Fixed, so that the chunks, and the order in
/// which their gradients are summed, do not depend on the thread count: results are
/// reproducible on any machine with the same inputs.
pub const CHUNK: usize = 512;

/// Chunks whose gradients one task sums in place (in chunk order) before the tasks' sums are
/// added in order. Fixed, like [`CHUNK`]; 4 keeps a 76,000-state batch at 38 tasks, enough to
/// balance two or more threads, with 38 partial gradients (56 MB for the paper's network)
/// instead of one per chunk.
pub const GROUP: usize = 4;

impl Mlp {
    /// All parameters as one vector: every weight matrix in nalgebra's column-major order,
    /// then every bias.
    pub fn flat(&self) -> Vec<f64> {
        flatten(&self.weights, &self.biases)
    }

    /// Every parameter tensor, mutable, in [`Mlp::flat`]'s order.
    pub fn tensors_mut(&mut self) -> impl Iterator<Item = &mut [f32]> {
        tensors_mut(&mut self.weights, &mut self.biases)
    }

    /// Sets all parameters from a vector in [`Mlp::flat`]'s order.
    pub fn set_flat(&mut self, flat: &[f64]) -> Result<(), ParameterCount> {
        unflatten(&mut self.weights, &mut self.biases, flat)
    }

    /// The directional derivative of the output along the parameter direction `direction`
    /// (forward-mode differentiation, Pearlmutter's R-operator), `outputs x batch`. With
    /// [`Mlp::backward`] it gives exact Gauss-Newton / Fisher-vector products, J^T M J v.
    pub fn jvp(&self, forward: &Forward, direction: &Gradients) -> DMatrix<f32> {
        let mut tangent: Option<DMatrix<f32>> = None;
        for l in 0..self.weights.len() {
            let input = &forward.activations[l];
            let mut dz = broadcast(&direction.biases[l], input.ncols());
            product(dz.as_mut_slice(), Operand::of(&direction.weights[l]), Operand::of(input), true);
            if let Some(t) = &tangent {
                product(dz.as_mut_slice(), Operand::of(&self.weights[l]), Operand::of(t), true);
            }
            self.activation(l).chain_in_place(dz.as_mut_slice(), forward.activations[l + 1].as_slice());
            tangent = Some(dz);
        }
        tangent.unwrap_or_else(|| DMatrix::zeros(0, 0))
    }

    /// Columns `start..start + len` of `input`, copied.
    fn chunk_of(input: &DMatrix<f32>, c: usize) -> DMatrix<f32> {
        let (rows, start) = (input.nrows(), c * CHUNK);
        let len = CHUNK.min(input.ncols() - start);
        DMatrix::from_column_slice(rows, len, &input.as_slice()[start * rows..(start + len) * rows])
    }

    /// [`Mlp::forward`] over fixed column chunks of `input` ([`CHUNK`]), in parallel.
    pub fn forward_chunks(&self, input: &DMatrix<f32>) -> Vec<Forward> {
        (0..input.ncols().div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| self.forward(&Self::chunk_of(input, c)))
            .collect()
    }

    /// The outputs of [`Mlp::forward_chunks`] without keeping the passes (each chunk's
    /// activations are dropped as soon as its outputs are copied): for line searches and
    /// predictions, where no backward pass follows.
    pub fn predict_chunks(&self, input: &DMatrix<f32>) -> DMatrix<f32> {
        let rows = self.weights.last().map_or(0, |w| w.nrows());
        let mut out = DMatrix::zeros(rows, input.ncols());
        if rows > 0 {
            out.as_mut_slice().par_chunks_mut(rows * CHUNK).enumerate().for_each(|(c, out)| {
                out.copy_from_slice(self.forward(&Self::chunk_of(input, c)).output().as_slice());
            });
        }
        out
    }

    /// For each of `losses` losses, the sum over chunks of [`Mlp::backward`]. The output
    /// gradients of a chunk (one per loss) are `output_gradients(first, forward)`, `first`
    /// being the batch column where the chunk starts. The losses share each chunk's pass while
    /// it is in cache. A loss's sum does not depend on the other losses computed with it.
    pub fn backward_chunks<F>(
        &self,
        forwards: &[Forward],
        losses: usize,
        output_gradients: F,
    ) -> Vec<Gradients>
    where
        F: Fn(usize, &Forward) -> Vec<DMatrix<f32>> + Sync,
    {
        let mut first = 0;
        let firsts: Vec<usize> = forwards
            .iter()
            .map(|f| {
                first += f.output().ncols();
                first - f.output().ncols()
            })
            .collect();
        self.sum_over_chunks(forwards.len(), losses, |c, sums| {
            self.backward_all(&forwards[c], output_gradients(firsts[c], &forwards[c]), sums);
        })
        .0
    }

    /// [`Mlp::backward_chunks`] on the chunks of `input`, each chunk's forward pass made just
    /// before its backward pass and dropped after it, so the batch's activations are never
    /// all in memory. `output_gradients(first, output)` sees the chunk's output. Returns the
    /// outputs (`outputs x batch`) and one gradient per loss.
    pub fn gradient_chunks<F>(
        &self,
        input: &DMatrix<f32>,
        losses: usize,
        output_gradients: F,
    ) -> (DMatrix<f32>, Vec<Gradients>)
    where
        F: Fn(usize, &DMatrix<f32>) -> Vec<DMatrix<f32>> + Sync,
    {
        let (sums, outputs) = self.sum_over_chunks(input.ncols().div_ceil(CHUNK), losses, |c, sums| {
            let forward = self.forward(&Self::chunk_of(input, c));
            self.backward_all(&forward, output_gradients(c * CHUNK, forward.output()), sums);
            forward.output().clone()
        });
        let rows = self.weights.last().map_or(0, |w| w.nrows());
        let mut out = DMatrix::zeros(rows, input.ncols());
        for (c, o) in outputs.iter().enumerate() {
            out.columns_mut(c * CHUNK, o.ncols()).copy_from(o);
        }
        (out, sums)
    }

    /// Backpropagates one output gradient per loss into that loss's sum.
    fn backward_all(&self, forward: &Forward, gradients: Vec<DMatrix<f32>>, sums: &mut [Gradients]) {
        assert_eq!(gradients.len(), sums.len(), "one output gradient per loss");
        for (sum, gradient) in sums.iter_mut().zip(gradients) {
            self.backward_into(forward, gradient, sum);
        }
    }

    /// Runs `per_chunk(c, sums)` for chunks 0..chunks in parallel, `sums` being one gradient
    /// per loss that the chunk adds to. Chunks are summed in fixed groups of [`GROUP`], in
    /// chunk order, and the groups' sums are added in order: the same result on any number of
    /// threads. Returns the sums and what each chunk returned, in chunk order.
    fn sum_over_chunks<T: Send>(
        &self,
        chunks: usize,
        losses: usize,
        per_chunk: impl Fn(usize, &mut [Gradients]) -> T + Sync,
    ) -> (Vec<Gradients>, Vec<T>) {
        let zeros = || vec![Gradients::zeros(self); losses];
        let parts: Vec<(Vec<Gradients>, Vec<T>)> = (0..chunks.div_ceil(GROUP))
            .into_par_iter()
            .map(|group| {
                let mut sums = zeros();
                let results = (group * GROUP..chunks.min((group + 1) * GROUP))
                    .map(|c| per_chunk(c, &mut sums))
                    .collect();
                (sums, results)
            })
            .collect();
        let mut total: Option<Vec<Gradients>> = None;
        let mut results = Vec::with_capacity(chunks);
        for (sums, part) in parts {
            match total.as_mut() {
                None => total = Some(sums),
                Some(total) => total.iter_mut().zip(&sums).for_each(|(t, s)| t.add_assign(s)),
            }
            results.extend(part);
        }
        (total.unwrap_or_else(zeros), results)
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
        // The same mask for every pass: a generator restarted from the same seed.
        let run = |net: &Mlp| {
            let mask = dropout_mask(
                6,
                x.ncols(),
                0.7,
                &mut <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(5),
            );
            net.forward_with_dropout(&x, Some((0, mask)))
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
    fn dropout_masks_keep_the_asked_share_at_the_right_scale() {
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(9);
        let mask = dropout_mask(1000, 200, 0.9, &mut rng);
        let kept = mask.iter().filter(|&&m| m != 0.0).count() as f64 / mask.len() as f64;
        // 200,000 Bernoulli(0.9) draws: the standard deviation of the share is 0.00067.
        assert!((kept - 0.9).abs() < 0.003, "{kept}");
        assert!(mask.iter().all(|&m| m == 0.0 || m == 1.0 / 0.9));
        assert!(dropout_mask(10, 10, 1.0, &mut rng).iter().all(|&m| m == 1.0));
        // Entry k is the k-th next_u32 of the same stream against keep x 2^32.
        let seeded = || <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(4);
        let mut reference = seeded();
        let mask = dropout_mask(7, 9, 0.3, &mut seeded());
        for &m in mask.iter() {
            let kept = f64::from(rand::Rng::next_u32(&mut reference)) < 0.3f64 * 4_294_967_296.0;
            assert_eq!(m, if kept { 1.0 / 0.3 } else { 0.0 });
        }
        assert!(dropout_mask(10, 10, 0.0, &mut rng).iter().all(|&m| m == 0.0));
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
    fn a_flat_vector_of_the_wrong_length_is_an_error_and_changes_nothing() {
        // [3, 4, 2]: 3x4 + 4x2 weights and 4 + 2 biases = 26 parameters.
        let mut net =
            Mlp::from_params(&MlpParams::he_init(&[3, 4, 2], 5), Activation::Tanh, Activation::Tanh);
        let before = net.flat();
        assert_eq!(before.len(), 26);
        for wrong in [0, 25, 27] {
            let error = net.set_flat(&vec![1.0; wrong]).unwrap_err();
            assert_eq!(error, ParameterCount { expected: 26, found: wrong });
            assert_eq!(Gradients::from_flat(&net, &vec![1.0; wrong]).unwrap_err(), error);
        }
        assert_eq!(net.flat(), before, "nothing was written");
        net.set_flat(&[0.5; 26]).unwrap();
        assert!(net.flat().iter().all(|&v| v == 0.5));
    }

    #[test]
    fn jvp_matches_a_central_finite_difference_of_the_output() {
        for (hidden, output) in [(Activation::Tanh, Activation::Tanh), (Activation::Relu, Activation::Linear)]
        {
            let net = Mlp::from_params(&MlpParams::he_init(&[5, 7, 4, 2], 11), hidden, output);
            let x = batch(5, 6);
            let direction: Vec<f64> =
                (0..net.parameter_count()).map(|k| ((k * 31 % 17) as f64 / 17.0) - 0.5).collect();
            let jvp = net.jvp(&net.forward(&x), &Gradients::from_flat(&net, &direction).unwrap());
            let eps = 1e-3;
            let shifted = |sign: f64| {
                let mut n = net.clone();
                let p: Vec<f64> =
                    net.flat().iter().zip(&direction).map(|(p, d)| p + sign * eps * d).collect();
                n.set_flat(&p).unwrap();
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
        copy.set_flat(&net.flat()).unwrap();
        assert_eq!(copy, net);
        // More than one group of chunks, the last chunk partial.
        let x = batch(6, (GROUP + 1) * CHUNK + 37);
        let c = DMatrix::from_fn(2, x.ncols(), |i, j| ((i + j) % 3) as f32 - 1.0);
        let whole = net.forward(&x);
        let chunks = net.forward_chunks(&x);
        assert_eq!(chunks.len(), GROUP + 2);
        let columns: Vec<_> = chunks.iter().flat_map(|f| f.output().column_iter()).collect();
        let outputs = DMatrix::from_columns(&columns);
        assert_eq!(outputs, net.predict_chunks(&x), "the same chunks give the same bits");
        for (a, b) in outputs.iter().zip(whole.output().iter()) {
            assert!((a - b).abs() <= 1e-6, "{a} vs {b}");
        }
        let g = net.backward(&whole, &c).to_flat();
        let sums = net.backward_chunks(&chunks, 2, |first, f| {
            let part = c.columns(first, f.output().ncols()).into_owned();
            vec![part.clone(), part * 2.0]
        });
        let (gc, doubled) = (&sums[0], &sums[1]);
        for ((a, b), d) in g.iter().zip(&gc.to_flat()).zip(&doubled.to_flat()) {
            assert!((a - b).abs() <= 1e-4 * (1.0 + a.abs()), "{a} vs {b}");
            assert!((2.0 * b - d).abs() <= 1e-4 * (1.0 + d.abs()), "{b} vs {d}");
        }
    }
}
