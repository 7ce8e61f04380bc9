//! Conjugate gradient for F x = b with F symmetric positive definite, given only products
//! F v (seed `utils/common.py` l.18-34: at most 20 iterations, stop when r.r < 1e-10), for one
//! or several right-hand sides at once.

/// r.r below which the seed stops.
pub const RESIDUAL_TOLERANCE: f64 = 1e-10;

/// Dot product.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

/// One system's conjugate-gradient state.
struct System {
    x: Vec<f64>,
    r: Vec<f64>,
    p: Vec<f64>,
    rr: f64,
    done: bool,
}

/// Solves F x = b approximately with `iterations` steps from x = 0, for each b of `bs`.
///
/// The systems run in lockstep, each with its own recurrence: every step asks `product` for
/// F p of all systems still running at once (so a caller can share one pass over the data
/// between them), and each result equals what that system alone would give. A system stops
/// when r.r falls below [`RESIDUAL_TOLERANCE`] or F is not positive along its p.
pub fn conjugate_gradients(
    mut product: impl FnMut(&[&[f64]]) -> Vec<Vec<f64>>,
    bs: &[&[f64]],
    iterations: usize,
) -> Vec<Vec<f64>> {
    let mut systems: Vec<System> = bs
        .iter()
        .map(|b| System { x: vec![0.0; b.len()], r: b.to_vec(), p: b.to_vec(), rr: dot(b, b), done: false })
        .collect();
    for _ in 0..iterations {
        for s in systems.iter_mut() {
            s.done |= s.rr < RESIDUAL_TOLERANCE;
        }
        let running: Vec<usize> = (0..systems.len()).filter(|&k| !systems[k].done).collect();
        if running.is_empty() {
            break;
        }
        let directions: Vec<&[f64]> = running.iter().map(|&k| systems[k].p.as_slice()).collect();
        let products = product(&directions);
        for (&k, fp) in running.iter().zip(products) {
            let s = &mut systems[k];
            let pfp = dot(&s.p, &fp);
            if pfp <= 0.0 || !pfp.is_finite() {
                // Not positive definite along p (cannot happen with damping > 0): stop here.
                s.done = true;
                continue;
            }
            let alpha = s.rr / pfp;
            for ((x, r), (p, fp)) in s.x.iter_mut().zip(s.r.iter_mut()).zip(s.p.iter().zip(&fp)) {
                *x += alpha * p;
                *r -= alpha * fp;
            }
            let rr_new = dot(&s.r, &s.r);
            let beta = rr_new / s.rr;
            for (p, r) in s.p.iter_mut().zip(&s.r) {
                *p = r + beta * *p;
            }
            s.rr = rr_new;
        }
    }
    systems.into_iter().map(|s| s.x).collect()
}

#[cfg(test)]
// Index loops read like the formulas they check.
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_small_spd_system_exactly_in_n_steps() {
        // F = M^T M + I for a fixed M; the reference solution by Gaussian elimination in f64.
        let m = [[2.0, 1.0, 0.0, 0.5], [0.0, 1.0, 3.0, 0.0], [1.0, 0.0, 1.0, 1.0], [0.5, 2.0, 0.0, 1.0]];
        let mut f = [[0.0; 4]; 4];
        for i in 0..4 {
            for j in 0..4 {
                f[i][j] = (0..4).map(|k| m[k][i] * m[k][j]).sum::<f64>() + if i == j { 1.0 } else { 0.0 };
            }
        }
        let b = [1.0, -2.0, 0.5, 3.0];
        let multiply = |v: &[f64]| -> Vec<f64> { (0..4).map(|i| dot(&f[i], v)).collect() };
        // A second, already-solved system (b = 0) and a third one run alongside.
        let b2 = [0.5, 0.5, -1.0, 2.0];
        let mut calls = Vec::new();
        let xs = conjugate_gradients(
            |vs| {
                calls.push(vs.len());
                vs.iter().map(|v| multiply(v)).collect()
            },
            &[&b, &[0.0; 4], &b2],
            10,
        );
        assert_eq!(xs[1], vec![0.0; 4], "a zero right-hand side needs no step");
        assert!(calls.iter().all(|&n| n <= 2), "{calls:?}");
        let x = &xs[0];
        // Elimination.
        let mut a: Vec<Vec<f64>> = (0..4).map(|i| f[i].iter().copied().chain([b[i]]).collect()).collect();
        for c in 0..4 {
            for r in c + 1..4 {
                let k = a[r][c] / a[c][c];
                for j in c..5 {
                    a[r][j] -= k * a[c][j];
                }
            }
        }
        let mut reference = [0.0; 4];
        for r in (0..4).rev() {
            reference[r] = (a[r][4] - (r + 1..4).map(|j| a[r][j] * reference[j]).sum::<f64>()) / a[r][r];
        }
        for (x, r) in x.iter().zip(reference) {
            assert!((x - r).abs() < 1e-9, "{x} vs {r}");
        }
        let residual: Vec<f64> = multiply(&xs[2]).iter().zip(&b2).map(|(a, b)| a - b).collect();
        assert!(dot(&residual, &residual) < 1e-12, "{residual:?}");
    }
}
