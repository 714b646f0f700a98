//! Acting's forward pass of a Gaussian policy on plain `f32` buffers, with exactly the
//! arithmetic of burn's CPU forward and none of its per-op cost.
//!
//! Why: an actor evaluates one observation (or a handful) per env step. At batch 1 burn's
//! forward is ~20 tensor ops, each allocating its output and dispatching; at the paper's size
//! that was 22–29 µs per step, 56 % of it in gemm's batch-1 path, which streams the output row
//! through memory once per input column. Here each layer keeps tiles of outputs in registers
//! across all input columns and reads every weight once.
//!
//! Bit for bit what [`GaussianPolicy::forward`] computes, so evaluations recorded with burn (the
//! shipped defaults' manifests) replay exactly: every output of a dense layer is
//! `x₀·w₀ⱼ`, then fused multiply-adds in input order (gemm's order for f32 on x86: one product,
//! then FMA per column, at any batch size, for inputs shorter than its 512-deep blocks), then
//! `+ bias`; ELU, tanh and the σ head use libm's `exp` / `tanh` and burn's formulas. The
//! equality is tested against burn's forward on random networks and inputs of every shape the
//! actors use (`tests` below).

use crate::activation::elu_exact;
use crate::image_encoder::ImageTorso;
use crate::networks::GaussianPolicy;
use burn::module::Module;
use burn::module::Param;
use burn::nn::Linear;
use burn::tensor::{Tensor, TensorData};

/// Outputs kept in registers at once: 8 AVX2 vectors, enough independent FMA chains to hide the
/// FMA latency.
const TILE: usize = 64;

/// One dense layer, weights `[inputs, outputs]` row-major (burn's layout).
#[derive(Debug, Clone)]
struct Dense {
    weight: Vec<f32>,
    bias: Option<Vec<f32>>,
    inputs: usize,
    outputs: usize,
}

fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    // A float tensor always converts to f32 data.
    t.into_data().convert::<f32>().try_to_vec::<f32>().unwrap_or_default()
}

impl Dense {
    fn of(layer: &Linear) -> Self {
        let [inputs, outputs] = layer.weight.dims();
        let weight = values(layer.weight.val());
        let bias = layer.bias.as_ref().map(|b: &Param<Tensor<1>>| values(b.val()));
        Dense { weight, bias, inputs, outputs }
    }

    /// `y = x·W + b` for one row `x` (`inputs` long) into `y` (`outputs` long).
    fn forward(&self, x: &[f32], y: &mut [f32]) {
        pulp::Arch::new().dispatch(DenseRow { weight: &self.weight, inputs: self.inputs, x, y });
        if let Some(b) = &self.bias {
            for (y, b) in y.iter_mut().zip(b) {
                *y += b;
            }
        }
    }
}

/// The multiply part of [`Dense::forward`] as a `pulp` operation, so its `#[inline(always)]`
/// body is compiled with the machine's vector instructions (as `activation.rs`'s loops).
struct DenseRow<'a> {
    weight: &'a [f32],
    inputs: usize,
    x: &'a [f32],
    y: &'a mut [f32],
}

impl pulp::WithSimd for DenseRow<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        let outputs = self.y.len();
        if self.inputs == 0 || outputs == 0 {
            self.y.fill(0.0);
            return;
        }
        let (x, w) = (self.x, self.weight);
        for (t, y) in self.y.chunks_mut(TILE).enumerate() {
            let j0 = t * TILE;
            if let Ok(y) = <&mut [f32; TILE]>::try_from(&mut *y) {
                let mut acc = [0.0f32; TILE];
                if let Some(row) = w.get(j0..j0 + TILE) {
                    for (a, w) in acc.iter_mut().zip(row) {
                        *a = x[0] * w;
                    }
                }
                for (c, &xc) in x.iter().enumerate().take(self.inputs).skip(1) {
                    let start = c * outputs + j0;
                    if let Some(row) = w.get(start..start + TILE).and_then(|r| <&[f32; TILE]>::try_from(r).ok()) {
                        for (a, w) in acc.iter_mut().zip(row) {
                            *a = xc.mul_add(*w, *a);
                        }
                    }
                }
                *y = acc;
            } else {
                // The last, narrower tile: one contiguous pass over it per input column (each
                // output still sums in input order).
                let width = y.len();
                for (out, w) in y.iter_mut().zip(&w[j0..j0 + width]) {
                    *out = x[0] * w;
                }
                for (c, &xc) in x.iter().enumerate().take(self.inputs).skip(1) {
                    let start = c * outputs + j0;
                    for (out, w) in y.iter_mut().zip(&w[start..start + width]) {
                        *out = xc.mul_add(*w, *out);
                    }
                }
            }
        }
    }
}

