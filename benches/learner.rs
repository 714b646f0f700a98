//! Learner updates per second at the three sizes of `../shared/anchors/learner_sizes.sh` (the JAX
//! anchor), on random batches of the same shapes; plus actor inference µs per step.
//!
//! | size   | B × K   | actor    | critic   | default  | observation         |
//! |--------|---------|----------|----------|----------|---------------------|
//! | small  | 32 × 10 | 64-64    | 128-128  | 64-64    | 41 proprio + 3 task |
//! | medium | 32 × 10 | 256-256  | 256-256  | 256-256  | 41 proprio + 3 task |
//! | paper  | 512 × 10| 300-200  | 400-300  | 300-200  | 153 proprio + 3 task|
//!
//! 8 actions everywhere. Two configurations per size: `anchor` (one action sample for the
//! values, like the JAX update: the like-for-like figure) and `ours` (the 2 value samples the
//! experiments use, Retrace, default-policy distillation — identical maths, more samples).
//!
//! Per size also the matmuls alone: every matmul of one update (the shapes behind the FLOP count)
//! through burn's gemm on the plain device, one after the other — the floor of this update in
//! burn; `benches/gemm_floor.py` times the same shapes with OpenBLAS.
//!
//! Each update is also timed with the composed graph of earlier builds (`set_fusion(false)`),
//! alternating with the fused layers in the same sitting.
//!
//! `vision` (issue 40): one SVG(0) update at the vision experiments' shapes — policy and critic
//! read 41 proprio values and a 32 × 32 RGB egocentric camera through the paper's ResNet (16, 32,
//! 32; one torso per network), the default reads proprio; small MLPs, batch 16 × (10 + 1) — with
//! the channels-last convolutions (`fused_torso`, what training runs) and with burn's composed
//! graph, alternating in the same sitting.
//!
//! Threads follow rayon: `RAYON_NUM_THREADS=1 taskset -c 0 cargo bench --bench learner` and
//! `RAYON_NUM_THREADS=2`. `LEARNER_SIZES=small,medium` restricts the sizes (`vision` is one of them).

#![allow(clippy::unwrap_used)]

/// The binary's allocator (see `cli/main.rs`), so that the bench times the path training runs.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

use criterion::{Criterion, criterion_group, criterion_main};
use infoasym::learn::adder::Sequence;
use infoasym::learn::batch::Batch;
use infoasym::learn::fused_dense::set_fusion;
use infoasym::learn::learning::{Learner, LearnerSetup};
use rand::{Rng, SeedableRng};
use std::hint::black_box;
use std::time::{Duration, Instant};

#[path = "common/learner_sizes.rs"]
mod learner_sizes;
use learner_sizes::{ACT, K, SIZES, Size, TASK, agent, sequences, spec};

/// Every matmul of one update as the learner runs it, `(rows, inner, cols)`: forward passes, and
/// for trained networks the input gradients `[n, o]·[o, i]` and weight gradients `[i, n]·[n, o]`
/// (the actor step differentiates through the target critic's inputs only).
fn matmul_shapes(size: &Size, value_samples: usize) -> Vec<(usize, usize, usize)> {
    let (p, te, a) = (size.proprio, size.task_encoder, ACT);
    let layers = |n: usize, dims: &[usize], encoder: bool| -> Vec<(usize, usize, usize)> {
        let mut out: Vec<_> = dims.windows(2).map(|w| (n, w[0], w[1])).collect();
        if encoder {
            out.push((n, TASK, te));
        }
        out
    };
    let actor = |n| layers(n, &[p + te, size.actor[0], size.actor[1], 2 * a], true);
    let critic = |n| layers(n, &[p + te + a, size.critic[0], size.critic[1], 1], true);
    let prior = |n| layers(n, &[p, size.default[0], size.default[1], 2 * a], false);
    let backward = |fwd: &[(usize, usize, usize)], weights: bool| -> Vec<(usize, usize, usize)> {
        let mut out: Vec<_> = fwd.iter().map(|&(n, i, o)| (n, o, i)).collect();
        if weights {
            out.extend(fwd.iter().map(|&(n, i, o)| (i, n, o)));
        }
        out
    };
    let (nk, na) = (size.batch * K, size.batch * (K + 1));
    let mut all = Vec::new();
    for _ in 0..2 {
        all.extend(actor(na));
    }
    all.extend(prior(na));
    for _ in 0..=value_samples {
        all.extend(critic(nk));
    }
    for (fwd, weights) in [(critic(nk), true), (actor(nk), true), (critic(nk), false), (prior(nk), true)] {
        all.extend(backward(&fwd, weights));
        all.extend(fwd);
    }
    all
}

