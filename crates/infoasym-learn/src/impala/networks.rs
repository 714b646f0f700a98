//! The V-trace agent's networks (burn), after IMPALA's (scalable_agent `experiment.py`):
//! frame → ResNet torso, concatenated with the other groups the network reads (the previous
//! action one-hot, the clipped previous reward) → LSTM core → a categorical policy head
//! (logits over the action set) and a value head. The three learned defaults of the paper:
//! a **vector** of logits (reads nothing), a **feed-forward** network and an **LSTM**, each on its
//! own information set. No parameters are shared between the agent and its default.
//!
//! Sequences are time-major: row t·B + b is step t of sequence b. A recurrent network's state
//! is zeroed before every step that starts an episode (`starts`), as IMPALA's core is when
//! `done` — so unrolls may cross episode boundaries.

use crate::image_encoder::ImageTorso;
use burn::module::{Module, Param};
use burn::nn::{Linear, LinearConfig, Lstm, LstmConfig, LstmState};
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor, TensorData};
use infoasym_spec::{ImageEncoderArch, InfoLayout};

/// The frame encoder plus pass-through of the vector groups: `[N, D] → [N, F]`.
#[derive(Module, Debug)]
pub struct Torso {
    /// The ResNet, when the input has an image group.
    pub image: Option<ImageTorso>,
    #[module(skip)]
    image_slice: Option<(usize, usize)>,
    #[module(skip)]
    input_dim: usize,
    #[module(skip)]
    output_dim: usize,
}

impl Torso {
    /// A torso for inputs laid out as `layout`.
    pub fn new(layout: &InfoLayout, encoder: &ImageEncoderArch, device: &Device) -> Self {
        let input_dim = layout.dim();
        match layout.images().first() {
            Some(&(offset, shape)) => Torso {
                image: Some(ImageTorso::new(encoder, shape, false, device)),
                image_slice: Some((offset, shape.len())),
                input_dim,
                output_dim: input_dim - shape.len() + encoder.features,
            },
            None => Torso { image: None, image_slice: None, input_dim, output_dim: input_dim },
        }
    }

    /// Features per row.
    pub fn output_dim(&self) -> usize {
        self.output_dim
    }

    /// `[N, D] → [N, F]`: the image slice replaced by its features, the rest passed through.
    pub fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        let (Some(image), Some((off, len))) = (&self.image, self.image_slice) else { return x };
        let mut parts = Vec::with_capacity(3);
        if off > 0 {
            parts.push(x.clone().narrow(1, 0, off));
        }
        parts.push(image.forward(x.clone().narrow(1, off, len)));
        let rest = self.input_dim - off - len;
        if rest > 0 {
            parts.push(x.narrow(1, off + len, rest));
        }
        if parts.len() == 1 { parts.pop().unwrap_or_else(|| unreachable!()) } else { Tensor::cat(parts, 1) }
    }
}

/// A zero LSTM state for `batch` sequences.
pub fn zero_state(batch: usize, hidden: usize, device: &Device) -> LstmState<2> {
    LstmState::new(Tensor::zeros([batch, hidden], device), Tensor::zeros([batch, hidden], device))
}

/// Runs `core` over T steps of B sequences (`x` `[T·B, F]`, time-major) from `state`, zeroing
/// the state of sequence b before step t where `starts[t·B + b]` is 1. Returns `[T·B, H]` and
/// the state after the last step.
pub fn run_core(
    core: &Lstm,
    x: Tensor<2>,
    starts: &[f32],
    batch: usize,
    state: LstmState<2>,
) -> (Tensor<2>, LstmState<2>) {
    let [n, f] = x.dims();
    let steps = n / batch;
    let device = x.device();
    let (mut cell, mut hidden) = (state.cell, state.hidden);
    let mut outputs = Vec::with_capacity(steps);
    for t in 0..steps {
        let keep: Vec<f32> = starts[t * batch..(t + 1) * batch].iter().map(|s| 1.0 - s).collect();
        if keep.iter().any(|&k| k != 1.0) {
            let keep = Tensor::<2>::from_data(TensorData::new(keep, [batch, 1]), &device);
            cell = cell * keep.clone();
            hidden = hidden * keep;
        }
        let input = x.clone().narrow(0, t * batch, batch).reshape([batch, 1, f]);
        let (out, next) = core.forward(input, Some(LstmState::new(cell, hidden)));
        outputs.push(out.reshape([batch, core.d_hidden]));
        (cell, hidden) = (next.cell, next.hidden);
    }
    (Tensor::cat(outputs, 0), LstmState::new(cell, hidden))
}

fn lstm(input: usize, hidden: usize, device: &Device) -> Lstm {
    LstmConfig::new(input, hidden, true).with_batch_first(true).init(device)
}

/// The agent: torso → LSTM → (logits, value).
#[derive(Module, Debug)]
pub struct AgentNet {
    /// Frame encoder and pass-through.
    pub torso: Torso,
    /// The recurrent core.
    pub core: Lstm,
    /// Logits over the action set.
    pub policy: Linear,
    /// The state value V(x).
    pub value: Linear,
}

