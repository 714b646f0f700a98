//! The fused dense layer: y = f(x·W + b) as **one** operation in burn's autodiff graph, with its
//! own backward, for the element-wise f the networks use (ELU, the Gaussian head's tanh /
//! scaled sigmoid, or none).
//!
//! Why: composed from burn's ops, one hidden layer is burn's linear node (matmul, then a
//! broadcast bias add; a `sum_dim` for the bias gradient) and the linearised activation's
//! multiply and add (`activation.rs`) — three autodiff nodes and five to seven tensor ops, each
//! with its allocation and its pass over the data. On the small learner bench those per-op costs
//! were half the update (issue 29's profile). Here the forward is burn's matmul followed by one
//! in-place pass that adds the bias and applies f while it records f′; the backward is one pass
//! (dz = dy ⊙ f′, the bias gradient summed in the same sweep) and burn's own linear backward
//! kernels for dX = dz·Wᵀ and dW = Xᵀ·dz. It is burn's backend-extension mechanism at its lowest
//! level: a [`Backward`] step registered on `Autodiff<Flex>` (reached through
//! `Tensor::try_into_primitive`), the parameters and optimiser staying burn's.
//!
//! Numerics: bit for bit the composed graph's. The value is evaluated as the composed path's
//! linearisation z ⊙ f′ + (f(z) − z ⊙ f′) (`activation::linearised`) — on the autodiff device
//! also when nothing is tracked, as the composed path does —, the bias gradient is summed over
//! rows in row order as burn-flex's `sum_dim` does, and the matmuls are burn's with the same
//! operands (its linear backward makes a strided input contiguous before transposing it; gemm on
//! the strided view would sum in another order). So training runs, the learning tests and resumed
//! checkpoints are unchanged (unit tests compare values and every gradient exactly,
//! `tests/fused_layers.rs` 500 updates and a whole run). Tensors on any other backend, a
//! checkpointing autodiff, layers without a bias or [`set_fusion`]`(false)` take the composed
//! path.

use crate::activation::{PlainExp, elu, elu_with, exp_nonpositive, sigmoid_polynomial, tanh_polynomial};
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::flex::FlexTensor;
use burn::backend::ops::{FloatTensorOps, ModuleOps};
use burn::backend::{Autodiff, Flex};
use burn::nn::Linear;
use burn::tensor::{Shape, Tensor, TensorData};
use std::sync::atomic::{AtomicBool, Ordering};

/// Whether [`dense`] fuses (on unless [`set_fusion`] turned it off).
static FUSION: AtomicBool = AtomicBool::new(true);

/// Turns the fused path on or off for the whole process. Off, every layer is the composed graph
/// of earlier builds ([`composed`]); the learner bench times both in one sitting this way.
pub fn set_fusion(on: bool) {
    FUSION.store(on, Ordering::Relaxed);
}

/// The element-wise function after a dense layer's affine map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Activation {
    /// None: a readout.
    Identity,
    /// ELU (α = 1), the paper's activation.
    Elu,
    /// The Gaussian head: tanh on the first `means` columns, σ_min + span·sigmoid on the rest.
    GaussianHead {
        /// Columns that are means.
        means: usize,
        /// σ_min.
        sigma_min: f32,
        /// σ_max − σ_min.
        span: f32,
    },
}

/// ELU(z) and its slope, e^z below zero (0 below −30, see `activation.rs`); NaN stays NaN (the
/// learner's finite-loss check must still fire).
#[inline(always)]
fn elu_value_and_slope(z: f32) -> (f32, f32) {
    let m = z.min(0.0);
    let e = if m < -30.0 { 0.0 } else { exp_nonpositive(m) };
    let value = if z > 0.0 { z } else { e - 1.0 };
    let slope = if z > 0.0 { 1.0 } else { e };
    (if z.is_nan() { z } else { value }, slope)
}

