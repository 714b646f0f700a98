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
    assert!(text.matches("verified").count() >= 1, "{text}");
}

fn actor_return(spec: &TaskSpec, actor: &Actor) -> f32 {
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
    common::mean_return(spec, 8, 77, |o| actor.act(&[o], &mut rng, true).unwrap().remove(0).action)
}

#[test]
fn the_shipped_ball_default_alone_moves_towards_targets_a_fresh_one_does_not() {
    let zoo = LocalZoo::open(format!("{}/zoo", env!("CARGO_MANIFEST_DIR")));
    let rel = zoo.load(&Reference::parse("ball-gtt-proprio@^1").unwrap()).unwrap();
    let spec: TaskSpec = TaskSpec::parse(&toml::to_string(&rel.manifest.source_task).unwrap(), None).unwrap();
    let env = PhysicsEnv::new(&spec).unwrap();
    let arch = &rel.manifest.architecture.policy;
    let sel = arch.layout.check_against(env.observation_spec()).unwrap();
    let dev = plain_device();
    let trained =
        Actor::new(infoasym::learn::weights::load_policy(arch, &rel.weights, &dev).unwrap(), sel.clone(), dev.clone());
    dev.seed(5);
    let fresh = Actor::new(GaussianPolicy::new(arch, &dev), sel, dev.clone());
    let (t, f) = (actor_return(&spec, &trained), actor_return(&spec, &fresh));
    eprintln!("shipped default alone: {t:.2}, fresh default: {f:.2}");
    // Measured when shipped: 18.69 vs 12.12 on these 8 episodes. The default sees no target, yet
    // its average behaviour (rolling, turning) earns more of the dense reward than a fresh one.
    assert!(t > f * 1.3 && t > f + 5.0, "shipped default {t} vs fresh default {f}");
}
