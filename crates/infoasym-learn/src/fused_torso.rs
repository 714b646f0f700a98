//! The image torso's stages channels-last (NHWC), as two kinds of autodiff node with their own
//! backward (issue 40's second step):
//! - a **stage entry**: 3×3 SAME convolution + bias + the 3×3 stride-2 SAME max-pool;
//! - a **residual block**: `x + conv1(relu(conv0(relu(x))))`, both ReLUs folded into the
//!   unfolding of the convolution that reads them.
//!
//! Why: with one burn op per convolution, pool, ReLU and add, the whole network ran well below
//! the sum of its convolutions (`docs/measurements.md`, 2026-12-24): each op allocated and wrote
//! a whole activation, and the NCHW layout cost a transpose around every matmul. Here the pixels
//! are already HWC, so the images stay `[N, H, W, C]` from the first convolution to the last,
//! and a convolution is one matmul each way with no layout pass:
//! - `cols [N·H·W, 9·Cin]`: row = output pixel, column `(kh·3 + kw)·Cin + ci` (for one `kh`, the
//!   `3·Cin` values of a row are contiguous in the input, so a row is three copies);
//! - forward `Y [N·H·W, Cout] = cols · Wm` with `Wm [9·Cin, Cout]`, the output already NHWC;
//! - backward `dWm = colsᵀ · dY`, `dcols = dY · Wmᵀ` folded back onto the input (col2im).
//!
//! Numerics: burn's convolution sums in another order, so this is not bit for bit the composed
//! graph; the tests bound the difference (the torso's output and every parameter gradient to
//! 1e-4 of its scale). It is the default on Flex: graph nodes on the autodiff device (training),
//! the same forward alone on the plain device (the learner's target passes, acting,
//! evaluation). Burn's composed graph stays selectable with [`set_conv_fusion`]`(false)`
//! (`--burn-convolutions` on the command line).

use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::NoCheckpointing;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::flex::FlexTensor;
use burn::backend::ops::FloatTensorOps;
use burn::backend::{Autodiff, BackendTypes, Flex};
use burn::nn::conv::Conv2d;
use burn::tensor::{Shape, Tensor, TensorData};
use std::cell::RefCell;
use std::sync::atomic::{AtomicBool, Ordering};

type Primitive = <Autodiff<Flex> as BackendTypes>::FloatTensorPrimitive;

/// Whether the image torso trains through these nodes (on unless [`set_conv_fusion`] turned it
/// off; see the module docs).
static CONV_FUSION: AtomicBool = AtomicBool::new(true);

/// Turns the channels-last nodes on or off for the whole process (off: burn's composed graph).
pub fn set_conv_fusion(on: bool) {
    CONV_FUSION.store(on, Ordering::Relaxed);
}

/// Whether the channels-last nodes are on.
pub fn conv_fusion() -> bool {
    CONV_FUSION.load(Ordering::Relaxed)
}

/// A loop nest to run compiled for the widest vector instructions the CPU has ([`vectorised`]).
trait Kernel {
    type Output;
    fn run(self) -> Self::Output;
}

/// Runs a [`Kernel`] through pulp's run-time dispatch (AVX2 on this project's machines; the
/// crate's baseline is SSE2): `run` is inlined into pulp's `#[target_feature]` function, so its
/// loops are compiled for that instruction set. (A closure was not inlined there and stayed
/// scalar SSE code: perf, 2026-12-24.)
struct Vectorised<K>(K);

impl<K: Kernel> pulp::WithSimd for Vectorised<K> {
    type Output = K::Output;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> K::Output {
        self.0.run()
    }
}

fn vectorised<K: Kernel>(kernel: K) -> K::Output {
    pulp::Arch::new().dispatch(Vectorised(kernel))
}

/// `[N, H, W, C]` of a channels-last activation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Nhwc {
    n: usize,
    h: usize,
    w: usize,
    c: usize,
}

