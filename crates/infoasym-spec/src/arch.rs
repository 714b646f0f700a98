//! The Gaussian policy architecture, as plain data, with a dependency-free reference forward
//! pass. A default policy saved to the zoo is this description plus named f32 tensors: anyone can
//! rebuild the forward pass from a manifest and a safetensors file, in any language.
//!
//! Forward pass (x is the selected observation of `layout`, or the constant `[1.0]` when the
//! information set is empty):
//! 1. if `task_encoder > 0` and the layout has a `task` group: replace the task slice of x by
//!    `elu(task · encoder.task.weight + encoder.task.bias)` (in place of the slice, same position);
//!    if the layout has an image group: replace its slice by the image encoder's features
//!    ([`ImageEncoderArch`], IMPALA's ResNet), also in place;
//! 2. for each hidden layer i: `h = elu(h · mlp.layers.i.weight + mlp.layers.i.bias)`;
//! 3. `o = h · head.weight + head.bias` (width 2A);
//!    `mean = tanh(o[..A])`, `std = σ_min + (σ_max − σ_min) · sigmoid(o[A..])`.
//!
//! Every weight is stored `[in, out]` (y = x·W + b); ELU uses α = 1.

use crate::{ImageShape, InfoLayout, ObsGroup};
use serde::{Deserialize, Serialize};

/// A Gaussian policy network description.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolicyArchitecture {
    /// The input layout (information set with offsets, dims and field names).
    pub layout: InfoLayout,
    /// Action dimension A.
    pub action_dim: usize,
    /// Hidden layer widths.
    pub hidden: Vec<usize>,
    /// Width of the task encoder (0: none).
    pub task_encoder: usize,
    /// σ_min of the head.
    pub sigma_min: f32,
    /// σ_max of the head.
    pub sigma_max: f32,
    /// The encoder of the layout's image group; required when the layout has one, absent (and
    /// not written) otherwise, so manifests of vector-only networks are unchanged.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image_encoder: Option<ImageEncoderArch>,
}

/// IMPALA's image encoder ("a 3-layer ResNet with filters (16, 32, 32)": the paper's appendix,
/// scalable_agent's `_torso`, acme's `ResNetTorso`), on an image group of `H × W × C` bytes:
///
/// 1. `x = pixels / 255`, laid out `[C, H, W]` (channel-major: the HWC observation transposed);
/// 2. for each stage s with `channels[s]` = C': a 3×3 convolution (stride 1, zero padding 1,
///    `encoder.image.stages.s.conv`); a 3×3 max-pool with stride 2 and TensorFlow's `SAME`
///    padding (output `⌈H/2⌉`; the padding, −∞, goes `⌊p/2⌋` before and the rest after); then
///    `blocks` residual blocks, each `x = x + conv1(relu(conv0(relu(x))))` with 3×3 convolutions of
///    C' filters (`encoder.image.stages.s.blocks.b.conv0` / `conv1`);
/// 3. `relu`, flatten in `[C', H', W']` order, `relu(x · encoder.image.linear.weight + bias)`
///    (`features` wide).
///
/// Convolution weights are stored `[out, in, 3, 3]` (cross-correlation, as every framework
/// computes it); the linear layer `[in, out]` as elsewhere.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImageEncoderArch {
    /// Filters per stage (the paper: 16, 32, 32).
    pub channels: Vec<usize>,
    /// Residual blocks per stage (IMPALA: 2).
    pub blocks: usize,
    /// Width of the final linear layer (IMPALA: 256).
    pub features: usize,
}

impl Default for ImageEncoderArch {
    fn default() -> Self {
        ImageEncoderArch { channels: vec![16, 32, 32], blocks: 2, features: 256 }
    }
}

impl ImageEncoderArch {
    /// Side after one SAME max-pool with stride 2.
    pub fn pooled(side: usize) -> usize {
        side.div_ceil(2)
    }

    /// `(before, after)` padding of the SAME 3×3, stride-2 pool on a side of `side`.
    pub fn pool_padding(side: usize) -> (usize, usize) {
        let total = ((Self::pooled(side) - 1) * 2 + 3).saturating_sub(side);
        (total / 2, total - total / 2)
    }

