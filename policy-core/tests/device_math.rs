//! Why the runtime's f32 path uses `libm` and not `micromath` on the microcontroller
//! (docs/device-math.md): micromath's fast approximations, measured here against an f64
//! reference, are far coarser than the path needs. Run with `--nocapture` for the numbers.

use micromath::F32Ext;

/// Largest |f(x) - reference(x)| over `xs`.
fn max_error(xs: impl Iterator<Item = f32>, f: impl Fn(f32) -> f64, reference: impl Fn(f64) -> f64) -> f64 {
    xs.map(|x| (f(x) - reference(f64::from(x))).abs()).fold(0.0, f64::max)
}

fn grid(lo: f32, hi: f32, n: usize) -> impl Iterator<Item = f32> {
    (0..=n).map(move |k| lo + (hi - lo) * k as f32 / n as f32)
}

#[test]
fn micromath_is_coarser_than_the_f32_path_allows_and_libm_is_not() {
    // tanh: every hidden unit of the paper's network; micromath has no tanh, so it would be
    // (e^2x - 1) / (e^2x + 1) from its exp.
    let mm_tanh = |x: f32| {
        let e = F32Ext::exp(2.0 * x);
        f64::from((e - 1.0) / (e + 1.0))
    };
    let tanh_mm = max_error(grid(-8.0, 8.0, 16_000), mm_tanh, f64::tanh);
    let tanh_libm = max_error(grid(-8.0, 8.0, 16_000), |x| f64::from(libm::tanhf(x)), f64::tanh);
    // atan2: the target bearing, an input of the network (in radians, at a 5 m target).
    let atan2 = |f: &dyn Fn(f32, f32) -> f32| {
        grid(-5.0, 5.0, 200)
            .flat_map(|y| grid(-5.0, 5.0, 200).map(move |x| (y, x)))
            .filter(|&(y, x)| x != 0.0 || y != 0.0)
            .map(|(y, x)| {
                let d = (f64::from(f(y, x)) - f64::atan2(f64::from(y), f64::from(x))).abs();
                d.min(std::f64::consts::TAU - d)
            })
            .fold(0.0, f64::max)
    };
    let atan2_mm = atan2(&|y, x| F32Ext::atan2(y, x));
    let atan2_libm = atan2(&libm::atan2f);
    // sqrt: the target distance; relative error over 1 mm to 30 m.
    let sqrt_rel = |f: &dyn Fn(f32) -> f32| {
        grid(1e-6, 900.0, 100_000)
            .map(|v| (f64::from(f(v)) - f64::from(v).sqrt()).abs() / f64::from(v).sqrt())
            .fold(0.0, f64::max)
    };
    let sqrt_mm = sqrt_rel(&|v| F32Ext::sqrt(v));
    let sqrt_libm = sqrt_rel(&libm::sqrtf);
    println!(
        "max error, micromath vs libm: tanh {tanh_mm:.2e} vs {tanh_libm:.2e}; atan2 {atan2_mm:.2e} vs {atan2_libm:.2e} rad; sqrt (relative) {sqrt_mm:.2e} vs {sqrt_libm:.2e}"
    );
    // libm is correctly rounded to within an f32 ulp or two (2^-24 relative ~ 6e-8).
    assert!(tanh_libm < 2e-7 && atan2_libm < 1e-6 && sqrt_libm < 1.2e-7);
    // micromath is off by more than the int8 path's own output step (2^-15 ~ 3e-5) on every
    // function: its f32 path would be less exact than the int8 one.
    assert!(tanh_mm > 3e-5 && atan2_mm > 3e-5 && sqrt_mm > 3e-5, "{tanh_mm} {atan2_mm} {sqrt_mm}");
}
