//! `infoasym zoo ...` and the `--default` resolution used by `train`.

use crate::flags::ZooCommand;
use anyhow::{Context, bail};
use infoasym::defaults::{Registry, check_walker_definition};
use infoasym::evaluation::{evaluate, evaluate_random, evaluate_sampled};
use infoasym::publish::{ReleaseRequest, manifest_for_run};
use infoasym::verification::{EvaluationReplay, default_actor, replay_evaluation, source_task};
use infoasym_envs::{PhysicsEnv, TaskSpec};
use infoasym_zoo::store::PublishOutcome;
use infoasym_zoo::{LocalZoo, Reference};
use std::path::PathBuf;
use std::process::ExitCode;

/// Runs a `zoo` subcommand.
pub fn run(cmd: ZooCommand) -> anyhow::Result<ExitCode> {
    match cmd {
        ZooCommand::List { zoo } => {
            let index = Registry::open(&zoo.registry, &zoo.cache)?.index()?;
            println!("{:<20} {:<10} {:<14} {:<16} sha256", "name", "version", "walker", "info set");
            for r in &index.releases {
                println!("{:<20} {:<10} {:<14} {:<16} {}", r.name, r.version, r.walker, r.info_set, r.sha256);
            }
            Ok(ExitCode::SUCCESS)
        }
        ZooCommand::Show { reference, zoo } => {
            let rel = Registry::open(&zoo.registry, &zoo.cache)?.load(&Reference::parse(&reference)?)?;
            print!("{}", rel.manifest.to_toml()?);
            Ok(ExitCode::SUCCESS)
        }
        ZooCommand::Verify { reference, all, eval, zoo } => verify(reference, all, eval, &zoo.registry, &zoo.cache),
        ZooCommand::Publish(args) => publish(args),
        ZooCommand::Pull { reference, registry, cache } => {
            let rel = Registry::open(&registry, &cache)?.load(&Reference::parse(&reference)?)?;
            println!("pulled {}@{} (sha256 {}), verified", rel.release.name, rel.release.version, rel.release.sha256);
            Ok(ExitCode::SUCCESS)
        }
        ZooCommand::Infer { reference, obs, zoo } => {
            let rel = Registry::open(&zoo.registry, &zoo.cache)?.load(&Reference::parse(&reference)?)?;
            let obs: Vec<f32> = serde_json::from_str(&obs).context("--obs must be a JSON array of numbers")?;
            let (mean, std) = infoasym_zoo::infer::infer(&rel.manifest, &rel.tensors, &obs)?;
            println!("{}", serde_json::json!({ "mean": mean, "std": std }));
            Ok(ExitCode::SUCCESS)
        }
        ZooCommand::Behaviour { reference, episodes, seed, sampled, task, zoo } => {
            behaviour(&reference, &BehaviourProtocol { episodes, seed, sampled, task }, &zoo.registry, &zoo.cache)
        }
        ZooCommand::Alias { name, alias, version, to } => {
            let zoo = LocalZoo::open(&to);
            zoo.set_alias(&name, &alias, &version, &now())?;
            println!("{name}@{alias} -> {version}");
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// How `zoo behaviour` lets the default act.
struct BehaviourProtocol {
    episodes: usize,
    seed: u64,
    sampled: bool,
    task: Option<PathBuf>,
}

/// `zoo behaviour`: the release's default alone versus random actions, as JSON lines.
fn behaviour(
    reference: &str,
    protocol: &BehaviourProtocol,
    registry: &str,
    cache: &Option<PathBuf>,
) -> anyhow::Result<ExitCode> {
    let (episodes, seed) = (protocol.episodes, protocol.seed);
    let rel = Registry::open(registry, cache)?.load(&Reference::parse(reference)?)?;
    let task = match &protocol.task {
        Some(path) => TaskSpec::load(path)?,
        None => source_task(&rel.manifest)?,
    };
    check_walker_definition(&rel, PhysicsEnv::new(&task)?.walker_def())?;
    let actor = default_actor(&rel, &task)?;
    let alone = if protocol.sampled {
        evaluate_sampled(&task, &actor, episodes, seed)?
    } else {
        evaluate(&task, &actor, None, episodes, seed, None)?
    };
    let action_dim = rel.manifest.architecture.policy.action_dim;
    let random = evaluate_random(&task, action_dim, episodes, seed)?;
    let name = format!("{}@{}", rel.release.name, rel.release.version);
    let actions = if protocol.sampled { "sampled" } else { "mean" };
    let task_name = protocol.task.as_ref().map_or("source task".to_string(), |p| p.display().to_string());
    for (policy, acts, rep) in [(name.as_str(), actions, &alone), ("random", "uniform", &random)] {
        println!(
            "{}",
            serde_json::json!({
                "policy": policy,
                "actions": acts,
                "task": task_name,
                "episodes": rep.episodes,
                "mean_return": rep.mean_return,
                "success_rate": rep.success_rate,
                "mean_distance": rep.mean_distance,
                "mean_box_displacement": rep.mean_box_displacement,
                "box_touched_rate": rep.box_touched_rate,
            })
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn now() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    format!("{secs}")
}

fn verify(
    reference: Option<String>,
    all: bool,
    eval: bool,
    registry: &str,
    cache: &Option<PathBuf>,
) -> anyhow::Result<ExitCode> {
    let reg = Registry::open(registry, cache)?;
    let refs: Vec<Reference> = match (reference, all) {
        (Some(r), false) => vec![Reference::parse(&r)?],
        (None, true) => reg
            .index()?
            .releases
            .iter()
            .map(|r| Reference::parse(&format!("{}@{}", r.name, r.version)))
            .collect::<Result<_, _>>()?,
        _ => bail!("give a reference or --all"),
    };
    let (mut failed, mut superseded) = (0, 0);
    for r in refs {
        match reg.load(&r) {
            Ok(rel) => {
                print!("{}@{}: sha256 and strict checks ok", rel.release.name, rel.release.version);
                if eval {
                    match replay_evaluation(&rel)? {
                        EvaluationReplay::Superseded(why) => {
                            println!("; evaluation not re-run: {why}");
                            superseded += 1;
                            continue;
                        }
                        replay @ EvaluationReplay::Replayed { replayed, recorded, tolerance } => {
                            let ok = replay.verified() == Some(true);
                            print!(
                                "; eval {replayed} (recorded {recorded}, |diff| {:.4}, tolerance {tolerance}): {}",
                                (replayed - recorded).abs(),
                                if ok { "verified" } else { "MISMATCH" }
                            );
                            failed += usize::from(!ok);
                        }
                    }
                }
                println!();
            }
            Err(e) => {
                println!("{r}: FAILED: {e:#}");
                failed += 1;
            }
        }
    }
    if superseded > 0 {
        eprintln!(
            "{superseded} release(s) were trained on an older walker definition: integrity verified, evaluation not re-run"
        );
    }
    if failed > 0 {
        eprintln!("{failed} release(s) failed verification");
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

fn publish(args: crate::flags::PublishArgs) -> anyhow::Result<ExitCode> {
    let request = ReleaseRequest {
        name: &args.name,
        version: &args.version,
        description: &args.description,
        evaluation_episodes: args.eval_episodes,
    };
    let (manifest, weights) = manifest_for_run(&args.run_dir, &request)?;
    let outcome = match Registry::open(&args.to, &args.cache)? {
        Registry::Local(z) => z.publish(&manifest, &weights)?,
        Registry::Remote(z) => z.publish(&manifest, &weights)?,
    };
    match outcome {
        PublishOutcome::Published => println!(
            "published {}@{} to {} (sha256 {})",
            manifest.name, manifest.version, args.to, manifest.weights.sha256
        ),
        PublishOutcome::AlreadyPresent => {
            println!("{}@{} is already published with these bytes; nothing changed", manifest.name, manifest.version)
        }
    }
    Ok(ExitCode::SUCCESS)
}