impl Nhwc {
    fn of(t: &FlexTensor) -> Self {
        let s = t.layout().shape();
        Nhwc { n: s[0], h: s[1], w: s[2], c: s[3] }
    }

    fn pixels(self) -> usize {
        self.n * self.h * self.w
    }

    fn len(self) -> usize {
        self.pixels() * self.c
    }

    fn shape(self) -> [usize; 4] {
        [self.n, self.h, self.w, self.c]
    }
}

fn tensor(values: Vec<f32>, shape: &[usize]) -> FlexTensor {
    FlexTensor::from_data(TensorData::new(values, Shape::from(shape.to_vec())))
}

/// `t` itself where it is contiguous from its start, else a contiguous copy.
fn contiguous(t: &FlexTensor) -> FlexTensor {
    if t.is_contiguous() && t.layout().start_offset() == 0 { t.clone() } else { t.to_contiguous() }
}

/// The f32 values of a contiguous tensor (one from [`contiguous`] or a matmul).
fn values(t: &FlexTensor) -> &[f32] {
    t.as_slice::<f32>().unwrap_or_default()
}

thread_local! {
    /// Unfolded inputs whose backward is done, kept for the next update's forward. Why: each
    /// is 9× its activation (up to 100 MB at 64²) and a fresh one faulted its pages in and
    /// zeroed them on every call — 19 % of the fused path's time before this pool (perf,
    /// 2026-12-24). A training thread keeps at most [`SPARE_BUFFERS`] of them.
    static SPARE: RefCell<Vec<Vec<f32>>> = const { RefCell::new(Vec::new()) };
}

/// How many spare buffers a thread keeps: one update's unfolded inputs (the paper's torso has
/// 15 convolutions) and the backward's.
const SPARE_BUFFERS: usize = 32;

/// An empty vector with room for `len` values: the smallest spare one that fits, else new.
fn take(len: usize) -> Vec<f32> {
    SPARE.with_borrow_mut(|spare| {
        let best = spare
            .iter()
            .enumerate()
            .filter(|(_, v)| v.capacity() >= len)
            .min_by_key(|(_, v)| v.capacity())
            .map(|(i, _)| i);
        match best {
            Some(i) => {
                let mut v = spare.swap_remove(i);
                v.clear();
                v
            }
            None => Vec::with_capacity(len),
        }
    })
}

/// Gives a large buffer whose work is done (an unfolded input, a convolution's output or its
/// gradient) back to [`SPARE`] (when no other tensor shares it).
fn give(t: FlexTensor) {
    if let Ok(v) = t.into_data().try_into_vec::<f32>() {
        SPARE.with_borrow_mut(|spare| {
            if spare.len() < SPARE_BUFFERS {
                spare.push(v);
            }
        });
    }
}

/// `cols [N·H·W, 9·C]` of `x` (zero outside the image), with `relu` applied to what is read
/// where the convolution reads `relu(x)`. Written row by row into a spare buffer, so that no
/// value is written twice. The torso's channel counts (the paper's 3 → 16, 32, 32 and the
/// V-trace agent's 3 → 8, 16, 16) get a loop with the count known at compile time: each pixel's
/// copies are then a few vector moves, not a call to `memcpy` (8 % of the fused path's time
/// with `memcpy`, perf 2026-12-24).
fn unfold(x: &[f32], d: Nhwc, relu: bool) -> FlexTensor {
    vectorised(Unfold { x, d, relu })
}

/// [`unfold`]'s loops.
struct Unfold<'a> {
    x: &'a [f32],
    d: Nhwc,
    relu: bool,
}

impl Kernel for Unfold<'_> {
    type Output = FlexTensor;

    #[inline(always)]
    fn run(self) -> FlexTensor {
        let Unfold { x, d, relu } = self;
        match (d.c, relu) {
            (3, false) => unfold_with::<3, false>(x, d),
            (8, false) => unfold_with::<8, false>(x, d),
            (8, true) => unfold_with::<8, true>(x, d),
            (16, false) => unfold_with::<16, false>(x, d),
            (16, true) => unfold_with::<16, true>(x, d),
            (32, false) => unfold_with::<32, false>(x, d),
            (32, true) => unfold_with::<32, true>(x, d),
            (_, false) => unfold_with::<0, false>(x, d),
            (_, true) => unfold_with::<0, true>(x, d),
        }
    }
}

