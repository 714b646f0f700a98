//! Categorical default policies (the V-trace learner's π0 over a discrete action set), as plain
//! data with a dependency-free reference forward pass — what a third party re-implements from a
//! description and the named f32 tensors, as [`crate::PolicyArchitecture`] is for Gaussian ones.
//!
//! Three kinds (the paper's DMLab defaults), tensors named `<Kind>.<path>`:
//! - `vector`: logits = `Vector.logits` (`[1, A]`); the input is ignored;
//! - `feed_forward`: x = the selected observation (an image group replaced by its ResNet
//!   features, [`ImageEncoderArch`], tensors `FeedForward.torso.image.*`);
//!   h = relu(x · `FeedForward.hidden.weight` + bias); logits = h · `FeedForward.head.weight` + bias;
//! - `lstm`: x as above (`Lstm.torso.image.*`), then per step, from a zero state: for each gate
//!   g ∈ {input, forget, output, cell}, z_g = x · `Lstm.core.<g>_gate.input_transform.weight` +
//!   its bias + h · `Lstm.core.<g>_gate.hidden_transform.weight` + its bias; then i, f, o =
//!   sigmoid of z_input, z_forget, z_output, u = tanh(z_cell), c = f·c + i·u, h = o·tanh(c);
//!   logits = h · `Lstm.head.weight` + bias.
//!
//! π0 = softmax(logits). Weights are stored `[in, out]` (y = x·W + b). A recurrent default's
//! logits at step t depend on the inputs of steps 0..=t of the episode (its state starts at zero
//! at the episode's first step).

use crate::arch::dense;
use crate::{ImageEncoderArch, InfoLayout};
use serde::{Deserialize, Serialize};

/// Which categorical default.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CategoricalKind {
    /// Logits that depend on nothing.
    Vector,
    /// A one-hidden-layer network on the layout.
    FeedForward,
    /// An LSTM on the layout.
    Lstm,
}

impl CategoricalKind {
    /// The tensor-name prefix.
    pub fn prefix(self) -> &'static str {
        match self {
            CategoricalKind::Vector => "Vector",
            CategoricalKind::FeedForward => "FeedForward",
            CategoricalKind::Lstm => "Lstm",
        }
    }
}

/// A categorical default-policy network description.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CategoricalArchitecture {
    /// Which network.
    pub kind: CategoricalKind,
    /// The input layout (empty for `vector`).
    pub layout: InfoLayout,
    /// Number of actions A.
    pub actions: usize,
    /// Hidden width (feed-forward layer or LSTM state; 0 for `vector`).
    pub hidden: usize,
    /// The image group's encoder, when the layout has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image_encoder: Option<ImageEncoderArch>,
}

const GATES: [&str; 4] = ["input", "forget", "output", "cell"];

impl CategoricalArchitecture {
    /// Width of the torso's output (the image slice replaced by its features).
    pub fn features(&self) -> usize {
        let images = self.layout.images();
        match (images.first(), &self.image_encoder) {
            (Some((_, shape)), Some(enc)) => self.layout.dim() - shape.len() + enc.features,
            _ => self.layout.dim(),
        }
    }

    /// Every tensor name with its shape.
    pub fn tensor_shapes(&self) -> Vec<(String, Vec<usize>)> {
        let p = self.kind.prefix();
        let mut out = Vec::new();
        if self.kind == CategoricalKind::Vector {
            out.push((format!("{p}.logits"), vec![1, self.actions]));
            return out;
        }
        if let (Some((_, shape)), Some(enc)) = (self.layout.images().first(), &self.image_encoder) {
            for (name, s) in enc.tensor_shapes(*shape) {
                out.push((name.replacen("encoder.image", &format!("{p}.torso.image"), 1), s));
            }
        }
        let (f, h, a) = (self.features(), self.hidden, self.actions);
        match self.kind {
            CategoricalKind::FeedForward => {
                out.push((format!("{p}.hidden.weight"), vec![f, h]));
                out.push((format!("{p}.hidden.bias"), vec![h]));
            }
            CategoricalKind::Lstm => {
                for g in GATES {
                    out.push((format!("{p}.core.{g}_gate.input_transform.weight"), vec![f, h]));
                    out.push((format!("{p}.core.{g}_gate.input_transform.bias"), vec![h]));
                    out.push((format!("{p}.core.{g}_gate.hidden_transform.weight"), vec![h, h]));
                    out.push((format!("{p}.core.{g}_gate.hidden_transform.bias"), vec![h]));
                }
            }
            CategoricalKind::Vector => {}
        }
        out.push((format!("{p}.head.weight"), vec![h, a]));
        out.push((format!("{p}.head.bias"), vec![a]));
        out
    }