impl Activation {
    /// f(z) and f′(z) for an element of column `j` (the training graph's vectorised
    /// polynomials; ELU's slope is 0 below −30, see `activation.rs`).
    #[inline(always)]
    fn value_and_slope(self, j: usize, z: f32) -> (f32, f32) {
        match self {
            Activation::Identity => (z, 1.0),
            Activation::Elu => elu_value_and_slope(z),
            Activation::GaussianHead { means, sigma_min, span } => {
                HeadFn { means, sigma_min, span }.value_and_slope(j, z)
            }
        }
    }

    fn has_slope(self) -> bool {
        self != Activation::Identity
    }
}

/// y = f(x·W + b) for `layer` (`[N, in]` → `[N, out]`).
///
/// On the autodiff device: one graph node with the backward above. Without gradients: the
/// matmul and one pass; `exp` names the ELU's exponential there, and [`PlainExp::Libm`] (acting,
/// evaluation, the shipped defaults' replays) keeps the composed path with libm's `expf` bit for
/// bit. The head's function is the vectorised polynomials' in every path: acting and evaluation
/// apply burn's (libm's) tanh and sigmoid themselves (`GaussianPolicy::forward_with`).
pub fn dense(x: Tensor<2>, layer: &Linear, f: Activation, exp: PlainExp) -> Tensor<2> {
    let Some(bias) = layer.bias.as_ref().filter(|_| FUSION.load(Ordering::Relaxed)) else {
        return composed(x, layer, f, exp);
    };
    let (weight, bias) = (layer.weight.val(), bias.val());
    if x.is_autodiff() {
        let parts = (
            x.clone().try_into_primitive::<Autodiff<Flex>>(),
            weight.try_into_primitive::<Autodiff<Flex>>(),
            bias.try_into_primitive::<Autodiff<Flex>>(),
        );
        return match parts {
            (Ok(x), Ok(w), Ok(b)) => Tensor::from_primitive::<Autodiff<Flex>>(dense_autodiff(x, w, b, f)),
            _ => composed(x, layer, f, exp),
        };
    }
    if exp == PlainExp::Libm && f != Activation::Identity {
        return composed(x, layer, f, exp);
    }
    match (
        x.clone().try_into_primitive::<Flex>(),
        weight.try_into_primitive::<Flex>(),
        bias.try_into_primitive::<Flex>(),
    ) {
        (Ok(xp), Ok(w), Ok(b)) => {
            let (z, _) = affine_activate(&xp, &w, &b, f, Pass::Plain);
            Tensor::from_primitive::<Flex>(z)
        }
        _ => composed(x, layer, f, exp),
    }
}

/// Whether [`dense`] on `x` takes the fused path (an autodiff tensor on the Flex CPU backend
/// without gradient checkpointing, fusion on).
pub fn fuses(x: &Tensor<2>) -> bool {
    FUSION.load(Ordering::Relaxed) && x.is_autodiff() && x.clone().try_into_primitive::<Autodiff<Flex>>().is_ok()
}

/// The same function from burn's ops (other backends; the reference the tests compare with).
pub fn composed(x: Tensor<2>, layer: &Linear, f: Activation, exp: PlainExp) -> Tensor<2> {
    let z = layer.forward(x);
    match f {
        Activation::Identity => z,
        Activation::Elu if exp == PlainExp::Libm && !z.is_autodiff() => elu(z),
        Activation::Elu => elu_with(z, exp),
        Activation::GaussianHead { .. } if !z.is_autodiff() => {
            crate::activation::pointwise(z, |j, v| f.value_and_slope(j, v).0)
        }
        Activation::GaussianHead { .. } => crate::activation::linearised(z, |j, v| f.value_and_slope(j, v)),
    }
}

/// Where a layer runs, which decides how its value is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pass {
    /// The plain device: f(z) (the composed path's one element-wise pass).
    Plain,
    /// The autodiff device, untracked (no parameter or input takes a gradient): the composed
    /// graph's linearised value z ⊙ f′ + (f(z) − z ⊙ f′), which it evaluates whether or not
    /// anything is tracked.
    Graph,
    /// The autodiff device, tracked: that value, and f′ kept for the backward.
    GraphWithSlopes,
}

