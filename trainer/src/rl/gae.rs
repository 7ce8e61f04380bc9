//! Advantages and returns of one episode (seed `utils/common.py` l.8-16, `train_cpo.py`
//! l.196-232; Schulman et al. 2016, "High-dimensional continuous control using generalized
//! advantage estimation").

/// Discounted sums from every step to the end: out_t = sum_k factor^k x_{t+k}.
pub fn discounted_to_go(x: &[f64], factor: f64) -> Vec<f64> {
    let mut out = vec![0.0; x.len()];
    let mut running = 0.0;
    for t in (0..x.len()).rev() {
        running = x[t] + factor * running;
        out[t] = running;
    }
    out
}

/// GAE(gamma, lambda) advantages of one episode. `values[t]` = V(s_t) and `last_value` =
/// V(s'_T), the value of the state after the last step.
///
/// The seed's terminal correction is kept: the last TD error is reduced by
/// lambda gamma V(s'_T), so the bootstrap of the last step is scaled by (1 - lambda), whether
/// the episode ended at the goal or at the timeout (docs/seed-code-facts.md §3, §10.4).
pub fn gae(rewards: &[f64], values: &[f64], last_value: f64, gamma: f64, lambda: f64) -> Vec<f64> {
    let n = rewards.len();
    let deltas: Vec<f64> = (0..n)
        .map(|t| {
            let next = if t + 1 < n { values[t + 1] } else { (1.0 - lambda) * last_value };
            rewards[t] + gamma * next - values[t]
        })
        .collect();
    discounted_to_go(&deltas, gamma * lambda)
}

#[cfg(test)]
// Index loops read like the formulas they check.
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;

    /// The lambda-return of step t by its definition (Sutton and Barto, "Reinforcement
    /// Learning", 2nd ed., eq. 12.3): a (1 - lambda) lambda^(n-1) weighted mix of the n-step
    /// returns, for an episode that ends after its last step in an absorbing state of value 0
    /// (so every return longer than the episode is the Monte Carlo return, and only the n-step
    /// return that ends exactly at the end bootstraps from V(s'_T) = `last`).
    fn lambda_return(r: &[f64], v: &[f64], last: f64, gamma: f64, lambda: f64, t: usize) -> f64 {
        let horizon = r.len() - t;
        let value_at = |k: usize| if k < r.len() { v[k] } else { last };
        let reward_sum = |steps: usize| (0..steps).map(|k| gamma.powi(k as i32) * r[t + k]).sum::<f64>();
        let n_step = |n: usize| reward_sum(n) + gamma.powi(n as i32) * value_at(t + n);
        let mixed: f64 = (1..=horizon).map(|n| (1.0 - lambda) * lambda.powi(n as i32 - 1) * n_step(n)).sum();
        mixed + lambda.powi(horizon as i32) * reward_sum(horizon)
    }

    #[test]
    fn gae_is_the_lambda_return_minus_the_value_with_an_absorbing_end() {
        let r = [0.3, -0.1, 0.0, 10.0, 0.2];
        let v = [1.0, 2.0, -0.5, 0.7, 3.0];
        for (last, gamma, lambda) in [(4.0, 0.99, 0.96), (-2.0, 0.9, 0.5), (1.0, 0.99, 0.0)] {
            let a = gae(&r, &v, last, gamma, lambda);
            for t in 0..r.len() {
                let reference = lambda_return(&r, &v, last, gamma, lambda, t) - v[t];
                assert!((a[t] - reference).abs() < 1e-12, "t {t}, lambda {lambda}: {} vs {reference}", a[t]);
            }
        }
    }

    #[test]
    fn with_lambda_one_advantages_are_monte_carlo_returns_minus_values() {
        let r = [1.0, 0.0, 2.0];
        let v = [0.5, 0.1, -0.3];
        let returns = discounted_to_go(&r, 0.9);
        assert!((returns[0] - (1.0 + 0.9 * 0.0 + 0.81 * 2.0)).abs() < 1e-12);
        let a = gae(&r, &v, 7.0, 0.9, 1.0);
        for t in 0..3 {
            assert!((a[t] - (returns[t] - v[t])).abs() < 1e-12);
        }
    }
}