/// burn-flex's sigmoid.
fn sigmoid(x: f32) -> f32 {
    if x >= 0.0 {
        1.0 / (1.0 + (-x).exp())
    } else {
        let e = x.exp();
        e / (1.0 + e)
    }
}

/// A policy snapshot for acting: the layers' weights as plain vectors.
#[derive(Debug, Clone)]
pub struct PolicyKernel {
    /// The task encoder and the slice `(offset, width)` of the input it replaces.
    encoder: Option<(Dense, usize, usize)>,
    /// The image encoder (burn's convolutions on the plain device: a conv stack has no batch-1
    /// overhead worth a hand-written kernel) and the slice `(offset, width)` it replaces.
    image: Option<(ImageTorso, usize, usize)>,
    input_dim: usize,
    hidden: Vec<Dense>,
    head: Dense,
    action_dim: usize,
    sigma_min: f32,
    sigma_max: f32,
}

impl PolicyKernel {
    /// The weights of `policy` (any device).
    pub fn of(policy: &GaussianPolicy) -> Self {
        let encoder = match (&policy.encoder.task, policy.encoder.slice()) {
            (Some(layer), Some((off, d))) => Some((Dense::of(layer), off, d)),
            _ => None,
        };
        let (action_dim, sigma_min, sigma_max) = policy.head_parameters();
        let image = match (&policy.encoder.image, policy.encoder.image_slice()) {
            (Some(torso), Some((off, d))) => Some((torso.valid(), off, d)),
            _ => None,
        };
        PolicyKernel {
            encoder,
            image,
            input_dim: policy.encoder.input_dim(),
            hidden: policy.mlp.layers.iter().map(Dense::of).collect(),
            head: Dense::of(&policy.head),
            action_dim,
            sigma_min,
            sigma_max,
        }
    }

    /// Mean and σ (`action_dim` each) for every `input_dim`-long row of `inputs`.
    pub fn forward(&self, inputs: &[f32]) -> (Vec<f32>, Vec<f32>) {
        match &self.image {
            Some(image) => self.forward_with_image(inputs, image),
            None => self.forward_vectors(inputs, self.input_dim),
        }
    }

    /// The image rows go through the torso in one batch; each row's image slice is then
    /// replaced by its features and the rest of the network runs on the result.
    fn forward_with_image(&self, inputs: &[f32], (torso, off, d): &(ImageTorso, usize, usize)) -> (Vec<f32>, Vec<f32>) {
        let rows = inputs.len().checked_div(self.input_dim).unwrap_or(0);
        let (off, d) = (*off, *d);
        let mut pixels = Vec::with_capacity(rows * d);
        for x in inputs.chunks_exact(self.input_dim.max(1)).take(rows) {
            pixels.extend_from_slice(&x[off..off + d]);
        }
        let device = crate::networks::plain_device();
        let features = values(torso.forward(Tensor::from_data(TensorData::new(pixels, [rows, d]), &device)));
        let f = features.len().checked_div(rows).unwrap_or(0);
        let width = self.input_dim - d + f;
        let mut replaced = Vec::with_capacity(rows * width);
        for (x, feat) in inputs.chunks_exact(self.input_dim.max(1)).take(rows).zip(features.chunks_exact(f.max(1))) {
            replaced.extend_from_slice(&x[..off]);
            replaced.extend_from_slice(feat);
            replaced.extend_from_slice(&x[off + d..]);
        }
        // The image group comes last in canonical order, so the task slice's offset is unchanged.
        self.forward_vectors(&replaced, width)
    }