/// [`unfold`] for `C` channels (`C = 0`: the count read from `d`).
#[inline(always)]
fn unfold_with<const C: usize, const RELU: bool>(x: &[f32], d: Nhwc) -> FlexTensor {
    let Nhwc { h, w, .. } = d;
    let c = if C == 0 { d.c } else { C };
    let mut cols = take(d.pixels() * 9 * c);
    let zeros = vec![0.0f32; c];
    for p in 0..d.pixels() {
        let (b, y, xx) = (p / (h * w), (p / w) % h, p % w);
        for kh in 0..3 {
            let row = (y + kh).checked_sub(1).filter(|&sy| sy < h).map(|sy| (b * h + sy) * w);
            for kw in 0..3 {
                let sx = (xx + kw).checked_sub(1).filter(|&sx| sx < w);
                match row.zip(sx) {
                    Some((row, sx)) => {
                        let src = &x[(row + sx) * c..][..c];
                        if RELU {
                            // Eight at a time through an array: a vector max and a fixed-size
                            // copy (a per-value `extend` was a scalar loop).
                            let mut chunks = src.chunks_exact(8);
                            for chunk in &mut chunks {
                                if let Ok(v) = <[f32; 8]>::try_from(chunk) {
                                    cols.extend_from_slice(&v.map(|v| v.max(0.0)));
                                }
                            }
                            cols.extend(chunks.remainder().iter().map(|v| v.max(0.0)));
                        } else {
                            cols.extend_from_slice(src);
                        }
                    }
                    None => cols.extend_from_slice(&zeros),
                }
            }
        }
    }
    tensor(cols, &[d.pixels(), 9 * c])
}

/// A convolution's weight `[Cout, Cin, 3, 3]` (its `cout`, `cin`, values) with every value
/// moved to `at(co, ci, k)` of a new `[rows, cols]` matrix (`k = kh·3 + kw`).
fn rearranged(
    w: &FlexTensor,
    rows_cols: impl Fn(usize, usize) -> [usize; 2],
    at: impl Fn(usize, usize, usize, usize, usize) -> usize,
) -> FlexTensor {
    let w = contiguous(w);
    let s = w.layout().shape();
    let (cout, cin) = (s[0], s[1]);
    let wv = values(&w);
    let mut out = vec![0.0f32; 9 * cin * cout];
    for co in 0..cout {
        for ci in 0..cin {
            for k in 0..9 {
                out[at(co, ci, k, cout, cin)] = wv[(co * cin + ci) * 9 + k];
            }
        }
    }
    tensor(out, &rows_cols(cout, cin))
}

/// The forward's `Wm [9·Cin, Cout]`, row `(kh·3 + kw)·Cin + ci`.
fn forward_weights(w: &FlexTensor) -> FlexTensor {
    rearranged(w, |cout, cin| [9 * cin, cout], |co, ci, k, cout, cin| (k * cin + ci) * cout + co)
}

/// The input gradient's weights `Wf [9·Cout, Cin]`: the kernel flipped and its channels
/// swapped, row `(kh·3 + kw)·Cout + co` holding `W[co, :, 2 − kh, 2 − kw]`, so that
/// `dx = unfold(dz) · Wf` (the transposed convolution as a convolution).
fn input_grad_weights(w: &FlexTensor) -> FlexTensor {
    rearranged(w, |cout, cin| [9 * cout, cin], |co, ci, k, cout, cin| ((8 - k) * cout + co) * cin + ci)
}

