//! The image encoder's 3×3 convolution (stride 1, padding 1, a bias) as **one** autodiff node:
//! forward and backward as im2col matmuls through burn's matmul (issue 40's first step).
//!
//! Why: burn-flex's convolution and its generic backward (the input gradient as a transposed
//! convolution, the weight gradient as a convolution with batch and channels swapped) ran at
//! 1.5–3× the OpenBLAS floor of the same matmuls on the paper's ResNet shapes
//! (`benches/image_encoder.rs` beside `benches/anchors/conv_gemm_floor.py`). Here the input is
//! unfolded once, `colsᵀ [9·Cin, N·H·W]` (row `ci·9 + kh·3 + kw`, so the weight `[Cout, Cin, 3, 3]`
//! is already `[Cout, 9·Cin]`), and kept for the backward:
//! - forward: `Yᵀ = cols·Wᵀ` (`[N·H·W, Cout]`), written back as NCHW with the bias added;
//! - backward: `dWᵀ = colsᵀ·dYᵀ`, `dcolsᵀ = Wᵀ·dY` folded back onto the input (col2im), and the
//!   bias gradient summed in the pass that lays `dY` out as `[Cout, N·H·W]`. Each matmul is in
//!   the orientation burn's gemm ran fastest on the encoder's shapes.
//!
//! Numerics: not burn's summation order, so not bit for bit its convolution; the unit tests bound
//! the difference (values and every gradient to 1e-4 relative). It is therefore **off** unless
//! [`set_conv_fusion`] turns it on: training runs and the shipped numbers are unchanged, and the
//! bench times both paths in one sitting. Tensors on any other backend, the plain (acting)
//! device, and other convolution shapes take burn's path.

use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::flex::FlexTensor;
use burn::backend::ops::FloatTensorOps;
use burn::backend::{Autodiff, Flex};
use burn::nn::PaddingConfig2d;
use burn::nn::conv::Conv2d;
use burn::tensor::{Shape, Tensor, TensorData};
use std::sync::atomic::{AtomicBool, Ordering};

/// Whether [`conv3x3`] fuses (off unless [`set_conv_fusion`] turned it on; see the module docs).
static CONV_FUSION: AtomicBool = AtomicBool::new(false);

/// Turns the fused convolution on or off for the whole process.
pub fn set_conv_fusion(on: bool) {
    CONV_FUSION.store(on, Ordering::Relaxed);
}

/// `conv(x)` for one of the encoder's 3×3 SAME convolutions: the fused node where it applies
/// (fusion on, an autodiff tensor on Flex, kernel 3×3, stride 1, dilation 1, one group,
/// padding 1, a bias), burn's convolution otherwise.
pub fn conv3x3(x: Tensor<4>, conv: &Conv2d) -> Tensor<4> {
    let Some(bias) = conv.bias.as_ref().filter(|_| fuses(&x, conv)) else {
        return conv.forward(x);
    };
    match (
        x.clone().try_into_primitive::<Autodiff<Flex>>(),
        conv.weight.val().try_into_primitive::<Autodiff<Flex>>(),
        bias.val().try_into_primitive::<Autodiff<Flex>>(),
    ) {
        (Ok(xp), Ok(w), Ok(b)) => Tensor::from_primitive::<Autodiff<Flex>>(conv_autodiff(xp, w, b)),
        _ => conv.forward(x),
    }
}

/// Whether [`conv3x3`] takes the fused node for `x` and `conv` (fusion on, an autodiff tensor on
/// Flex, the encoder's convolution shape with a bias).
pub fn fuses(x: &Tensor<4>, conv: &Conv2d) -> bool {
    CONV_FUSION.load(Ordering::Relaxed)
        && conv.bias.is_some()
        && conv.kernel_size == [3, 3]
        && conv.stride == [1, 1]
        && conv.dilation == [1, 1]
        && conv.groups == 1
        && conv.padding == PaddingConfig2d::Explicit(1, 1, 1, 1)
        && x.is_autodiff()
        && x.clone().try_into_primitive::<Autodiff<Flex>>().is_ok()
        && conv.weight.val().try_into_primitive::<Autodiff<Flex>>().is_ok()
}

/// `t` itself where it is contiguous from its start, else a contiguous copy: what the loops
/// below read through [`slice`] without copying the (large) activations again.
fn contiguous(t: &FlexTensor) -> FlexTensor {
    if t.is_contiguous() && t.layout().start_offset() == 0 { t.clone() } else { t.to_contiguous() }
}