/// z = x·W, then in one pass z ← f(z + b) (evaluated as `pass` says) and, when tracked, the
/// slopes f′.
fn affine_activate(
    x: &FlexTensor,
    w: &FlexTensor,
    b: &FlexTensor,
    f: Activation,
    pass: Pass,
) -> (FlexTensor, Option<FlexTensor>) {
    let mut z = Flex::float_matmul(x.clone(), w.clone());
    let dims = z.layout().shape().clone();
    let cols = dims[1];
    let bias = contiguous_values(b);
    let mut slope = (pass == Pass::GraphWithSlopes && f.has_slope()).then(|| vec![0.0f32; dims[0] * cols]);
    let linearised = pass != Pass::Plain && f.has_slope();
    bias_activate(z.storage_mut::<f32>(), &bias, slope.as_deref_mut(), linearised, cols, f);
    let slope = slope.map(|s| FlexTensor::from_data(TensorData::new(s, dims)));
    (z, slope)
}

/// The contiguous values of a (small) tensor, copied only when it is a strided view.
fn contiguous_values(t: &FlexTensor) -> Vec<f32> {
    match t.as_slice::<f32>() {
        Some(s) => s.to_vec(),
        None => t.to_contiguous().as_slice::<f32>().map(<[f32]>::to_vec).unwrap_or_default(),
    }
}

/// f(z) and f′(z) for an element of column j; an `#[inline(always)]` method, where a closure
/// was not inlined into the wide loop (a call per element, 5 % of a small update).
trait Elementwise {
    fn value_and_slope(&self, j: usize, z: f32) -> (f32, f32);
}

struct IdentityFn;
struct EluFn;
/// The Gaussian head's f: tanh on the first `means` columns, σ_min + span·sigmoid after.
struct HeadFn {
    means: usize,
    sigma_min: f32,
    span: f32,
}

impl Elementwise for IdentityFn {
    #[inline(always)]
    fn value_and_slope(&self, _: usize, z: f32) -> (f32, f32) {
        (z, 1.0)
    }
}

impl Elementwise for EluFn {
    #[inline(always)]
    fn value_and_slope(&self, _: usize, z: f32) -> (f32, f32) {
        elu_value_and_slope(z)
    }
}

impl Elementwise for HeadFn {
    #[inline(always)]
    fn value_and_slope(&self, j: usize, z: f32) -> (f32, f32) {
        if j < self.means {
            let t = tanh_polynomial(z);
            (t, 1.0 - t * t)
        } else {
            let s = sigmoid_polynomial(z);
            (self.sigma_min + self.span * s, self.span * s * (1.0 - s))
        }
    }
}

/// The forward pass's element-wise loop, as a `pulp` operation so that it runs in the widest
/// vectors the CPU has (see `activation.rs`), specialised per activation (with a `match` on the
/// variant inside, the loop did not vectorise: 13 % of a small update).
struct BiasActivate<'a, F> {
    z: &'a mut [f32],
    bias: &'a [f32],
    slopes: Option<&'a mut [f32]>,
    linearised: bool,
    cols: usize,
    f: F,
}

impl<F: Elementwise> pulp::WithSimd for BiasActivate<'_, F> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        let cols = self.cols.max(1);
        match (self.slopes, self.linearised) {
            (Some(slopes), _) => {
                for (row, slope_row) in self.z.chunks_mut(cols).zip(slopes.chunks_mut(cols)) {
                    for (j, ((v, s), &b)) in row.iter_mut().zip(slope_row).zip(self.bias).enumerate() {
                        let z = *v + b;
                        let (value, slope) = self.f.value_and_slope(j, z);
                        // The composed graph's z ⊙ f′ + (f(z) − z ⊙ f′), so that training is bit
                        // for bit what it was (`activation::linearised`).
                        *v = z * slope + (value - z * slope);
                        *s = slope;
                    }
                }
            }
            (None, true) => {
                for row in self.z.chunks_mut(cols) {
                    for (j, (v, &b)) in row.iter_mut().zip(self.bias).enumerate() {
                        let z = *v + b;
                        let (value, slope) = self.f.value_and_slope(j, z);
                        *v = z * slope + (value - z * slope);
                    }
                }
            }
            (None, false) => {
                for row in self.z.chunks_mut(cols) {
                    for (j, (v, &b)) in row.iter_mut().zip(self.bias).enumerate() {
                        *v = self.f.value_and_slope(j, *v + b).0;
                    }
                }
            }
        }
    }
}