/// `dWm [9·Cin, Cout]` → the weight's gradient `[Cout, Cin, 3, 3]` (the inverse of
/// [`forward_weights`]).
fn weight_grad(dwm: &[f32], cin: usize, cout: usize) -> FlexTensor {
    let mut dw = vec![0.0f32; 9 * cin * cout];
    for co in 0..cout {
        for ci in 0..cin {
            for k in 0..9 {
                dw[(co * cin + ci) * 9 + k] = dwm[(k * cin + ci) * cout + co];
            }
        }
    }
    tensor(dw, &[cout, cin, 3, 3])
}

/// `cols · Wm + bias`: the convolution's output `[N·H·W, Cout]`, contiguous.
fn conv_forward(cols: &FlexTensor, wm: FlexTensor, bias: &FlexTensor) -> FlexTensor {
    let mut y = contiguous(&Flex::float_matmul(cols.clone(), wm));
    let bias = contiguous(bias);
    let bias = values(&bias);
    for row in y.storage_mut::<f32>().chunks_exact_mut(bias.len().max(1)) {
        for (v, &b) in row.iter_mut().zip(bias) {
            *v += b;
        }
    }
    y
}

/// The weight's and the bias's gradients of one convolution from `dz [N·H·W, Cout]`:
/// `dWm = colsᵀ · dz` and the column sums of `dz`.
fn param_grads(cols: &FlexTensor, dz: &FlexTensor, cin: usize) -> (FlexTensor, FlexTensor) {
    let cout = dz.layout().shape()[1];
    let mut db = vec![0.0f32; cout];
    for row in values(dz).chunks_exact(cout.max(1)) {
        for (acc, &g) in db.iter_mut().zip(row) {
            *acc += g;
        }
    }
    let dwm = contiguous(&Flex::float_matmul(Flex::float_swap_dims(cols.clone(), 0, 1), dz.clone()));
    (weight_grad(values(&dwm), cin, cout), tensor(db, &[cout]))
}

/// The gradient of a convolution's input, `[N·H·W, Cin]`, from `dz [N·H·W, Cout]` of the
/// same image size: `unfold(dz) · Wf` (no col2im pass, and the large operand a spare buffer).
fn input_grad(dz: &FlexTensor, w: &FlexTensor, out: Nhwc) -> FlexTensor {
    let cols = unfold(values(dz), out, false);
    let dx = contiguous(&Flex::float_matmul(cols.clone(), input_grad_weights(w)));
    give(cols);
    dx
}

/// The 3×3 stride-2 SAME max-pool of `z` (−∞ padding, `⌊p/2⌋` before). Only the maxima: the
/// backward finds which input each one took ([`unpool`]), so that the forward-only passes (the
/// learner's targets, acting) never track it. With the position tracked beside the maximum the
/// compiler kept this loop scalar and branchy (13 % of a vision update, perf 2026-12-24); a plain
/// `max` vectorises.
fn max_pool(z: &[f32], d: Nhwc) -> (Vec<f32>, Nhwc) {
    vectorised(MaxPool { z, d })
}

/// [`max_pool`]'s loops.
struct MaxPool<'a> {
    z: &'a [f32],
    d: Nhwc,
}

/// Visits the input pixels of each output pixel's window in window order: `f(output offset,
/// input offset)`, both in values (times the channel count).
#[inline(always)]
fn for_each_window(d: Nhwc, mut f: impl FnMut(usize, usize)) {
    use infoasym_spec::ImageEncoderArch as A;
    let Nhwc { n, h, w, c } = d;
    let (oh, ow) = (A::pooled(h), A::pooled(w));
    let (top, left) = (A::pool_padding(h).0, A::pool_padding(w).0);
    for b in 0..n {
        for i in 0..oh {
            for j in 0..ow {
                let o = ((b * oh + i) * ow + j) * c;
                for di in 0..3 {
                    let Some(ii) = (2 * i + di).checked_sub(top).filter(|&ii| ii < h) else { continue };
                    for dj in 0..3 {
                        let Some(jj) = (2 * j + dj).checked_sub(left).filter(|&jj| jj < w) else { continue };
                        f(o, ((b * h + ii) * w + jj) * c);
                    }
                }
            }
        }
    }
}