/// The f32 values of a tensor made by [`contiguous`] (or by a matmul, which writes a new,
/// contiguous tensor).
fn slice(t: &FlexTensor) -> &[f32] {
    t.as_slice::<f32>().unwrap_or_default()
}

/// `[N, C, H, W]` of a 4-D tensor.
fn dims4(t: &FlexTensor) -> [usize; 4] {
    let s = t.layout().shape();
    [s[0], s[1], s[2], s[3]]
}

/// The valid `x` range of kernel column `kw` (offset `kw − 1`) on a row of `w`: output columns
/// `lo..hi` read input columns `lo + kw − 1 ..`.
fn valid(kw: usize, w: usize) -> (usize, usize) {
    (usize::from(kw == 0), if kw == 2 { w.saturating_sub(1) } else { w })
}

/// `colsᵀ [9·C, N·H·W]` of an NCHW input (zero outside the image: padding 1).
fn unfold(x: &[f32], [n, c, h, w]: [usize; 4]) -> Vec<f32> {
    let (hw, nhw) = (h * w, n * h * w);
    let mut cols = vec![0.0f32; 9 * c * nhw];
    for ci in 0..c {
        for kh in 0..3 {
            for kw in 0..3 {
                let row = &mut cols[(ci * 9 + kh * 3 + kw) * nhw..][..nhw];
                let (lo, hi) = valid(kw, w);
                for b in 0..n {
                    let src = &x[(b * c + ci) * hw..][..hw];
                    let dst = &mut row[b * hw..][..hw];
                    for y in 0..h {
                        let Some(sy) = (y + kh).checked_sub(1).filter(|&sy| sy < h) else { continue };
                        if lo < hi {
                            dst[y * w + lo..y * w + hi]
                                .copy_from_slice(&src[sy * w + lo + kw - 1..sy * w + hi + kw - 1]);
                        }
                    }
                }
            }
        }
    }
    cols
}

/// The adjoint of [`unfold`]: sums `dcolsᵀ [9·C, N·H·W]` back onto `[N, C, H, W]`.
fn fold(dcols: &[f32], [n, c, h, w]: [usize; 4]) -> Vec<f32> {
    let (hw, nhw) = (h * w, n * h * w);
    let mut dx = vec![0.0f32; n * c * hw];
    for ci in 0..c {
        for kh in 0..3 {
            for kw in 0..3 {
                let row = &dcols[(ci * 9 + kh * 3 + kw) * nhw..][..nhw];
                let (lo, hi) = valid(kw, w);
                for b in 0..n {
                    let src = &row[b * hw..][..hw];
                    let dst = &mut dx[(b * c + ci) * hw..][..hw];
                    for y in 0..h {
                        let Some(sy) = (y + kh).checked_sub(1).filter(|&sy| sy < h) else { continue };
                        if lo < hi {
                            let out = &mut dst[sy * w + lo + kw - 1..sy * w + hi + kw - 1];
                            for (o, &g) in out.iter_mut().zip(&src[y * w + lo..y * w + hi]) {
                                *o += g;
                            }
                        }
                    }
                }
            }
        }
    }
    dx
}

/// `Yᵀ [N·H·W, Cout]` (channels last) → NCHW with `bias` added.
fn to_nchw(y: &[f32], bias: &[f32], n: usize, cout: usize, hw: usize) -> Vec<f32> {
    let mut out = vec![0.0f32; n * cout * hw];
    for b in 0..n {
        let src = &y[b * hw * cout..][..hw * cout];
        let dst = &mut out[b * cout * hw..][..cout * hw];
        for (p, px) in src.chunks_exact(cout).enumerate() {
            for (co, (&v, &bias)) in px.iter().zip(bias).enumerate() {
                dst[co * hw + p] = v + bias;
            }
        }
    }
    out
}

/// NCHW `dY` → channels last, `[N·H·W, Cout]` (the weight gradient's right operand).
fn to_nhwc(dy: &[f32], n: usize, cout: usize, hw: usize) -> Vec<f32> {
    let mut out = vec![0.0f32; n * cout * hw];
    for b in 0..n {
        let src = &dy[b * cout * hw..][..cout * hw];
        let dst = &mut out[b * hw * cout..][..hw * cout];
        for (co, plane) in src.chunks_exact(hw).enumerate() {
            for (p, &g) in plane.iter().enumerate() {
                dst[p * cout + co] = g;
            }
        }
    }
    out
}