    /// Checks sizes and the layout; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        if self.actions < 2 {
            return Err(format!("actions: at least 2, got {}", self.actions));
        }
        self.layout.validate().map_err(|e| format!("layout.{e}"))?;
        match self.kind {
            CategoricalKind::Vector if self.layout.dim() > 0 || self.hidden != 0 => {
                Err("a vector default reads nothing: layout must be empty and hidden 0".into())
            }
            CategoricalKind::FeedForward | CategoricalKind::Lstm if self.hidden == 0 => {
                Err("hidden: at least 1".into())
            }
            CategoricalKind::FeedForward | CategoricalKind::Lstm if self.layout.dim() == 0 => {
                Err("layout: a feed_forward or lstm default needs at least one group".into())
            }
            _ => match (self.layout.images().is_empty(), &self.image_encoder) {
                (false, None) => Err("image_encoder: the layout has an image group".into()),
                (true, Some(_)) => Err("image_encoder: the layout has no image group".into()),
                (_, Some(e)) => e.validate(),
                _ => Ok(()),
            },
        }
    }

    fn torso<'a>(&self, tensor: &dyn Fn(&str) -> &'a [f32], x: &[f32]) -> Vec<f32> {
        let (Some(&(off, shape)), Some(enc)) = (self.layout.images().first(), &self.image_encoder) else {
            return x.to_vec();
        };
        let p = self.kind.prefix();
        let renamed = |name: &str| tensor(&name.replacen("encoder.image", &format!("{p}.torso.image"), 1));
        let mut out = x[..off].to_vec();
        out.extend(enc.forward(&renamed, shape, &x[off..off + shape.len()]));
        out.extend_from_slice(&x[off + shape.len()..]);
        out
    }

    /// The state a recurrent default starts an episode from (`(c, h)`, zeros; empty for the
    /// others).
    pub fn initial_state(&self) -> (Vec<f32>, Vec<f32>) {
        match self.kind {
            CategoricalKind::Lstm => (vec![0.0; self.hidden], vec![0.0; self.hidden]),
            _ => (Vec::new(), Vec::new()),
        }
    }

    /// Reference logits of one step with input `x` (`layout.dim()` values), advancing a
    /// recurrent default's `state` (from [`CategoricalArchitecture::initial_state`]).
    pub fn step<'a>(
        &self,
        tensor: &dyn Fn(&str) -> &'a [f32],
        state: &mut (Vec<f32>, Vec<f32>),
        x: &[f32],
    ) -> Vec<f32> {
        let p = self.kind.prefix();
        let t = |name: String| tensor(&name);
        match self.kind {
            CategoricalKind::Vector => t(format!("{p}.logits")).to_vec(),
            CategoricalKind::FeedForward => {
                let mut h = dense(
                    &self.torso(tensor, x),
                    t(format!("{p}.hidden.weight")),
                    t(format!("{p}.hidden.bias")),
                    false,
                );
                for v in &mut h {
                    *v = v.max(0.0);
                }
                dense(&h, t(format!("{p}.head.weight")), t(format!("{p}.head.bias")), false)
            }
            CategoricalKind::Lstm => {
                let sigmoid = |v: f32| 1.0 / (1.0 + (-v).exp());
                let x = self.torso(tensor, x);
                let (c, h) = state;
                let z: Vec<Vec<f32>> = GATES
                    .iter()
                    .map(|g| {
                        let gate = format!("{p}.core.{g}_gate");
                        let a = dense(
                            &x,
                            t(format!("{gate}.input_transform.weight")),
                            t(format!("{gate}.input_transform.bias")),
                            false,
                        );
                        let b = dense(
                            h,
                            t(format!("{gate}.hidden_transform.weight")),
                            t(format!("{gate}.hidden_transform.bias")),
                            false,
                        );
                        a.iter().zip(b).map(|(u, v)| u + v).collect()
                    })
                    .collect();
                for k in 0..self.hidden {
                    let (i, f, o, u) = (sigmoid(z[0][k]), sigmoid(z[1][k]), sigmoid(z[2][k]), z[3][k].tanh());
                    c[k] = f * c[k] + i * u;
                    h[k] = o * c[k].tanh();
                }
                dense(h, t(format!("{p}.head.weight")), t(format!("{p}.head.bias")), false)
            }
        }
    }

    /// Reference logits for an episode's inputs `inputs[t]` (each `layout.dim()` values), one
    /// row per step; a recurrent default starts from a zero state at step 0.
    pub fn forward_sequence<'a>(&self, tensor: &dyn Fn(&str) -> &'a [f32], inputs: &[Vec<f32>]) -> Vec<Vec<f32>> {
        let mut state = self.initial_state();
        inputs.iter().map(|x| self.step(tensor, &mut state, x)).collect()
    }
}
