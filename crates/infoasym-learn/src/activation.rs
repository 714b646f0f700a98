//! ELU (α = 1), the paper's activation, without libm's scalar `expf` and without `mask_fill`.
//!
//! Profiled on the bench's small size, ELU through burn ops was the largest cost of an update:
//! first `clamp` (on the autodiff backend a comparison plus `mask_fill` forward and backward,
//! 22 %), then — after switching to `relu` — Flex's element-wise `exp`, a scalar call into libm
//! per element (27 %). Here exp(min(x, 0)) is computed once per forward on the raw data with a
//! branch-free polynomial that the compiler vectorises, and enters the graph as a constant
//! (on the plain device, for acting and evaluation, one pass with libm's exp; see `elu_exact`):
//!
//!   y = r + m ⊙ g + c,  r = relu(x), m = x − r = min(x, 0), g = e^m, c = e^m − 1 − m ⊙ e^m
//!
//! with g and c constants. Its value is r + e^m − 1 = ELU(x) (to one rounding of the sum) and its
//! gradient is 1\[x > 0\] + 1\[x ≤ 0\]·e^x, the ELU's. Inputs above 88 cannot overflow (m = 0 there),
//! so no NaN gradient appears (burn's own `elu` evaluates exp(x) on both branches), and a NaN
//! input stays NaN (relu propagates it) so the learner's finite-loss check still fires.

use burn::tensor::activation::relu;
use burn::tensor::{Tensor, TensorData};

/// ELU (α = 1) of a `[N, D]` tensor, differentiable on an autodiff device.
pub fn elu(x: Tensor<2>) -> Tensor<2> {
    let (dims, device) = (x.dims(), x.device());
    let values = tensor_values(x.clone());
    if !x.is_autodiff() {
        return Tensor::from_data(TensorData::new(values.into_iter().map(elu_exact).collect(), dims), &device);
    }
    let (mut g, mut c) = (vec![0.0f32; values.len()], vec![0.0f32; values.len()]);
    // Plain slices, no branches: this loop vectorises.
    for ((&v, g), c) in values.iter().zip(&mut g).zip(&mut c) {
        let m = v.min(0.0);
        // Below −30, e^m (< 1e−13) cannot change the value (−1 to f32 precision) and as a
        // gradient factor it only makes denormals: an upstream gradient of 1e−3 times e^−87 is
        // a subnormal, and gemm on subnormals ran 6× slower (a fine-tuning run fell from 150 to
        // 22 updates/s with 80 % of its time in the gemm microkernel). Saturated units pass 0.
        let e = if m < -30.0 { 0.0 } else { exp_nonpositive(m) };
        *g = e;
        *c = (e - 1.0) - m * e;
    }
    let constant = |v: Vec<f32>| Tensor::<2>::from_data(TensorData::new(v, dims), &device);
    let r = relu(x.clone());
    let m = x - r.clone();
    r + m * constant(g) + constant(c)
}

/// The inference ELU, bit for bit the formula the shipped defaults were evaluated with:
/// (max(x, 0) + e^min(x, 0)) − 1 with libm's `expf` and Flex's NaN-propagating clamps. Acting,
/// evaluation and `zoo verify --eval` replay chaotic physics, where a one-ulp change in an
/// action changes a recorded return beyond its tolerance; so only the training graph gets the
/// fast exp.
fn elu_exact(v: f32) -> f32 {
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
        for (i, &x) in xs.iter().enumerate() {
            let (want, dwant) = if x > 0.0 { (x, 1.0) } else { (x.exp() - 1.0, x.exp()) };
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

    #[test]
    fn nan_stays_nan() {
        let (y, _) = values_and_gradients(&Device::flex().autodiff(), &[f32::NAN, 1.0]);
        assert!(y[0].is_nan() && y[1] == 1.0);
        let plain = elu(Tensor::<2>::from_data(TensorData::new(vec![f32::NAN], [1, 1]), &Device::flex()));
        assert!(plain.into_scalar::<f32>().is_nan());
    }
}