/// Seconds per update of [`matmul_shapes`] through burn's gemm (plain device, best of 3).
/// With `GEMM_PER_SHAPE=1`: every distinct matmul shape of the `anchor` update, timed alone in
/// burn's gemm (best of three), in the format `benches/gemm_floor.py` prints for OpenBLAS with the
/// same variable, so that the two can be set side by side shape by shape.
fn matmuls_per_shape(size: &Size) {
    use burn::tensor::{Device, Tensor, TensorData};
    let device = Device::flex();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut shapes = matmul_shapes(size, 1);
    shapes.sort_unstable();
    let mut counted: Vec<((usize, usize, usize), usize)> = Vec::new();
    for s in shapes {
        match counted.last_mut() {
            Some((last, n)) if *last == s => *n += 1,
            _ => counted.push((s, 1)),
        }
    }
    for ((m, k, n), count) in counted {
        let mut random = |r: usize, c: usize| {
            let v: Vec<f32> = (0..r * c).map(|_| rng.random_range(-1.0..1.0)).collect();
            Tensor::<2>::from_data(TensorData::new(v, [r, c]), &device)
        };
        let (a, b) = (random(m, k), random(k, n));
        let reps = (2e8 / (2 * m * k * n) as f64).clamp(3.0, 2000.0) as usize;
        let best = (0..3)
            .map(|_| {
                let t0 = Instant::now();
                for _ in 0..reps {
                    black_box(a.clone().matmul(b.clone()).into_data());
                }
                t0.elapsed().as_secs_f64() / reps as f64
            })
            .fold(f64::INFINITY, f64::min);
        println!(
            "gemm shape [{}] {m}x{k}x{n} (x{count}): {:.1} us, {:.1} GFLOP/s (burn)",
            size.name,
            best * 1e6,
            2.0 * (m * k * n) as f64 / best / 1e9
        );
    }
}

fn matmuls_alone(size: &Size, value_samples: usize) -> f64 {
    use burn::tensor::{Device, Tensor, TensorData};
    let device = Device::flex();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut random = |r: usize, c: usize| {
        let v: Vec<f32> = (0..r * c).map(|_| rng.random_range(-1.0..1.0)).collect();
        Tensor::<2>::from_data(TensorData::new(v, [r, c]), &device)
    };
    let operands: Vec<_> =
        matmul_shapes(size, value_samples).into_iter().map(|(n, i, o)| (random(n, i), random(i, o))).collect();
    let reps = if size.name == "paper" { 3 } else { 50 };
    (0..3)
        .map(|_| {
            let t0 = Instant::now();
            for _ in 0..reps {
                for (x, w) in &operands {
                    black_box(x.clone().matmul(w.clone()).into_data());
                }
            }
            t0.elapsed().as_secs_f64() / reps as f64
        })
        .fold(f64::INFINITY, f64::min)
}

/// Matmul FLOPs of one update as the learner runs it (forward 2·n·i·o per matmul of
/// [`matmul_shapes`]).
fn gflop(size: &Size, value_samples: usize) -> f64 {
    matmul_shapes(size, value_samples).iter().map(|&(n, i, o)| 2.0 * (n * i * o) as f64).sum::<f64>() / 1e9
}

