//! The image encoder's forward + backward, frames per second (criterion's "thrpt" in frames/s):
//! the paper's ResNet (16, 32, 32; two residual blocks per stage; 256 features) on a batch of
//! 176 frames — the 16 × (10 + 1) observations one update's batch holds at the vision
//! experiments' shapes — at 32 × 32 and 64 × 64, loss = mean of the features. Beside
//! `benches/anchors/vision_anchor.py` (the same network in JAX, one core):
//! `RAYON_NUM_THREADS=1 taskset -c 0 cargo bench --bench image_encoder`.
//!
//! Before criterion it prints, per image size, where the time goes (issue 40): the encoder's
//! FLOPs per frame (convolutions and the linear layer, forward and the gradients training
//! computes), the whole forward + backward's GFLOP/s, and each stage's parts alone — its entry
//! (convolution + pool) and one residual block, forward + backward on the same batch — with
//! their GFLOP/s. The shapes' GEMM floor, every convolution as its im2col matmuls in OpenBLAS on
//! one core, is `benches/anchors/conv_gemm_floor.py`. Each figure is printed for burn's composed
//! graph (NCHW) and for the channels-last nodes training runs (`fused_torso`), in one sitting.

#![allow(clippy::unwrap_used)]

/// The binary's allocator (see `cli/main.rs`), so that the bench times the path training runs.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor, TensorData};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use infoasym::learn::fused_torso::{self, set_conv_fusion};
use infoasym::learn::image_encoder::ImageTorso;
use infoasym::learn::networks::seeded_init;
use infoasym::spec::{ImageEncoderArch, ImageShape};
use rand::{Rng, SeedableRng};
use std::hint::black_box;
use std::time::{Duration, Instant};

const BATCH: usize = 176;

/// One convolution shape of the torso: `count` 3×3 convolutions `cin → cout` on a `side × side`
/// input; `input_grad` where training also needs the gradient of its input (all but the first,
/// whose input is the pixels).
struct ConvShape {
    cin: usize,
    cout: usize,
    side: usize,
    count: usize,
    input_grad: bool,
}

/// The torso's convolutions, as `ImageTorso::new` builds them.
fn conv_shapes(arch: &ImageEncoderArch, image: ImageShape) -> Vec<ConvShape> {
    let (mut side, mut input) = (image.height, image.channels);
    let mut out = Vec::new();
    for (s, &c) in arch.channels.iter().enumerate() {
        out.push(ConvShape { cin: input, cout: c, side, count: 1, input_grad: s > 0 });
        side = ImageEncoderArch::pooled(side);
        out.push(ConvShape { cin: c, cout: c, side, count: 2 * arch.blocks, input_grad: true });
        input = c;
    }
    out
}

/// FLOPs per frame of one shape, forward and the gradients training computes (weights, and the
/// input where needed), each `2·H·W·9·cin·cout`.
fn conv_flops(c: &ConvShape) -> f64 {
    let one = 2.0 * (c.side * c.side * 9 * c.cin * c.cout) as f64;
    one * (2.0 + f64::from(u8::from(c.input_grad))) * c.count as f64
}

/// Median seconds of `reps` calls of `f` (after one warm-up call).
fn median_secs(reps: usize, mut f: impl FnMut()) -> f64 {
    f();
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[reps / 2]
}

