//! Networks (burn): the Gaussian policy (also the default policy π0) and the critic.
//!
//! The paper's appendix D: actor MLP (300, 200), critic MLP (400, 300) + linear readout, ELU
//! everywhere, a one-layer ELU task encoder (50) on the `task` group, and a Gaussian head with
//! mean = tanh(μ), σ = σ_min + (σ_max − σ_min)·sigmoid(·). The default policy has the actor's
//! structure but reads only its information set; no parameters are shared. Tensor names match
//! [`PolicyArchitecture::tensor_shapes`] so saved weights can be checked without burn.

use crate::image_encoder::ImageTorso;
use burn::module::{Module, ModuleMapper, Param, ParamId};
use burn::nn::{Initializer, LayerNorm, LayerNormConfig, Linear, LinearConfig};
use burn::tensor::activation::{sigmoid, tanh};
use burn::tensor::{Device, Tensor};
use infoasym_spec::PolicyArchitecture;

/// The device type of inference snapshots.
pub type PlainDevice = Device;

/// The plain (no autodiff) CPU device actors and evaluators run on.
pub fn plain_device() -> Device {
    Device::flex()
}

/// Replaces the task slice of the input by its ELU encoding and the image slice by its ResNet
/// features (or passes the input through).
#[derive(Module, Debug)]
pub struct Encoder {
    /// The task encoder, when the input has a task group and the encoder is enabled.
    pub task: Option<Linear>,
    /// The image encoder, when the input has an image group.
    pub image: Option<ImageTorso>,
    #[module(skip)]
    slice: Option<(usize, usize)>,
    #[module(skip)]
    image_slice: Option<(usize, usize)>,
    #[module(skip)]
    input_dim: usize,
}

/// How a network's parameters start: drawn from burn's RNG (a fresh network, built inside
/// [`seeded_init`]) or all zero (a network about to receive saved weights, which must not
/// draw from, and so disturb, the process-wide RNG another thread may be initialising from).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Start {
    Random,
    Zero,
}

impl Start {
    fn linear(self, input: usize, output: usize, device: &Device) -> Linear {
        let config = LinearConfig::new(input, output);
        match self {
            Start::Random => config.init(device),
            Start::Zero => config.with_initializer(Initializer::Zeros).init(device),
        }
    }
}

/// burn's CPU backend keeps one process-wide RNG, which `Device::seed` resets and every fresh
/// parameter draws from. Two learners built at once on two threads (parallel tests, parallel
/// runs in one process) would interleave their draws and get different weights from the same
/// seed; this lock makes "seed, then build" one step.
static INIT_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Seeds burn's RNG with `seed` and runs `build` while no other thread can draw from it: the
/// one way this crate initialises networks, so a seed gives the same weights whatever else the
/// process is doing. `build` must finish the initialisation (burn initialises parameters
/// lazily; [`with_stable_ids`] touches every one).
pub fn seeded_init<T>(device: &Device, seed: u64, build: impl FnOnce() -> T) -> T {
    let _guard = INIT_LOCK.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    device.seed(seed);
    build()
}

impl Encoder {
    fn new(arch: &PolicyArchitecture, start: Start, device: &Device) -> Self {
        let slice = arch.task_slice();
        let task = slice.map(|(_, d)| start.linear(d, arch.task_encoder, device));
        let (image, image_slice) = match (arch.image(), &arch.image_encoder) {
            (Some((off, shape)), Some(enc)) => {
                (Some(ImageTorso::new(enc, shape, start == Start::Zero, device)), Some((off, shape.len())))
            }
            _ => (None, None),
        };
        Encoder { task, image, slice, image_slice, input_dim: arch.input_dim() }
    }

    /// The `(offset, width)` of the input slice the image encoder replaces, when it has one.
    pub fn image_slice(&self) -> Option<(usize, usize)> {
        self.image_slice
    }

