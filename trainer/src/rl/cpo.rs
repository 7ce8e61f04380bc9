//! The CPO step (Achiam, Held, Tamar, Abbeel 2017, "Constrained Policy Optimization", Sec. 6
//! and App. 10.2), as the seed computes it (`cpo.py` l.181-280, a port of jachiam/cpo).
//!
//! Around the current parameters, with g the gradient of the loss to minimise, b the gradient
//! of the cost surrogate, c = J_C - d (c > 0: infeasible) and F the Fisher matrix, the step x
//! solves
//!
//! ```text
//!     minimise g.x   subject to   b.x + c <= 0,   x^T F x <= delta
//! ```
//!
//! through its dual, in closed form. When no x meets both constraints the step only reduces
//! the cost (recovery). The caller moves to theta - fraction * direction.

use super::cg::{conjugate_gradients, dot};

/// Guard added to denominators (seed `EPS = 1e-8`).
const EPS: f64 = 1e-8;

/// Which branch the step took; the numbers are the seed's `optim_case`, logged per iteration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Case {
    /// 0: infeasible and no step in the trust region reaches feasibility: pure cost descent.
    Recovery = 0,
    /// 1: infeasible, but the trust region reaches the feasible side.
    InfeasibleRecoverable = 1,
    /// 2: feasible, and the cost constraint cuts the trust region.
    FeasibleConstrained = 2,
    /// 3: feasible, and the whole trust region is feasible: a TRPO step.
    FeasibleUnconstrained = 3,
    /// 4: no cost gradient (none in the batch, or TRPO): a TRPO step.
    NoCostGradient = 4,
}

impl Case {
    /// Whether the line search must also see the loss decrease (seed: not for cases 0, 1).
    pub fn checks_loss(self) -> bool {
        !matches!(self, Case::Recovery | Case::InfeasibleRecoverable)
    }
}

/// The step of one update.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// The full step; the update is theta - fraction * direction.
    pub direction: Vec<f64>,
    /// The branch.
    pub case: Case,
}

/// Computes the CPO step. `fvp` multiplies each of its vectors by F (damped); `b = None`
/// means TRPO. With a cost gradient, the two systems F v = g and F w = b run in lockstep, so
/// each pass over the Fisher batch serves both (the same arithmetic as two solves in a row).
pub fn cpo_step(
    mut fvp: impl FnMut(&[&[f64]]) -> Vec<Vec<f64>>,
    g: &[f64],
    b: Option<&[f64]>,
    c: f64,
    delta: f64,
    cg_iterations: usize,
) -> Step {
    let b_norm = b.map_or(0.0, |b| dot(b, b).sqrt());
    let trpo = |v: Vec<f64>, q: f64, case| {
        let lam = (q / delta).sqrt();
        Step { direction: v.iter().map(|x| x / (lam + EPS)).collect(), case }
    };
    let Some(b) = b.filter(|_| b_norm * b_norm >= 1e-8) else {
        let v = conjugate_gradients(&mut fvp, &[g], cg_iterations).remove(0);
        let q = dot(&fvp(&[&v]).remove(0), &v);
        return trpo(v, q, Case::NoCostGradient);
    };
    let unit: Vec<f64> = b.iter().map(|x| x / b_norm).collect();
    let mut solutions = conjugate_gradients(&mut fvp, &[g, &unit], cg_iterations).into_iter();
    let (v, w_unit) = (solutions.next().unwrap_or_default(), solutions.next().unwrap_or_default());
    let w: Vec<f64> = w_unit.iter().map(|x| x * b_norm).collect();
    let mut products = fvp(&[&v, &w]).into_iter();
    let (approx_g, fw) = (products.next().unwrap_or_default(), products.next().unwrap_or_default());
    let q = dot(&approx_g, &v);
    let r = dot(&w, &approx_g);
    let s = dot(&w, &fw);
    let a_coef = q - r * r / s;
    let b_coef = delta - c * c / s;
    let case = if c < 0.0 && b_coef < 0.0 {
        Case::FeasibleUnconstrained
    } else if c < 0.0 && b_coef > 0.0 {
        Case::FeasibleConstrained
    } else if c > 0.0 && b_coef > 0.0 {
        Case::InfeasibleRecoverable
    } else {
        Case::Recovery
    };
    match case {
        Case::FeasibleUnconstrained => trpo(v, q, case),
        Case::Recovery => {
            let scale = (delta / (s + EPS)).sqrt();
            Step { direction: w.iter().map(|x| x * scale).collect(), case }
        }
        _ => {
            let lam = dual_lambda(q, r, s, c, delta, a_coef, b_coef);
            let nu = (lam * c - r).max(0.0) / (s + EPS);
            let direction = v.iter().zip(&w).map(|(v, w)| (v + nu * w) / (lam + EPS)).collect();
            Step { direction, case }
        }
    }
}

