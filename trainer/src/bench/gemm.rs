//! `bench learn`'s GEMM figure: the trainer's matrix kernel ([`crate::nn::kernel`]) on the
//! paper network's largest layer (300 x 1000, 80% of its multiply-adds) at batch 8192, next to
//! reference SGEMMs timed in the same run, all on one thread. The trainer's figure is the
//! layer's pass as the networks run a batch ([`Mlp::predict_chunks`]: chunks of
//! [`crate::nn::CHUNK`] columns, bias included); the kernel called once on all 8192 columns,
//! a shape the trainer never multiplies, is reported beside it. The references:
//!
//! - OpenBLAS's `cblas_sgemm`, loaded at run time from the system's `libopenblas.so.0` when
//!   there is one (Debian: `apt-get install libopenblas0-pthread`), with its thread count set
//!   to 1. Nothing links against it: without it the bench says so and goes on;
//! - `matrixmultiply::sgemm` (bluss; the kernel nalgebra and ndarray use), always.

use crate::nn::kernel::{Operand, product};
use crate::nn::{Activation, Mlp};
use crate::params::{Dense, MlpParams};
use nalgebra::DMatrix;
use serde::Serialize;
use std::ffi::{CStr, c_char, c_int, c_void};
use std::time::Instant;

/// The layer's shape: outputs, inputs, batch.
pub const SHAPE: (usize, usize, usize) = (300, 1000, 8192);

/// One kernel's speed.
#[derive(Clone, Debug, Serialize)]
pub struct GemmFigure {
    /// What was timed.
    pub name: String,
    /// Best of the rounds, G multiply-adds per second on one thread.
    pub gmacs: f64,
}

/// The trainer's kernel and the references.
#[derive(Clone, Debug, Serialize)]
pub struct GemmBench {
    /// The trainer's kernel, as the networks run the batch (in column chunks).
    pub trainer: GemmFigure,
    /// The trainer's kernel called once on the whole batch.
    pub trainer_single_call: GemmFigure,
    /// The references, OpenBLAS first when present.
    pub references: Vec<GemmFigure>,
    /// Why OpenBLAS is missing, when it is.
    pub openblas_missing: Option<String>,
}

impl GemmBench {
    /// The fastest reference.
    pub fn best_reference(&self) -> Option<&GemmFigure> {
        self.references.iter().max_by(|a, b| a.gmacs.total_cmp(&b.gmacs))
    }
}

/// `cblas_sgemm` (cblas.h): order, transposes, M, N, K, alpha, A, lda, B, ldb, beta, C, ldc.
type Sgemm = unsafe extern "C" fn(
    c_int,
    c_int,
    c_int,
    c_int,
    c_int,
    c_int,
    f32,
    *const f32,
    c_int,
    *const f32,
    c_int,
    f32,
    *mut f32,
    c_int,
);

/// `cblas_sgemm` from a loaded OpenBLAS.
struct OpenBlas {
    sgemm: Sgemm,
    name: String,
}

/// A kernel under test: its name and `c = a b` on the bench's operands.
type Kernel<'a> = (String, Box<dyn Fn(&mut DMatrix<f32>) + 'a>);

/// CBLAS constants (cblas.h): column-major order, no transpose.
const CBLAS_COL_MAJOR: c_int = 102;
const CBLAS_NO_TRANS: c_int = 111;

impl OpenBlas {
    /// Loads the system's OpenBLAS and sets it to one thread.
    fn load() -> Result<Self, String> {
        // SAFETY: dlopen and dlsym with NUL-terminated names; the symbols are cast to the
        // signatures OpenBLAS's cblas.h declares for them (blasint = 32-bit int in Debian's
        // libopenblas0, which is not the 64-bit-index build); the handle is never closed, so
        // the pointers stay valid for the process.
        unsafe {
            let handle = libc::dlopen(c"libopenblas.so.0".as_ptr(), libc::RTLD_NOW | libc::RTLD_LOCAL);
            if handle.is_null() {
                return Err("libopenblas.so.0 not found (apt-get install libopenblas0-pthread)".into());
            }
            let symbol = |name: &CStr| -> Result<*mut c_void, String> {
                let p = libc::dlsym(handle, name.as_ptr());
                if p.is_null() { Err(format!("libopenblas.so.0 has no {name:?}")) } else { Ok(p) }
            };
            let set_threads: unsafe extern "C" fn(c_int) =
                std::mem::transmute(symbol(c"openblas_set_num_threads")?);
            let config: unsafe extern "C" fn() -> *const c_char =
                std::mem::transmute(symbol(c"openblas_get_config")?);
            let sgemm = std::mem::transmute::<*mut c_void, Sgemm>(symbol(c"cblas_sgemm")?);
            set_threads(1);
            let name =
                format!("OpenBLAS cblas_sgemm ({})", CStr::from_ptr(config()).to_string_lossy().trim());
            Ok(OpenBlas { sgemm, name })
        }
    }