    /// `[N, input_dim]` → `[N, encoded_dim]`.
    pub fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        self.forward_with(x, PlainExp::Libm)
    }

    /// The `(offset, width)` of the input slice the task encoder replaces, when it has one.
    pub fn slice(&self) -> Option<(usize, usize)> {
        self.slice
    }

    /// The input width.
    pub fn input_dim(&self) -> usize {
        self.input_dim
    }

    /// [`Encoder::forward`], naming the exponential a no-gradient ELU uses.
    pub fn forward_with(&self, x: Tensor<2>, exp: PlainExp) -> Tensor<2> {
        if self.image.is_none() {
            return match (&self.task, self.slice) {
                (Some(enc), Some((off, d))) => {
                    let mut parts = Vec::with_capacity(3);
                    if off > 0 {
                        parts.push(x.clone().narrow(1, 0, off));
                    }
                    parts.push(dense(x.clone().narrow(1, off, d), enc, Activation::Elu, exp));
                    let rest = self.input_dim - off - d;
                    if rest > 0 {
                        parts.push(x.narrow(1, off + d, rest));
                    }
                    Tensor::cat(parts, 1)
                }
                _ => x,
            };
        }
        // With an image: every encoded slice in input order, the plain stretches between them.
        let mut slices: Vec<(usize, usize, bool)> = Vec::with_capacity(2);
        if let (Some(_), Some((off, d))) = (&self.task, self.slice) {
            slices.push((off, d, false));
        }
        if let Some((off, d)) = self.image_slice {
            slices.push((off, d, true));
        }
        slices.sort_by_key(|s| s.0);
        let mut parts = Vec::with_capacity(5);
        let mut at = 0;
        for (off, d, is_image) in slices {
            if off > at {
                parts.push(x.clone().narrow(1, at, off - at));
            }
            let part = x.clone().narrow(1, off, d);
            parts.push(match (is_image, &self.image, &self.task) {
                (true, Some(torso), _) => torso.forward(part),
                (false, _, Some(enc)) => dense(part, enc, Activation::Elu, exp),
                _ => part,
            });
            at = off + d;
        }
        if self.input_dim > at {
            parts.push(x.narrow(1, at, self.input_dim - at));
        }
        Tensor::cat(parts, 1)
    }
}

pub use crate::activation::{PlainExp, elu, elu_with};
use crate::fused_dense::{Activation, dense};

/// A stack of ELU-activated linear layers, optionally with a LayerNorm between each linear
/// layer and its ELU (the critic's `critic_layer_norm` option).
#[derive(Module, Debug)]
pub struct Mlp {
    /// The layers.
    pub layers: Vec<Linear>,
    /// One LayerNorm per layer, or none (the policies never have them, so their tensor names
    /// stay those of [`PolicyArchitecture::tensor_shapes`]).
    pub norms: Vec<LayerNorm>,
}

impl Mlp {
    fn new(input: usize, sizes: &[usize], layer_norm: bool, start: Start, device: &Device) -> Self {
        let mut width = input;
        let layers = sizes
            .iter()
            .map(|&h| {
                let l = start.linear(width, h, device);
                width = h;
                l
            })
            .collect();
        let norms =
            if layer_norm { sizes.iter().map(|&h| LayerNormConfig::new(h).init(device)).collect() } else { vec![] };
        Mlp { layers, norms }
    }

    /// ELU after every layer (acme's `activate_final=True`), LayerNorm before it when enabled.
    pub fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        self.forward_with(x, PlainExp::Libm)
    }

    /// [`Mlp::forward`], naming the exponential a no-gradient ELU uses.
    pub fn forward_with(&self, mut x: Tensor<2>, exp: PlainExp) -> Tensor<2> {
        if self.norms.is_empty() {
            // One fused node per layer (`fused_dense.rs`).
            for l in &self.layers {
                x = dense(x, l, Activation::Elu, exp);
            }
            return x;
        }
        for (i, l) in self.layers.iter().enumerate() {
            x = l.forward(x);
            if let Some(norm) = self.norms.get(i) {
                x = norm.forward(x);
            }
            x = elu_with(x, exp);
        }
        x
    }
}

/// A near-zero-initialised readout, so that initial means are ≈ 0 and σ ≈ (σ_min + σ_max)/2
/// (acme's `VarianceScaling(1e-4)` head).
fn small_linear(input: usize, output: usize, start: Start, device: &Device) -> Linear {
    match start {
        Start::Random => LinearConfig::new(input, output)
            .with_initializer(Initializer::Uniform { min: -1e-3, max: 1e-3 })
            .init(device),
        Start::Zero => start.linear(input, output, device),
    }
}

