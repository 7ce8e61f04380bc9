//! The stochastic policy: a diagonal Gaussian whose mean is the network's tanh output scaled
//! to the action ranges and whose log-std is a learnt, state-independent vector of size 2
//! (seed `cpo.py` l.65-103, docs/seed-code-facts.md §1).
//!
//! Parameters, flattened, are the network's ([`Mlp::flat`]) followed by the two log-stds.
//! The Fisher information of a Gaussian with fixed covariance is exact and closed form:
//! for the mean parameters F = E_s[J_mu^T Sigma^-1 J_mu], for each log-std 2, and no cross
//! terms; its products come from one forward-mode and one backward pass (no Hessian of the KL
//! is formed).

use crate::nn::{Forward, Gradients, Mlp, ParameterCount};
use nalgebra::DMatrix;
use policy_core::weights::ActionRange;
use rand::Rng;

const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// The policy.
#[derive(Clone, Debug, PartialEq)]
pub struct GaussianPolicy {
    /// The mean network (tanh output).
    pub net: Mlp,
    /// log sigma of (v, omega).
    pub log_std: [f64; 2],
    /// The physical ranges the tanh outputs map to.
    pub actions: [ActionRange; 2],
}

/// Half the width of a range: d(mean)/d(tanh output).
fn half_width(r: &ActionRange) -> f64 {
    f64::from(r.hi - r.lo) * 0.5
}

impl GaussianPolicy {
    /// Parameters in the flat order.
    pub fn flat(&self) -> Vec<f64> {
        let mut p = self.net.flat();
        p.extend(self.log_std);
        p
    }

    /// Sets parameters from the flat order: the network's, then the two log-stds.
    pub fn set_flat(&mut self, flat: &[f64]) -> Result<(), ParameterCount> {
        let too_short = ParameterCount { expected: self.net.parameter_count() + 2, found: flat.len() };
        let [network @ .., log_std_v, log_std_omega] = flat else { return Err(too_short) };
        self.net
            .set_flat(network)
            .map_err(|e| ParameterCount { expected: e.expected + 2, found: flat.len() })?;
        self.log_std = [*log_std_v, *log_std_omega];
        Ok(())
    }

    /// sigma of (v, omega).
    pub fn std(&self) -> [f64; 2] {
        self.log_std.map(f64::exp)
    }

    /// Physical means from the network outputs (`2 x batch`).
    pub fn means(&self, outputs: &DMatrix<f32>) -> DMatrix<f64> {
        DMatrix::from_fn(2, outputs.ncols(), |k, j| f64::from(self.actions[k].denormalise(outputs[(k, j)])))
    }

    /// One action per column of `means`, a = mean + sigma * N(0, 1).
    pub fn sample(&self, mean: [f64; 2], rng: &mut impl Rng) -> [f64; 2] {
        let s = self.std();
        [0, 1].map(|k| mean[k] + s[k] * navsim::rng::standard_normal(rng))
    }

    /// log pi(a | s) of each column.
    pub fn log_probs(&self, means: &DMatrix<f64>, actions: &DMatrix<f64>) -> Vec<f64> {
        let s = self.std();
        (0..means.ncols())
            .map(|j| {
                (0..2)
                    .map(|k| {
                        let z = (actions[(k, j)] - means[(k, j)]) / s[k];
                        -0.5 * z * z - self.log_std[k] - 0.5 * LN_2PI
                    })
                    .sum()
            })
            .collect()
    }

    /// Entropy of the action distribution (the same in every state).
    pub fn entropy(&self) -> f64 {
        self.log_std.iter().map(|l| l + 0.5 * (LN_2PI + 1.0)).sum()
    }

    /// Mean over columns of KL(pi_self || pi_old), summed over the two dimensions (seed
    /// `cpo.py` l.122-127).
    pub fn mean_kl(&self, means: &DMatrix<f64>, old: &GaussianPolicy, old_means: &DMatrix<f64>) -> f64 {
        let (s, so) = (self.std(), old.std());
        let n = means.ncols().max(1) as f64;
        let mut total = 0.0;
        for j in 0..means.ncols() {
            for k in 0..2 {
                let d = means[(k, j)] - old_means[(k, j)];
                total += (so[k] / s[k]).ln() + (s[k] * s[k] + d * d) / (2.0 * so[k] * so[k]) - 0.5;
            }
        }
        total / n
    }