/// Runs [`BiasActivate`] with the loop specialised to `f`.
fn bias_activate(
    z: &mut [f32],
    bias: &[f32],
    slopes: Option<&mut [f32]>,
    linearised: bool,
    cols: usize,
    f: Activation,
) {
    let arch = pulp::Arch::new();
    match f {
        Activation::Identity => arch.dispatch(BiasActivate { z, bias, slopes, linearised, cols, f: IdentityFn }),
        Activation::Elu => arch.dispatch(BiasActivate { z, bias, slopes, linearised, cols, f: EluFn }),
        Activation::GaussianHead { means, sigma_min, span } => {
            arch.dispatch(BiasActivate { z, bias, slopes, linearised, cols, f: HeadFn { means, sigma_min, span } })
        }
    }
}

/// The backward pass's element-wise loop: dz = dy ⊙ f′ in place, the bias gradient summed over
/// rows in the same sweep.
struct SlopeTimesGrad<'a> {
    grad: &'a mut [f32],
    slopes: Option<&'a [f32]>,
    bias_grad: &'a mut [f32],
    cols: usize,
}

impl pulp::WithSimd for SlopeTimesGrad<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        let cols = self.cols.max(1);
        match self.slopes {
            Some(slopes) => {
                for (row, slope_row) in self.grad.chunks_mut(cols).zip(slopes.chunks(cols)) {
                    for ((g, &s), acc) in row.iter_mut().zip(slope_row).zip(self.bias_grad.iter_mut()) {
                        *g *= s;
                        *acc += *g;
                    }
                }
            }
            None => {
                for row in self.grad.chunks(cols) {
                    for (&g, acc) in row.iter().zip(self.bias_grad.iter_mut()) {
                        *acc += g;
                    }
                }
            }
        }
    }
}

/// The graph node of one fused layer: its parents are x, W and b.
#[derive(Debug)]
struct DenseBackward;

/// What the backward needs: the input, the weight and f′ at the layer's output.
#[derive(Debug, Clone)]
struct DenseState {
    x: FlexTensor,
    w: FlexTensor,
    slopes: Option<FlexTensor>,
}

impl Backward<Flex, 3> for DenseBackward {
    type State = DenseState;

    fn backward(self, ops: Ops<Self::State, 3>, grads: &mut Gradients, _: &mut Checkpointer) {
        let DenseState { x, w, slopes } = ops.state;
        let mut dz = grads.consume::<Flex>(&ops.node);
        if !dz.is_contiguous() || !dz.is_unique() || dz.layout().start_offset() != 0 {
            dz = dz.to_contiguous();
        }
        let dims = dz.layout().shape().clone();
        let cols = dims[1];
        let mut bias_grad = vec![0.0f32; cols];
        {
            let slope_values = slopes.as_ref().and_then(|s| s.as_slice::<f32>());
            let values = dz.storage_mut::<f32>();
            pulp::Arch::new().dispatch(SlopeTimesGrad {
                grad: values,
                slopes: slope_values,
                bias_grad: &mut bias_grad,
                cols,
            });
        }
        let [x_parent, w_parent, b_parent] = ops.parents;
        // burn's own linear backward kernels (dX = dz·Wᵀ, dW = Xᵀ·dz): they make a strided input
        // contiguous before transposing it, and gemm on another layout sums in another order, so
        // anything else would not be bit for bit the composed graph.
        if let Some(node) = x_parent {
            grads.register::<Flex>(node.id, Flex::linear_x_backward(w, dz.clone()));
        }
        if let Some(node) = w_parent {
            grads.register::<Flex>(node.id, Flex::linear_weight_backward(x, dz));
        }
        if let Some(node) = b_parent {
            grads.register::<Flex>(node.id, FlexTensor::from_data(TensorData::new(bias_grad, Shape::new([cols]))));
        }
    }
}