fn bench(c: &mut Criterion) {
    let threads = rayon::current_num_threads();
    let wanted = std::env::var("LEARNER_SIZES").unwrap_or_else(|_| "small,medium,paper,vision".into());
    let mut group = c.benchmark_group(format!("learner_{threads}threads"));
    group.sample_size(10).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(3));
    for size in SIZES.iter().filter(|s| wanted.split(',').any(|w| w == s.name)) {
        if std::env::var("GEMM_PER_SHAPE").is_ok_and(|v| v == "1") {
            matmuls_per_shape(size);
        }
        let seqs = sequences(size);
        let refs: Vec<&Sequence> = seqs.iter().collect();
        let obs = size.proprio + TASK;
        for (config, samples) in [("anchor", 1usize), ("ours", 2)] {
            let setup = LearnerSetup { obs_spec: &spec(size), action_dim: ACT, loaded_default: None, seed: 0 };
            let mut learner = Learner::new(agent(size, samples), setup).expect("learner");
            let (pi, d) = (learner.policy_input().expect("input"), learner.default_input().expect("input"));
            let batch = Batch::build(&refs, obs, ACT, 0.99, &pi, &d).expect("batch");
            for _ in 0..3 {
                learner.update(&batch).expect("warm-up update");
            }
            // Best of three repetitions, as the anchor reports; each beside the same updates with
            // the composed graph of earlier builds (`fused_dense::set_fusion(false)`), alternating,
            // so that both see the same machine.
            let (mut per, mut per_composed) = (f64::INFINITY, f64::INFINITY);
            for _ in 0..3 {
                for fused in [true, false] {
                    set_fusion(fused);
                    let t0 = Instant::now();
                    for _ in 0..size.updates {
                        black_box(learner.update(&batch).expect("update"));
                    }
                    let t = t0.elapsed().as_secs_f64() / size.updates as f64;
                    if fused {
                        per = per.min(t);
                    } else {
                        per_composed = per_composed.min(t);
                    }
                }
            }
            set_fusion(true);
            let g = gflop(size, samples);
            println!(
                "learner[{}, {config}, {threads} thread(s)]: {:.2} updates/s, {:.0} transitions/s, {g:.3} GFLOP/update, {:.1} GFLOP/s",
                size.name,
                1.0 / per,
                (size.batch * K) as f64 / per,
                g / per,
            );
            println!(
                "learner[{}, {config}, composed graph]: {:.2} updates/s (the fused layers {:.2}x as fast)",
                size.name,
                1.0 / per_composed,
                per_composed / per,
            );
            let alone = matmuls_alone(size, samples);
            println!(
                "learner[{}, {config}, matmuls alone]: {:.2} ms/update ({g:.3} GFLOP) in burn's gemm, at most {:.2} updates/s; the rest of the update {:.2} ms",
                size.name,
                alone * 1e3,
                1.0 / alone,
                (per - alone) * 1e3,
            );
            group.bench_function(format!("update_{}_{config}", size.name), |b| {
                b.iter(|| black_box(learner.update(&batch).expect("update")))
            });
        }
    }
    if wanted.split(',').any(|w| w == "vision") {
        vision_update(&mut group);
    }
    // Actor inference at the paper's size, batch of 1: the per-step cost of acting.
    let paper = &SIZES[2];
    let learner = Learner::new(
        agent(paper, 1),
        LearnerSetup { obs_spec: &spec(paper), action_dim: ACT, loaded_default: None, seed: 0 },
    )
    .expect("learner");
    let actor = learner.actor().expect("actor");
    let obs = vec![0.1f32; paper.proprio + TASK];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    // Beside it, the same forward through burn's ops (what acting ran before `PolicyKernel`),
    // alternated with it so that both see the same machine.
    let plain = infoasym::learn::networks::plain_device();
    let burn_policy = infoasym::learn::networks::GaussianPolicy::new(&learner.policy_arch, &plain);
    let burn_forward = |x: &[f32]| {
        let t = burn::tensor::Tensor::<2>::from_data(burn::tensor::TensorData::new(x.to_vec(), [1, x.len()]), &plain);
        let (m, s) = burn_policy.forward(t);
        (m.into_data(), s.into_data())
    };
    let n = 2000;
    let (mut ours, mut burns) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..5 {
        let t0 = Instant::now();
        for _ in 0..n {
            black_box(actor.act(&[&obs], &mut rng, false).expect("act"));
        }
        ours = ours.min(t0.elapsed().as_secs_f64() * 1e6 / n as f64);
        let t0 = Instant::now();
        for _ in 0..n {
            black_box(burn_forward(&obs));
        }
        burns = burns.min(t0.elapsed().as_secs_f64() * 1e6 / n as f64);
    }
    println!("actor inference [paper, batch 1]: {ours:.1} µs/step (best of 5); burn's forward alone: {burns:.1} µs");
    group.bench_function("actor_inference_batch1", |b| {
        b.iter(|| black_box(actor.act(&[&obs], &mut rng, false).expect("act")))
    });
    group.finish();
}

