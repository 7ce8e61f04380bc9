//! Conjugate gradient for F x = b with F symmetric positive definite, given only products
//! F v (seed `utils/common.py` l.18-34: at most 20 iterations, stop when r.r < 1e-10).

/// r.r below which the seed stops.
pub const RESIDUAL_TOLERANCE: f64 = 1e-10;

/// Dot product.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

/// Solves F x = b approximately with `iterations` steps from x = 0.
pub fn conjugate_gradient(
    mut product: impl FnMut(&[f64]) -> Vec<f64>,
    b: &[f64],
    iterations: usize,
) -> Vec<f64> {
    let mut x = vec![0.0; b.len()];
    let mut r = b.to_vec();
    let mut p = b.to_vec();
    let mut rr = dot(&r, &r);
    for _ in 0..iterations {
        if rr < RESIDUAL_TOLERANCE {
            break;
        }
        let fp = product(&p);
        let pfp = dot(&p, &fp);
        if pfp <= 0.0 || !pfp.is_finite() {
            // Not positive definite along p (cannot happen with damping > 0): stop here.
            break;
        }
        let alpha = rr / pfp;
        for ((x, r), (p, fp)) in x.iter_mut().zip(r.iter_mut()).zip(p.iter().zip(&fp)) {
            *x += alpha * p;
            *r -= alpha * fp;
        }
        let rr_new = dot(&r, &r);
        let beta = rr_new / rr;
        for (p, r) in p.iter_mut().zip(&r) {
            *p = r + beta * *p;
        }
        rr = rr_new;
    }
    x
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
        let x = conjugate_gradient(|v| (0..4).map(|i| dot(&f[i], v)).collect(), &b, 10);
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
    }
}