/// The Gaussian policy (actor or default policy).
#[derive(Module, Debug)]
pub struct GaussianPolicy {
    /// Task encoder.
    pub encoder: Encoder,
    /// Hidden layers.
    pub mlp: Mlp,
    /// `2A` outputs: mean pre-activations, then σ pre-activations.
    pub head: Linear,
    #[module(skip)]
    action_dim: usize,
    #[module(skip)]
    sigma_min: f32,
    #[module(skip)]
    sigma_max: f32,
}

impl GaussianPolicy {
    /// Builds a freshly initialised policy for `arch`, drawing from burn's RNG: call it inside
    /// [`seeded_init`].
    pub fn new(arch: &PolicyArchitecture, device: &Device) -> Self {
        Self::build(arch, Start::Random, device)
    }

    /// A policy for `arch` with every parameter zero, to load saved weights into; it draws
    /// nothing from burn's RNG.
    pub fn blank(arch: &PolicyArchitecture, device: &Device) -> Self {
        Self::build(arch, Start::Zero, device)
    }

    fn build(arch: &PolicyArchitecture, start: Start, device: &Device) -> Self {
        let encoder = Encoder::new(arch, start, device);
        let mlp = Mlp::new(arch.encoded_dim(), &arch.hidden, false, start, device);
        let last = arch.hidden.last().copied().unwrap_or(arch.encoded_dim());
        GaussianPolicy {
            encoder,
            mlp,
            head: small_linear(last, 2 * arch.action_dim, start, device),
            action_dim: arch.action_dim,
            sigma_min: arch.sigma_min,
            sigma_max: arch.sigma_max,
        }
    }

    /// `(action_dim, σ_min, σ_max)` of the Gaussian head.
    pub fn head_parameters(&self) -> (usize, f32, f32) {
        (self.action_dim, self.sigma_min, self.sigma_max)
    }

    /// `[N, input_dim]` → (mean `[N, A]`, σ `[N, A]`).
    pub fn forward(&self, x: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
        self.forward_with(x, PlainExp::Libm)
    }

    /// [`GaussianPolicy::forward`], naming the exponential a no-gradient ELU uses.
    pub fn forward_with(&self, x: Tensor<2>, exp: PlainExp) -> (Tensor<2>, Tensor<2>) {
        let h = self.mlp.forward_with(self.encoder.forward_with(x, exp), exp);
        self.head_from(h, exp)
    }

    /// [`GaussianPolicy::forward`] and the head's pre-activations `[N, 2A]` (means', then σs'),
    /// for a penalty that keeps them where tanh and the sigmoid still respond (`head_penalty`).
    /// The mean and σ are the same values `forward` gives; the pre-activations are one more
    /// small readout of the same hidden layer.
    pub fn forward_with_logits(&self, x: Tensor<2>) -> (Tensor<2>, Tensor<2>, Tensor<2>) {
        let h = self.mlp.forward_with(self.encoder.forward_with(x, PlainExp::Libm), PlainExp::Libm);
        let logits = self.head.forward(h.clone());
        let (mean, std) = self.head_from(h, PlainExp::Libm);
        (mean, std, logits)
    }

    fn head_from(&self, h: Tensor<2>, exp: PlainExp) -> (Tensor<2>, Tensor<2>) {
        let a = self.action_dim;
        if !h.is_autodiff() && exp == PlainExp::Libm {
            // Acting and evaluation: burn's (libm's) tanh and sigmoid, as recorded evaluations were.
            let o = self.head.forward(h);
            let mean = tanh(o.clone().narrow(1, 0, a));
            let std = sigmoid(o.narrow(1, a, a)) * (self.sigma_max - self.sigma_min) + self.sigma_min;
            return (mean, std);
        }
        // Training graph and target passes: the readout and both halves of the head (tanh on the
        // means, σ_min + (σ_max − σ_min)·sigmoid on the σs, the vectorised polynomials) as one
        // fused node (`fused_dense.rs`).
        let f = Activation::GaussianHead { means: a, sigma_min: self.sigma_min, span: self.sigma_max - self.sigma_min };
        let o = dense(h, &self.head, f, exp);
        (o.clone().narrow(1, 0, a), o.narrow(1, a, a))
    }
}

