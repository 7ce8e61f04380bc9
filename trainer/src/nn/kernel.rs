//! Matrix products of the host networks, on the `gemm` crate's kernels (the f32 kernels behind
//! faer: AVX-512, AVX2+FMA or scalar code, chosen at run time by CPU feature detection, so the
//! same binary runs on any x86-64 or other target).
//!
//! Operands are column-major `f32` slices, as nalgebra stores a [`DMatrix`], read as they are
//! or transposed (a transpose only swaps the strides). Every product runs on the calling
//! thread: the networks parallelise over fixed chunks of the batch instead, so that results do
//! not depend on the thread count.

use nalgebra::DMatrix;

/// A matrix operand: `rows x cols`, element (i, j) at `data[i * row_stride + j * col_stride]`.
#[derive(Clone, Copy, Debug)]
pub struct Operand<'a> {
    data: &'a [f32],
    rows: usize,
    cols: usize,
    row_stride: usize,
    col_stride: usize,
}

impl<'a> Operand<'a> {
    /// A whole matrix, as nalgebra stores it (column-major).
    pub fn of(m: &'a DMatrix<f32>) -> Self {
        let (rows, cols) = m.shape();
        Operand { data: m.as_slice(), rows, cols, row_stride: 1, col_stride: rows }
    }

    /// The transpose (no copy).
    pub fn t(self) -> Self {
        Operand {
            rows: self.cols,
            cols: self.rows,
            row_stride: self.col_stride,
            col_stride: self.row_stride,
            ..self
        }
    }
}

/// `dst = lhs rhs`, or `dst += lhs rhs` with `accumulate`; `dst` is column-major with
/// as many rows as `lhs` and as many columns as `rhs`.
///
/// # Panics
/// When the shapes do not agree (a bug in the caller, never bad input: every shape here comes
/// from a network's own layer sizes). The check is what makes the unchecked kernel call sound.
pub fn product(dst: &mut [f32], lhs: Operand<'_>, rhs: Operand<'_>, accumulate: bool) {
    let (m, k, n) = (lhs.rows, lhs.cols, rhs.cols);
    assert!(
        rhs.rows == k && dst.len() == m * n,
        "product of {m}x{k} and {}x{n} into {}",
        rhs.rows,
        dst.len()
    );
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            dst.fill(0.0);
        }
        return;
    }
    // Both operands are exactly `rows * cols` long with unit stride on one axis and the
    // other dimension's length on the other (see `Operand::of` and `t`), so every index
    // the kernel forms, i * rs + j * cs for i < rows and j < cols, is inside its slice; `dst`
    // was checked above.
    let s = |x: usize| x as isize;
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            s(m),
            1,
            accumulate,
            lhs.data.as_ptr(),
            s(lhs.col_stride),
            s(lhs.row_stride),
            rhs.data.as_ptr(),
            s(rhs.col_stride),
            s(rhs.row_stride),
            1.0,
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

/// The instruction set the kernels run on here (the `gemm` crate picks the same at run time).
pub fn instruction_set() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return "AVX-512";
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            return "AVX2+FMA";
        }
    }
    "portable"
}

/// `lhs rhs` as a new matrix.
pub fn multiply(lhs: Operand<'_>, rhs: Operand<'_>) -> DMatrix<f32> {
    let mut out = DMatrix::zeros(lhs.rows, rhs.cols);
    product(out.as_mut_slice(), lhs, rhs, false);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The f64 triple loop on the same values.
    fn reference(a: &DMatrix<f32>, b: &DMatrix<f32>) -> DMatrix<f64> {
        DMatrix::from_fn(a.nrows(), b.ncols(), |i, j| {
            (0..a.ncols()).map(|p| f64::from(a[(i, p)]) * f64::from(b[(p, j)])).sum()
        })
    }

    fn filled(rows: usize, cols: usize, seed: usize) -> DMatrix<f32> {
        DMatrix::from_fn(rows, cols, |i, j| (((i * 31 + j * 17 + seed * 7) % 23) as f32 - 11.0) * 0.09)
    }

    fn close(got: &DMatrix<f32>, want: &DMatrix<f64>) {
        assert_eq!(got.shape(), want.shape());
        for (g, w) in got.iter().zip(want.iter()) {
            assert!((f64::from(*g) - w).abs() <= 1e-4 * (1.0 + w.abs()), "{g} vs {w}");
        }
    }

    #[test]
    fn products_in_every_transpose_match_the_f64_triple_loop() {
        // Odd sizes, so the kernels' edge paths run too; 300 x 1000 x 70 is a layer's shape.
        for (m, k, n) in [(1, 1, 1), (7, 5, 3), (33, 65, 17), (300, 1000, 70), (2, 100, 9)] {
            let (a, b) = (filled(m, k, 1), filled(k, n, 2));
            let want = reference(&a, &b);
            close(&multiply(Operand::of(&a), Operand::of(&b)), &want);
            let (at, bt) = (a.transpose(), b.transpose());
            close(&multiply(Operand::of(&at).t(), Operand::of(&b)), &want);
            close(&multiply(Operand::of(&a), Operand::of(&bt).t()), &want);
            close(&multiply(Operand::of(&at).t(), Operand::of(&bt).t()), &want);
        }
    }

    #[test]
    fn accumulation_adds_to_the_destination_and_empty_inner_dimensions_give_zero() {
        let (a, b) = (filled(6, 4, 3), filled(4, 5, 4));
        let mut dst = filled(6, 5, 5);
        let start = dst.map(f64::from);
        product(dst.as_mut_slice(), Operand::of(&a), Operand::of(&b), true);
        close(&dst, &(start + reference(&a, &b)));
        let empty = DMatrix::<f32>::zeros(6, 0);
        let mut dst = filled(6, 5, 6);
        product(dst.as_mut_slice(), Operand::of(&empty), Operand::of(&DMatrix::zeros(0, 5)), false);
        assert!(dst.iter().all(|&v| v == 0.0));
    }
}