    /// Gradients of sum_j weight_j log pi(a_j | s_j) over the batch `observations`, one per
    /// weight vector: `weights[r][j]` is the per-sample coefficient of the r-th, e.g. -A_j / N.
    /// The vectors share one forward and backward pass, chunk by chunk
    /// ([`Mlp::gradient_chunks`]). Also returns the network's outputs on the batch.
    pub fn weighted_log_prob_gradients(
        &self,
        observations: &DMatrix<f32>,
        actions: &DMatrix<f64>,
        weights: &[&[f64]],
    ) -> (DMatrix<f32>, Vec<Vec<f64>>) {
        let s = self.std();
        // d log pi / d mean_k = (a_k - mean_k) / sigma_k^2; d mean_k / d tanh_k = half width.
        let (outputs, net_grads) = self.net.gradient_chunks(observations, weights.len(), |first, out| {
            weights
                .iter()
                .map(|weight| {
                    DMatrix::from_fn(2, out.ncols(), |k, j| {
                        let col = first + j;
                        let mean = f64::from(self.actions[k].denormalise(out[(k, j)]));
                        (weight[col] * (actions[(k, col)] - mean) / (s[k] * s[k])
                            * half_width(&self.actions[k])) as f32
                    })
                })
                .collect()
        });
        let means = self.means(&outputs);
        let gradients = net_grads
            .iter()
            .zip(weights)
            .map(|(net_grad, weight)| {
                let mut g = net_grad.to_flat();
                // d log pi / d log sigma_k = z_k^2 - 1.
                for k in 0..2 {
                    let total: f64 = (0..means.ncols())
                        .map(|j| {
                            let z = (actions[(k, j)] - means[(k, j)]) / s[k];
                            weight[j] * (z * z - 1.0)
                        })
                        .sum();
                    g.push(total);
                }
                g
            })
            .collect();
        (outputs, gradients)
    }

    /// The Fisher-vector products F v of the mean KL at the current parameters, on the cached
    /// forward passes `forwards` (of the current network), plus `damping` v, for each v of
    /// `vs`. The vectors share each chunk's pass; each product is the same as alone.
    pub fn fisher_vector_products(&self, forwards: &[Forward], vs: &[&[f64]], damping: f64) -> Vec<Vec<f64>> {
        let directions: Vec<Gradients> = vs
            .iter()
            .map(|v| {
                let network = &v[..v.len().saturating_sub(2)];
                Gradients::from_flat(&self.net, network)
                    .expect("CG directions have the policy's parameter count")
            })
            .collect();
        let s = self.std();
        let n: usize = forwards.iter().map(|f| f.output().ncols()).sum();
        let scale = 1.0 / n.max(1) as f64;
        // J^T Sigma^-1 J v / N, with J the Jacobian of the physical mean: the tanh output's
        // Jacobian times the half width on each side.
        let products = self.net.backward_chunks(forwards, vs.len(), |_, f| {
            directions
                .iter()
                .map(|direction| {
                    let jv = self.net.jvp(f, direction);
                    DMatrix::from_fn(2, jv.ncols(), |k, j| {
                        let h = half_width(&self.actions[k]);
                        (f64::from(jv[(k, j)]) * h * h / (s[k] * s[k]) * scale) as f32
                    })
                })
                .collect()
        });
        products
            .iter()
            .zip(vs)
            .map(|(product, v)| {
                let n_net = v.len() - 2;
                let mut out = product.to_flat();
                out.extend([2.0 * v[n_net], 2.0 * v[n_net + 1]]);
                for (o, vi) in out.iter_mut().zip(v.iter()) {
                    *o += damping * vi;
                }
                out
            })
            .collect()
    }
}