    /// Values after the last stage, flattened (the final linear layer's input).
    pub fn flat_dim(&self, image: ImageShape) -> usize {
        let (mut h, mut w) = (image.height, image.width);
        for _ in &self.channels {
            (h, w) = (Self::pooled(h), Self::pooled(w));
        }
        self.channels.last().copied().unwrap_or(image.channels) * h * w
    }

    /// Every tensor name with its shape, in a fixed order.
    pub fn tensor_shapes(&self, image: ImageShape) -> Vec<(String, Vec<usize>)> {
        let mut out = Vec::new();
        let mut input = image.channels;
        for (s, &c) in self.channels.iter().enumerate() {
            let mut conv = |name: String, cin: usize| {
                out.push((format!("{name}.weight"), vec![c, cin, 3, 3]));
                out.push((format!("{name}.bias"), vec![c]));
            };
            conv(format!("encoder.image.stages.{s}.conv"), input);
            for b in 0..self.blocks {
                conv(format!("encoder.image.stages.{s}.blocks.{b}.conv0"), c);
                conv(format!("encoder.image.stages.{s}.blocks.{b}.conv1"), c);
            }
            input = c;
        }
        out.push(("encoder.image.linear.weight".into(), vec![self.flat_dim(image), self.features]));
        out.push(("encoder.image.linear.bias".into(), vec![self.features]));
        out
    }

    pub(crate) fn validate(&self) -> Result<(), String> {
        if self.channels.is_empty() {
            return Err("image_encoder.channels: at least one stage".into());
        }
        if let Some(i) = self.channels.iter().position(|&c| c == 0) {
            return Err(format!("image_encoder.channels[{i}]: at least 1 filter"));
        }
        if self.features == 0 {
            return Err("image_encoder.features: at least 1".into());
        }
        Ok(())
    }

    /// Reference forward pass of one image (`pixels`: HWC values 0–255) to `features` values.
    pub fn forward<'a>(&self, tensor: &dyn Fn(&str) -> &'a [f32], image: ImageShape, pixels: &[f32]) -> Vec<f32> {
        let (mut h, mut w, mut c) = (image.height, image.width, image.channels);
        // HWC bytes → CHW in [0, 1].
        let mut x = vec![0.0f32; c * h * w];
        for (i, p) in pixels.iter().enumerate().take(c * h * w) {
            let (pix, ch) = (i / c, i % c);
            x[ch * h * w + pix] = p / 255.0;
        }
        for (s, &cs) in self.channels.iter().enumerate() {
            let name = format!("encoder.image.stages.{s}");
            x = conv3x3(&x, c, h, w, tensor(&format!("{name}.conv.weight")), tensor(&format!("{name}.conv.bias")));
            c = cs;
            (x, h, w) = max_pool_same(&x, c, h, w);
            for b in 0..self.blocks {
                let block = format!("{name}.blocks.{b}");
                let r: Vec<f32> = x.iter().map(|v| v.max(0.0)).collect();
                let r = conv3x3(
                    &r,
                    c,
                    h,
                    w,
                    tensor(&format!("{block}.conv0.weight")),
                    tensor(&format!("{block}.conv0.bias")),
                );
                let r: Vec<f32> = r.iter().map(|v| v.max(0.0)).collect();
                let r = conv3x3(
                    &r,
                    c,
                    h,
                    w,
                    tensor(&format!("{block}.conv1.weight")),
                    tensor(&format!("{block}.conv1.bias")),
                );
                for (xi, ri) in x.iter_mut().zip(r) {
                    *xi += ri;
                }
            }
        }
        let flat: Vec<f32> = x.iter().map(|v| v.max(0.0)).collect();
        let mut y = dense(&flat, tensor("encoder.image.linear.weight"), tensor("encoder.image.linear.bias"), false);
        for v in &mut y {
            *v = v.max(0.0);
        }
        y
    }
}

