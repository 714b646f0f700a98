//! The learner learns on real physics: the jumping ball, dense go-to-target on a 4 × 4 m area,
//! small networks, the paper's method (KL-regularised towards a learned proprioceptive default),
//! 16k environment steps (about 1.5 minutes on 2 cores). The trained policy, acting with mean
//! actions, must clearly beat the random policy on the same evaluation episodes.
//!
//! Measured on the spec-3 (dm_control-actuated) ball, seed 0: trained 55.0, random 17.0 (mean
//! return over 10 evaluation episodes, `infoasym eval` / `env rollout`); seed 1 reached 67.9.

#![allow(clippy::unwrap_used)]

mod common;

use common::mean_return;
use infoasym::envs::{PhysicsEnv, TaskSpec};
use infoasym::learn::trainer::{TrainRequest, load_run, train};
use infoasym::learn::{AgentConfig, RunConfig};
use infoasym::spec::Env;
use rand::{Rng, SeedableRng};
use serde::Deserialize;

#[derive(Deserialize)]
struct Experiment {
    agent: AgentConfig,
    run: RunConfig,
}

#[test]
fn kl_regularised_learner_beats_random_on_the_jumping_ball() {
    let root = env!("CARGO_MANIFEST_DIR");
    let exp: Experiment =
        toml::from_str(&std::fs::read_to_string(format!("{root}/tasks/experiments/ball_shaped_small.toml")).unwrap())
            .unwrap();
    let spec =
        TaskSpec::load(std::path::Path::new(&format!("{root}/tasks/jumping_ball/go_to_target_small.toml"))).unwrap();
    let mut run = exp.run.clone();
    run.seed = 0;
    let dir = tempfile::tempdir().unwrap();
    let envs = (0..run.actors).map(|_| PhysicsEnv::new(&spec).unwrap()).collect();
    train(TrainRequest {
        agent: exp.agent,
        run,
        envs,
        out: dir.path().to_path_buf(),
        resume: false,
        loaded_default: None,
        provenance: serde_json::json!({}),
        stop_after_rounds: None,
        on_round: None,
    })
    .unwrap();
    let probe = PhysicsEnv::new(&spec).unwrap();
    let (_, policy, _) = load_run(dir.path(), probe.observation_spec()).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let trained = mean_return(&spec, 10, 1000, |o| policy.act(&[o], &mut rng, true).unwrap().remove(0).action);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    let random = mean_return(&spec, 10, 1000, |_| (0..3).map(|_| rng.random_range(-1.0..1.0)).collect());
    assert!(trained > 2.0 * random && trained > random + 15.0, "trained {trained} vs random {random}");
}
