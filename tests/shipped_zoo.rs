//! The defaults shipped in `zoo/` load, pass their hash, strict and compatibility checks, re-run
//! their recorded evaluation, and behave differently from a fresh (untrained) default.

#![allow(clippy::unwrap_used)]

mod common;

use infoasym::envs::{PhysicsEnv, TaskSpec};
use infoasym::learn::acting::Actor;
use infoasym::learn::networks::{GaussianPolicy, plain_device};
use infoasym::spec::Env;
use infoasym::zoo::{LocalZoo, Reference};
use std::process::Command;

#[test]
fn shipped_releases_verify_including_their_evaluation() {
    let out = Command::new(env!("CARGO_BIN_EXE_infoasym"))
        .args(["zoo", "verify", "--all", "--eval"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", String::from_utf8_lossy(&out.stderr));
    let line = |r: &str| text.lines().find(|l| l.starts_with(r)).unwrap_or_default().to_string();
    assert!(line("ball-gtt-proprio@2.0.0").contains("): verified"), "{text}");
    // 1.0.0 was trained on the spec-2 ball: intact and loadable, but not re-evaluable here.
    let old = line("ball-gtt-proprio@1.0.0");
    assert!(old.contains("sha256 and strict checks ok") && old.contains("evaluation not re-run"), "{text}");
    assert!(old.contains("spec version 2") && old.contains("spec version 3"), "{text}");
    // Every shipped release has a model card, and it describes this release's manifest.
    for l in text.lines().filter(|l| l.contains("sha256 and strict checks ok")) {
        assert!(l.contains("; card ok"), "{l}");
    }
}

#[test]
fn zoo_show_prints_the_card_and_zoo_list_what_each_release_does() {
    let (code, card, err) = common::infoasym(&["zoo", "show", "quadruped-gtt-proprio@2.0.0"]);
    assert_eq!(code, 0, "{err}");
    assert!(card.starts_with("---\nname: quadruped-gtt-proprio\nversion: 2.0.0\n"), "{card}");
    for section in
        ["## How it was made", "Reproduce:", "## Compatibility", "| `proprio` |", "```python", "## Known limitations"]
    {
        assert!(card.contains(section), "the card lacks {section:?}");
    }
    let (code, manifest, _) = common::infoasym(&["zoo", "show", "quadruped-gtt-proprio@2.0.0", "--manifest"]);
    assert_eq!(code, 0);
    assert!(manifest.starts_with("schema_version = 1"), "{manifest}");
    let (code, list, _) = common::infoasym(&["zoo", "list"]);
    assert_eq!(code, 0);
    let line = list.lines().find(|l| l.starts_with("quadruped-gtt-proprio  2.0.0")).unwrap_or_default();
    assert!(
        line.contains("go_to_moving_target") && line.contains("walks ") && line.contains(" m per episode"),
        "{list}"
    );
}

/// `infoasym train <experiment> --default <reference> --default-mode frozen` must be refused
/// (exit 2) before a run folder is written; returns stderr.
fn refused_as_default(experiment: &str, reference: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let args = ["train", experiment, "--steps", "200", "--default", reference, "--default-mode", "frozen", "--out"];
    let mut args: Vec<&str> = args.to_vec();
    args.push(out.to_str().unwrap());
    let (code, _, err) = common::infoasym(&args);
    assert_eq!(code, 2, "{err}");
    assert!(!out.exists(), "a run folder was written");
    err
}

#[test]
fn a_release_for_an_older_walker_is_refused_as_a_default_naming_both_spec_versions() {
    let err = refused_as_default("tasks/experiments/ball_shaped_small.toml", "ball-gtt-proprio@1.0.0");
    assert!(err.contains("ball-gtt-proprio@1.0.0") && err.contains("spec version 2"), "{err}");
    assert!(err.contains("spec version 3") && err.contains("retrain"), "{err}");
}

/// The shipped default `reference` and the source task it was trained on.
fn shipped_default(reference: &str) -> (TaskSpec, Actor, infoasym::spec::PolicyArchitecture) {
    let zoo = LocalZoo::open(format!("{}/zoo", env!("CARGO_MANIFEST_DIR")));
    let rel = zoo.load(&Reference::parse(reference).unwrap()).unwrap();
    let spec: TaskSpec = TaskSpec::parse(&toml::to_string(&rel.manifest.source_task).unwrap(), None).unwrap();
    let env = PhysicsEnv::new(&spec).unwrap();
    let arch = rel.manifest.architecture.policy.clone().unwrap();
    let sel = arch.layout.check_against(env.observation_spec()).unwrap();
    let dev = plain_device();
    let actor = Actor::new(&infoasym::learn::weights::load_policy(&arch, &rel.weights, &dev).unwrap(), sel)
        .with_normalization(rel.manifest.normalization.affine());
    (spec, actor, arch)
}

fn actor_return(spec: &TaskSpec, actor: &Actor) -> f32 {
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
    common::mean_return(spec, 8, 77, |o| actor.act(&[o], &mut rng, true).unwrap().remove(0).action)
}

fn actor_distance(spec: &TaskSpec, actor: &Actor) -> f32 {
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
    common::mean_distance_covered(spec, 8, 77, |o| actor.act(&[o], &mut rng, true).unwrap().remove(0).action)
}

#[test]
fn the_shipped_ball_default_alone_rolls_and_earns_more_than_a_fresh_one() {
    let (spec, trained, arch) = shipped_default("ball-gtt-proprio@^2");
    let env = PhysicsEnv::new(&spec).unwrap();
    let sel = arch.layout.check_against(env.observation_spec()).unwrap();
    let dev = plain_device();
    dev.seed(5);
    let fresh = Actor::new(&GaussianPolicy::new(&arch, &dev), sel);
    let (t, f) = (actor_return(&spec, &trained), actor_return(&spec, &fresh));
    eprintln!("shipped default alone: {t:.2}, fresh default: {f:.2}");
    let (dt, df) = (actor_distance(&spec, &trained), actor_distance(&spec, &fresh));
    eprintln!("distance covered: shipped {dt:.2} m, fresh {df:.2} m");
    // Measured when 2.0.0 shipped (spec-3 ball), on these 8 episodes: return 14.31 vs 10.23,
    // distance covered 3.02 m vs 1.03 m. The default sees no target; what it learned is to
    // roll and turn, which covers ground and earns more of the dense reward than a fresh one.
    assert!(dt > 2.0 * df && dt > df + 1.0, "shipped default covers {dt} m vs fresh default {df} m");
    assert!(t > f * 1.2, "shipped default {t} vs fresh default {f}");
}

/// Distance covered per episode by the shipped default `reference` alone (mean actions) and by
/// uniformly random actions, on the default's source task.
fn walked_versus_random(reference: &str) -> (f32, f32) {
    let (spec, trained, _) = shipped_default(reference);
    let walked = actor_distance(&spec, &trained);
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(3);
    let random = common::mean_distance_covered(&spec, 8, 77, |_| {
        (0..8).map(|_| rand::Rng::random_range(&mut rng, -1.0f32..1.0)).collect()
    });
    eprintln!("{reference} alone covers {walked:.2} m per episode, a random policy {random:.2} m");
    (walked, random)
}

#[test]
fn the_shipped_quadruped_default_alone_walks_further_than_a_random_policy() {
    let (walked, random) = walked_versus_random("quadruped-gtt-proprio@^1");
    assert!(walked > 1.5 * random && walked > random + 1.0, "default {walked} m vs random {random} m");
}

#[test]
fn the_go_to_moving_target_default_alone_walks_much_further_than_a_random_policy() {
    // Measured when 2.0.0 shipped (`zoo behaviour`, 30 episodes of 15 s): 19.4 m against 6.1 m.
    let (walked, random) = walked_versus_random("quadruped-gtt-proprio@^2");
    assert!(walked > 2.0 * random && walked > random + 4.0, "default {walked} m vs random {random} m");
}

#[test]
fn a_quadruped_default_is_refused_on_the_ball() {
    let err = refused_as_default("tasks/experiments/ball_shaped_small.toml", "quadruped-gtt-proprio@^1");
    assert!(err.contains("quadruped-gtt-proprio@1.0.0") && err.contains("`quadruped`"), "{err}");
    assert!(err.contains("`jumping_ball`"), "{err}");
}

#[test]
fn the_shipped_box_default_alone_moves_the_box_more_than_a_random_policy() {
    let (spec, trained, _) = shipped_default("quadruped-mb-box@^1");
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
    let moved =
        common::mean_box_displacement(&spec, 10, 77, |o| trained.act(&[o], &mut rng, true).unwrap().remove(0).action);
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(3);
    let random = common::mean_box_displacement(&spec, 10, 77, |_| {
        (0..8).map(|_| rand::Rng::random_range(&mut rng, -1.0f32..1.0)).collect()
    });
    eprintln!("box default alone moves the box {moved:.3} m per episode, a random policy {random:.3} m");
    assert!(moved > 2.0 * random && moved > random + 0.05, "default {moved} m vs random {random} m");
}

#[test]
fn a_box_default_is_refused_on_a_task_without_a_box() {
    let err = refused_as_default("tasks/experiments/quadruped_3_targets_small.toml", "quadruped-mb-box@^1");
    assert!(err.contains("quadruped-mb-box@1.0.0") && err.contains("box"), "{err}");
}

#[test]
fn zoo_behaviour_lets_the_walking_default_act_sampled_and_blind_on_a_transfer_target() {
    // What the KL pulls a regularised policy towards: the default's full distribution, on the
    // go-to-one-of-3 task it never saw (blind to which target is commanded).
    let (code, out, err) = common::infoasym(&[
        "zoo",
        "behaviour",
        "quadruped-gtt-proprio@^2",
        "--sampled",
        "--task",
        "tasks/quadruped/go_to_3_targets_small.toml",
        "--episodes",
        "4",
    ]);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<serde_json::Value> = out.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 2, "{out}");
    assert_eq!(lines[0]["actions"], "sampled");
    assert_eq!(lines[0]["task"], "tasks/quadruped/go_to_3_targets_small.toml");
    assert_eq!(lines[1]["policy"], "random");
    let (walked, random) = (lines[0]["mean_distance"].as_f64().unwrap(), lines[1]["mean_distance"].as_f64().unwrap());
    // Measured (20 episodes): sampled 8.2 m, mean actions 9.7 m, random 4.1 m.
    assert!(walked > random + 2.0, "sampled default {walked} m vs random {random} m");
    // A task the default cannot read is refused, not evaluated.
    let (code, _, err) = common::infoasym(&[
        "zoo",
        "behaviour",
        "quadruped-gtt-proprio@^2",
        "--task",
        "tasks/jumping_ball/go_to_target_small.toml",
    ]);
    assert_eq!(code, 2, "{err}");
}

/// The manifest schema grew optional fields for categorical defaults (`environment`,
/// `architecture.categorical`); every shipped manifest still reads, and writes back to exactly
/// its own bytes, so its recorded sha256 (the index's, the card's) is unchanged.
#[test]
fn shipped_manifests_round_trip_byte_for_byte() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("zoo");
    let mut seen = 0;
    for name in std::fs::read_dir(&root).unwrap() {
        let name = name.unwrap().path();
        if !name.is_dir() {
            continue;
        }
        for version in std::fs::read_dir(&name).unwrap() {
            let path = version.unwrap().path().join("manifest.toml");
            if !path.exists() {
                continue;
            }
            let text = std::fs::read_to_string(&path).unwrap();
            let m = infoasym::zoo::manifest::Manifest::parse(&text, "shipped").unwrap();
            assert!(m.walker.is_some() && m.environment.is_none() && m.architecture.categorical.is_none());
            assert_eq!(m.to_toml().unwrap(), text, "{}", path.display());
            seen += 1;
        }
    }
    assert!(seen >= 3, "the shipped zoo has its releases");
}
