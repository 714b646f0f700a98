//! The Gaussian policy architecture, as plain data, with a dependency-free reference forward
//! pass. A default policy saved to the zoo is this description plus named f32 tensors: anyone can
//! rebuild the forward pass from a manifest and a safetensors file, in any language.
//!
//! Forward pass (x is the selected observation of `layout`, or the constant `[1.0]` when the
//! information set is empty):
//! 1. if `task_encoder > 0` and the layout has a `task` group: replace the task slice of x by
//!    `elu(task · encoder.task.weight + encoder.task.bias)` (in place of the slice, same position);
//! 2. for each hidden layer i: `h = elu(h · mlp.layers.i.weight + mlp.layers.i.bias)`;
//! 3. `o = h · head.weight + head.bias` (width 2A);
//!    `mean = tanh(o[..A])`, `std = σ_min + (σ_max − σ_min) · sigmoid(o[A..])`.
//!
//! Every weight is stored `[in, out]` (y = x·W + b); ELU uses α = 1.

use crate::{InfoLayout, ObsGroup};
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
        self.layout.validate().map_err(|e| format!("layout.{e}"))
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

    /// Width after the encoder.
    pub fn encoded_dim(&self) -> usize {
        match self.task_slice() {
            Some((_, d)) => self.input_dim() - d + self.task_encoder,
            None => self.input_dim(),
        }
    }

    /// Every tensor name with its shape, in a fixed order.
    pub fn tensor_shapes(&self) -> Vec<(String, Vec<usize>)> {
        let mut out = Vec::new();
        if let Some((_, d)) = self.task_slice() {
            out.push(("encoder.task.weight".to_string(), vec![d, self.task_encoder]));
            out.push(("encoder.task.bias".to_string(), vec![self.task_encoder]));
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
        let mut h = match self.task_slice() {
            Some((off, d)) => {
                let enc = dense(&x[off..off + d], tensor("encoder.task.weight"), tensor("encoder.task.bias"), true);
                let mut v = x[..off].to_vec();
                v.extend(enc);
                v.extend_from_slice(&x[off + d..]);
                v
            }
            None => x,
        };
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
fn dense(x: &[f32], w: &[f32], b: &[f32], activate: bool) -> Vec<f32> {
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
