//! The networks' element-wise functions — ELU (α = 1), the paper's activation, and the Gaussian
//! head's tanh and sigmoid — without libm's scalar calls and without `mask_fill`, and the one
//! way they enter the autodiff graph ([`linearised`]: value and exact slope as constants, one
//! multiply-add).
//!
//! Profiled on the bench's small size, ELU through burn ops was the largest cost of an update:
//! first `clamp` (on the autodiff backend a comparison plus `mask_fill` forward and backward,
//! 22 %), then — after switching to `relu` — Flex's element-wise `exp`, a scalar call into libm
//! per element (27 %). Here e^min(x, 0) is computed once per forward on the raw data with a
//! branch-free polynomial that the compiler vectorises, and the graph sees only
//!
//!   y = x ⊙ s + c,  s = 1\[x > 0\] + 1\[x ≤ 0\]·e^x,  c = ELU(x) − x ⊙ s
//!
//! with s and c constants: one multiplication and one addition (forward and backward) instead of
//! relu, a subtraction, a multiplication and two additions. Its value is ELU(x) (to one rounding
//! of the sum; exactly x for x > 0) and its gradient s, the ELU's. Inputs above 88 cannot
//! overflow (the exponential only sees min(x, 0)), so no NaN gradient appears (burn's own `elu`
//! evaluates exp(x) on both branches), and a NaN input stays NaN (c is NaN there), so the
//! learner's finite-loss check still fires.
//!
//! Without gradients the ELU is one pass over the data, with the exponential the caller names
//! ([`PlainExp`]): libm's for acting and evaluation (bit for bit what recorded evaluations were
//! produced with), the polynomial for the learner's target passes.
//!
//! The head's tanh and sigmoid are Cephes-style polynomials on the same exponential
//! ([`tanh_polynomial`], [`sigmoid_polynomial`], within 4 ulp of libm), linearised the same way
//! (`networks.rs`); acting keeps burn's (libm's) tanh and sigmoid.

use burn::tensor::{Tensor, TensorData};

/// Which exponential a no-gradient ELU evaluates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlainExp {
    /// libm's `expf`: acting, evaluation and `zoo verify --eval` replay chaotic physics, where a
    /// one-ulp change in an action changes a recorded return beyond its tolerance.
    Libm,
    /// The training graph's vectorised polynomial (within 2 ulp of libm): the learner's target
    /// passes, which only feed the losses.
    Polynomial,
}

/// ELU (α = 1) of a `[N, D]` tensor, differentiable on an autodiff device; without gradients it
/// uses libm's exp (see [`PlainExp::Libm`]).
pub fn elu(x: Tensor<2>) -> Tensor<2> {
    elu_with(x, PlainExp::Libm)
}

/// ELU (α = 1), naming the exponential a no-gradient evaluation uses.
pub fn elu_with(x: Tensor<2>, plain_exp: PlainExp) -> Tensor<2> {
    if !x.is_autodiff() {
        return match plain_exp {
            PlainExp::Libm => {
                let (dims, device) = (x.dims(), x.device());
                let out = tensor_values(x).into_iter().map(elu_exact).collect();
                Tensor::from_data(TensorData::new(out, dims), &device)
            }
            PlainExp::Polynomial => pointwise(x, |_, v| elu_polynomial(v)),
        };
    }
    // The slope first (exactly e^x, also where the value rounds to −1), the value from it.
    linearised(x, |_, v| {
        let slope = if v > 0.0 { 1.0 } else { saturated_exp(v) };
        (if v > 0.0 { v } else { slope - 1.0 }, slope)
    })
}

/// f(x) on the autodiff device as x ⊙ s + c, with s = f'(x) and c = f(x) − x ⊙ s constants
/// computed from the raw data in the widest vectors the CPU has (`f(column, x)` gives the value
/// and the slope): the value is f(x) to one rounding of the sum, the gradient exactly s, and the
/// graph holds one multiplication and one addition whatever f is. A NaN value or slope makes c,
/// hence the output, NaN.
pub fn linearised(x: Tensor<2>, f: impl Fn(usize, f32) -> (f32, f32)) -> Tensor<2> {
    let (dims, device) = (x.dims(), x.device());
    let xs = tensor_values(x.clone());
    let (mut slopes, mut constants) = (vec![0.0f32; xs.len()], vec![0.0f32; xs.len()]);
    pulp::Arch::new().dispatch(Linearise { xs: &xs, slopes: &mut slopes, constants: &mut constants, cols: dims[1], f });
    let constant = |v: Vec<f32>| Tensor::<2>::from_data(TensorData::new(v, dims), &device);
    x * constant(slopes) + constant(constants)
}

