//! The reward value function V(s) and its fit: one trust-region natural-gradient step of
//! least-squares regression on Monte-Carlo returns per iteration (seed `cpo.py` l.300-455,
//! the rllab "GaussianMLPBaseline with a trust region" style; docs/seed-code-facts.md §3).
//!
//! The regression is read as a Gaussian model N(V(s), sigma^2) with sigma^2 the current mean
//! squared error; the step keeps KL(N(V_old, sigma^2) || N(V_new, sigma^2)) =
//! mean (V_new - V_old)^2 / (2 sigma^2) under the limit, so its Fisher matrix is
//! J^T J / (N sigma^2).

use super::cg::{conjugate_gradients, dot};
use super::cpo::line_search;
use crate::nn::{Gradients, Mlp};
use nalgebra::DMatrix;

/// Settings of the fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ValueFitConfig {
    /// KL limit.
    pub max_kl: f64,
    /// CG iterations.
    pub cg_iterations: usize,
    /// Damping of the Fisher-vector products.
    pub damping: f64,
    /// Line-search steps and ratio.
    pub backtracks: usize,
    /// Backtracking ratio.
    pub backtrack_ratio: f64,
    /// Fisher-vector products on every k-th sample.
    pub fisher_subsample: usize,
}

/// What the fit did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ValueFit {
    /// Explained variance of the returns before the step, 1 - Var(y - V) / Var(y).
    pub explained_variance_before: f64,
    /// After the step (equal to before when the step was rejected).
    pub explained_variance_after: f64,
}

/// 1 - Var(y - p) / Var(y); 0 when y is constant.
pub fn explained_variance(predictions: &[f64], targets: &[f64]) -> f64 {
    let var = |x: &mut dyn Iterator<Item = f64>, n: f64| {
        let v: Vec<f64> = x.collect();
        let mean = v.iter().sum::<f64>() / n;
        v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n
    };
    let n = targets.len().max(1) as f64;
    let vy = var(&mut targets.iter().copied(), n);
    if vy <= 0.0 {
        return 0.0;
    }
    1.0 - var(&mut predictions.iter().zip(targets).map(|(p, y)| y - p), n) / vy
}

/// The value function's pass over a batch at its current parameters: one forward and one
/// backward pass per chunk ([`Mlp::gradient_chunks`]), no activations kept.
#[derive(Clone, Debug)]
pub struct Regression {
    /// V(s) of every column.
    pub predictions: Vec<f64>,
    /// Gradient of the mean squared error towards the targets, flat ([`Mlp::flat`]'s order).
    pub gradient: Vec<f64>,
}

impl Regression {
    /// The pass of `net` over `x` towards `targets`.
    pub fn at(net: &Mlp, x: &DMatrix<f32>, targets: &[f64]) -> Self {
        let n = targets.len().max(1) as f64;
        // d MSE / d V_j = 2 (V_j - y_j) / N.
        let (outputs, mut gradients) = net.gradient_chunks(x, 1, |first, out| {
            vec![DMatrix::from_fn(1, out.ncols(), |_, j| {
                (2.0 * (f64::from(out[(0, j)]) - targets[first + j]) / n) as f32
            })]
        });
        Regression {
            predictions: outputs.iter().map(|&v| f64::from(v)).collect(),
            gradient: gradients.pop().map(|g| g.to_flat()).unwrap_or_default(),
        }
    }
}

fn mse(p: &[f64], y: &[f64]) -> f64 {
    p.iter().zip(y).map(|(p, y)| (p - y) * (p - y)).sum::<f64>() / y.len().max(1) as f64
}

/// Every k-th column of `x`.
pub fn every_kth_column(x: &DMatrix<f32>, k: usize) -> DMatrix<f32> {
    let k = k.max(1);
    let n = x.ncols().div_ceil(k);
    DMatrix::from_fn(x.nrows(), n, |i, j| x[(i, j * k)])
}