/// The vision SVG(0) update (see the module docs): updates/s with the channels-last convolutions
/// and with burn's composed graph, best of three alternating repetitions.
fn vision_update(group: &mut criterion::BenchmarkGroup<criterion::measurement::WallTime>) {
    use infoasym::learn::config::AgentConfig;
    use infoasym::learn::fused_torso::set_conv_fusion;
    use infoasym::learn::packing::ObsPacking;
    use infoasym::spec::{ImageShape, InfoSet, ObsGroup, ObservationSpec};
    let image = ImageShape { height: 32, width: 32, channels: 3 };
    let (proprio, batch, updates) = (41, 16, 3);
    let spec = ObservationSpec::from_groups(vec![
        (ObsGroup::Proprio, vec![("proprio".into(), proprio)]),
        (ObsGroup::EgocentricCamera, vec![("pixels".into(), image.len())]),
    ])
    .with_image(ObsGroup::EgocentricCamera, image);
    let agent = AgentConfig {
        policy_info: InfoSet::parse("proprio,egocentric_camera").expect("groups"),
        default_info: InfoSet::parse("proprio").expect("groups"),
        actor_sizes: vec![64, 64],
        critic_sizes: vec![128, 128],
        default_sizes: vec![64, 64],
        batch_size: batch,
        value_samples: 1,
        ..AgentConfig::default()
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let seqs: Vec<Sequence> = (0..batch)
        .map(|_| Sequence {
            obs: (0..(K + 1) * proprio).map(|_| rng.random_range(-1.0..1.0)).collect(),
            pixels: (0..(K + 1) * image.len()).map(|_| rng.random::<u8>()).collect(),
            actions: (0..K * ACT).map(|_| rng.random_range(-1.0..1.0)).collect(),
            rewards: (0..K).map(|_| rng.random::<f32>()).collect(),
            bootstrap: vec![1.0; K],
            log_mu: vec![-5.0; K],
            mask: vec![1.0; K],
        })
        .collect();
    let refs: Vec<&Sequence> = seqs.iter().collect();
    let setup = LearnerSetup { obs_spec: &spec, action_dim: ACT, loaded_default: None, seed: 0 };
    let mut learner = Learner::new(agent, setup).expect("learner");
    let (pi, d) = (learner.policy_input().expect("input"), learner.default_input().expect("input"));
    let batch = Batch::build_packed(&refs, &ObsPacking::of(&spec), ACT, 0.99, &pi, &d).expect("batch");
    for fused in [true, false] {
        set_conv_fusion(fused);
        learner.update(&batch).expect("warm-up update");
    }
    let (mut per, mut per_composed) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..3 {
        for fused in [true, false] {
            set_conv_fusion(fused);
            let t0 = Instant::now();
            for _ in 0..updates {
                black_box(learner.update(&batch).expect("update"));
            }
            let t = t0.elapsed().as_secs_f64() / updates as f64;
            if fused {
                per = per.min(t);
            } else {
                per_composed = per_composed.min(t);
            }
        }
    }
    println!(
        "learner[vision 32x32, paper ResNet, {} thread(s)]: channels-last convolutions {:.3} s/update ({:.2} updates/s); burn's composed graph {:.3} s/update; {:.2}x as fast",
        rayon::current_num_threads(),
        per,
        1.0 / per,
        per_composed,
        per_composed / per
    );
    set_conv_fusion(true);
    group.bench_function("update_vision_32x32", |b| b.iter(|| black_box(learner.update(&batch).expect("update"))));
}

criterion_group!(benches, bench);
criterion_main!(benches);
