//! One V-trace learner update at the experiment's sizes (criterion's time per update; "thrpt"
//! in transitions/s): B = 16 unrolls of T = 20 steps (21 observations) of the first-person
//! maze at 32 × 32 RGB with 648 and with 9 actions, the agent ResNet (8, 16, 16; one block per
//! stage; 128 features) → LSTM 128 → logits and value, a vector default, V-trace, Adam —
//! built by `vtrace::builder::build`, as training runs are. Beside
//! `benches/anchors/vtrace_anchor.py` (the same update in JAX with rlax's V-trace, one core):
//! `RAYON_NUM_THREADS=1 taskset -c 0 cargo bench --bench vtrace_update`.

#![allow(clippy::unwrap_used)]

/// The binary's allocator (see `cli/main.rs`), so that the bench times the path training runs.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use infoasym::envs::first_person::{ActionSet, FirstPersonMaze, MazeTaskSpec};
use infoasym::learn::vtrace::actor::Discrete;
use infoasym::learn::vtrace::builder::{Built, build};
use infoasym::learn::vtrace::config::{DefaultConfig, DefaultKind, VtraceConfig};
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group(format!("vtrace_update_{}threads", rayon::current_num_threads()));
    group.sample_size(10).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(8));
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for set in [ActionSet::Lab648, ActionSet::Human9] {
        let mut task = MazeTaskSpec::load(&root.join("tasks/first_person/explore_goal_locations_small.toml")).unwrap();
        task.action_set = set;
        let config = VtraceConfig {
            default: DefaultConfig { kind: DefaultKind::Vector, info: vec![], hidden: 64 },
            ..VtraceConfig::default()
        };
        let envs: Vec<Discrete<FirstPersonMaze>> =
            (0..config.batch).map(|_| Discrete(FirstPersonMaze::new(task.clone()).unwrap())).collect();
        let Built { mut learner, mut actors, head, .. } = build(&config, envs, 0, None).unwrap();
        let actions = head.outputs();
        let (unroll, _) = actors.unroll(&learner.agent(), learner.default_net().as_ref(), config.unroll).unwrap();
        group.throughput(Throughput::Elements((config.unroll * config.batch) as u64));
        group.bench_function(format!("update/{actions}_actions"), |b| {
            b.iter(|| black_box(learner.update(&unroll).unwrap()))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