impl Kernel for MaxPool<'_> {
    type Output = (Vec<f32>, Nhwc);

    #[inline(always)]
    fn run(self) -> Self::Output {
        use infoasym_spec::ImageEncoderArch as A;
        let MaxPool { z, d } = self;
        let out = Nhwc { h: A::pooled(d.h), w: A::pooled(d.w), ..d };
        let c = d.c;
        let mut p = vec![f32::NEG_INFINITY; out.len()];
        for_each_window(d, |o, at| {
            for (m, &v) in p[o..o + c].iter_mut().zip(&z[at..at + c]) {
                *m = m.max(v);
            }
        });
        (p, out)
    }
}

/// The adjoint of [`max_pool`]: each output's gradient onto the first input in window order
/// that equals its maximum (burn's pool takes the first maximum too), `[N·H·W, C]` of the
/// pool's input `d`.
fn unpool(dp: &[f32], pooled: &[f32], z: &[f32], d: Nhwc) -> Vec<f32> {
    vectorised(Unpool { dp, pooled, z, d })
}

/// [`unpool`]'s loops. Branch-free (a hit is a select, "already taken" an f32 flag beside the
/// values), so that the channel loop vectorises: the branchy search took 15 % of the encoder's
/// forward + backward (perf, 2026-12-24).
struct Unpool<'a> {
    dp: &'a [f32],
    pooled: &'a [f32],
    z: &'a [f32],
    d: Nhwc,
}

impl Kernel for Unpool<'_> {
    type Output = Vec<f32>;

    #[inline(always)]
    fn run(self) -> Vec<f32> {
        let Unpool { dp, pooled, z, d } = self;
        let c = d.c;
        // A spare buffer (the convolution's whole output): a fresh one faulted its pages in on
        // every backward.
        let mut dz = take(d.len());
        dz.resize(d.len(), 0.0);
        let mut taken = vec![0.0f32; c];
        let mut last = usize::MAX;
        for_each_window(d, |o, at| {
            if o != last {
                taken.fill(0.0);
                last = o;
            }
            let (zv, pv, gv) = (&z[at..at + c], &pooled[o..o + c], &dp[o..o + c]);
            for ((((dzv, t), &zv), &pv), &g) in dz[at..at + c].iter_mut().zip(taken.iter_mut()).zip(zv).zip(pv).zip(gv)
            {
                let hit = zv == pv && *t == 0.0;
                *dzv += if hit { g } else { 0.0 };
                *t = if hit { 1.0 } else { *t };
            }
        });
        dz
    }
}

/// The stage entry's node: parents x, W, b.
#[derive(Debug)]
struct EntryBackward;

/// What the entry's backward needs.
#[derive(Debug, Clone)]
struct EntryState {
    cols: FlexTensor,
    /// The convolution's output (`[N·H·W, C]`) and the pooled output: where each maximum came
    /// from is found from them.
    z: FlexTensor,
    pooled: FlexTensor,
    conv_out: Nhwc,
    w: FlexTensor,
}

impl Backward<Flex, 3> for EntryBackward {
    type State = EntryState;

    fn backward(self, ops: Ops<Self::State, 3>, grads: &mut Gradients, _: &mut Checkpointer) {
        let EntryState { cols, z, pooled, conv_out, w } = ops.state;
        let dp = contiguous(&grads.consume::<Flex>(&ops.node));
        let dz = unpool(values(&dp), values(&pooled), values(&z), conv_out);
        drop((pooled, dp));
        give(z);
        let dz = tensor(dz, &[conv_out.pixels(), conv_out.c]);
        let [x_parent, w_parent, b_parent] = ops.parents;
        let cin = w.layout().shape()[1];
        let (dw, db) = param_grads(&cols, &dz, cin);
        give(cols);
        if let Some(node) = x_parent {
            let input = Nhwc { c: cin, ..conv_out };
            let dx = input_grad(&dz, &w, conv_out);
            grads.register::<Flex>(node.id, Flex::float_reshape(dx, Shape::new(input.shape())));
        }
        give(dz);
        if let Some(node) = w_parent {
            grads.register::<Flex>(node.id, dw);
        }
        if let Some(node) = b_parent {
            grads.register::<Flex>(node.id, db);
        }
    }
}

