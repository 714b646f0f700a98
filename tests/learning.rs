//! The learner learns on real physics: the jumping ball, dense go-to-target on a 4 × 4 m area,
//! small networks, the paper's method (KL-regularised towards a learned proprioceptive default),
//! 16k environment steps (about 1.5 minutes on 2 cores). The trained policy, acting with mean
//! actions, must clearly beat the random policy on the same evaluation episodes.
//!
//! Measured on the spec-3 (dm_control-actuated) ball, seed 0: trained 55.0, random 17.0 (mean
//! return over 10 evaluation episodes, `infoasym eval` / `env rollout`); seed 1 reached 67.9.

#![allow(clippy::unwrap_used)]

use infoasym::envs::{PhysicsEnv, TaskSpec};
use infoasym::evaluation::{evaluate, evaluate_random};
use infoasym::learn::run::folder::load_run;
use infoasym::pipeline::TrainJob;
use infoasym::spec::Env;

#[test]
fn kl_regularised_learner_beats_random_on_the_jumping_ball() {
    let root = env!("CARGO_MANIFEST_DIR");
    let dir = tempfile::tempdir().unwrap();
    // Exactly what `infoasym train tasks/experiments/ball_shaped_small.toml --seed 0` runs.
    let job = TrainJob {
        out: Some(dir.path().to_path_buf()),
        seed: Some(0),
        registry: format!("{root}/zoo"),
        ..TrainJob::new(format!("{root}/tasks/experiments/ball_shaped_small.toml"))
    };
    job.prepare().unwrap().train(None).unwrap();
    let spec =
        TaskSpec::load(std::path::Path::new(&format!("{root}/tasks/jumping_ball/go_to_target_small.toml"))).unwrap();
    let probe = PhysicsEnv::new(&spec).unwrap();
    let (_, policy, _) = load_run(dir.path(), probe.observation_spec()).unwrap();
    let trained = evaluate(&spec, &policy, None, 10, 1000, None).unwrap().mean_return;
    let random = evaluate_random(&spec, probe.action_spec().dim(), 10, 1000).unwrap().mean_return;
    assert!(trained > 2.0 * random && trained > random + 15.0, "trained {trained} vs random {random}");
}
