//! Learned versus transferred defaults (the design card's third use), at a small seeded budget:
//! on the sparse quadruped transfer task, an agent regularised towards the shipped
//! `quadruped-gtt-proprio` default (frozen, or fine-tuned) against one that learns its default
//! from scratch. What a transferred walking default changes first is behaviour: KL[π ‖ π0]
//! pulls the young policy towards the default's gait, so it covers ground (and can stumble on a
//! target) while a policy regularised towards a default learned from scratch still stands
//! nearly still. The measure is the trained policy's distance covered with mean actions, which
//! is robust at a budget far below the one where returns separate (see the README's transfer
//! comparison for those).

#![allow(clippy::unwrap_used)]

mod common;

use infoasym::envs::{PhysicsEnv, TaskSpec};
use infoasym::learn::trainer::load_run;
use infoasym::spec::Env;

const EXPERIMENT: &str = "tasks/experiments/quadruped_3_targets_small.toml";
const TASK: &str = "tasks/quadruped/go_to_3_targets_small.toml";
const STEPS: &str = "3000";

/// Trains one seed with `extra` flags; returns the trained policy's mean-action distance covered
/// per episode on the transfer task.
fn distance_after_training(seed: u64, extra: &[&str]) -> f32 {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let seed_text = seed.to_string();
    let mut args = vec!["train", EXPERIMENT, "--seed", &seed_text, "--steps", STEPS, "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let (code, _, err) = common::infoasym(&args);
    assert_eq!(code, 0, "{err}");
    let spec = TaskSpec::load(std::path::Path::new(&format!("{}/{TASK}", env!("CARGO_MANIFEST_DIR")))).unwrap();
    let (_, policy, _) = load_run(&out, PhysicsEnv::new(&spec).unwrap().observation_spec()).unwrap();
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
    common::mean_distance_covered(&spec, 5, 500, |o| policy.act(&[o], &mut rng, true).unwrap().remove(0).action)
}

#[test]
fn a_transferred_walking_default_makes_the_early_policy_walk_a_learned_one_does_not() {
    let mut rows = Vec::new();
    for seed in 0..3 {
        let learned = distance_after_training(seed, &[]);
        let frozen =
            distance_after_training(seed, &["--default", "quadruped-gtt-proprio@^1", "--default-mode", "frozen"]);
        let finetuned =
            distance_after_training(seed, &["--default", "quadruped-gtt-proprio@^1", "--default-mode", "finetune"]);
        eprintln!(
            "seed {seed}: distance per episode learned {learned:.2} m, frozen {frozen:.2} m, fine-tuned {finetuned:.2} m"
        );
        rows.push((learned, frozen, finetuned));
    }
    // Measured when written (3k env steps, seeds 0-2): learned 0.35 / 0.22 / 0.31 m, frozen
    // 2.62 / 2.64 / 2.58 m, fine-tuned 4.14 / 2.81 / 1.63 m per 10 s episode. The assertion
    // asks for a third of the smallest gap, on every seed.
    for (seed, (learned, frozen, finetuned)) in rows.into_iter().enumerate() {
        assert!(frozen > 3.0 * learned && frozen > learned + 1.0, "seed {seed}: frozen {frozen} vs learned {learned}");
        assert!(
            finetuned > 2.0 * learned && finetuned > learned + 0.5,
            "seed {seed}: fine-tuned {finetuned} vs learned {learned}"
        );
    }
}