/// Registers one fused layer on the autodiff graph: tracked when any of x, W, b takes a gradient
/// (f′ kept for the backward), untracked otherwise (the value only, in the graph's form).
fn dense_autodiff(
    x: <Autodiff<Flex> as burn::backend::BackendTypes>::FloatTensorPrimitive,
    w: <Autodiff<Flex> as burn::backend::BackendTypes>::FloatTensorPrimitive,
    b: <Autodiff<Flex> as burn::backend::BackendTypes>::FloatTensorPrimitive,
    f: Activation,
) -> <Autodiff<Flex> as burn::backend::BackendTypes>::FloatTensorPrimitive {
    let prep = DenseBackward.prepare::<burn::backend::autodiff::checkpoint::strategy::NoCheckpointing>([
        x.node(),
        w.node(),
        b.node(),
    ]);
    match prep.compute_bound().stateful() {
        OpsKind::Tracked(prep) => {
            let (xp, wp, bp) = (x.primitive().clone(), w.primitive().clone(), b.primitive().clone());
            let (y, slopes) = affine_activate(&xp, &wp, &bp, f, Pass::GraphWithSlopes);
            prep.finish(DenseState { x: xp, w: wp, slopes }, y)
        }
        OpsKind::UnTracked(prep) => {
            let (y, _) = affine_activate(x.primitive(), w.primitive(), b.primitive(), f, Pass::Graph);
            prep.finish(y)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::module::Module;
    use burn::nn::LinearConfig;
    use burn::tensor::Device;
    use rand::{Rng, SeedableRng};

    fn random(rows: usize, cols: usize, scale: f32, seed: u64, device: &Device) -> Tensor<2> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let v: Vec<f32> = (0..rows * cols).map(|_| rng.random_range(-scale..scale)).collect();
        Tensor::from_data(TensorData::new(v, [rows, cols]), device)
    }

    fn values(t: Tensor<2>) -> Vec<f32> {
        t.inner().into_data().try_to_vec::<f32>().expect("f32")
    }

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    fn close(a: &[f32], b: &[f32], tol: f32, what: &str) {
        assert_eq!(a.len(), b.len());
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!((x - y).abs() <= tol * (1.0 + y.abs()), "{what}[{i}]: fused {x}, composed {y}");
        }
    }

    /// Two layers and a readout, fused and composed, on the same random weights: values and the
    /// gradients of every parameter and of the input match to float tolerance.
    #[test]
    fn values_and_gradients_are_burns_composed_graph_bit_for_bit_on_random_networks() {
        let device = Device::flex().autodiff();
        let heads = [Activation::Identity, Activation::GaussianHead { means: 3, sigma_min: 0.1, span: 0.9 }];
        for (seed, head) in [(1u64, heads[0]), (2, heads[1]), (3, heads[1])] {
            device.seed(seed);
            let layers = [
                LinearConfig::new(7, 33).init(&device),
                LinearConfig::new(33, 20).init(&device),
                LinearConfig::new(20, 6).init(&device),
            ];
            let x = random(17, 7, 3.0, seed, &device).require_grad();
            assert!(fuses(&x), "the test must exercise the fused node");
            let up = random(17, 6, 1.0, seed + 10, &device);
            let run = |fused: bool| {
                let forward = if fused { dense } else { composed };
                let h = forward(x.clone(), &layers[0], Activation::Elu, PlainExp::Polynomial);
                let h = forward(h, &layers[1], Activation::Elu, PlainExp::Polynomial);
                let y = forward(h, &layers[2], head, PlainExp::Polynomial);
                let grads = (y.clone() * up.clone()).sum().backward();
                let mut out = vec![values(y), values(x.grad(&grads).expect("dx"))];
                for l in &layers {
                    out.push(values(l.weight.grad(&grads).expect("dW")));
                    out.push(
                        l.bias
                            .as_ref()
                            .expect("bias")
                            .grad(&grads)
                            .expect("db")
                            .into_data()
                            .try_to_vec::<f32>()
                            .expect("f32"),
                    );
                }
                out
            };
            let (fused, reference) = (run(true), run(false));
            let names = ["y", "dx", "dW1", "db1", "dW2", "db2", "dW3", "db3"];
            for ((a, b), name) in fused.iter().zip(&reference).zip(names) {
                close(a, b, 1e-5, name);
                // Stronger: the same floats (the fused node evaluates the composed graph's
                // expressions in its order).
                assert_eq!(bits(a), bits(b), "{name} (seed {seed}, {head:?}) is not bit for bit");
            }
        }
    }

    /// On the autodiff device with nothing tracked (the target critic inside the actor step),
    /// the value is still the composed graph's linearised one.
    #[test]
    fn untracked_layers_on_the_autodiff_device_give_the_composed_values() {
        let device = Device::flex().autodiff();
        device.seed(6);
        let layer = LinearConfig::new(9, 12).init(&device).no_grad();
        let x = random(5, 9, 4.0, 6, &device);
        assert!(fuses(&x));
        let head = Activation::GaussianHead { means: 6, sigma_min: 0.3, span: 0.7 };
        for f in [Activation::Elu, Activation::Identity, head] {
            let a = values(dense(x.clone(), &layer, f, PlainExp::Polynomial));
            let b = values(composed(x.clone(), &layer, f, PlainExp::Polynomial));
            assert_eq!(bits(&a), bits(&b), "{f:?}");
        }
    }

    #[test]
    fn without_gradients_the_polynomial_path_is_the_composed_one_bit_for_bit() {
        let device = Device::flex();
        device.seed(4);
        let layer = LinearConfig::new(9, 12).init(&device);
        let x = random(5, 9, 4.0, 4, &device);
        for f in
            [Activation::Elu, Activation::Identity, Activation::GaussianHead { means: 6, sigma_min: 0.3, span: 0.7 }]
        {
            let a = values(dense(x.clone(), &layer, f, PlainExp::Polynomial));
            let b = values(composed(x.clone(), &layer, f, PlainExp::Polynomial));
            assert_eq!(a, b, "{f:?}");
        }
        // Libm is the inference ELU bit for bit: burn's affine map, then (max(z, 0) + e^min(z, 0))
        // − 1 with libm's expf on every element (acting and evaluation replay recorded physics,
        // where one ulp changes a return), and not the polynomial's exponential.
        let a = values(dense(x.clone(), &layer, Activation::Elu, PlainExp::Libm));
        let z = values(layer.forward(x.clone()));
        let by_hand: Vec<f32> = z.iter().map(|&v| (v.max(0.0) + v.min(0.0).exp()) - 1.0).collect();
        assert_eq!(bits(&a), bits(&by_hand), "the Libm path is not libm's ELU of the affine map");
        let poly = values(dense(x, &layer, Activation::Elu, PlainExp::Polynomial));
        assert!(z.iter().any(|&v| v < -0.5), "the inputs must reach the exponential's range");
        assert_ne!(bits(&poly), bits(&a), "the polynomial exponential should differ from libm's somewhere");
    }

    #[test]
    fn a_nan_input_gives_a_nan_output() {
        let device = Device::flex().autodiff();
        device.seed(5);
        let layer = LinearConfig::new(2, 3).init(&device);
        let x = Tensor::<2>::from_data(TensorData::new(vec![f32::NAN, 1.0], [1, 2]), &device);
        assert!(values(dense(x, &layer, Activation::Elu, PlainExp::Polynomial)).iter().all(|v| v.is_nan()));
    }
}
