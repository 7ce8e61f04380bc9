//! Layer activations and their derivatives, written so that the loops over a layer vectorise.

/// Activation of a layer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Activation {
    /// tanh.
    Tanh,
    /// max(0, x).
    Relu,
    /// Identity (value-function outputs).
    Linear,
}

/// tanh by the odd rational minimax approximation x P(x^2) / Q(x^2) (degrees 13 / 6) that
/// Eigen uses for float tanh (`generic_fast_tanh_float`), clamped where tanh rounds to +/-1 in
/// f32. Branch-free, so loops over it vectorise; the libm call it replaces took most of a
/// forward pass. Largest error against f64 tanh: 4e-7 (a test measures it).
pub fn fast_tanh(x: f32) -> f32 {
    const CLAMP: f32 = 7.905_311;
    const ALPHA: [f32; 7] = [
        4.893_524_6e-3,
        6.372_619_3e-4,
        1.485_722_4e-5,
        5.122_297e-8,
        -8.604_672e-11,
        2.000_188e-13,
        -2.760_768_5e-16,
    ];
    const BETA: [f32; 4] = [4.893_525e-3, 2.268_434_6e-3, 1.185_347e-4, 1.198_258_4e-6];
    let x = x.clamp(-CLAMP, CLAMP);
    let x2 = x * x;
    let mut p = ALPHA[6];
    for &a in ALPHA[..6].iter().rev() {
        p = p * x2 + a;
    }
    let mut q = BETA[3];
    for &b in BETA[..3].iter().rev() {
        q = q * x2 + b;
    }
    x * p / q
}

impl Activation {
    /// Applies the activation to every value, in place.
    pub(super) fn apply_in_place(self, values: &mut [f32]) {
        match self {
            Activation::Tanh => values.iter_mut().for_each(|v| *v = fast_tanh(*v)),
            Activation::Relu => values.iter_mut().for_each(|v| *v = v.max(0.0)),
            Activation::Linear => {}
        }
    }

    /// Multiplies `grad` in place by the derivative, read from the activations `a` alone:
    /// tanh' = 1 - a^2, and relu' = 1 where a > 0 (which is where z > 0). So a forward pass
    /// keeps no pre-activations, half the memory of a batch's pass.
    pub(super) fn chain_in_place(self, grad: &mut [f32], a: &[f32]) {
        match self {
            Activation::Tanh => grad.iter_mut().zip(a).for_each(|(g, a)| *g *= 1.0 - a * a),
            Activation::Relu => grad.iter_mut().zip(a).for_each(|(g, &a)| {
                if a <= 0.0 {
                    *g = 0.0;
                }
            }),
            Activation::Linear => {}
        }
    }
}