/// The entry's forward: the unfolded input, the convolution's output, the pooled output.
fn entry_forward(x: &FlexTensor, w: &FlexTensor, b: &FlexTensor) -> (FlexTensor, FlexTensor, Nhwc, FlexTensor) {
    let d = Nhwc::of(x);
    let x = contiguous(x);
    let cols = unfold(values(&x), d, false);
    let z = conv_forward(&cols, forward_weights(w), b);
    let conv_out = Nhwc { c: z.layout().shape()[1], ..d };
    let (p, out) = max_pool(values(&z), conv_out);
    (cols, z, conv_out, tensor(p, &out.shape()))
}

fn entry_autodiff(x: Primitive, w: Primitive, b: Primitive) -> Primitive {
    let prep = EntryBackward.prepare::<NoCheckpointing>([x.node(), w.node(), b.node()]);
    match prep.compute_bound().stateful() {
        OpsKind::Tracked(prep) => {
            let wp = w.primitive().clone();
            let (cols, z, conv_out, y) = entry_forward(x.primitive(), &wp, b.primitive());
            prep.finish(EntryState { cols, z, pooled: y.clone(), conv_out, w: wp }, y)
        }
        OpsKind::UnTracked(prep) => {
            let (cols, z, _, y) = entry_forward(x.primitive(), w.primitive(), b.primitive());
            give(cols);
            give(z);
            prep.finish(y)
        }
    }
}

/// The residual block's node: parents x, W0, b0, W1, b1.
#[derive(Debug)]
struct BlockBackward;

/// What the block's backward needs: the input (its ReLU's mask), both unfolded inputs, the first
/// convolution's output (the second ReLU's mask), both weights.
#[derive(Debug, Clone)]
struct BlockState {
    x: FlexTensor,
    cols0: FlexTensor,
    h: FlexTensor,
    cols1: FlexTensor,
    w0: FlexTensor,
    w1: FlexTensor,
}

/// `g ⊙ [v > 0]` in place: the gradient through a ReLU of `v`.
fn relu_mask(g: &mut [f32], v: &[f32]) {
    for (g, &v) in g.iter_mut().zip(v) {
        *g = if v > 0.0 { *g } else { 0.0 };
    }
}

impl Backward<Flex, 5> for BlockBackward {
    type State = BlockState;

    fn backward(self, ops: Ops<Self::State, 5>, grads: &mut Gradients, _: &mut Checkpointer) {
        let BlockState { x, cols0, h, cols1, w0, w1 } = ops.state;
        let d = Nhwc::of(&x);
        let dy = contiguous(&grads.consume::<Flex>(&ops.node));
        let dr = Flex::float_reshape(dy.clone(), Shape::new([d.pixels(), d.c]));
        let [x_parent, w0_parent, b0_parent, w1_parent, b1_parent] = ops.parents;
        let (dw1, db1) = param_grads(&cols1, &dr, d.c);
        give(cols1);
        let mut dh = input_grad(&dr, &w1, d);
        relu_mask(dh.storage_mut::<f32>(), values(&h));
        drop(h);
        let (dw0, db0) = param_grads(&cols0, &dh, d.c);
        give(cols0);
        if let Some(node) = x_parent {
            let mut dx = input_grad(&dh, &w0, d);
            let x = contiguous(&x);
            for ((o, &v), &g) in dx.storage_mut::<f32>().iter_mut().zip(values(&x)).zip(values(&dy)) {
                *o = if v > 0.0 { *o + g } else { g };
            }
            grads.register::<Flex>(node.id, Flex::float_reshape(dx, Shape::new(d.shape())));
        }
        for (parent, grad) in [(w0_parent, dw0), (b0_parent, db0), (w1_parent, dw1), (b1_parent, db1)] {
            if let Some(node) = parent {
                grads.register::<Flex>(node.id, grad);
            }
        }
    }
}