/// The loop of [`linearised`], compiled for the widest vector instructions this CPU has (AVX-512,
/// AVX2 + FMA, or baseline SSE2), detected at run time by `pulp` (gemm's own dispatcher). The
/// build targets baseline x86-64 and the workspace forbids `unsafe`, so without this the ELU's
/// loops ran 4 lanes wide (22 % of a small update). The loop is a `pulp` operation, not a closure:
/// its `#[inline(always)]` body is compiled inside the dispatcher's wide function, where a
/// closure was not inlined and ran narrow (2 % of an update became 12 %). Every path performs the
/// same IEEE operations — Rust never contracts a multiply and an add into an FMA — so the results
/// do not depend on the CPU.
struct Linearise<'a, F> {
    xs: &'a [f32],
    slopes: &'a mut [f32],
    constants: &'a mut [f32],
    cols: usize,
    f: F,
}

impl<F: Fn(usize, f32) -> (f32, f32)> pulp::WithSimd for Linearise<'_, F> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        let cols = self.cols.max(1);
        let rows = self.xs.chunks(cols).zip(self.slopes.chunks_mut(cols)).zip(self.constants.chunks_mut(cols));
        for ((row, slope_row), constant_row) in rows {
            for (j, ((&v, s), c)) in row.iter().zip(slope_row).zip(constant_row).enumerate() {
                let (value, slope) = (self.f)(j, v);
                *s = slope;
                *c = value - v * slope;
            }
        }
    }
}

/// f(x) without gradients, `f(column, x)` in the widest vectors the CPU has.
pub fn pointwise(x: Tensor<2>, f: impl Fn(usize, f32) -> f32) -> Tensor<2> {
    let (dims, device) = (x.dims(), x.device());
    let xs = tensor_values(x);
    let mut ys = vec![0.0f32; xs.len()];
    pulp::Arch::new().dispatch(Pointwise { xs: &xs, ys: &mut ys, cols: dims[1], f });
    Tensor::from_data(TensorData::new(ys, dims), &device)
}

/// The loop of [`pointwise`] as a `pulp` operation (see [`Linearise`]).
struct Pointwise<'a, F> {
    xs: &'a [f32],
    ys: &'a mut [f32],
    cols: usize,
    f: F,
}

impl<F: Fn(usize, f32) -> f32> pulp::WithSimd for Pointwise<'_, F> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        let cols = self.cols.max(1);
        for (row, out) in self.xs.chunks(cols).zip(self.ys.chunks_mut(cols)) {
            for (j, (&v, y)) in row.iter().zip(out).enumerate() {
                *y = (self.f)(j, v);
            }
        }
    }
}

/// tanh within a few ulp (Cephes' `tanhf`: an odd polynomial below 0.625, 1 − 2/(e^{2|x|} + 1)
/// above), NaN-propagating and branch-free, so loops over it vectorise.
#[inline(always)]
pub fn tanh_polynomial(x: f32) -> f32 {
    let a = x.abs();
    let z = x * x;
    let mut p = -5.704_988_7e-3;
    p = p * z + 2.063_909e-2;
    p = p * z - 5.373_971_6e-2;
    p = p * z + 1.333_144_2e-1;
    p = p * z - 3.333_328e-1;
    let small = p * z * x + x;
    // e^{−2|x|} ≤ 1, so 1 − 2t/(1 + t) has no overflow; the sign is put back afterwards.
    let t = exp_nonpositive(-2.0 * a);
    let large = ((1.0 - t) / (1.0 + t)).copysign(x);
    let y = if a < 0.625 { small } else { large };
    if x.is_nan() { x } else { y }
}

/// The logistic sigmoid within a few ulp, from e^{−|x|}: 1/(1 + e) for x ≥ 0, e/(1 + e) below;
/// NaN-propagating and branch-free.
#[inline(always)]
pub fn sigmoid_polynomial(x: f32) -> f32 {
    let e = exp_nonpositive(-x.abs());
    let y = if x >= 0.0 { 1.0 / (1.0 + e) } else { e / (1.0 + e) };
    if x.is_nan() { x } else { y }
}

/// e^min(v, 0), and exactly 0 below −30.
///
/// Below −30, e^m (< 1e−13) cannot change the value (−1 to f32 precision) and as a gradient
/// factor it only makes denormals: an upstream gradient of 1e−3 times e^−87 is a subnormal, and
/// gemm on subnormals ran 6× slower (a fine-tuning run fell from 150 to 22 updates/s with 80 % of
/// its time in the gemm microkernel). Saturated units pass 0.
#[inline(always)]
fn saturated_exp(v: f32) -> f32 {
    let m = v.min(0.0);
    if m < -30.0 { 0.0 } else { exp_nonpositive(m) }
}