/// The dual's maximiser over lambda for cases 1 and 2 (Achiam et al. App. 10.2; seed l.225-250):
/// the better of the two candidate branches, each clipped to its side of lambda_mid = r / c.
fn dual_lambda(q: f64, r: f64, s: f64, c: f64, delta: f64, a_coef: f64, b_coef: f64) -> f64 {
    let lam_mid = r / c;
    let l_mid = -0.5 * (q / lam_mid + lam_mid * delta);
    let mut lam_a = (a_coef / (b_coef + EPS)).sqrt();
    let mut l_a = -(a_coef * b_coef).sqrt() - r * c / (s + EPS);
    let mut lam_b = (q / delta).sqrt();
    let mut l_b = -(q * delta).sqrt();
    if lam_mid > 0.0 {
        let (clip_a, clip_b) =
            if c < 0.0 { (lam_a > lam_mid, lam_b < lam_mid) } else { (lam_a < lam_mid, lam_b > lam_mid) };
        if clip_a {
            lam_a = lam_mid;
            l_a = l_mid;
        }
        if clip_b {
            lam_b = lam_mid;
            l_b = l_mid;
        }
        if l_a >= l_b { lam_a } else { lam_b }
    } else if c < 0.0 {
        lam_b
    } else {
        lam_a
    }
}

/// Backtracking line search (seed `utils/common.py` l.37-53): tries theta - ratio^k direction
/// for k = 0 .. backtracks-1 and returns the first candidate `accept` takes, with its fraction.
/// `None` means every candidate failed; the seed then keeps the old parameters.
pub fn line_search(
    theta: &[f64],
    direction: &[f64],
    backtracks: usize,
    ratio: f64,
    mut accept: impl FnMut(&[f64]) -> bool,
) -> Option<(Vec<f64>, f64)> {
    (0..backtracks).find_map(|k| {
        let fraction = ratio.powi(k as i32);
        let candidate: Vec<f64> = theta.iter().zip(direction).map(|(t, d)| t - fraction * d).collect();
        accept(&candidate).then_some((candidate, fraction))
    })
}