/// NCHW `dY` → `[Cout, N·H·W]`, and the bias gradient (its sum per channel).
fn from_nchw(dy: &[f32], n: usize, cout: usize, hw: usize) -> (Vec<f32>, Vec<f32>) {
    let mut out = vec![0.0f32; n * cout * hw];
    let mut bias = vec![0.0f32; cout];
    for co in 0..cout {
        let row = &mut out[co * n * hw..][..n * hw];
        for b in 0..n {
            let src = &dy[(b * cout + co) * hw..][..hw];
            row[b * hw..][..hw].copy_from_slice(src);
            bias[co] += src.iter().sum::<f32>();
        }
    }
    (out, bias)
}

fn tensor(values: Vec<f32>, shape: &[usize]) -> FlexTensor {
    FlexTensor::from_data(TensorData::new(values, Shape::from(shape.to_vec())))
}

/// The forward: `colsᵀ`, and the output in NCHW.
fn forward(x: &FlexTensor, w: &FlexTensor, b: &FlexTensor) -> (FlexTensor, FlexTensor) {
    let dims @ [n, c, h, wd] = dims4(x);
    let cout = dims4(w)[0];
    let cols = tensor(unfold(slice(&contiguous(x)), dims), &[9 * c, n * h * wd]);
    let wmat = Flex::float_reshape(contiguous(w), Shape::new([cout, 9 * c]));
    // `Yᵀ = cols·Wᵀ` (`[N·H·W, Cout]`): burn's gemm runs this orientation (many rows, few
    // columns) 1.1–2.7× faster than `W·colsᵀ` on these shapes (measured, 2026-12-24).
    let y = Flex::float_matmul(Flex::float_swap_dims(cols.clone(), 0, 1), Flex::float_swap_dims(wmat, 0, 1));
    let out = tensor(to_nchw(slice(&contiguous(&y)), slice(&contiguous(b)), n, cout, h * wd), &[n, cout, h, wd]);
    (cols, out)
}

/// The graph node of one fused convolution: its parents are x, W and b.
#[derive(Debug)]
struct ConvBackward;

/// What the backward needs: the unfolded input, the input's and the weight's shapes, the weight.
#[derive(Debug, Clone)]
struct ConvState {
    cols: FlexTensor,
    x_dims: [usize; 4],
    w: FlexTensor,
}

impl Backward<Flex, 3> for ConvBackward {
    type State = ConvState;

    fn backward(self, ops: Ops<Self::State, 3>, grads: &mut Gradients, _: &mut Checkpointer) {
        let ConvState { cols, x_dims, w } = ops.state;
        let [n, c, h, wd] = x_dims;
        let dy = contiguous(&grads.consume::<Flex>(&ops.node));
        let cout = dims4(&w)[0];
        let [x_parent, w_parent, b_parent] = ops.parents;
        let (dy_mat, bias_grad) = from_nchw(slice(&dy), n, cout, h * wd);
        let dy_nhwc = w_parent.is_some().then(|| to_nhwc(slice(&dy), n, cout, h * wd));
        drop(dy);
        let dy_mat = tensor(dy_mat, &[cout, n * h * wd]);
        if let Some(node) = x_parent {
            let wmat_t = Flex::float_swap_dims(Flex::float_reshape(contiguous(&w), Shape::new([cout, 9 * c])), 0, 1);
            let dcols = contiguous(&Flex::float_matmul(wmat_t, dy_mat.clone()));
            grads.register::<Flex>(node.id, tensor(fold(slice(&dcols), x_dims), &x_dims));
        }
        if let (Some(node), Some(dy_nhwc)) = (w_parent, dy_nhwc) {
            // `dWᵀ = colsᵀ·dYᵀ` (`[9·Cin, Cout]`), both operands contiguous: 1.9–2.9× burn's gemm
            // on `dY·cols` with a transposed view (measured, 2026-12-24).
            let dw_t = Flex::float_matmul(cols, tensor(dy_nhwc, &[n * h * wd, cout]));
            let dw = Flex::float_swap_dims(dw_t, 0, 1).to_contiguous();
            grads.register::<Flex>(node.id, Flex::float_reshape(dw, Shape::new([cout, c, 3, 3])));
        }
        if let Some(node) = b_parent {
            grads.register::<Flex>(node.id, tensor(bias_grad, &[cout]));
        }
    }
}

