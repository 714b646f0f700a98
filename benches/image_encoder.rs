//! The image encoder's forward + backward, frames per second (criterion's "thrpt" in frames/s):
//! the paper's ResNet (16, 32, 32; two residual blocks per stage; 256 features) on a batch of
//! 176 frames — the 16 × (10 + 1) observations one update's batch holds at the vision
//! experiments' shapes — at 32 × 32 and 64 × 64, loss = mean of the features. Beside
//! `benches/anchors/vision_anchor.py` (the same network in JAX, one core):
//! `RAYON_NUM_THREADS=1 taskset -c 0 cargo bench --bench image_encoder`.

#![allow(clippy::unwrap_used)]

/// The binary's allocator (see `cli/main.rs`), so that the bench times the path training runs.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

use burn::tensor::{Device, Tensor, TensorData};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use infoasym::learn::image_encoder::ImageTorso;
use infoasym::learn::networks::seeded_init;
use infoasym::spec::{ImageEncoderArch, ImageShape};
use rand::{Rng, SeedableRng};
use std::hint::black_box;
use std::time::Duration;

const BATCH: usize = 176;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group(format!("image_encoder_{}threads", rayon::current_num_threads()));
    group.sample_size(10).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(5));
    let device = Device::flex().autodiff();
    for side in [32usize, 64] {
        let image = ImageShape { height: side, width: side, channels: 3 };
        let torso = seeded_init(&device, 0, || ImageTorso::new(&ImageEncoderArch::default(), image, false, &device));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let pixels: Vec<f32> = (0..BATCH * image.len()).map(|_| rng.random_range(0..=255) as f32).collect();
        group.throughput(Throughput::Elements(BATCH as u64));
        group.bench_function(format!("forward_backward/{side}x{side}"), |b| {
            b.iter(|| {
                let x = Tensor::<2>::from_data(TensorData::new(pixels.clone(), [BATCH, image.len()]), &device);
                let loss = torso.forward(x).mean();
                black_box(loss.backward());
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
