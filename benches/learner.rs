//! Learner updates per second at the paper's scale: B = 512 sequences × K = 10, actor (300, 200),
//! critic (400, 300), default (300, 200); observation 156 = 153 proprio + 3 task, 8 actions —
//! the configuration of the JAX anchor (`../shared/anchors/learner_jax.py`: 2.67 updates/s on one
//! core, 5.0–5.6 on two; 16.56 GFLOP per update). Also: actor inference µs per step.
//!
//! Threads follow rayon: run `RAYON_NUM_THREADS=1 cargo bench --bench learner` and `=2`.
//! Two configurations are measured: `anchor` (one action sample for the values, like the JAX
//! update) and `ours` (the default 4 value samples, Retrace, default-policy distillation).

#![allow(clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use infoasym::learn::adder::Sequence;
use infoasym::learn::batch::Batch;
use infoasym::learn::config::AgentConfig;
use infoasym::learn::learning::{Learner, LearnerSetup};
use infoasym::spec::{ObsGroup, ObservationSpec};
use rand::{Rng, SeedableRng};
use std::hint::black_box;
use std::time::Instant;

const B: usize = 512;
const K: usize = 10;
const OBS: usize = 156;
const ACT: usize = 8;

fn spec() -> ObservationSpec {
    ObservationSpec::from_groups(vec![
        (ObsGroup::Proprio, vec![("proprio".into(), 153)]),
        (ObsGroup::Task, vec![("task".into(), 3)]),
    ])
}

fn sequences() -> Vec<Sequence> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    (0..B)
        .map(|_| Sequence {
            obs: (0..(K + 1) * OBS).map(|_| rng.random_range(-1.0..1.0)).collect(),
            actions: (0..K * ACT).map(|_| rng.random_range(-1.0..1.0)).collect(),
            rewards: (0..K).map(|_| rng.random::<f32>()).collect(),
            bootstrap: vec![1.0; K],
            log_mu: vec![-5.0; K],
            mask: vec![1.0; K],
        })
        .collect()
}

/// Matmul FLOPs of one update (forward 2·n·i·o per layer; backward twice that), per network pass.
fn gflop(value_samples: usize) -> f64 {
    let mlp = |n: f64, sizes: &[f64]| -> f64 { sizes.windows(2).map(|w| 2.0 * n * w[0] * w[1]).sum() };
    let (nk, na) = ((B * K) as f64, (B * (K + 1)) as f64);
    let actor = |n| mlp(n, &[153.0 + 50.0, 300.0, 200.0, 16.0]) + 2.0 * n * 3.0 * 50.0;
    let critic = |n| mlp(n, &[153.0 + 50.0 + 8.0, 400.0, 300.0, 1.0]) + 2.0 * n * 3.0 * 50.0;
    let prior = |n| mlp(n, &[153.0, 300.0, 200.0, 16.0]);
    let targets = actor(na) * 2.0 + critic(na) * value_samples as f64 + critic(nk) + actor(nk) + prior(na) + actor(nk);
    let critic_step = critic(nk) * 3.0;
    let actor_step = actor(nk) * 3.0 + critic(nk) * 2.0 + prior(nk);
    let prior_step = prior(nk) * 3.0;
    (targets + critic_step + actor_step + prior_step) / 1e9
}

fn bench(c: &mut Criterion) {
    let threads = rayon::current_num_threads();
    let seqs = sequences();
    let refs: Vec<&Sequence> = seqs.iter().collect();
    let mut group = c.benchmark_group(format!("learner_{threads}threads"));
    group.sample_size(10);
    for (name, samples) in [("anchor", 1usize), ("ours", 4)] {
        let agent = AgentConfig { value_samples: samples, ..AgentConfig::default() };
        let mut learner =
            Learner::new(agent, LearnerSetup { obs_spec: &spec(), action_dim: ACT, loaded_default: None, seed: 0 })
                .expect("learner");
        let batch =
            Batch::build(&refs, OBS, ACT, 0.99, learner.policy_selector(), learner.default_selector()).expect("batch");
        learner.update(&batch).expect("warm-up update");
        let t0 = Instant::now();
        let n = 5;
        for _ in 0..n {
            black_box(learner.update(&batch).expect("update"));
        }
        let per = t0.elapsed().as_secs_f64() / n as f64;
        let g = gflop(samples);
        println!(
            "learner[{name}, {threads} thread(s)]: {:.2} updates/s, {:.0} transitions/s, {g:.2} GFLOP/update, {:.1} GFLOP/s ({:.0}% of the ~{} GFLOP/s GEMM ceiling)",
            1.0 / per,
            (B * K) as f64 / per,
            g / per,
            100.0 * g / per / if threads > 1 { 185.0 } else { 90.0 },
            if threads > 1 { 185 } else { 90 }
        );
        group.bench_function(format!("update_{name}"), |b| {
            b.iter(|| black_box(learner.update(&batch).expect("update")))
        });
    }
    // Actor inference: batch of 1, the per-step cost of acting.
    let learner = Learner::new(
        AgentConfig::default(),
        LearnerSetup { obs_spec: &spec(), action_dim: ACT, loaded_default: None, seed: 0 },
    )
    .expect("learner");
    let actor = learner.actor();
    let obs = vec![0.1f32; OBS];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    group.sample_size(50);
    group.bench_function("actor_inference_batch1", |b| {
        b.iter(|| black_box(actor.act(&[&obs], &mut rng, false).expect("act")))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
