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

/// The learned default π0. One exists per learner (and per actor snapshot), so the variants'
/// size difference costs nothing worth a box (which burn's `Module` derive does not take).
#[derive(Module, Debug)]
#[allow(clippy::large_enum_variant)]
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

/// The manifest-level description of a learned default built by [`DefaultNet`]'s constructors
/// from `layout`, `encoder` and `hidden` (`None` for the uniform default, which has no network).
pub fn default_architecture(
    kind: super::config::DefaultKind,
    layout: &InfoLayout,
    encoder: &ImageEncoderArch,
    hidden: usize,
    actions: usize,
) -> Option<infoasym_spec::CategoricalArchitecture> {
    use super::config::DefaultKind;
    use infoasym_spec::{CategoricalArchitecture, CategoricalKind};
    let kind = match kind {
        DefaultKind::Uniform => return None,
        DefaultKind::Vector => CategoricalKind::Vector,
        DefaultKind::FeedForward => CategoricalKind::FeedForward,
        DefaultKind::Lstm => CategoricalKind::Lstm,
    };
    let vector = kind == CategoricalKind::Vector;
    Some(CategoricalArchitecture {
        kind,
        layout: if vector { InfoLayout { groups: vec![] } } else { layout.clone() },
        actions,
        hidden: if vector { 0 } else { hidden },
        image_encoder: (!vector && !layout.images().is_empty()).then(|| encoder.clone()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::networks::seeded_init;
    use crate::vtrace::config::DefaultKind;
    use infoasym_spec::{ImageShape, InfoSet, ObsGroup, ObservationSpec};
    use rand::{Rng, SeedableRng};

    /// The burn networks compute exactly what the manifest's reference forward pass describes,
    /// for every kind (an LSTM over a whole episode, a feed-forward default through the ResNet).
    #[test]
    fn defaults_match_the_reference_forward_pass() {
        let image = ImageShape { height: 5, width: 4, channels: 3 };
        let spec = ObservationSpec::from_groups(vec![
            (ObsGroup::EgocentricCamera, vec![("pixels".into(), image.len())]),
            (ObsGroup::PreviousAction, vec![("one_hot".into(), 6)]),
        ])
        .with_image(ObsGroup::EgocentricCamera, image);
        let enc = ImageEncoderArch { channels: vec![3, 2], blocks: 1, features: 5 };
        let device = Device::flex();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for (kind, groups) in [
            (DefaultKind::Vector, vec![]),
            (DefaultKind::FeedForward, vec![ObsGroup::EgocentricCamera, ObsGroup::PreviousAction]),
            (DefaultKind::Lstm, vec![ObsGroup::PreviousAction]),
            (DefaultKind::Lstm, vec![ObsGroup::EgocentricCamera, ObsGroup::PreviousAction]),
        ] {
            let layout = InfoSet::new(groups).expect("set").resolve(&spec).expect("resolve").layout();
            let net = seeded_init(&device, 1, || match kind {
                DefaultKind::Vector => {
                    // A non-uniform vector, so the check is not trivially zeros.
                    let mut n = DefaultNet::vector(6, &device);
                    if let DefaultNet::Vector(v) = &mut n {
                        v.logits = Param::from_tensor(Tensor::from_data(
                            TensorData::new(vec![0.3, -1.0, 0.2, 0.0, 1.5, -0.4], [1, 6]),
                            &device,
                        ));
                    }
                    n
                }
                DefaultKind::FeedForward => DefaultNet::feed_forward(&layout, &enc, 7, 6, &device),
                _ => DefaultNet::lstm(&layout, &enc, 7, 6, &device),
            });
            let arch = default_architecture(kind, &layout, &enc, 7, 6).expect("learned");
            arch.validate().expect("valid");
            let bytes = crate::weights::module_bytes(&net).expect("bytes");
            let st = safetensors::SafeTensors::deserialize(&bytes).expect("safetensors");
            let mut stored: Vec<(String, Vec<usize>)> =
                st.tensors().into_iter().map(|(n, v)| (n, v.shape().to_vec())).collect();
            stored.sort();
            let mut described = arch.tensor_shapes();
            described.sort();
            assert_eq!(stored, described, "{kind:?}: tensor names and shapes");
            let tensors: std::collections::BTreeMap<String, Vec<f32>> = st
                .tensors()
                .into_iter()
                .map(|(n, v)| {
                    (n, v.data().chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect())
                })
                .collect();
            let steps = 4;
            let inputs: Vec<Vec<f32>> = (0..steps)
                .map(|_| {
                    let mut x: Vec<f32> = Vec::new();
                    if !layout.images().is_empty() {
                        x.extend((0..image.len()).map(|_| rng.random_range(0..=255) as f32));
                    }
                    if layout.dim() > 0 {
                        let mut one_hot = vec![0.0; 6];
                        one_hot[rng.random_range(0..6)] = 1.0;
                        x.extend(one_hot);
                    }
                    x
                })
                .collect();
            let lookup = |name: &str| tensors.get(name).map(Vec::as_slice).unwrap_or(&[]);
            let reference = arch.forward_sequence(&lookup, &inputs);
            let x = Tensor::<2>::from_data(TensorData::new(inputs.concat(), [steps, layout.dim()]), &device);
            let (logits, _) = net.forward(x, &[1.0, 0.0, 0.0, 0.0], 1, None);
            let got: Vec<f32> = logits.into_data().try_to_vec::<f32>().expect("f32");
            for (t, row) in reference.iter().enumerate() {
                for (a, r) in row.iter().enumerate() {
                    let g = got[t * 6 + a];
                    assert!((g - r).abs() < 1e-4, "{kind:?} step {t} action {a}: burn {g} vs reference {r}");
                }
            }
        }
    }
}
