//! Env steps per second per walker on go-to-target, 1 and 2 threads (criterion prints
//! "thrpt" in env steps/s). The quadruped runs at dm_control's timesteps (control 0.025 s,
//! physics 0.005 s) so the figure compares with the dm_control anchor
//! (GoToTarget(Ant): 1355 steps/s/core incl. resets, `../shared/anchors/RESULTS.md`).
//!
//! `camera_steps`: the quadruped in the maze (11 × 11 cells, 8 apples) and in the walls corridor
//! with its egocentric camera at 32 × 32 and 64 × 64, one thread, at dm_control's timesteps
//! for those tasks (control 0.05 s, physics 0.005 s), beside `benches/anchors/vision_anchor.py`
//! (dm_control's Ant there, rendered by MuJoCo through OSMesa).

#![allow(clippy::unwrap_used)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use infoasym::envs::task_spec::{
    CameraConfig, ForageInMaze, GoToKTargets, RunThroughCorridor, TaskConfig, TaskSpec, WalkerKind,
};
use infoasym::envs::{PhysicsEnv, VecEnv};
use infoasym::spec::Env;
use rand::{Rng, SeedableRng};
use std::hint::black_box;

const STEPS: usize = 400;

fn spec(walker: WalkerKind) -> TaskSpec {
    let mut s = TaskSpec::new(walker, TaskConfig::GoToKTargets(GoToKTargets { num_targets: 1, ..Default::default() }));
    s.timing.control_dt = Some(0.025);
    s.timing.physics_dt = Some(0.005);
    s
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("env_steps");
    group.sample_size(10);
    for walker in WalkerKind::ALL {
        for threads in [1usize, 2] {
            let envs: Vec<PhysicsEnv> = (0..threads).map(|_| PhysicsEnv::new(&spec(walker)).expect("spec")).collect();
            let n_act = envs[0].action_spec().dim();
            let mut venv = VecEnv::new(envs, 0, threads);
            venv.reset();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
            group.throughput(Throughput::Elements((STEPS * threads) as u64));
            group.bench_function(format!("{}/{}threads", walker.name(), threads), |b| {
                b.iter(|| {
                    for _ in 0..STEPS {
                        let acts: Vec<Vec<f32>> =
                            (0..threads).map(|_| (0..n_act).map(|_| rng.random_range(-1.0..1.0)).collect()).collect();
                        black_box(venv.step(&acts).expect("valid actions"));
                    }
                })
            });
        }
    }
    group.finish();
}

fn camera_bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("camera_steps");
    group.sample_size(10);
    for (name, task) in [
        ("maze", TaskConfig::ForageInMaze(ForageInMaze::default())),
        ("corridor", TaskConfig::RunThroughCorridor(RunThroughCorridor::default())),
    ] {
        for side in [32usize, 64] {
            let mut spec = TaskSpec::new(WalkerKind::Quadruped, task.clone());
            spec.camera = Some(CameraConfig { width: side, height: side, ..CameraConfig::default() });
            let env = PhysicsEnv::new(&spec).expect("spec");
            let n_act = env.action_spec().dim();
            let mut venv = VecEnv::new(vec![env], 0, 1);
            venv.reset();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
            group.throughput(Throughput::Elements(STEPS as u64));
            group.bench_function(format!("quadruped_{name}/{side}x{side}"), |b| {
                b.iter(|| {
                    for _ in 0..STEPS {
                        let acts = vec![(0..n_act).map(|_| rng.random_range(-1.0..1.0)).collect::<Vec<f32>>()];
                        black_box(venv.step(&acts).expect("valid actions"));
                    }
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench, camera_bench);
criterion_main!(benches);
