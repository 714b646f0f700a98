//! The image encoder (burn): IMPALA's ResNet torso, the paper's "3-layer ResNet with filter
//! sizes (16, 32, 32)", exactly as [`ImageEncoderArch`] describes it — the manifest's description
//! is what a third party re-implements, and `tests` below check this module against that
//! reference forward pass.
//!
//! It reads the image slice of a network's flat input (`[N, H·W·C]` values 0–255, HWC), so the
//! replay, the batches and every other network keep their flat `[N, D]` inputs; the slice is
//! reshaped to `[N, H, W, C]`, moved to `[N, C, H, W]` and scaled by 1/255 here.

use crate::fused_torso;
use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::pool::{MaxPool2d, MaxPool2dConfig};
use burn::nn::{Initializer, Linear, LinearConfig, PaddingConfig2d};
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor};
use infoasym_spec::{ImageEncoderArch, ImageShape};

/// `y = x + conv1(relu(conv0(relu(x))))`.
#[derive(Module, Debug)]
pub struct ResidualBlock {
    /// First 3×3 convolution.
    pub conv0: Conv2d,
    /// Second 3×3 convolution.
    pub conv1: Conv2d,
}

/// One stage: a 3×3 convolution, a SAME 3×3 stride-2 max-pool, residual blocks.
#[derive(Module, Debug)]
pub struct Stage {
    /// The stage's entry convolution.
    pub conv: Conv2d,
    /// The pool (no parameters).
    pub pool: MaxPool2d,
    /// The residual blocks.
    pub blocks: Vec<ResidualBlock>,
}

/// The torso: stages, then `relu → flatten → linear → relu`.
#[derive(Module, Debug)]
pub struct ImageTorso {
    /// The stages.
    pub stages: Vec<Stage>,
    /// The final linear layer (`[flat, features]`).
    pub linear: Linear,
    #[module(skip)]
    image: ImageShape,
}

fn conv3x3(input: usize, output: usize, zero: bool, device: &Device) -> Conv2d {
    let config = Conv2dConfig::new([input, output], [3, 3]).with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1));
    if zero { config.with_initializer(Initializer::Zeros).init(device) } else { config.init(device) }
}

impl ImageTorso {
    /// A torso for `image`; `zero` gives all-zero parameters (to load saved weights into,
    /// drawing nothing from burn's RNG), otherwise burn's default initialisers.
    pub fn new(arch: &ImageEncoderArch, image: ImageShape, zero: bool, device: &Device) -> Self {
        let (mut h, mut w, mut input) = (image.height, image.width, image.channels);
        let mut stages = Vec::with_capacity(arch.channels.len());
        for &c in &arch.channels {
            let (top, bottom) = ImageEncoderArch::pool_padding(h);
            let (left, right) = ImageEncoderArch::pool_padding(w);
            let pool = MaxPool2dConfig::new([3, 3])
                .with_strides([2, 2])
                .with_padding(PaddingConfig2d::Explicit(top, left, bottom, right))
                .init();
            let blocks = (0..arch.blocks)
                .map(|_| ResidualBlock { conv0: conv3x3(c, c, zero, device), conv1: conv3x3(c, c, zero, device) })
                .collect();
            stages.push(Stage { conv: conv3x3(input, c, zero, device), pool, blocks });
            (h, w, input) = (ImageEncoderArch::pooled(h), ImageEncoderArch::pooled(w), c);
        }
        let config = LinearConfig::new(arch.flat_dim(image), arch.features);
        let linear = if zero { config.with_initializer(Initializer::Zeros).init(device) } else { config.init(device) };
        ImageTorso { stages, linear, image }
    }

    /// The image it reads.
    pub fn image(&self) -> ImageShape {
        self.image
    }

    /// `[N, H·W·C]` pixel values (0–255, HWC) → `[N, features]`.
    pub fn forward(&self, pixels: Tensor<2>) -> Tensor<2> {
        self.forward_on(pixels, fused_torso::conv_fusion())
    }