/// Registers one fused convolution on the autodiff graph (tracked when any of x, W, b takes a
/// gradient, the unfolded input kept for the backward; untracked otherwise).
fn conv_autodiff(
    x: <Autodiff<Flex> as burn::backend::BackendTypes>::FloatTensorPrimitive,
    w: <Autodiff<Flex> as burn::backend::BackendTypes>::FloatTensorPrimitive,
    b: <Autodiff<Flex> as burn::backend::BackendTypes>::FloatTensorPrimitive,
) -> <Autodiff<Flex> as burn::backend::BackendTypes>::FloatTensorPrimitive {
    let prep = ConvBackward.prepare::<burn::backend::autodiff::checkpoint::strategy::NoCheckpointing>([
        x.node(),
        w.node(),
        b.node(),
    ]);
    match prep.compute_bound().stateful() {
        OpsKind::Tracked(prep) => {
            let (xp, wp, bp) = (x.primitive().clone(), w.primitive().clone(), b.primitive().clone());
            let x_dims = dims4(&xp);
            let (cols, y) = forward(&xp, &wp, &bp);
            prep.finish(ConvState { cols, x_dims, w: wp }, y)
        }
        OpsKind::UnTracked(prep) => {
            let (_, y) = forward(x.primitive(), w.primitive(), b.primitive());
            prep.finish(y)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::networks::seeded_init;
    use burn::nn::conv::Conv2dConfig;
    use burn::tensor::Device;

    fn vals<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.into_data().convert::<f32>().try_to_vec::<f32>().unwrap()
    }

    fn close(a: &[f32], b: &[f32], what: &str) {
        assert_eq!(a.len(), b.len(), "{what}");
        let scale = b.iter().fold(0.0f32, |m, v| m.max(v.abs())).max(1e-6);
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!((x - y).abs() <= 1e-4 * scale, "{what}[{i}]: fused {x} vs burn {y} (scale {scale})");
        }
    }

    /// The fused node against burn's convolution: the output and the gradients of the input,
    /// the weight and the bias, on odd and even sides, one and several channels, a strided input.
    #[test]
    fn the_fused_convolution_matches_burns_value_and_every_gradient() {
        let device = Device::flex().autodiff();
        for (n, cin, cout, h, w) in [(2, 3, 4, 5, 7), (3, 4, 2, 8, 8), (1, 1, 1, 1, 1), (2, 2, 3, 2, 9)] {
            let conv = seeded_init(&device, 7, || {
                Conv2dConfig::new([cin, cout], [3, 3]).with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1)).init(&device)
            });
            let data: Vec<f32> = (0..n * cin * h * w).map(|i| ((i as f32) * 0.61).sin()).collect();
            // NHWC values read through a permute, as the torso reads its pixels: a strided view.
            let input =
                || Tensor::<4>::from_data(TensorData::new(data.clone(), [n, h, w, cin]), &device).require_grad();
            let probe: Vec<f32> = (0..n * cout * h * w).map(|i| ((i as f32) * 0.23).cos()).collect();
            let probe = Tensor::<4>::from_data(TensorData::new(probe, [n, cout, h, w]), &device);
            let mut results = Vec::new();
            for fused in [false, true] {
                set_conv_fusion(fused);
                let x = input();
                assert_eq!(fuses(&x, &conv), fused, "the test must run both paths");
                let y = conv3x3(x.clone().permute([0, 3, 1, 2]), &conv);
                let loss = (y.clone() * probe.clone()).sum();
                let grads = loss.backward();
                let gx = vals(x.grad(&grads).unwrap());
                let gw = vals(conv.weight.grad(&grads).unwrap());
                let gb = vals(conv.bias.as_ref().unwrap().grad(&grads).unwrap());
                results.push((vals(y), gx, gw, gb));
            }
            set_conv_fusion(false);
            let (burn, fused) = (&results[0], &results[1]);
            let case = format!("n {n} cin {cin} cout {cout} {h}x{w}");
            close(&fused.0, &burn.0, &format!("{case} output"));
            close(&fused.1, &burn.1, &format!("{case} input gradient"));
            close(&fused.2, &burn.2, &format!("{case} weight gradient"));
            close(&fused.3, &burn.3, &format!("{case} bias gradient"));
        }
    }
}