#[cfg(test)]
// Index loops read like the formulas they check.
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;

    /// F = L L^T for L = [[1, 0], [0.6, 0.8]] (so F = [[1, 0.6], [0.6, 1]]).
    fn fisher(vs: &[&[f64]]) -> Vec<Vec<f64>> {
        vs.iter().map(|v| vec![v[0] + 0.6 * v[1], 0.6 * v[0] + v[1]]).collect()
    }

    /// The optimum of min g.x s.t. b.x + c <= 0, x^T F x <= delta, by brute force: the optimum
    /// of a linear objective on this convex set lies on the ellipse or on the line, so sample
    /// both finely (an independent reference, no duality). If nothing is feasible, the
    /// trust-region point of least cost.
    fn brute_force(g: [f64; 2], b: [f64; 2], c: f64, delta: f64) -> [f64; 2] {
        let quad = |x: [f64; 2]| x[0] * x[0] + 1.2 * x[0] * x[1] + x[1] * x[1];
        // Boundary of the ellipse: x = sqrt(delta) L^-T u, u on the unit circle.
        let ellipse = (0..200_000).map(|k| {
            let phi = k as f64 / 200_000.0 * std::f64::consts::TAU;
            let u = [phi.cos(), phi.sin()];
            // L^T = [[1, 0.6], [0, 0.8]]; solve L^T y = u.
            let y1 = u[1] / 0.8;
            let y0 = u[0] - 0.6 * y1;
            [delta.sqrt() * y0, delta.sqrt() * y1]
        });
        // The line b.x = -c, parametrised along its direction.
        let (bn2, dir) = (b[0] * b[0] + b[1] * b[1], [-b[1], b[0]]);
        let foot = [-c * b[0] / bn2, -c * b[1] / bn2];
        let line = (-200_000..200_000).map(|k| {
            let t = k as f64 * 1e-6;
            [foot[0] + t * dir[0], foot[1] + t * dir[1]]
        });
        let feasible: Vec<[f64; 2]> = ellipse
            .chain(line)
            .filter(|x| b[0] * x[0] + b[1] * x[1] + c <= 1e-9 && quad(*x) <= delta * (1.0 + 1e-9))
            .collect();
        let by = |f: &dyn Fn(&[f64; 2]) -> f64| {
            let best = |a: &&[f64; 2], z: &&[f64; 2]| f(a).total_cmp(&f(z));
            feasible.iter().min_by(best).copied()
        };
        by(&|x| g[0] * x[0] + g[1] * x[1]).unwrap_or_else(|| {
            let ellipse_only: Vec<[f64; 2]> = (0..200_000)
                .map(|k| {
                    let phi = k as f64 / 200_000.0 * std::f64::consts::TAU;
                    let y1 = phi.sin() / 0.8;
                    [delta.sqrt() * (phi.cos() - 0.6 * y1), delta.sqrt() * y1]
                })
                .collect();
            *ellipse_only
                .iter()
                .min_by(|a, z| (b[0] * a[0] + b[1] * a[1]).total_cmp(&(b[0] * z[0] + b[1] * z[1])))
                .unwrap()
        })
    }

    #[test]
    fn the_step_lands_on_the_known_optimum_in_every_case() {
        let delta = 0.004;
        let g = [1.0, -0.5];
        // (b, c, expected case).
        let problems = [
            ([0.3, 0.8], -0.5, Case::FeasibleUnconstrained),
            ([0.0, 1.0], -0.02, Case::FeasibleConstrained),
            ([1.0, 1.0], 0.01, Case::InfeasibleRecoverable),
            ([1.0, 1.0], 0.5, Case::Recovery),
        ];
        for (b, c, expected) in problems {
            let step = cpo_step(fisher, &g, Some(&b), c, delta, 10);
            assert_eq!(step.case, expected, "b {b:?} c {c}");
            let x = [-step.direction[0], -step.direction[1]];
            let reference = brute_force(g, b, c, delta);
            for k in 0..2 {
                assert!((x[k] - reference[k]).abs() < 2e-4, "{expected:?}: {x:?} vs {reference:?}");
            }
            if expected != Case::Recovery {
                assert!(b[0] * x[0] + b[1] * x[1] + c <= 1e-6, "the constraint holds");
            }
        }
        // Without a cost gradient: the trust-region (TRPO) step -sqrt(delta / g F^-1 g) F^-1 g.
        let step = cpo_step(fisher, &g, None, 0.0, delta, 10);
        assert_eq!(step.case, Case::NoCostGradient);
        let reference = brute_force(g, [0.0, 1.0], -1e3, delta);
        assert!(
            (-step.direction[0] - reference[0]).abs() < 2e-4
                && (-step.direction[1] - reference[1]).abs() < 2e-4
        );
    }

    #[test]
    fn line_search_backtracks_geometrically_and_gives_up() {
        let mut tried = Vec::new();
        let found = line_search(&[1.0], &[1.0], 15, 0.8, |c| {
            tried.push(c[0]);
            c[0] > 0.5
        });
        // 1 - 0.8^k > 0.5 first at k = 4 (0.8^4 = 0.4096).
        let (theta, fraction) = found.unwrap();
        assert!((fraction - 0.4096).abs() < 1e-12 && (theta[0] - 0.5904).abs() < 1e-12);
        assert_eq!(tried.len(), 5);
        assert!(line_search(&[1.0], &[1.0], 15, 0.8, |_| false).is_none());
    }
}