/// The no-gradient ELU with the polynomial exponential; NaN stays NaN. Branch-free (selects), so
/// a loop over it vectorises.
#[inline(always)]
fn elu_polynomial(v: f32) -> f32 {
    let value = if v > 0.0 { v } else { saturated_exp(v) - 1.0 };
    if v.is_nan() { v } else { value }
}

/// The inference ELU, bit for bit the formula the shipped defaults were evaluated with:
/// (max(x, 0) + e^min(x, 0)) − 1 with libm's `expf` and Flex's NaN-propagating clamps. Acting,
/// evaluation and `zoo verify --eval` replay chaotic physics, where a one-ulp change in an
/// action changes a recorded return beyond its tolerance; so only the training graph gets the
/// fast exp.
pub(crate) fn elu_exact(v: f32) -> f32 {
    let r = if v.is_nan() || v > 0.0 { v } else { 0.0 };
    let m = if v.is_nan() || v < 0.0 { v } else { 0.0 };
    (r + m.exp()) - 1.0
}

fn tensor_values(x: Tensor<2>) -> Vec<f32> {
    // A float tensor always converts to f32 data; an empty vector would only shorten the output.
    x.inner().into_data().convert::<f32>().try_into_vec::<f32>().unwrap_or_default()
}

/// e^x for x ≤ 0 (inputs below −87 give e^−87 ≈ 1.6e−38 instead of a smaller number): Cody–Waite
/// range reduction x = n·ln 2 + r, |r| ≤ ln 2 / 2, and Cephes' degree-6 polynomial for e^r.
/// Branch-free, so loops over it vectorise; within 2 ulp of libm on [−87, 0].
#[inline(always)]
pub fn exp_nonpositive(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    // Adding and subtracting 1.5·2^23 rounds to the nearest integer in f32 arithmetic.
    const ROUND: f32 = 12_582_912.0;
    let x = x.max(-87.0);
    let t = x * LOG2E + ROUND;
    let n = t - ROUND;
    let r = x - n * LN2_HI - n * LN2_LO;
    let mut p = 1.987_569_1e-4;
    p = p * r + 1.398_2e-3;
    p = p * r + 8.333_452e-3;
    p = p * r + 4.166_579_6e-2;
    p = p * r + 1.666_666_5e-1;
    p = p * r + 0.5;
    let er = p * r * r + r + 1.0;
    // 2^n through the exponent bits. n sits in the low mantissa bits of t (two's complement
    // after subtracting ROUND's bits): integer ops only, no float-to-int cast, which would be
    // a saturating conversion that does not vectorise. n ∈ [−126, 0] keeps the result normal.
    let biased = t.to_bits().wrapping_sub(ROUND.to_bits()).wrapping_add(127);
    er * f32::from_bits(biased << 23)
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Device;

    #[test]
    fn exp_is_within_two_ulp_of_libm_on_the_nonpositive_range() {
        let mut worst = 0.0f32;
        for i in 0..=870_000 {
            let x = -(i as f32) * 1e-4;
            let (got, want) = (exp_nonpositive(x), x.exp());
            let ulp = (want.to_bits() as i64 - got.to_bits() as i64).unsigned_abs() as f32;
            worst = worst.max(ulp);
        }
        assert!(worst <= 2.0, "worst error {worst} ulp");
        assert_eq!(exp_nonpositive(0.0), 1.0);
    }

    fn values_and_gradients(device: &Device, xs: &[f32]) -> (Vec<f32>, Vec<f32>) {
        let x = Tensor::<2>::from_data(TensorData::new(xs.to_vec(), [1, xs.len()]), device).require_grad();
        let y = elu(x.clone());
        let grads = y.clone().sum().backward();
        let dy = x.grad(&grads).expect("gradient").into_data().try_to_vec::<f32>().expect("f32");
        (y.inner().into_data().try_to_vec::<f32>().expect("f32"), dy)
    }

    #[test]
    fn values_and_gradients_match_the_definition_and_stay_finite_at_large_inputs() {
        let xs = [-100.0f32, -30.0, -2.0, -0.5, -1e-3, 0.25, 3.0, 100.0, 1e30];
        let (y, dy) = values_and_gradients(&Device::flex().autodiff(), &xs);
        let plain: Vec<f32> = elu(Tensor::<2>::from_data(TensorData::new(xs.to_vec(), [1, xs.len()]), &Device::flex()))
            .into_data()
            .try_to_vec::<f32>()
            .expect("f32");
        let fast: Vec<f32> = elu_with(
            Tensor::<2>::from_data(TensorData::new(xs.to_vec(), [1, xs.len()]), &Device::flex()),
            PlainExp::Polynomial,
        )
        .into_data()
        .try_to_vec::<f32>()
        .expect("f32");
        for (i, &x) in xs.iter().enumerate() {
            let (want, dwant) = if x > 0.0 { (x, 1.0) } else { (x.exp() - 1.0, x.exp()) };
            assert!((fast[i] - want).abs() <= 2e-7 * want.abs().max(1.0), "polynomial elu({x}) = {}", fast[i]);
            assert!((y[i] - want).abs() <= 2e-7 * want.abs().max(1.0), "elu({x}) = {}, want {want}", y[i]);
            assert!((plain[i] - y[i]).abs() <= 2e-7 * want.abs().max(1.0), "plain elu({x}) = {}", plain[i]);
            assert!((dy[i] - dwant).abs() <= 2e-7, "elu'({x}) = {}, want {dwant}", dy[i]);
        }
    }

    #[test]
    fn saturated_units_pass_an_exact_zero_gradient_and_no_subnormal() {
        let (y, dy) = values_and_gradients(&Device::flex().autodiff(), &[-31.0, -90.0, -1e6]);
        assert!(y.iter().all(|&v| v == -1.0), "{y:?}");
        assert!(dy.iter().all(|&d| d == 0.0), "{dy:?}");
        let (_, dy) = values_and_gradients(&Device::flex().autodiff(), &[-29.0]);
        assert!(dy[0].is_normal() && (dy[0] - (-29.0f32).exp()).abs() <= 1e-18);
    }

    fn ulp_distance(a: f32, b: f32) -> u32 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs() as u32
    }

    #[test]
    fn tanh_and_sigmoid_polynomials_are_within_a_few_ulp_of_libm() {
        let (mut worst_tanh, mut worst_sigmoid) = (0u32, 0u32);
        for i in -200_000..=200_000 {
            let x = i as f32 * 1e-4;
            // Near zero tanh's absolute error is what matters (the means are compared in
            // absolute terms); the polynomial there is within 2 ulp anyway.
            worst_tanh = worst_tanh.max(ulp_distance(tanh_polynomial(x), x.tanh()));
            let sigmoid = 1.0 / (1.0 + (-x).exp());
            worst_sigmoid = worst_sigmoid.max(ulp_distance(sigmoid_polynomial(x), sigmoid));
        }
        assert!(worst_tanh <= 4, "tanh: worst {worst_tanh} ulp");
        assert!(worst_sigmoid <= 4, "sigmoid: worst {worst_sigmoid} ulp");
        assert_eq!(tanh_polynomial(0.0), 0.0);
        assert_eq!(tanh_polynomial(100.0), 1.0);
        assert_eq!(tanh_polynomial(-100.0), -1.0);
        assert_eq!(sigmoid_polynomial(0.0), 0.5);
        assert!(tanh_polynomial(f32::NAN).is_nan() && sigmoid_polynomial(f32::NAN).is_nan());
    }

    #[test]
    fn a_linearised_function_has_its_value_and_its_derivative() {
        let xs = [-3.0f32, -0.5, 0.0, 0.2, 2.5];
        let device = Device::flex().autodiff();
        let x = Tensor::<2>::from_data(TensorData::new(xs.to_vec(), [1, xs.len()]), &device).require_grad();
        let y = linearised(x.clone(), |_, v| (tanh_polynomial(v), 1.0 - v.tanh().powi(2)));
        let grads = (y.clone() * 2.0).sum().backward();
        let dy = x.grad(&grads).expect("gradient").into_data().try_to_vec::<f32>().expect("f32");
        let y = y.inner().into_data().try_to_vec::<f32>().expect("f32");
        for (i, &x) in xs.iter().enumerate() {
            assert!((y[i] - x.tanh()).abs() <= 2e-7, "tanh({x}) = {}", y[i]);
            assert!((dy[i] - 2.0 * (1.0 - x.tanh().powi(2))).abs() <= 1e-6, "d tanh({x}) = {}", dy[i]);
        }
    }

    #[test]
    fn nan_stays_nan() {
        let (y, _) = values_and_gradients(&Device::flex().autodiff(), &[f32::NAN, 1.0]);
        assert!(y[0].is_nan() && y[1] == 1.0);
        for exp in [PlainExp::Libm, PlainExp::Polynomial] {
            let plain = elu_with(Tensor::<2>::from_data(TensorData::new(vec![f32::NAN], [1, 1]), &Device::flex()), exp);
            assert!(plain.into_scalar::<f32>().is_nan(), "{exp:?}");
        }
    }
}