    /// The vector network on rows `input_dim` wide (the input, or the input with its image
    /// slice already replaced by features).
    fn forward_vectors(&self, inputs: &[f32], input_dim: usize) -> (Vec<f32>, Vec<f32>) {
        let rows = inputs.len().checked_div(input_dim).unwrap_or(0);
        let a = self.action_dim;
        let (mut means, mut stds) = (Vec::with_capacity(rows * a), Vec::with_capacity(rows * a));
        let widest = self.hidden.iter().map(|l| l.outputs).chain([input_dim, self.head.outputs]).max().unwrap_or(0);
        let encoded = self.encoder.as_ref().map_or(input_dim, |(e, _, d)| input_dim - d + e.outputs);
        let (mut h, mut next) = (vec![0.0f32; widest.max(encoded)], vec![0.0f32; widest.max(encoded)]);
        for x in inputs.chunks_exact(input_dim.max(1)).take(rows) {
            let mut width = match &self.encoder {
                Some((enc, off, d)) => {
                    h[..*off].copy_from_slice(&x[..*off]);
                    enc.forward(&x[*off..off + d], &mut h[*off..off + enc.outputs]);
                    for v in &mut h[*off..off + enc.outputs] {
                        *v = elu_exact(*v);
                    }
                    let rest = &x[off + d..];
                    h[off + enc.outputs..off + enc.outputs + rest.len()].copy_from_slice(rest);
                    off + enc.outputs + rest.len()
                }
                None => {
                    h[..x.len()].copy_from_slice(x);
                    x.len()
                }
            };
            for layer in &self.hidden {
                layer.forward(&h[..width], &mut next[..layer.outputs]);
                for v in &mut next[..layer.outputs] {
                    *v = elu_exact(*v);
                }
                std::mem::swap(&mut h, &mut next);
                width = layer.outputs;
            }
            self.head.forward(&h[..width], &mut next[..self.head.outputs]);
            let span = self.sigma_max - self.sigma_min;
            means.extend(next[..a].iter().map(|&v| v.tanh()));
            stds.extend(next[a..2 * a].iter().map(|&v| sigmoid(v) * span + self.sigma_min));
        }
        (means, stds)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::networks::plain_device;
    use burn::tensor::TensorData;
    use infoasym_spec::{InfoSet, ObsGroup, ObservationSpec, PolicyArchitecture};
    use rand::{Rng, SeedableRng};

    fn arch(proprio: usize, task: usize, hidden: Vec<usize>, task_encoder: usize) -> PolicyArchitecture {
        let mut groups = vec![];
        if proprio > 0 {
            groups.push((ObsGroup::Proprio, vec![("proprio".to_string(), proprio)]));
        }
        if task > 0 {
            groups.push((ObsGroup::Task, vec![("task".to_string(), task)]));
        }
        let names: Vec<ObsGroup> = groups.iter().map(|g| g.0).collect();
        let spec = ObservationSpec::from_groups(groups);
        let sel = InfoSet::new(names).and_then(|s| s.resolve(&spec)).unwrap_or_else(|e| panic!("{e}"));
        PolicyArchitecture {
            layout: sel.layout(),
            action_dim: 8,
            hidden,
            task_encoder,
            sigma_min: 0.3,
            sigma_max: 1.0,
            image_encoder: None,
        }
    }

    /// Random weights of a typical scale (the freshly initialised head is near zero).
    fn randomised(policy: GaussianPolicy, rng: &mut impl Rng) -> GaussianPolicy {
        struct Noise<'r, R>(&'r mut R);
        impl<R: Rng> burn::module::ModuleMapper for Noise<'_, R> {
            fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
                let (id, value, mapper) = param.consume();
                let (shape, device) = (value.shape(), value.device());
                let n = shape.num_elements();
                let data: Vec<f32> = (0..n).map(|_| self.0.random_range(-0.3f32..0.3)).collect();
                Param::from_mapped_value(id, Tensor::from_data(TensorData::new(data, shape), &device), mapper)
            }
        }
        burn::module::Module::map(policy, &mut Noise(rng))
    }

    #[test]
    fn equals_burns_forward_bit_for_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let device = plain_device();
        for (arch, rows) in [
            (arch(153, 3, vec![300, 200], 50), [1usize, 2, 5]),
            (arch(41, 3, vec![64, 64], 16), [1, 2, 32]),
            (arch(41, 3, vec![256, 256], 0), [1, 3, 4]),
            (arch(20, 0, vec![7], 0), [1, 2, 3]),
            // An empty information set reads a constant 1.
            (arch(0, 0, vec![64, 64], 0), [1, 2, 3]),
        ] {
            let policy = randomised(GaussianPolicy::blank(&arch, &device), &mut rng);
            let kernel = PolicyKernel::of(&policy);
            for n in rows {
                let dim = arch.input_dim();
                let x: Vec<f32> = (0..n * dim).map(|_| rng.random_range(-3.0f32..3.0)).collect();
                let (m, s) = policy.forward(Tensor::from_data(TensorData::new(x.clone(), [n, dim]), &device));
                let (km, ks) = kernel.forward(&x);
                assert_eq!(
                    values(m).iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    km.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    "means, hidden {:?}, {n} rows",
                    arch.hidden
                );
                assert_eq!(
                    values(s).iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    ks.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    "stds, hidden {:?}, {n} rows",
                    arch.hidden
                );
            }
        }
    }

    #[test]
    fn with_an_image_group_it_computes_burns_forward() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let device = plain_device();
        let image = infoasym_spec::ImageShape { height: 6, width: 5, channels: 3 };
        let spec = ObservationSpec::from_groups(vec![
            (ObsGroup::Proprio, vec![("proprio".to_string(), 4)]),
            (ObsGroup::Task, vec![("task".to_string(), 3)]),
            (ObsGroup::EgocentricCamera, vec![("pixels".to_string(), image.len())]),
        ])
        .with_image(ObsGroup::EgocentricCamera, image);
        let sel = InfoSet::parse("proprio+task+egocentric_camera").unwrap().resolve(&spec).unwrap();
        let arch = PolicyArchitecture {
            layout: sel.layout(),
            action_dim: 2,
            hidden: vec![16],
            task_encoder: 4,
            sigma_min: 0.3,
            sigma_max: 1.0,
            image_encoder: Some(infoasym_spec::ImageEncoderArch { channels: vec![3, 4], blocks: 1, features: 8 }),
        };
        arch.validate().unwrap();
        let policy = randomised(GaussianPolicy::blank(&arch, &device), &mut rng);
        let kernel = PolicyKernel::of(&policy);
        for n in [1usize, 3] {
            let dim = arch.input_dim();
            let x: Vec<f32> = (0..n * dim)
                .map(|i| if i % dim < 7 { rng.random_range(-3.0f32..3.0) } else { rng.random_range(0..=255) as f32 })
                .collect();
            let (m, s) = policy.forward(Tensor::from_data(TensorData::new(x.clone(), [n, dim]), &device));
            let (km, ks) = kernel.forward(&x);
            for (a, b) in values(m).iter().chain(&values(s)).zip(km.iter().chain(&ks)) {
                assert!((a - b).abs() < 1e-5, "{n} rows: burn {a} vs kernel {b}");
            }
            // And the manifest's reference forward pass (a third party's implementation).
            let tensors: Vec<(String, Vec<f32>)> = crate::weights::named_tensors(&policy);
            let lookup = |name: &str| -> &[f32] { &tensors.iter().find(|t| t.0 == name).unwrap().1 };
            let (rm, rs) = arch.forward(&lookup, &x[..dim]);
            for (a, b) in rm.iter().chain(&rs).zip(km[..2].iter().chain(&ks[..2])) {
                assert!((a - b).abs() < 1e-4, "reference {a} vs kernel {b}");
            }
        }
    }

    #[test]
    fn nan_inputs_give_nan_outputs() {
        let device = plain_device();
        let arch = arch(5, 3, vec![4], 2);
        let kernel = PolicyKernel::of(&GaussianPolicy::blank(&arch, &device));
        let mut x = vec![0.5f32; arch.input_dim()];
        x[0] = f32::NAN;
        let (m, s) = kernel.forward(&x);
        assert!(m.iter().chain(&s).all(|v| v.is_nan()));
    }
}