/// What a forward pass over sequences returns.
pub struct AgentOutput {
    /// `[T·B, A]`.
    pub logits: Tensor<2>,
    /// `[T·B, 1]`.
    pub values: Tensor<2>,
    /// The core's state after the last step.
    pub state: LstmState<2>,
}

impl AgentNet {
    /// A fresh agent reading inputs laid out as `layout`, with `actions` logits.
    pub fn new(
        layout: &InfoLayout,
        encoder: &ImageEncoderArch,
        hidden: usize,
        actions: usize,
        device: &Device,
    ) -> Self {
        let torso = Torso::new(layout, encoder, device);
        let core = lstm(torso.output_dim(), hidden, device);
        AgentNet {
            torso,
            core,
            policy: LinearConfig::new(hidden, actions).init(device),
            value: LinearConfig::new(hidden, 1).init(device),
        }
    }

    /// The core's width.
    pub fn hidden(&self) -> usize {
        self.core.d_hidden
    }

    /// Forward over T steps of B sequences (see [`run_core`]).
    pub fn forward(&self, x: Tensor<2>, starts: &[f32], batch: usize, state: LstmState<2>) -> AgentOutput {
        let features = self.torso.forward(x);
        let (h, state) = run_core(&self.core, features, starts, batch, state);
        AgentOutput { logits: self.policy.forward(h.clone()), values: self.value.forward(h), state }
    }
}

/// A vector default: `[1, A]` logits that depend on nothing (starts uniform).
#[derive(Module, Debug)]
pub struct VectorDefault {
    /// The logits.
    pub logits: Param<Tensor<2>>,
}

/// A feed-forward default: torso → relu(linear) → logits.
#[derive(Module, Debug)]
pub struct FeedForwardDefault {
    /// Frame encoder and pass-through.
    pub torso: Torso,
    /// The hidden layer.
    pub hidden: Linear,
    /// The logits head.
    pub head: Linear,
}

/// An LSTM default: torso → LSTM → logits.
#[derive(Module, Debug)]
pub struct LstmDefault {
    /// Frame encoder and pass-through (the paper's LSTM default reads previous actions only).
    pub torso: Torso,
    /// The recurrent core.
    pub core: Lstm,
    /// The logits head.
    pub head: Linear,
}

/// The learned default π0.
#[derive(Module, Debug)]
pub enum DefaultNet {
    /// Reads nothing.
    Vector(VectorDefault),
    /// Reads its information set, no memory.
    FeedForward(FeedForwardDefault),
    /// Reads its information set through an LSTM.
    Lstm(LstmDefault),
}

impl DefaultNet {
    /// A vector of `actions` logits, all zero (π0 starts uniform).
    pub fn vector(actions: usize, device: &Device) -> Self {
        DefaultNet::Vector(VectorDefault { logits: Param::from_tensor(Tensor::zeros([1, actions], device)) })
    }

    /// A feed-forward default on `layout`.
    pub fn feed_forward(
        layout: &InfoLayout,
        encoder: &ImageEncoderArch,
        hidden: usize,
        actions: usize,
        device: &Device,
    ) -> Self {
        let torso = Torso::new(layout, encoder, device);
        let f = torso.output_dim();
        DefaultNet::FeedForward(FeedForwardDefault {
            torso,
            hidden: LinearConfig::new(f, hidden).init(device),
            head: LinearConfig::new(hidden, actions).init(device),
        })
    }

    /// An LSTM default on `layout`.
    pub fn lstm(
        layout: &InfoLayout,
        encoder: &ImageEncoderArch,
        hidden: usize,
        actions: usize,
        device: &Device,
    ) -> Self {
        let torso = Torso::new(layout, encoder, device);
        let f = torso.output_dim();
        DefaultNet::Lstm(LstmDefault {
            torso,
            core: lstm(f, hidden, device),
            head: LinearConfig::new(hidden, actions).init(device),
        })
    }

    /// The LSTM's width, for a recurrent default.
    pub fn recurrent_hidden(&self) -> Option<usize> {
        match self {
            DefaultNet::Lstm(d) => Some(d.core.d_hidden),
            _ => None,
        }
    }

    /// Logits `[T·B, A]` over T steps of B sequences (`x` `[T·B, D]`; a vector default reads
    /// only its row count), with a recurrent default's state carried as in [`run_core`] (a
    /// zero state when `state` is `None`).
    pub fn forward(
        &self,
        x: Tensor<2>,
        starts: &[f32],
        batch: usize,
        state: Option<LstmState<2>>,
    ) -> (Tensor<2>, Option<LstmState<2>>) {
        match self {
            DefaultNet::Vector(d) => {
                let n = x.dims()[0];
                (d.logits.val().repeat_dim(0, n), None)
            }
            DefaultNet::FeedForward(d) => (d.head.forward(relu(d.hidden.forward(d.torso.forward(x)))), None),
            DefaultNet::Lstm(d) => {
                let device = x.device();
                let state = state.unwrap_or_else(|| zero_state(batch, d.core.d_hidden, &device));
                let (h, state) = run_core(&d.core, d.torso.forward(x), starts, batch, state);
                (d.head.forward(h), Some(state))
            }
        }
    }
}