    fn multiply(&self, a: &DMatrix<f32>, b: &DMatrix<f32>, c: &mut DMatrix<f32>) {
        let (m, k, n) = (a.nrows() as c_int, a.ncols() as c_int, b.ncols() as c_int);
        assert!(b.nrows() == a.ncols() && c.shape() == (a.nrows(), b.ncols()));
        // SAFETY: column-major operands of the checked shapes, leading dimensions = rows.
        unsafe {
            (self.sgemm)(
                CBLAS_COL_MAJOR,
                CBLAS_NO_TRANS,
                CBLAS_NO_TRANS,
                m,
                n,
                k,
                1.0,
                a.as_ptr(),
                m,
                b.as_ptr(),
                k,
                0.0,
                c.as_mut_ptr(),
                m,
            );
        }
    }
}

fn matrixmultiply(a: &DMatrix<f32>, b: &DMatrix<f32>, c: &mut DMatrix<f32>) {
    let (m, k, n) = (a.nrows(), a.ncols(), b.ncols());
    assert!(b.nrows() == k && c.shape() == (m, n));
    // SAFETY: column-major operands of the checked shapes: row stride 1, column stride = rows.
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            1.0,
            a.as_ptr(),
            1,
            m as isize,
            b.as_ptr(),
            1,
            k as isize,
            0.0,
            c.as_mut_ptr(),
            1,
            m as isize,
        );
    }
}

/// Times every kernel on the same operands, `rounds` interleaved rounds each, and keeps each
/// kernel's best round (the machine is shared and noisy; the best round is the kernel's).
pub fn bench_gemm(rounds: usize) -> GemmBench {
    bench_gemm_on(SHAPE, rounds).0
}

/// [`bench_gemm`] on `(outputs, inputs, batch)`, also returning each kernel's product.
fn bench_gemm_on((m, k, n): (usize, usize, usize), rounds: usize) -> (GemmBench, Vec<DMatrix<f32>>) {
    let a = DMatrix::from_fn(m, k, |i, j| (((i * 7 + j * 3) % 19) as f32 - 9.0) * 0.01);
    let b = DMatrix::from_fn(k, n, |i, j| (((i * 5 + j * 11) % 23) as f32 - 11.0) * 0.01);
    let macs = (m * k * n) as f64;
    let openblas = OpenBlas::load();
    // The layer as a one-layer network (weights `a`, zero bias), run on one thread.
    let layer = Mlp::from_params(
        &MlpParams {
            layers: vec![Dense { inputs: k, weights: a.transpose().as_slice().to_vec(), bias: vec![0.0; m] }],
        },
        Activation::Linear,
        Activation::Linear,
    );
    let one_thread = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("a one-thread pool");
    let kernel = crate::nn::kernel::instruction_set();
    let mut kernels: Vec<Kernel> = vec![
        (
            format!("trainer: gemm 0.19 ({kernel}), {}-column chunks", crate::nn::CHUNK),
            Box::new(|c: &mut DMatrix<f32>| *c = one_thread.install(|| layer.predict_chunks(&b))),
        ),
        (
            format!("trainer: gemm 0.19 ({kernel}), one call"),
            Box::new(|c: &mut DMatrix<f32>| {
                product(c.as_mut_slice(), Operand::of(&a), Operand::of(&b), false)
            }),
        ),
    ];
    if let Ok(blas) = &openblas {
        kernels.push((blas.name.clone(), Box::new(|c: &mut DMatrix<f32>| blas.multiply(&a, &b, c))));
    }
    kernels.push((
        "matrixmultiply 0.3 sgemm".into(),
        Box::new(|c: &mut DMatrix<f32>| matrixmultiply(&a, &b, c)),
    ));
    let mut best = vec![0.0f64; kernels.len()];
    let mut products = vec![DMatrix::zeros(m, n); kernels.len()];
    for _ in 0..rounds.max(1) {
        for (((_, run), best), c) in kernels.iter().zip(best.iter_mut()).zip(products.iter_mut()) {
            run(c); // warm: packing buffers, page faults
            let start = Instant::now();
            run(c);
            *best = best.max(macs / start.elapsed().as_secs_f64() / 1e9);
        }
    }
    let mut figures = kernels.into_iter().zip(best).map(|((name, _), gmacs)| GemmFigure { name, gmacs });
    let trainer = figures.next().expect("the trainer's chunked pass is first");
    let trainer_single_call = figures.next().expect("the trainer's single call is second");
    let bench = GemmBench {
        trainer,
        trainer_single_call,
        references: figures.collect(),
        openblas_missing: openblas.err(),
    };
    (bench, products)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_timed_kernel_computes_the_layers_product() {
        // Against an f64 triple loop, on a batch of three chunks and a bit (so the last chunk
        // is partial): a kernel that timed the wrong product would make its figure meaningless.
        let (m, k, n) = (30, 100, 2 * crate::nn::CHUNK + 77);
        let (bench, products) = bench_gemm_on((m, k, n), 1);
        assert_eq!(products.len(), 2 + bench.references.len());
        let a = DMatrix::from_fn(m, k, |i, j| (((i * 7 + j * 3) % 19) as f64 - 9.0) * 0.01);
        let b = DMatrix::from_fn(k, n, |i, j| (((i * 5 + j * 11) % 23) as f64 - 11.0) * 0.01);
        let want = &a * &b;
        for c in &products {
            let worst = c.iter().zip(want.iter()).map(|(c, w)| (f64::from(*c) - w).abs()).fold(0.0, f64::max);
            assert!(worst < 1e-5, "off by {worst}");
        }
    }
}