#[cfg(test)]
// Index loops read like the formulas they check.
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use crate::nn::Activation;
    use crate::params::MlpParams;
    use policy_core::weights::ActionRange;

    fn policy() -> GaussianPolicy {
        GaussianPolicy {
            net: Mlp::from_params(&MlpParams::he_init(&[3, 4, 2], 7), Activation::Tanh, Activation::Tanh),
            log_std: [0.5f64.ln(), 0.75f64.ln()],
            actions: [ActionRange { lo: -0.2, hi: 0.9 }, ActionRange { lo: -1.5, hi: 1.5 }],
        }
    }

    #[test]
    fn set_flat_takes_the_network_then_both_log_stds_and_rejects_any_other_length() {
        let mut pi = policy();
        let n = pi.net.parameter_count(); // 26
        for wrong in [0, 1, n, n + 1, n + 3] {
            assert_eq!(pi.set_flat(&vec![0.1; wrong]), Err(ParameterCount { expected: n + 2, found: wrong }));
        }
        assert_eq!(pi.flat(), policy().flat(), "nothing was written");
        let mut flat = vec![0.25; n];
        flat.extend([-1.0, -2.0]);
        pi.set_flat(&flat).unwrap();
        assert_eq!(pi.log_std, [-1.0, -2.0]);
        assert_eq!(pi.flat(), flat);
    }

    fn states(n: usize) -> DMatrix<f32> {
        DMatrix::from_fn(3, n, |i, j| ((i * 5 + j * 3) as f32 * 0.71).sin())
    }

    fn kl_at(old: &GaussianPolicy, theta: &[f64], x: &DMatrix<f32>) -> f64 {
        let mut p = old.clone();
        p.set_flat(theta).unwrap();
        let old_means = old.means(old.net.forward(x).output());
        p.mean_kl(&p.means(p.net.forward(x).output()), old, &old_means)
    }

    /// F against the Hessian of the mean KL at theta_old, by central second differences in
    /// every pair of coordinates (an independent, derivative-free reference).
    #[test]
    fn fisher_vector_products_match_a_finite_difference_hessian_of_the_kl() {
        let pi = policy();
        let x = states(9);
        let theta = pi.flat();
        let n = theta.len();
        let forwards = pi.net.forward_chunks(&x);
        let eps = 1e-2;
        let at = |i: usize, si: f64, j: usize, sj: f64| {
            let mut t = theta.clone();
            t[i] += si * eps;
            t[j] += sj * eps;
            kl_at(&pi, &t, &x)
        };
        let mut hessian = vec![vec![0.0; n]; n];
        for i in 0..n {
            for j in 0..n {
                hessian[i][j] = (at(i, 1.0, j, 1.0) - at(i, 1.0, j, -1.0) - at(i, -1.0, j, 1.0)
                    + at(i, -1.0, j, -1.0))
                    / (4.0 * eps * eps);
            }
        }
        for trial in 0..3 {
            let v: Vec<f64> = (0..n).map(|k| (((k + 7 * trial) * 13 % 11) as f64 / 11.0) - 0.45).collect();
            let fv = pi.fisher_vector_products(&forwards, &[&v], 0.0).remove(0);
            // Alongside another vector, the product is the same to the bit.
            let other: Vec<f64> = v.iter().rev().map(|x| 2.0 * x).collect();
            assert_eq!(pi.fisher_vector_products(&forwards, &[&other, &v], 0.0)[1], fv);
            for i in 0..n {
                let reference: f64 = (0..n).map(|j| hessian[i][j] * v[j]).sum();
                assert!(
                    (fv[i] - reference).abs() <= 2e-3 * (1.0 + reference.abs()),
                    "{trial} {i}: {} vs {reference}",
                    fv[i]
                );
            }
        }
    }

    /// The log-likelihood gradient against central differences of sum_j w_j log pi.
    #[test]
    fn log_prob_gradient_matches_finite_differences() {
        let pi = policy();
        let x = states(7);
        let actions = DMatrix::from_fn(2, 7, |k, j| 0.3 * (j as f64) - 0.5 + 0.2 * k as f64);
        let w: Vec<f64> = (0..7).map(|j| (j as f64 - 3.0) * 0.4).collect();
        let (outputs, mut g) = pi.weighted_log_prob_gradients(&x, &actions, &[&w]);
        assert_eq!(&outputs, pi.net.forward(&x).output());
        let g = g.remove(0);
        let objective = |theta: &[f64]| {
            let mut p = pi.clone();
            p.set_flat(theta).unwrap();
            let lp = p.log_probs(&p.means(p.net.forward(&x).output()), &actions);
            lp.iter().zip(&w).map(|(l, w)| l * w).sum::<f64>()
        };
        let theta = pi.flat();
        for i in 0..theta.len() {
            let (mut plus, mut minus) = (theta.clone(), theta.clone());
            plus[i] += 1e-3;
            minus[i] -= 1e-3;
            let numeric = (objective(&plus) - objective(&minus)) / 2e-3;
            assert!((numeric - g[i]).abs() <= 2e-3 * (1.0 + numeric.abs()), "{i}: {numeric} vs {}", g[i]);
        }
    }

    #[test]
    fn entropy_and_log_probs_match_the_closed_form_gaussian() {
        let pi = policy();
        let means = DMatrix::from_column_slice(2, 1, &[0.1, -0.2]);
        let a = DMatrix::from_column_slice(2, 1, &[0.6, 0.55]);
        // N(0.6; 0.1, 0.5) N(0.55; -0.2, 0.75): z = 1 and 1.
        let expected = -1.0 - 0.5f64.ln() - 0.75f64.ln() - LN_2PI;
        assert!((pi.log_probs(&means, &a)[0] - expected).abs() < 1e-12);
        let h = (0.5f64 * 0.75 * 2.0 * std::f64::consts::PI * std::f64::consts::E).ln();
        assert!((pi.entropy() - h).abs() < 1e-12);
    }
}