/// The block's forward: `(cols0, h, cols1, y)`.
fn block_forward(
    x: &FlexTensor,
    [w0, b0, w1, b1]: [&FlexTensor; 4],
) -> (FlexTensor, FlexTensor, FlexTensor, FlexTensor) {
    let d = Nhwc::of(x);
    let x = contiguous(x);
    let cols0 = unfold(values(&x), d, true);
    let h = conv_forward(&cols0, forward_weights(w0), b0);
    let cols1 = unfold(values(&h), d, true);
    let mut y = conv_forward(&cols1, forward_weights(w1), b1);
    for (o, &v) in y.storage_mut::<f32>().iter_mut().zip(values(&x)) {
        *o += v;
    }
    (cols0, h, cols1, Flex::float_reshape(y, Shape::new(d.shape())))
}

fn block_autodiff(x: Primitive, [w0, b0, w1, b1]: [Primitive; 4]) -> Primitive {
    let prep = BlockBackward.prepare::<NoCheckpointing>([x.node(), w0.node(), b0.node(), w1.node(), b1.node()]);
    match prep.compute_bound().stateful() {
        OpsKind::Tracked(prep) => {
            let (xp, w0p, w1p) = (x.primitive().clone(), w0.primitive().clone(), w1.primitive().clone());
            let (cols0, h, cols1, y) = block_forward(&xp, [&w0p, b0.primitive(), &w1p, b1.primitive()]);
            prep.finish(BlockState { x: xp, cols0, h, cols1, w0: w0p, w1: w1p }, y)
        }
        OpsKind::UnTracked(prep) => {
            let params = [w0.primitive(), b0.primitive(), w1.primitive(), b1.primitive()];
            let (cols0, _, cols1, y) = block_forward(x.primitive(), params);
            give(cols0);
            give(cols1);
            prep.finish(y)
        }
    }
}

/// A tensor's autodiff primitive on Flex, where it is one.
fn primitive<const D: usize>(t: Tensor<D>) -> Option<Primitive> {
    t.try_into_primitive::<Autodiff<Flex>>().ok()
}

/// Whether a convolution has the shape these nodes compute: 3×3, stride 1, dilation 1, one
/// group, padding 1, a bias.
pub fn fusable_conv(conv: &Conv2d) -> bool {
    conv.bias.is_some()
        && conv.kernel_size == [3, 3]
        && conv.stride == [1, 1]
        && conv.dilation == [1, 1]
        && conv.groups == 1
        && conv.padding == burn::nn::PaddingConfig2d::Explicit(1, 1, 1, 1)
}

/// `(W, b)` of a fusable convolution as autodiff primitives.
fn conv_params(conv: &Conv2d) -> Option<(Primitive, Primitive)> {
    Some((primitive(conv.weight.val())?, primitive(conv.bias.as_ref()?.val())?))
}

/// A tensor on the plain Flex device (no autodiff) as its primitive.
fn plain<const D: usize>(t: Tensor<D>) -> Option<FlexTensor> {
    t.try_into_primitive::<Flex>().ok()
}

/// `(W, b)` of a fusable convolution on the plain device.
fn plain_params(conv: &Conv2d) -> Option<(FlexTensor, FlexTensor)> {
    Some((plain(conv.weight.val())?, plain(conv.bias.as_ref()?.val())?))
}