/// One trust-region step of `net` towards `targets` on inputs `x`, from its pass over them
/// at the current parameters (`start`).
pub fn fit(
    net: &mut Mlp,
    x: &DMatrix<f32>,
    targets: &[f64],
    start: &Regression,
    config: ValueFitConfig,
) -> ValueFit {
    let old = &start.predictions;
    let before = explained_variance(old, targets);
    let old_mse = mse(old, targets);
    let variance = old_mse.max(1e-8);
    let n = targets.len().max(1) as f64;
    let gradient = &start.gradient;
    let sub = net.forward_chunks(&every_kth_column(x, config.fisher_subsample));
    let m: usize = sub.iter().map(|f| f.output().ncols()).sum();
    let fvp = |v: &[f64]| {
        let direction =
            Gradients::from_flat(net, v).expect("CG directions have the value net's parameter count");
        let scale = 1.0 / (m.max(1) as f64 * variance);
        let mut out = net.backward_chunks(&sub, 1, |_, f| {
            vec![net.jvp(f, &direction).map(|t| (f64::from(t) * scale) as f32)]
        })[0]
            .to_flat();
        for (o, v) in out.iter_mut().zip(v) {
            *o += config.damping * v;
        }
        out
    };
    let s = conjugate_gradients(|vs| vs.iter().map(|v| fvp(v)).collect(), &[gradient], config.cg_iterations)
        .remove(0);
    let sfs = dot(&s, &fvp(&s));
    let full: Vec<f64> = s.iter().map(|x| x * (2.0 * config.max_kl / sfs.max(1e-12)).sqrt()).collect();
    let theta = net.flat();
    let mut trial = net.clone();
    let mut after = before;
    let accepted = line_search(&theta, &full, config.backtracks, config.backtrack_ratio, |candidate| {
        trial.set_flat(candidate).expect("a line-search candidate has the value net's parameter count");
        let p: Vec<f64> = trial.predict_chunks(x).iter().map(|&v| f64::from(v)).collect();
        let kl = p.iter().zip(old).map(|(a, b)| (a - b) * (a - b)).sum::<f64>() / (2.0 * variance * n);
        let ok = mse(&p, targets) < old_mse && kl < config.max_kl;
        if ok {
            after = explained_variance(&p, targets);
        }
        ok
    });
    if let Some((theta, _)) = accepted.as_ref() {
        net.set_flat(theta).expect("the accepted step has the value net's parameter count");
    }
    ValueFit { explained_variance_before: before, explained_variance_after: after }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::Activation;
    use crate::params::MlpParams;

    #[test]
    fn explained_variance_of_perfect_and_mean_predictions() {
        let y = [1.0, 2.0, 4.0];
        assert!((explained_variance(&y, &y) - 1.0).abs() < 1e-12);
        assert!(explained_variance(&[7.0 / 3.0; 3], &y).abs() < 1e-12);
    }

    #[test]
    fn the_regression_pass_gives_the_predictions_and_the_finite_difference_gradient() {
        let net =
            Mlp::from_params(&MlpParams::he_init(&[3, 5, 4, 1], 8), Activation::Tanh, Activation::Linear);
        let x = DMatrix::from_fn(3, 11, |i, j| ((i * 5 + j * 3) as f32 * 0.37).sin());
        let y: Vec<f64> = (0..11).map(|j| (j as f64 * 0.3).cos()).collect();
        let pass = Regression::at(&net, &x, &y);
        let reference: Vec<f64> = net.forward(&x).output().iter().map(|&v| f64::from(v)).collect();
        assert_eq!(pass.predictions, reference);
        let mse_at = |theta: &[f64]| {
            let mut n = net.clone();
            n.set_flat(theta).unwrap();
            let p: Vec<f64> = n.forward(&x).output().iter().map(|&v| f64::from(v)).collect();
            mse(&p, &y)
        };
        let theta = net.flat();
        for i in 0..theta.len() {
            let (mut plus, mut minus) = (theta.clone(), theta.clone());
            plus[i] += 1e-3;
            minus[i] -= 1e-3;
            let numeric = (mse_at(&plus) - mse_at(&minus)) / 2e-3;
            let analytic = pass.gradient[i];
            assert!(
                (numeric - analytic).abs() <= 2e-3 * (1.0 + numeric.abs()),
                "{i}: {numeric} vs {analytic}"
            );
        }
    }

    #[test]
    fn repeated_steps_fit_a_smooth_function_within_the_kl_limit() {
        let mut net =
            Mlp::from_params(&MlpParams::he_init(&[2, 16, 16, 1], 3), Activation::Tanh, Activation::Linear);
        let x = DMatrix::from_fn(2, 200, |i, j| ((i * 97 + j * 31) % 200) as f32 / 100.0 - 1.0);
        let y: Vec<f64> =
            (0..200).map(|j| f64::from(x[(0, j)]) * 2.0 - f64::from(x[(1, j)]).powi(2)).collect();
        let config = ValueFitConfig {
            max_kl: 0.05,
            cg_iterations: 20,
            damping: 1e-3,
            backtracks: 15,
            backtrack_ratio: 0.8,
            fisher_subsample: 1,
        };
        let mut last = None;
        for _ in 0..30 {
            let start = Regression::at(&net, &x, &y);
            let before = start.predictions.clone();
            let fit = fit(&mut net, &x, &y, &start, config);
            let after: Vec<f64> = net.forward(&x).output().iter().map(|&v| f64::from(v)).collect();
            let variance = mse(&before, &y);
            let kl =
                before.iter().zip(&after).map(|(a, b)| (a - b) * (a - b)).sum::<f64>() / (400.0 * variance);
            assert!(kl < config.max_kl * 1.0001, "KL {kl}");
            last = Some(fit);
        }
        let last = last.unwrap();
        assert!(last.explained_variance_after > 0.9, "{last:?}");
    }
}
