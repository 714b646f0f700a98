//! The image encoder (burn): IMPALA's ResNet torso, the paper's "3-layer ResNet with filter
//! sizes (16, 32, 32)", exactly as [`ImageEncoderArch`] describes it — the manifest's description
//! is what a third party re-implements, and `tests` below check this module against that
//! reference forward pass.
//!
//! It reads the image slice of a network's flat input (`[N, H·W·C]` values 0–255, HWC), so the
//! replay, the batches and every other network keep their flat `[N, D]` inputs; the slice is
//! reshaped to `[N, H, W, C]`, moved to `[N, C, H, W]` and scaled by 1/255 here.

use crate::fused_conv;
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
        let n = pixels.dims()[0];
        let ImageShape { height, width, channels } = self.image;
        let mut x = pixels.reshape([n, height, width, channels]).permute([0, 3, 1, 2]) / 255.0;
        // `conv3x3` is burn's convolution unless the fused node is switched on (`fused_conv`).
        for stage in &self.stages {
            x = stage.pool.forward(fused_conv::conv3x3(x, &stage.conv));
            for block in &stage.blocks {
                let r = fused_conv::conv3x3(relu(fused_conv::conv3x3(relu(x.clone()), &block.conv0)), &block.conv1);
                x = x + r;
            }
        }
        let flat: Tensor<2> = relu(x).flatten(1, 3);
        relu(self.linear.forward(flat))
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

    #[test]
    fn the_burn_torso_computes_the_manifests_reference_forward_pass() {
        let device = plain_device();
        for (image, arch) in [
            (
                ImageShape { height: 8, width: 8, channels: 3 },
                ImageEncoderArch { channels: vec![4, 8], blocks: 1, features: 5 },
            ),
            (
                ImageShape { height: 7, width: 10, channels: 4 },
                ImageEncoderArch { channels: vec![3, 4, 4], blocks: 2, features: 6 },
            ),
        ] {
            let torso = seeded_init(&device, 3, || ImageTorso::new(&arch, image, false, &device));
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
            let rows = 3;
            let pixels: Vec<f32> = (0..rows * image.len()).map(|_| rng.random_range(0..=255) as f32).collect();
            let out =
                values(torso.forward(Tensor::from_data(TensorData::new(pixels.clone(), [rows, image.len()]), &device)));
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
            for r in 0..rows {
                let reference = arch.forward(&lookup, image, &pixels[r * image.len()..(r + 1) * image.len()]);
                for (a, b) in reference.iter().zip(&out[r * arch.features..(r + 1) * arch.features]) {
                    assert!((a - b).abs() < 1e-4 * (1.0 + a.abs()), "{image} row {r}: reference {a} vs burn {b}");
                }
            }
        }
    }
}
