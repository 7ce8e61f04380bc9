//! Exact Euclidean distance transform of a grid's blocked cells (Felzenszwalb & Huttenlocher,
//! "Distance Transforms of Sampled Functions", Theory of Computing 2012): O(cells), two passes
//! of the 1D lower envelope of parabolas.
//!
//! `distance[c]` is the distance in metres from the centre of cell c to the centre of the
//! nearest blocked cell (0 on blocked cells). Cells outside the grid count as blocked, as they
//! do everywhere in the simulator, so the field is bounded by the distance to the border.

use super::grid::Grid;

/// Squared distances below this are "infinite" in the 1D pass.
const FAR: f64 = 1e20;

/// The distance field of a grid.
#[derive(Clone, Debug)]
pub struct DistanceField {
    width: usize,
    height: usize,
    resolution: f64,
    distance: Vec<f32>,
}

/// 1D squared distance transform of `f` (in cells^2) into `out`, F&H Algorithm 1.
fn transform_1d(f: &[f64], out: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    let mut k = 0usize;
    v[0] = 0;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in 1..n {
        let fq = f[q] + (q * q) as f64;
        loop {
            let p = v[k];
            let s = (fq - (f[p] + (p * p) as f64)) / (2.0 * q as f64 - 2.0 * p as f64);
            if s <= z[k] && k > 0 {
                k -= 1;
            } else {
                k += 1;
                v[k] = q;
                z[k] = s;
                z[k + 1] = f64::INFINITY;
                break;
            }
        }
    }
    k = 0;
    for (q, o) in out.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        *o = (q as f64 - p as f64).powi(2) + f[p];
    }
}

impl DistanceField {
    /// Computes the field. The grid is padded by one blocked cell on every side, which is how
    /// "outside is blocked" enters the transform.
    pub fn new(grid: &Grid) -> Self {
        let (w, h) = (grid.width() + 2, grid.height() + 2);
        let mut sq = vec![0.0f64; w * h];
        for j in 0..h {
            for i in 0..w {
                let blocked = grid.is_blocked(i as i64 - 1, j as i64 - 1);
                sq[j * w + i] = if blocked { 0.0 } else { FAR };
            }
        }
        let n = w.max(h);
        let (mut f, mut out, mut v, mut z) = (vec![0.0; n], vec![0.0; n], vec![0usize; n], vec![0.0; n + 1]);
        for i in 0..w {
            for j in 0..h {
                f[j] = sq[j * w + i];
            }
            transform_1d(&f[..h], &mut out[..h], &mut v, &mut z);
            for j in 0..h {
                sq[j * w + i] = out[j];
            }
        }
        for j in 0..h {
            f[..w].copy_from_slice(&sq[j * w..(j + 1) * w]);
            transform_1d(&f[..w], &mut out[..w], &mut v, &mut z);
            sq[j * w..(j + 1) * w].copy_from_slice(&out[..w]);
        }
        let (gw, gh) = (grid.width(), grid.height());
        let mut distance = vec![0.0f32; gw * gh];
        for j in 0..gh {
            for i in 0..gw {
                distance[j * gw + i] = (sq[(j + 1) * w + i + 1].sqrt() * grid.resolution()) as f32;
            }
        }
        DistanceField { width: gw, height: gh, resolution: grid.resolution(), distance }
    }

    /// Distance (metres) from the centre of cell (i, j) to the nearest blocked cell centre;
    /// 0 outside the grid.
    #[inline]
    pub fn at(&self, i: i64, j: i64) -> f32 {
        if i < 0 || j < 0 || i >= self.width as i64 || j >= self.height as i64 {
            return 0.0;
        }
        self.distance[j as usize * self.width + i as usize]
    }

    /// Cell side, metres.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::grid::Cell;

    /// Brute force: distance to the nearest blocked cell centre, padding included.
    fn brute(grid: &Grid, i: i64, j: i64) -> f64 {
        let mut best = f64::INFINITY;
        for bj in -1..=grid.height() as i64 {
            for bi in -1..=grid.width() as i64 {
                if grid.is_blocked(bi, bj) {
                    best = best.min((((bi - i).pow(2) + (bj - j).pow(2)) as f64).sqrt());
                }
            }
        }
        best * grid.resolution()
    }

    #[test]
    fn matches_brute_force_on_a_random_grid() {
        let mut grid = Grid::free(23, 17, 0.1, [0.0, 0.0]);
        let mut state = 12345u64;
        for j in 0..17 {
            for i in 0..23 {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                if state >> 60 == 0 {
                    grid.set(i, j, Cell::Occupied);
                }
            }
        }
        let field = DistanceField::new(&grid);
        for j in 0..17 {
            for i in 0..23 {
                let expected = brute(&grid, i, j);
                assert!((f64::from(field.at(i, j)) - expected).abs() < 1e-5, "({i},{j})");
            }
        }
    }

    #[test]
    fn empty_grid_measures_to_the_border() {
        let field = DistanceField::new(&Grid::free(5, 9, 0.5, [0.0, 0.0]));
        assert!((field.at(0, 0) - 0.5).abs() < 1e-6);
        assert!((field.at(2, 4) - 1.5).abs() < 1e-6); // 3 cells to the left/right padding
    }
}
