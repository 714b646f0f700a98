//! Learned versus transferred defaults (the design card's third use), at a small seeded budget:
//! on the sparse quadruped transfer tasks, an agent regularised towards a shipped default
//! (frozen, or fine-tuned) against one that learns its default from scratch.
//!
//! Go-to-one-of-3-targets with `quadruped-gtt-proprio`: What a transferred walking default changes first is behaviour: KL[π ‖ π0]
//! pulls the young policy towards the default's gait, so it covers ground (and can stumble on a
//! target) while a policy regularised towards a default learned from scratch still stands
//! nearly still. The measure is the trained policy's distance covered with mean actions, which
//! is robust at a budget far below the one where returns separate (see the README's transfer
//! comparison for those).

#![allow(clippy::unwrap_used)]

mod common;

use infoasym::envs::{PhysicsEnv, TaskSpec};
use infoasym::learn::run::folder::load_run;
use infoasym::spec::Env;

const EXPERIMENT: &str = "tasks/experiments/quadruped_3_targets_small.toml";
const TASK: &str = "tasks/quadruped/go_to_3_targets_small.toml";
const BOX_EXPERIMENT: &str = "tasks/experiments/quadruped_box_and_go_small.toml";
const BOX_TASK: &str = "tasks/quadruped/move_box_and_go_small.toml";
const STEPS: &str = "3000";
/// The seeds the walking test trains and asserts on, every one of them.
const SEEDS: std::ops::Range<u64> = 0..5;

/// What is measured on the trained policy (mean actions, 5 episodes).
#[derive(Clone, Copy)]
enum Measure {
    /// Path length of the walker per episode.
    Distance,
    /// Displacement of the box per episode.
    BoxDisplacement,
}

/// Trains one seed of `experiment` with `extra` flags; returns `measure` of the trained policy
/// with mean actions on `task`.
fn after_training(experiment: &str, task: &str, measure: Measure, seed: u64, extra: &[&str]) -> f32 {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let seed_text = seed.to_string();
    let mut args = vec!["train", experiment, "--seed", &seed_text, "--steps", STEPS, "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let (code, _, err) = common::infoasym(&args);
    assert_eq!(code, 0, "{err}");
    let spec = TaskSpec::load(std::path::Path::new(&format!("{}/{task}", env!("CARGO_MANIFEST_DIR")))).unwrap();
    let (_, policy, _) = load_run(&out, PhysicsEnv::new(&spec).unwrap().observation_spec()).unwrap();
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
    let act = |o: &[f32]| policy.act(&[o], &mut rng, true).unwrap().remove(0).action;
    match measure {
        Measure::Distance => common::mean_distance_covered(&spec, 5, 500, act),
        Measure::BoxDisplacement => common::mean_box_displacement(&spec, 5, 500, act),
    }
}

fn distance_after_training(seed: u64, extra: &[&str]) -> f32 {
    after_training(EXPERIMENT, TASK, Measure::Distance, seed, extra)
}

#[test]
fn a_transferred_walking_default_makes_the_early_policy_walk_a_learned_one_does_not() {
    let mut rows = Vec::new();
    for seed in SEEDS {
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
    // Measured 2026-12-18 (3k env steps, seeds 0-4, metres per 10 s episode): learned 0.27 /
    // 0.27 / 0.26 / 2.57 / 0.29, frozen 1.70 / 3.91 / 4.58 / 3.14 / 3.52, fine-tuned 1.59 /
    // 4.68 / 2.78 / 1.94 / 3.62. A learned default leaves the young policy standing on four seeds
    // of five (seed 3's policy walks by itself); a frozen walking default pulls it along on every
    // seed (gap ≥ 0.57 m); a fine-tuned one, distilled towards the young policy from the first
    // update, has let go on some seeds (3: 0.63 m behind learned) and is ahead on the others.
    let col = |f: fn(&(f32, f32, f32)) -> f32| rows.iter().map(|r| f64::from(f(r))).collect::<Vec<f64>>();
    let (learned, frozen, finetuned) = (col(|r| r.0), col(|r| r.1), col(|r| r.2));
    let iqm = infoasym::statistics::iqm;
    // Frozen: ahead on every seed by half the smallest measured gap, and its interquartile mean
    // (robust to a seed like 3) over four times the learned arm's (measured 3.52 against 0.28).
    for (seed, (l, f)) in learned.iter().zip(&frozen).enumerate() {
        assert!(f > &(l + 0.25), "seed {seed}: frozen {f} vs learned {l}");
    }
    assert!(iqm(&frozen) > 4.0 * iqm(&learned), "IQM frozen {} vs learned {}", iqm(&frozen), iqm(&learned));
    // Fine-tuned: over every seed, the paired gain exceeds twice its standard error (measured
    // 2.19 m against 0.87 m: the spread between seeds is what the margin is made of), and the
    // interquartile mean is over four times the learned arm's (measured 2.78 against 0.28).
    let gain: Vec<f64> = finetuned.iter().zip(&learned).map(|(a, b)| a - b).collect();
    let mean = gain.iter().sum::<f64>() / gain.len() as f64;
    let sd = (gain.iter().map(|g| (g - mean).powi(2)).sum::<f64>() / (gain.len() - 1) as f64).sqrt();
    let se = sd / (gain.len() as f64).sqrt();
    assert!(mean > 2.0 * se, "fine-tuned − learned: mean {mean:.2} m, standard error {se:.2} m ({gain:?})");
    assert!(iqm(&finetuned) > 4.0 * iqm(&learned), "IQM fine-tuned {} vs learned {}", iqm(&finetuned), iqm(&learned));
}

/// Move-box-and-go with `quadruped-mb-box`: the box-aware default pulls the young policy towards
/// approaching and nudging the box (the default alone displaces it ~0.2 m per episode, random
/// actions ~0.03 m), while a policy regularised towards a default learned from scratch barely
/// moves and so barely touches the box.
#[test]
fn a_transferred_box_default_makes_the_early_policy_move_the_box_a_learned_one_does_not() {
    let mut rows = Vec::new();
    for seed in 0..3 {
        let moved = |extra: &[&str]| after_training(BOX_EXPERIMENT, BOX_TASK, Measure::BoxDisplacement, seed, extra);
        let learned = moved(&[]);
        let frozen = moved(&["--default", "quadruped-mb-box@^1", "--default-mode", "frozen"]);
        eprintln!("seed {seed}: box displacement per episode learned {learned:.3} m, frozen mb-box {frozen:.3} m");
        rows.push((learned, frozen));
    }
    // Measured when written (3k env steps, seeds 0-2): learned 0.000 / 0.000 / 0.000 m, frozen
    // 0.155 / 0.259 / 0.571 m per 20 s episode. The assertion asks for a third of the smallest gap.
    for (seed, (learned, frozen)) in rows.into_iter().enumerate() {
        assert!(frozen > 2.0 * learned && frozen > learned + 0.05, "seed {seed}: frozen {frozen} vs learned {learned}");
    }
}