/// The where-the-time-goes report for one image size (see the module docs).
fn report(device: &Device, image: ImageShape, torso: &ImageTorso, pixels: &[f32]) {
    let arch = ImageEncoderArch::default();
    let side = image.height;
    let shapes = conv_shapes(&arch, image);
    let linear = 2.0 * 2.0 * (arch.flat_dim(image) * arch.features) as f64;
    let convs: f64 = shapes.iter().map(conv_flops).sum();
    let whole_of = |fused: bool| {
        median_secs(7, || {
            let x = Tensor::<2>::from_data(TensorData::new(pixels.to_vec(), [BATCH, image.len()]), device);
            black_box(torso.forward_on(x, fused).mean().backward());
        })
    };
    let (whole, whole_fused) = (whole_of(false), whole_of(true));
    let per_frame = convs + linear;
    println!(
        "image_encoder[{side}x{side}, {} thread(s)]: {:.2} MFLOP/frame forward + backward (convolutions {:.2}, linear {:.2}); {:.1} ms per {BATCH}-frame batch = {:.0} frames/s = {:.1} GFLOP/s",
        rayon::current_num_threads(),
        per_frame / 1e6,
        convs / 1e6,
        linear / 1e6,
        whole * 1e3,
        BATCH as f64 / whole,
        per_frame * BATCH as f64 / whole / 1e9
    );
    println!(
        "image_encoder[{side}x{side}, channels-last nodes]: {:.1} ms per batch = {:.0} frames/s = {:.1} GFLOP/s ({:.2}x burn's composed graph, same sitting)",
        whole_fused * 1e3,
        BATCH as f64 / whole_fused,
        per_frame * BATCH as f64 / whole_fused / 1e9,
        whole / whole_fused
    );
    // Each stage's parts alone, on inputs of their shapes: the entry (convolution + pool) and
    // one residual block, forward + backward, burn's composed ops (NCHW) against the
    // channels-last nodes (NHWC).
    let mut alone = (0.0, 0.0);
    let (mut s_side, mut cin) = (side, image.channels);
    for (s, stage) in torso.stages.iter().enumerate() {
        let entry = &shapes[2 * s];
        let blocks = &shapes[2 * s + 1];
        let wave = |len: usize| (0..len).map(|i| (i as f32 * 0.37).sin()).collect::<Vec<f32>>();
        let entry_in = wave(BATCH * cin * s_side * s_side);
        let time = |nhwc: bool, data: &[f32], c: usize, side: usize, grad: bool, f: &dyn Fn(Tensor<4>) -> Tensor<4>| {
            median_secs(7, || {
                let shape = if nhwc { [BATCH, side, side, c] } else { [BATCH, c, side, side] };
                let mut x = Tensor::<4>::from_data(TensorData::new(data.to_vec(), shape), device);
                if grad {
                    x = x.require_grad();
                }
                black_box(f(x).mean().backward());
            })
        };
        let burn_entry =
            time(false, &entry_in, cin, s_side, entry.input_grad, &|x| stage.pool.forward(stage.conv.forward(x)));
        let fused_entry = time(true, &entry_in, cin, s_side, entry.input_grad, &|x| {
            fused_torso::stage_entry(x, &stage.conv).unwrap()
        });
        let c = stage.conv.weight.dims()[0];
        s_side = ImageEncoderArch::pooled(s_side);
        let block_in = wave(BATCH * c * s_side * s_side);
        let block = &stage.blocks[0];
        let burn_block = time(false, &block_in, c, s_side, true, &|x| {
            x.clone() + block.conv1.forward(relu(block.conv0.forward(relu(x))))
        });
        let fused_block = time(true, &block_in, c, s_side, true, &|x| {
            fused_torso::residual_block(x, &block.conv0, &block.conv1).unwrap()
        });
        let n_blocks = stage.blocks.len() as f64;
        alone.0 += burn_entry + n_blocks * burn_block;
        alone.1 += fused_entry + n_blocks * fused_block;
        let gflops = |flops: f64, secs: f64| flops * BATCH as f64 / secs / 1e9;
        println!(
            "  stage{s} entry  {:>2} -> {:<2} on {:>2}x{:<2} + pool: burn {:.2} ms ({:.1} GFLOP/s), channels-last {:.2} ms ({:.1} GFLOP/s){}",
            cin,
            c,
            entry.side,
            entry.side,
            burn_entry * 1e3,
            gflops(conv_flops(entry), burn_entry),
            fused_entry * 1e3,
            gflops(conv_flops(entry), fused_entry),
            if entry.input_grad { "" } else { " (no input gradient)" }
        );
        println!(
            "  stage{s} block  {c:>2} -> {c:<2} on {:>2}x{:<2} (x{}): burn {:.2} ms each ({:.1} GFLOP/s), channels-last {:.2} ms ({:.1} GFLOP/s)",
            blocks.side,
            blocks.side,
            stage.blocks.len(),
            burn_block * 1e3,
            gflops(conv_flops(blocks) / n_blocks, burn_block),
            fused_block * 1e3,
            gflops(conv_flops(blocks) / n_blocks, fused_block),
        );
        cin = c;
    }
    println!(
        "  the parts alone: burn {:.1} ms of its whole {:.1} ms; channels-last {:.1} ms of its whole {:.1} ms (the rest: scaling, the last ReLU, the linear layer, the graph)",
        alone.0 * 1e3,
        whole * 1e3,
        alone.1 * 1e3,
        whole_fused * 1e3,
    );
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group(format!("image_encoder_{}threads", rayon::current_num_threads()));
    group.sample_size(10).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(5));
    let device = Device::flex().autodiff();
    for side in [32usize, 64] {
        let image = ImageShape { height: side, width: side, channels: 3 };
        let torso = seeded_init(&device, 0, || ImageTorso::new(&ImageEncoderArch::default(), image, false, &device));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let pixels: Vec<f32> = (0..BATCH * image.len()).map(|_| rng.random_range(0..=255) as f32).collect();
        // `IMAGE_ENCODER_ONCE=burn|fused`: two forward + backward passes on that path, then the
        // next size, no report and no criterion — for `valgrind --tool=callgrind`, whose
        // instruction counts repeat where this VM's timings do not.
        if let Ok(path) = std::env::var("IMAGE_ENCODER_ONCE") {
            set_conv_fusion(path == "fused");
            for _ in 0..2 {
                let x = Tensor::<2>::from_data(TensorData::new(pixels.clone(), [BATCH, image.len()]), &device);
                black_box(torso.forward(x).mean().backward());
            }
            set_conv_fusion(true);
            continue;
        }
        // `IMAGE_ENCODER_REPORT=0` skips the report (for profiling one criterion bench).
        if std::env::var("IMAGE_ENCODER_REPORT").as_deref() != Ok("0") {
            report(&device, image, &torso, &pixels);
        }
        group.throughput(Throughput::Elements(BATCH as u64));
        for (label, fused) in [("forward_backward", false), ("forward_backward_channels_last", true)] {
            set_conv_fusion(fused);
            group.bench_function(format!("{label}/{side}x{side}"), |b| {
                b.iter(|| {
                    let x = Tensor::<2>::from_data(TensorData::new(pixels.clone(), [BATCH, image.len()]), &device);
                    let loss = torso.forward(x).mean();
                    black_box(loss.backward());
                })
            });
        }
        set_conv_fusion(true);
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