/// Q(x, a): encoder, concatenation with the (clipped) action, MLP, linear readout.
#[derive(Module, Debug)]
pub struct Critic {
    /// Task encoder.
    pub encoder: Encoder,
    /// Hidden layers.
    pub mlp: Mlp,
    /// Scalar readout.
    pub head: Linear,
}

impl Critic {
    /// Builds a critic reading `arch.layout` plus `arch.action_dim` actions; `layer_norm` puts a
    /// LayerNorm after every hidden linear layer (as SimBa / BRO / DroQ critics do).
    /// Drawn from burn's RNG: call it inside [`seeded_init`].
    pub fn new(arch: &PolicyArchitecture, sizes: &[usize], layer_norm: bool, device: &Device) -> Self {
        Self::build(arch, sizes, layer_norm, Start::Random, device)
    }

    /// A critic with every parameter zero, to load saved weights into; it draws nothing from
    /// burn's RNG.
    pub fn blank(arch: &PolicyArchitecture, sizes: &[usize], layer_norm: bool, device: &Device) -> Self {
        Self::build(arch, sizes, layer_norm, Start::Zero, device)
    }

    fn build(arch: &PolicyArchitecture, sizes: &[usize], layer_norm: bool, start: Start, device: &Device) -> Self {
        let encoder = Encoder::new(arch, start, device);
        let mlp = Mlp::new(arch.encoded_dim() + arch.action_dim, sizes, layer_norm, start, device);
        let last = sizes.last().copied().unwrap_or(1);
        Critic { encoder, mlp, head: small_linear(last, 1, start, device) }
    }

    /// `[N, input_dim]`, `[N, A]` → `[N, 1]`. Actions are clipped to [-1, 1] as the env does.
    pub fn forward(&self, x: Tensor<2>, action: Tensor<2>) -> Tensor<2> {
        self.forward_with(x, action, PlainExp::Libm)
    }

    /// [`Critic::forward`], naming the exponential a no-gradient ELU uses.
    pub fn forward_with(&self, x: Tensor<2>, action: Tensor<2>, exp: PlainExp) -> Tensor<2> {
        self.forward_encoded(self.encoder.forward_with(x, exp), action, exp)
    }

    /// Whether the critic reads an image: its encoder then costs most of its forward pass, and
    /// the learner encodes each state once for all the actions it scores there.
    pub fn reads_image(&self) -> bool {
        self.encoder.image.is_some()
    }

    /// The critic's encoded input, `[N, input_dim]` → `[N, encoded_dim]`.
    pub fn encode(&self, x: Tensor<2>, exp: PlainExp) -> Tensor<2> {
        self.encoder.forward_with(x, exp)
    }

    /// Q from an encoded input ([`Critic::encode`]) and actions: the rest of [`Critic::forward_with`].
    pub fn forward_encoded(&self, encoded: Tensor<2>, action: Tensor<2>, exp: PlainExp) -> Tensor<2> {
        let h = Tensor::cat(vec![encoded, action.clamp(-1.0, 1.0)], 1);
        dense(self.mlp.forward_with(h, exp), &self.head, Activation::Identity, exp)
    }
}

/// Re-numbers a module's parameters `base, base + 1, ...` in visiting order.
///
/// burn gives every parameter a random id and keys optimiser state by it; weights restored from a
/// checkpoint into a fresh module would get new ids and silently lose the Adam moments. With
/// stable ids per network, a restored optimiser state finds its parameters again (the
/// resume-equals-uninterrupted test checks this).
pub fn with_stable_ids<M: Module>(module: M, base: u64) -> M {
    struct Renumber(u64);
    impl ModuleMapper for Renumber {
        fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
            let (_, value, mapper) = param.consume();
            self.0 += 1;
            Param::from_mapped_value(ParamId::from(self.0), value, mapper)
        }
    }
    module.map(&mut Renumber(base))
}
