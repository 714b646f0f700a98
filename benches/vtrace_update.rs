//! One V-trace learner update at the experiment's sizes (criterion's time per update; "thrpt"
//! in transitions/s): B = 16 unrolls of T = 20 steps (21 observations) of the first-person
//! maze at 32 × 32 RGB with 648 and with 9 actions, the agent ResNet (8, 16, 16; one block per
//! stage; 128 features) → LSTM 128 → logits and value, a vector default, V-trace, Adam. Beside
//! `benches/anchors/vtrace_anchor.py` (the same update in JAX with rlax's V-trace, one core):
//! `RAYON_NUM_THREADS=1 taskset -c 0 cargo bench --bench vtrace_update`.

#![allow(clippy::unwrap_used)]

/// The binary's allocator (see `cli/main.rs`), so that the bench times the path training runs.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

use burn::tensor::Device;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use infoasym::envs::first_person::{ActionSet, FirstPersonMaze, MazeTaskSpec};
use infoasym::learn::impala::actor::{Actors, Discrete, VtraceEnv};
use infoasym::learn::impala::config::{DefaultConfig, DefaultKind, ImpalaConfig};
use infoasym::learn::impala::learning::ImpalaLearner;
use infoasym::learn::impala::trainer::{build_networks, head_for};
use infoasym::learn::packing::ObsPacking;
use infoasym::spec::InfoSet;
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
        let config = ImpalaConfig {
            default: DefaultConfig { kind: DefaultKind::Vector, info: vec![], hidden: 64 },
            ..ImpalaConfig::default()
        };
        let envs: Vec<Discrete<FirstPersonMaze>> =
            (0..config.batch).map(|_| Discrete(FirstPersonMaze::new(task.clone()).unwrap())).collect();
        let obs = envs[0].observation_spec().clone();
        let head = head_for(envs[0].action_space(), &config);
        let actions = head.outputs();
        let ps = InfoSet::new(config.policy_info.iter().copied()).unwrap().resolve(&obs).unwrap();
        let ds = InfoSet::empty().resolve(&obs).unwrap();
        let device = Device::flex().autodiff();
        let (agent, default) = build_networks(&config, &obs, actions, 0, &device).unwrap();
        let mut learner = ImpalaLearner::new(
            config.clone(),
            agent,
            default,
            head,
            ObsPacking::of(&obs),
            ps.clone(),
            ds.clone(),
            device,
        );
        let mut actors = Actors::new(envs, head, 0, config.lstm_hidden, None, ps, ds);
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