/// A 3×3 convolution, stride 1, zero padding 1, on a `[cin, h, w]` input with weights
/// `[cout, cin, 3, 3]`.
fn conv3x3(x: &[f32], cin: usize, h: usize, w: usize, weight: &[f32], bias: &[f32]) -> Vec<f32> {
    let cout = bias.len();
    let mut y = vec![0.0f32; cout * h * w];
    for o in 0..cout {
        for i in 0..h {
            for j in 0..w {
                let mut acc = bias[o];
                for ci in 0..cin {
                    for di in 0..3 {
                        for dj in 0..3 {
                            let (ii, jj) = ((i + di) as isize - 1, (j + dj) as isize - 1);
                            if ii < 0 || jj < 0 || ii >= h as isize || jj >= w as isize {
                                continue;
                            }
                            acc += weight[((o * cin + ci) * 3 + di) * 3 + dj]
                                * x[(ci * h + ii as usize) * w + jj as usize];
                        }
                    }
                }
                y[(o * h + i) * w + j] = acc;
            }
        }
    }
    y
}

/// The 3×3, stride-2 max-pool with SAME padding ([`ImageEncoderArch::pool_padding`]).
fn max_pool_same(x: &[f32], c: usize, h: usize, w: usize) -> (Vec<f32>, usize, usize) {
    let (oh, ow) = (ImageEncoderArch::pooled(h), ImageEncoderArch::pooled(w));
    let (top, left) = (ImageEncoderArch::pool_padding(h).0, ImageEncoderArch::pool_padding(w).0);
    let mut y = vec![f32::NEG_INFINITY; c * oh * ow];
    for ch in 0..c {
        for i in 0..oh {
            for j in 0..ow {
                let mut m = f32::NEG_INFINITY;
                for di in 0..3 {
                    for dj in 0..3 {
                        let (ii, jj) = ((2 * i + di) as isize - top as isize, (2 * j + dj) as isize - left as isize);
                        if ii >= 0 && jj >= 0 && ii < h as isize && jj < w as isize {
                            m = m.max(x[(ch * h + ii as usize) * w + jj as usize]);
                        }
                    }
                }
                y[(ch * oh + i) * ow + j] = m;
            }
        }
    }
    (y, oh, ow)
}

impl PolicyArchitecture {
    /// Checks every size, bound and offset that must hold for the network to exist and the
    /// layout to be readable; the error names the field (`sigma_min`, `hidden[1]`,
    /// `layout.groups[0].offset`, ...).
    pub fn validate(&self) -> Result<(), String> {
        if self.action_dim == 0 {
            return Err("action_dim: must be at least 1".into());
        }
        if let Some(i) = self.hidden.iter().position(|&h| h == 0) {
            return Err(format!("hidden[{i}]: a layer width must be at least 1"));
        }
        if !(self.sigma_min.is_finite() && self.sigma_min > 0.0) {
            return Err(format!("sigma_min: {} must be a positive number", self.sigma_min));
        }
        if !(self.sigma_max.is_finite() && self.sigma_max > self.sigma_min) {
            return Err(format!("sigma_max: {} must be finite and above sigma_min {}", self.sigma_max, self.sigma_min));
        }
        self.layout.validate().map_err(|e| format!("layout.{e}"))?;
        match (self.image(), &self.image_encoder) {
            (Some(_), None) => Err("image_encoder: the layout has an image group, so the network needs one".into()),
            (None, Some(_)) => Err("image_encoder: the layout has no image group to encode".into()),
            (Some(_), Some(enc)) => enc.validate(),
            (None, None) => Ok(()),
        }
    }

    /// `(offset, shape)` of the layout's image group, if it has one (at most one is supported:
    /// the egocentric camera).
    pub fn image(&self) -> Option<(usize, ImageShape)> {
        self.layout.images().first().copied()
    }

    /// `(offset, input width, encoded width)` of the image slice, when there is an encoder.
    fn image_slice(&self) -> Option<(usize, usize, usize)> {
        let (off, shape) = self.image()?;
        self.image_encoder.as_ref().map(|e| (off, shape.len(), e.features))
    }

    /// Width of the raw network input (1 for the empty information set: a constant).
    pub fn input_dim(&self) -> usize {
        self.layout.dim().max(1)
    }