    /// [`ImageTorso::forward`] through `fused_torso`'s channels-last nodes where `channels_last`
    /// and they apply (a tensor on Flex), through burn's composed graph otherwise.
    pub fn forward_on(&self, pixels: Tensor<2>, channels_last: bool) -> Tensor<2> {
        if channels_last && let Some(features) = self.forward_channels_last(pixels.clone()) {
            return features;
        }
        let n = pixels.dims()[0];
        let ImageShape { height, width, channels } = self.image;
        let mut x = pixels.reshape([n, height, width, channels]).permute([0, 3, 1, 2]) / 255.0;
        for stage in &self.stages {
            x = stage.pool.forward(stage.conv.forward(x));
            for block in &stage.blocks {
                x = x.clone() + block.conv1.forward(relu(block.conv0.forward(relu(x))));
            }
        }
        let flat: Tensor<2> = relu(x).flatten(1, 3);
        relu(self.linear.forward(flat))
    }

    /// The same forward pass through `fused_torso`'s channels-last nodes, where `pixels` is a
    /// tensor on Flex, autodiff or plain (`None` otherwise). The pixels are HWC already;
    /// only the last stage's small output is moved to NCHW, the order the linear layer reads.
    fn forward_channels_last(&self, pixels: Tensor<2>) -> Option<Tensor<2>> {
        let convs = self
            .stages
            .iter()
            .flat_map(|s| std::iter::once(&s.conv).chain(s.blocks.iter().flat_map(|b| [&b.conv0, &b.conv1])));
        if !convs.into_iter().all(fused_torso::fusable_conv) {
            return None;
        }
        let n = pixels.dims()[0];
        let ImageShape { height, width, channels } = self.image;
        let mut x = pixels.reshape([n, height, width, channels]) / 255.0;
        for stage in &self.stages {
            x = fused_torso::stage_entry(x, &stage.conv)?;
            for block in &stage.blocks {
                x = fused_torso::residual_block(x, &block.conv0, &block.conv1)?;
            }
        }
        let flat: Tensor<2> = relu(x).permute([0, 3, 1, 2]).flatten(1, 3);
        Some(relu(self.linear.forward(flat)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::networks::{plain_device, seeded_init};
    use burn::tensor::TensorData;
    use rand::{Rng, SeedableRng};

    fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.into_data().convert::<f32>().try_to_vec::<f32>().unwrap()
    }

    /// Even and odd sides (the pool's padding), one and two blocks: the shapes both torso tests
    /// check.
    fn torso_cases() -> [(ImageShape, ImageEncoderArch); 2] {
        [
            (
                ImageShape { height: 8, width: 8, channels: 3 },
                ImageEncoderArch { channels: vec![4, 8], blocks: 1, features: 5 },
            ),
            (
                ImageShape { height: 7, width: 10, channels: 4 },
                ImageEncoderArch { channels: vec![3, 4, 4], blocks: 2, features: 6 },
            ),
        ]
    }

    /// Both paths on the plain device (burn's composed graph and the channels-last forward)
    /// against the manifest's reference forward pass.
    #[test]
    fn the_torso_computes_the_manifests_reference_forward_pass_on_both_paths() {
        let device = plain_device();
        for (image, arch) in torso_cases() {
            let torso = seeded_init(&device, 3, || ImageTorso::new(&arch, image, false, &device));
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
            let rows = 3;
            let pixels: Vec<f32> = (0..rows * image.len()).map(|_| rng.random_range(0..=255) as f32).collect();
            let input = || Tensor::from_data(TensorData::new(pixels.clone(), [rows, image.len()]), &device);
            assert!(torso.forward_channels_last(input()).is_some(), "the channels-last path applies");
            let outs = [false, true].map(|channels_last| values(torso.forward_on(input(), channels_last)));
            // The named tensors, as a manifest's safetensors file would hold them.
            let mut tensors: Vec<(String, Vec<f32>)> = Vec::new();
            for (s, stage) in torso.stages.iter().enumerate() {
                let mut conv = |name: String, c: &Conv2d| {
                    tensors.push((format!("{name}.weight"), values(c.weight.val())));
                    tensors.push((format!("{name}.bias"), values(c.bias.as_ref().unwrap().val())));
                };
                conv(format!("encoder.image.stages.{s}.conv"), &stage.conv);
                for (b, block) in stage.blocks.iter().enumerate() {
                    conv(format!("encoder.image.stages.{s}.blocks.{b}.conv0"), &block.conv0);
                    conv(format!("encoder.image.stages.{s}.blocks.{b}.conv1"), &block.conv1);
                }
            }
            tensors.push(("encoder.image.linear.weight".into(), values(torso.linear.weight.val())));
            tensors.push(("encoder.image.linear.bias".into(), values(torso.linear.bias.as_ref().unwrap().val())));
            let shapes = arch.tensor_shapes(image);
            assert_eq!(
                shapes.iter().map(|s| &s.0).collect::<Vec<_>>(),
                tensors.iter().map(|t| &t.0).collect::<Vec<_>>()
            );
            for ((_, shape), (name, v)) in shapes.iter().zip(&tensors) {
                assert_eq!(shape.iter().product::<usize>(), v.len(), "{name}");
            }
            let lookup = |name: &str| -> &[f32] { &tensors.iter().find(|t| t.0 == name).unwrap().1 };
            for (out, path) in outs.iter().zip(["burn's graph", "channels-last"]) {
                for r in 0..rows {
                    let reference = arch.forward(&lookup, image, &pixels[r * image.len()..(r + 1) * image.len()]);
                    for (a, b) in reference.iter().zip(&out[r * arch.features..(r + 1) * arch.features]) {
                        assert!((a - b).abs() < 1e-4 * (1.0 + a.abs()), "{image} row {r}: reference {a} vs {path} {b}");
                    }
                }
            }
        }
    }

    fn close(a: &[f32], b: &[f32], what: &str) {
        assert_eq!(a.len(), b.len(), "{what}");
        let scale = b.iter().fold(0.0f32, |m, v| m.max(v.abs())).max(1e-6);
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!((x - y).abs() <= 1e-4 * scale, "{what}[{i}]: channels-last {x} vs burn {y} (scale {scale})");
        }
    }

    /// The channels-last path (`fused_torso`) against burn's composed graph: the features and the
    /// gradient of every parameter, on even and odd sides (the pool's padding), one and two blocks.
    #[test]
    fn the_channels_last_torso_matches_burns_graph_value_and_every_gradient() {
        let device = Device::flex().autodiff();
        for (image, arch) in torso_cases() {
            let torso = seeded_init(&device, 5, || ImageTorso::new(&arch, image, false, &device));
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
            let rows = 3;
            let pixels: Vec<f32> = (0..rows * image.len()).map(|_| rng.random_range(0..=255) as f32).collect();
            let probe: Vec<f32> = (0..rows * arch.features).map(|i| ((i as f32) * 0.7).sin()).collect();
            let mut runs = Vec::new();
            for fused in [false, true] {
                let x = Tensor::<2>::from_data(TensorData::new(pixels.clone(), [rows, image.len()]), &device);
                assert!(torso.forward_channels_last(x.clone()).is_some(), "the channels-last path applies");
                let y = torso.forward_on(x, fused);
                let probe = Tensor::<2>::from_data(TensorData::new(probe.clone(), [rows, arch.features]), &device);
                let grads = (y.clone() * probe).sum().backward();
                let mut out = vec![("features".to_string(), values(y))];
                for (s, stage) in torso.stages.iter().enumerate() {
                    let mut convs = vec![(format!("stage{s}.conv"), &stage.conv)];
                    for (b, block) in stage.blocks.iter().enumerate() {
                        convs.push((format!("stage{s}.block{b}.conv0"), &block.conv0));
                        convs.push((format!("stage{s}.block{b}.conv1"), &block.conv1));
                    }
                    for (name, c) in convs {
                        out.push((format!("{name}.weight"), values(c.weight.grad(&grads).unwrap())));
                        out.push((format!("{name}.bias"), values(c.bias.as_ref().unwrap().grad(&grads).unwrap())));
                    }
                }
                out.push(("linear.weight".into(), values(torso.linear.weight.grad(&grads).unwrap())));
                runs.push(out);
            }
            for ((name, burn), (_, fused)) in runs[0].iter().zip(&runs[1]) {
                close(fused, burn, &format!("{image} {name}"));
            }
        }
    }
}
