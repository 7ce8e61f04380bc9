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

    #[test]
    fn gae_equals_the_explicit_double_sum() {
        let r = [0.3, -0.1, 0.0, 10.0, 0.2];
        let v = [1.0, 2.0, -0.5, 0.7, 3.0];
        let (last, gamma, lambda) = (4.0, 0.99, 0.96);
        let a = gae(&r, &v, last, gamma, lambda);
        let n = r.len();
        for t in 0..n {
            // Independent: sum over k of (gamma lambda)^k delta_{t+k}, written out.
            let mut reference = 0.0;
            for k in t..n {
                let next = if k + 1 < n { v[k + 1] } else { last };
                let mut delta = r[k] + gamma * next - v[k];
                if k + 1 == n {
                    delta -= lambda * gamma * last;
                }
                reference += (gamma * lambda).powi((k - t) as i32) * delta;
            }
            assert!((a[t] - reference).abs() < 1e-12, "{t}");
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