/// The stage entry, `max_pool(conv(x) + b)`, on NHWC `x`: a graph node on the autodiff device,
/// the forward alone on the plain device (the learner's target passes, acting), `None` where
/// `x` or the parameters are on neither.
pub fn stage_entry(x: Tensor<4>, conv: &Conv2d) -> Option<Tensor<4>> {
    if x.is_autodiff() {
        let (w, b) = conv_params(conv)?;
        return Some(Tensor::from_primitive::<Autodiff<Flex>>(entry_autodiff(primitive(x)?, w, b)));
    }
    let (w, b) = plain_params(conv)?;
    let (cols, z, _, y) = entry_forward(&plain(x)?, &w, &b);
    give(cols);
    give(z);
    Some(Tensor::from_primitive::<Flex>(y))
}

/// The residual block `x + conv1(relu(conv0(relu(x))))` on NHWC `x` (devices as
/// [`stage_entry`]).
pub fn residual_block(x: Tensor<4>, conv0: &Conv2d, conv1: &Conv2d) -> Option<Tensor<4>> {
    if x.is_autodiff() {
        let (w0, b0) = conv_params(conv0)?;
        let (w1, b1) = conv_params(conv1)?;
        return Some(Tensor::from_primitive::<Autodiff<Flex>>(block_autodiff(primitive(x)?, [w0, b0, w1, b1])));
    }
    let ((w0, b0), (w1, b1)) = (plain_params(conv0)?, plain_params(conv1)?);
    let (cols0, _, cols1, y) = block_forward(&plain(x)?, [&w0, &b0, &w1, &b1]);
    give(cols0);
    give(cols1);
    Some(Tensor::from_primitive::<Flex>(y))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The input gradient as a convolution with the flipped kernel is the adjoint of the
    /// forward convolution: `<conv(x), g> = <x, input_grad(g)>` for random `x`, `g`, `W`.
    #[test]
    fn the_input_gradient_is_the_adjoint_of_the_convolution() {
        for (d, cout) in [
            (Nhwc { n: 2, h: 3, w: 5, c: 2 }, 3),
            (Nhwc { n: 1, h: 1, w: 1, c: 3 }, 1),
            (Nhwc { n: 1, h: 4, w: 2, c: 1 }, 2),
        ] {
            let wave = |len: usize, f: f32| (0..len).map(|i| ((i as f32) * f).sin()).collect::<Vec<f32>>();
            let x = wave(d.len(), 0.37);
            let g = wave(d.pixels() * cout, 0.11);
            let w = tensor(wave(cout * d.c * 9, 0.53), &[cout, d.c, 3, 3]);
            let zero = tensor(vec![0.0; cout], &[cout]);
            let y = conv_forward(&unfold(&x, d, false), forward_weights(&w), &zero);
            let dx = input_grad(&tensor(g.clone(), &[d.pixels(), cout]), &w, Nhwc { c: cout, ..d });
            let lhs: f64 = values(&y).iter().zip(&g).map(|(a, b)| f64::from(a * b)).sum();
            let rhs: f64 = x.iter().zip(values(&dx)).map(|(a, b)| f64::from(a * b)).sum();
            assert!((lhs - rhs).abs() < 1e-4 * (1.0 + lhs.abs()), "{d:?}: {lhs} vs {rhs}");
        }
    }

    /// The loops specialised to the torso's channel counts unfold as the general one does.
    #[test]
    fn the_specialised_unfolds_are_the_general_one() {
        for c in [3, 8, 16, 32] {
            let d = Nhwc { n: 2, h: 3, w: 4, c };
            let x: Vec<f32> = (0..d.len()).map(|i| ((i as f32) * 0.29).sin()).collect();
            for relu in [false, true] {
                let general = if relu { unfold_with::<0, true>(&x, d) } else { unfold_with::<0, false>(&x, d) };
                let picked = unfold(&x, d, relu);
                assert_eq!(values(&picked), values(&general), "c {c} relu {relu}");
                if relu {
                    assert!(values(&picked).iter().all(|&v| v >= 0.0));
                }
            }
        }
    }
}