    /// `(offset, dim)` of the task slice that the encoder reads, if any.
    pub fn task_slice(&self) -> Option<(usize, usize)> {
        if self.task_encoder == 0 {
            return None;
        }
        self.layout.groups.iter().find(|g| g.group == ObsGroup::Task).map(|g| (g.offset, g.dim))
    }

    /// Width after the encoders.
    pub fn encoded_dim(&self) -> usize {
        let mut dim = self.input_dim();
        if let Some((_, d)) = self.task_slice() {
            dim = dim - d + self.task_encoder;
        }
        if let Some((_, d, f)) = self.image_slice() {
            dim = dim - d + f;
        }
        dim
    }

    /// Every tensor name with its shape, in a fixed order.
    pub fn tensor_shapes(&self) -> Vec<(String, Vec<usize>)> {
        let mut out = Vec::new();
        if let Some((_, d)) = self.task_slice() {
            out.push(("encoder.task.weight".to_string(), vec![d, self.task_encoder]));
            out.push(("encoder.task.bias".to_string(), vec![self.task_encoder]));
        }
        if let (Some((_, shape)), Some(enc)) = (self.image(), &self.image_encoder) {
            out.extend(enc.tensor_shapes(shape));
        }
        let mut width = self.encoded_dim();
        for (i, &h) in self.hidden.iter().enumerate() {
            out.push((format!("mlp.layers.{i}.weight"), vec![width, h]));
            out.push((format!("mlp.layers.{i}.bias"), vec![h]));
            width = h;
        }
        out.push(("head.weight".to_string(), vec![width, 2 * self.action_dim]));
        out.push(("head.bias".to_string(), vec![2 * self.action_dim]));
        out
    }

    /// Reference forward pass; `tensor(name)` returns the row-major values of a tensor.
    /// `obs` is the *selected* observation (empty for the empty information set).
    pub fn forward<'a>(&self, tensor: &dyn Fn(&str) -> &'a [f32], obs: &[f32]) -> (Vec<f32>, Vec<f32>) {
        let x: Vec<f32> = if self.layout.dim() == 0 { vec![1.0] } else { obs.to_vec() };
        // Each encoded slice replaces its input slice in place; slices are disjoint groups.
        let mut h = Vec::with_capacity(self.encoded_dim());
        let mut at = 0;
        let mut slices: Vec<(usize, usize, Vec<f32>)> = Vec::new();
        if let Some((off, d)) = self.task_slice() {
            let enc = dense(&x[off..off + d], tensor("encoder.task.weight"), tensor("encoder.task.bias"), true);
            slices.push((off, d, enc));
        }
        if let (Some((off, shape)), Some(enc)) = (self.image(), &self.image_encoder) {
            slices.push((off, shape.len(), enc.forward(tensor, shape, &x[off..off + shape.len()])));
        }
        slices.sort_by_key(|s| s.0);
        for (off, d, enc) in slices {
            h.extend_from_slice(&x[at..off]);
            h.extend(enc);
            at = off + d;
        }
        h.extend_from_slice(&x[at..]);
        for i in 0..self.hidden.len() {
            h = dense(&h, tensor(&format!("mlp.layers.{i}.weight")), tensor(&format!("mlp.layers.{i}.bias")), true);
        }
        let o = dense(&h, tensor("head.weight"), tensor("head.bias"), false);
        let a = self.action_dim;
        let mean = o[..a].iter().map(|v| v.tanh()).collect();
        let std =
            o[a..].iter().map(|v| self.sigma_min + (self.sigma_max - self.sigma_min) / (1.0 + (-v).exp())).collect();
        (mean, std)
    }
}

/// y = x·W + b with W `[in, out]`, then ELU if `activate`.
pub(crate) fn dense(x: &[f32], w: &[f32], b: &[f32], activate: bool) -> Vec<f32> {
    let out = b.len();
    let mut y = b.to_vec();
    for (i, xi) in x.iter().enumerate() {
        let row = &w[i * out..(i + 1) * out];
        for (yj, wij) in y.iter_mut().zip(row) {
            *yj += xi * wij;
        }
    }
    if activate {
        for v in &mut y {
            if *v < 0.0 {
                *v = v.exp() - 1.0;
            }
        }
    }
    y
}
