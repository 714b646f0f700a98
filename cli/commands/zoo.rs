//! `infoasym zoo ...` and the `--default` resolution used by `train`.

use crate::flags::ZooCommand;
use anyhow::bail;
use infoasym::defaults::{Registry, check_walker_definition};
use infoasym::evaluation::{evaluate, evaluate_random, evaluate_sampled};
use infoasym::release::card::check_card;
use infoasym::release::gaussian::{ReleaseRequest, default_actor, manifest_for_run, source_task};
use infoasym::release::{EvaluationReplay, Family, render_card, replay_evaluation};
use infoasym_envs::{PhysicsEnv, TaskSpec};
use infoasym_zoo::store::PublishOutcome;
use infoasym_zoo::{LocalZoo, Reference};
use std::path::PathBuf;
use std::process::ExitCode;

/// Runs a `zoo` subcommand.
pub fn run(cmd: ZooCommand) -> anyhow::Result<ExitCode> {
    match cmd {
        ZooCommand::List { zoo } => list(&zoo.registry, &zoo.cache),
        ZooCommand::Show { reference, manifest, zoo } => {
            let registry = Registry::open(&zoo.registry, &zoo.cache)?;
            let rel = registry.load(&Reference::parse(&reference)?)?;
            let card = match &registry {
                Registry::Local(z) if !manifest => z.card(&rel.release)?,
                _ => None,
            };
            match card {
                Some(card) => print!("{card}"),
                None => print!("{}", rel.manifest.to_toml()?),
            }
            Ok(ExitCode::SUCCESS)
        }
        ZooCommand::Card { reference, all, to } => write_cards(reference, all, &to),
        ZooCommand::Verify { reference, all, eval, zoo } => verify(reference, all, eval, &zoo.registry, &zoo.cache),
        ZooCommand::Publish(args) => publish(args),
        ZooCommand::Pull { reference, registry, cache } => {
            let rel = Registry::open(&registry, &cache)?.load(&Reference::parse(&reference)?)?;
            println!(
                "pulled {}@{} (sha256 {}), verified; {}",
                rel.release.name,
                rel.release.version,
                rel.release.sha256,
                rel.signer.describe()
            );
            Ok(ExitCode::SUCCESS)
        }
        ZooCommand::Keygen { out, name, unencrypted } => {
            let password = if unencrypted {
                None
            } else {
                match std::env::var(infoasym_zoo::signing::PASSWORD_ENV) {
                    Ok(p) if !p.is_empty() => Some(p),
                    _ => Some(ask_new_password()?),
                }
            };
            let made = infoasym_zoo::signing::keygen(&out, &name, password)?;
            println!(
                "key {} written: secret {} (keep it out of every repository), public {}",
                made.id,
                made.secret.display(),
                made.public.display()
            );
            println!(
                "trust it: copy {} into a zoo's trusted_keys/, or pass --trust {}",
                made.public.display(),
                made.public.display()
            );
            Ok(ExitCode::SUCCESS)
        }
        ZooCommand::Sign { reference, all, key, to } => sign(reference, all, &key, &to),
        ZooCommand::Infer { reference, obs, previous_actions, previous_rewards, image, zoo } => {
            let rel = Registry::open(&zoo.registry, &zoo.cache)?.load(&Reference::parse(&reference)?)?;
            let input = infoasym::release::InferInput { obs, previous_actions, previous_rewards, image };
            println!("{}", infoasym::release::infer(&rel, &input)?);
            Ok(ExitCode::SUCCESS)
        }
        ZooCommand::Behaviour { reference, episodes, seed, sampled, task, html, zoo } => {
            behaviour(&reference, &BehaviourProtocol { episodes, seed, sampled, task, html }, &zoo.registry, &zoo.cache)
        }
        ZooCommand::Alias { name, alias, version, to } => {
            let zoo = LocalZoo::open(&to);
            zoo.set_alias(&name, &alias, &version, &now())?;
            println!("{name}@{alias} -> {version}");
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// `zoo list`: one line per release a person can scan. A local zoo's lines add each release's
/// source task and, from its card, what it does alone; a remote index has neither.
fn list(registry: &str, cache: &Option<PathBuf>) -> anyhow::Result<ExitCode> {
    let registry = Registry::open(registry, cache)?;
    let index = registry.index()?;
    println!(
        "{:<22} {:<8} {:<13} {:<12} {:<24} acting alone (mean actions)",
        "name", "version", "walker", "info set", "source task"
    );
    for r in &index.releases {
        let (task, alone) = match &registry {
            Registry::Local(z) => {
                let rel = z.load_release(r)?;
                let t = &rel.manifest.source_task;
                // A walker's task file names `task.kind`; a maze task file names `task` itself.
                let kind = t.get("task").and_then(|t| t.get("kind").or(Some(t))).and_then(|k| k.as_str());
                let alone = match Family::of(&rel.manifest)? {
                    Family::Categorical(_) => {
                        format!("return {:.2} (sampled actions)", rel.manifest.evaluation.mean_return)
                    }
                    Family::Gaussian(_) => {
                        let card = z.card(r)?.filter(|c| check_card(c, &rel).is_ok());
                        card.as_deref()
                            .and_then(card_distance)
                            .map_or("no card".to_string(), |d| format!("walks {d} m per episode"))
                    }
                };
                (kind.unwrap_or("?").to_string(), alone)
            }
            Registry::Remote(_) => ("—".into(), "—".into()),
        };
        println!("{:<22} {:<8} {:<13} {:<12} {:<24} {alone}", r.name, r.version, r.walker, r.info_set, task);
    }
    Ok(ExitCode::SUCCESS)
}

/// The distance-walked metric of a card's front matter.
fn card_distance(card: &str) -> Option<&str> {
    let mut lines = card.lines().skip_while(|l| !l.contains("name: distance walked"));
    lines.next()?;
    lines.next()?.trim().strip_prefix("value:").map(str::trim)
}

/// `zoo card`: writes the model card of one or every release of a local zoo.
fn write_cards(reference: Option<String>, all: bool, to: &str) -> anyhow::Result<ExitCode> {
    let zoo = LocalZoo::open(to);
    let releases: Vec<_> = match (reference, all) {
        (Some(r), false) => vec![zoo.resolve(&Reference::parse(&r)?)?],
        (None, true) => zoo.index()?.releases,
        _ => bail!("give a reference or --all"),
    };
    for r in releases {
        let rel = zoo.load_release(&r)?;
        write_card(&zoo, &rel)?;
    }
    Ok(ExitCode::SUCCESS)
}

fn write_card(zoo: &LocalZoo, rel: &infoasym_zoo::store::LoadedRelease) -> anyhow::Result<()> {
    let card = render_card(rel)?;
    zoo.write_card(&rel.release, &card)?;
    println!(
        "wrote the card of {}@{} ({}/{}/{}/README.md)",
        rel.release.name,
        rel.release.version,
        zoo.root().display(),
        rel.release.name,
        rel.release.version
    );
    Ok(())
}

/// How `zoo behaviour` lets the default act.
struct BehaviourProtocol {
    episodes: usize,
    seed: u64,
    sampled: bool,
    task: Option<PathBuf>,
    html: Option<PathBuf>,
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
    let mut steps = Vec::new();
    let record = protocol.html.as_ref().map(|_| &mut steps);
    let alone = if protocol.sampled {
        evaluate_sampled(&task, &actor, episodes, seed, record)?
    } else {
        evaluate(&task, &actor, None, episodes, seed, record)?
    };
    if let Some(page) = &protocol.html {
        let title = format!("{}@{} acting alone", rel.release.name, rel.release.version);
        infoasym::viewer::write_replay(page, &task, &steps, &title)?;
        eprintln!("wrote {}", page.display());
    }
    let action_dim = rel.manifest.gaussian()?.action_dim;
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
                "mean_box_target_reduction": rep.mean_box_target_reduction,
                "box_target_reduction_95": interval_95(&rep.box_target_reductions),
                "box_target_reductions": rep.box_target_reductions,
                "success_rate_95": interval_95(&episode_successes(rep)),
            })
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// The 95 % percentile-bootstrap interval of the mean of per-episode values, `[lo, hi]`
/// (`null` for fewer than two episodes): the width a default's chance line is read with.
fn interval_95(values: &[f32]) -> Option<[f64; 2]> {
    let v: Vec<f64> = values.iter().map(|&x| f64::from(x)).collect();
    let e = infoasym::statistics::bootstrap(&v, infoasym::statistics::mean, 95);
    (e.lo.is_finite() && e.hi.is_finite()).then_some([e.lo, e.hi])
}

/// 1 for each episode that succeeded, 0 otherwise, in episode order. An episode counts as a
/// success when its report's success rate says so: rebuilt from the count, which is all the
/// report keeps (the order does not matter to the interval).
fn episode_successes(rep: &infoasym::evaluation::EvalReport) -> Vec<f32> {
    let hits = (rep.success_rate * rep.episodes as f32).round() as usize;
    (0..rep.episodes).map(|i| if i < hits { 1.0 } else { 0.0 }).collect()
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
    let refs = references(reference, all, || reg.index())?;
    let (mut failed, mut superseded) = (0, 0);
    for r in refs {
        match reg.load(&r) {
            Ok(rel) => {
                print!(
                    "{}@{}: sha256 and strict checks ok; {}",
                    rel.release.name,
                    rel.release.version,
                    rel.signer.describe()
                );
                if let Registry::Local(z) = &reg {
                    // The folder's .minisig is the copy the stock minisign tool reads: it must be
                    // the index's signature (the one loads check).
                    let file = z.signature_file(&rel.release)?;
                    if file != rel.release.signature {
                        print!(
                            "; SIGNATURE FILE MISMATCH: the folder's {} {} the index's signature",
                            infoasym_zoo::signing::SIGNATURE,
                            if file.is_none() { "is missing, unlike" } else { "differs from" }
                        );
                        failed += 1;
                    }
                    match z.card(&rel.release)?.map(|c| check_card(&c, &rel)) {
                        Some(Ok(())) => print!("; card ok"),
                        Some(Err(why)) => {
                            print!("; CARD MISMATCH: {why}");
                            failed += 1;
                        }
                        None => {
                            // `zoo publish` writes the card with every release: a folder
                            // without one has lost a file of the release.
                            print!("; CARD MISSING: the release folder has lost its README.md");
                            failed += 1;
                        }
                    }
                }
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

/// The releases a command acts on: the one given, or with `--all` every release in `index()`.
fn references(
    reference: Option<String>,
    all: bool,
    index: impl FnOnce() -> anyhow::Result<infoasym_zoo::ZooIndex>,
) -> anyhow::Result<Vec<Reference>> {
    match (reference, all) {
        (Some(r), false) => Ok(vec![Reference::parse(&r)?]),
        (None, true) => Ok(index()?
            .releases
            .iter()
            .map(|r| Reference::parse(&format!("{}@{}", r.name, r.version)))
            .collect::<Result<_, _>>()?),
        _ => bail!("give a reference or --all"),
    }
}

/// A new key's password, asked twice on the terminal.
fn ask_new_password() -> anyhow::Result<String> {
    let first = rpassword_prompt("password for the new secret key (empty: refused; use --unencrypted for none): ")?;
    if first.is_empty() {
        bail!("an empty password: pass --unencrypted to store the key without one");
    }
    if rpassword_prompt("again: ")? != first {
        bail!("the two passwords differ; nothing was written");
    }
    Ok(first)
}

fn rpassword_prompt(prompt: &str) -> anyhow::Result<String> {
    rpassword::prompt_password(prompt).map_err(|e| {
        anyhow::anyhow!(
            "cannot read a password from the terminal ({e}); set {} or pass --unencrypted",
            infoasym_zoo::signing::PASSWORD_ENV
        )
    })
}

/// `zoo sign`: adds the publisher's signature to releases already published in a local zoo.
fn sign(reference: Option<String>, all: bool, key: &std::path::Path, to: &str) -> anyhow::Result<ExitCode> {
    let key = infoasym_zoo::signing::SigningKey::read(key)?;
    let zoo = LocalZoo::open(to);
    let refs = references(reference, all, || Ok(zoo.index()?))?;
    for r in refs {
        let (rel, outcome) = zoo.sign(&r, &key)?;
        match outcome {
            PublishOutcome::Published => println!("{}@{}: signed by {}", rel.name, rel.version, key.public.id),
            PublishOutcome::AlreadyPresent => {
                println!("{}@{}: already signed by {}; nothing changed", rel.name, rel.version, key.public.id)
            }
        }
    }
    let trust = zoo.trust_policy()?;
    if !trust.keys.iter().any(|k| k.key.id == key.public.id) {
        eprintln!(
            "note: key {} is not in {}/{}/: loads that check a trust list will not trust these signatures until its .pub is there",
            key.public.id,
            to,
            infoasym_zoo::trust::TRUST_DIR
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// Refuses a publish the target zoo would refuse to load: unsigned into a zoo with a trust list,
/// or signed with a key outside it (unless `--allow-unsigned`).
fn check_publish_trust(zoo: &LocalZoo, key: Option<&infoasym_zoo::signing::SigningKey>) -> anyhow::Result<()> {
    let trust = zoo.trust_policy()?;
    if !trust.configured() || trust.allow_unsigned {
        return Ok(());
    }
    let trusted = || trust.keys.iter().map(|k| k.key.id.to_string()).collect::<Vec<_>>().join(", ");
    match key {
        None => bail!(
            "{} trusts only releases signed by {} (its {}/ folder): pass --sign KEYFILE, or --allow-unsigned; nothing was published",
            zoo.root().display(),
            trusted(),
            infoasym_zoo::trust::TRUST_DIR
        ),
        Some(k) if !trust.keys.iter().any(|t| t.key.id == k.public.id) => bail!(
            "{} trusts only {}; key {} is not among them: add its .pub to {}/ first; nothing was published",
            zoo.root().display(),
            trusted(),
            k.public.id,
            infoasym_zoo::trust::TRUST_DIR
        ),
        Some(_) => Ok(()),
    }
}

fn publish(args: crate::flags::PublishArgs) -> anyhow::Result<ExitCode> {
    let request = ReleaseRequest {
        name: &args.name,
        version: &args.version,
        description: &args.description,
        evaluation_episodes: args.eval_episodes,
    };
    // A V-trace run (`infoasym vtrace train`) holds a categorical default and its description.
    let (manifest, weights) = if args.run_dir.join("default_architecture.json").exists() {
        infoasym::release::categorical::manifest_for_vtrace_run(&args.run_dir, &request)?
    } else {
        manifest_for_run(&args.run_dir, &request)?
    };
    let key = args.sign.as_deref().map(infoasym_zoo::signing::SigningKey::read).transpose()?;
    let registry = Registry::open(&args.to, &args.cache)?;
    let outcome = match &registry {
        Registry::Local(z) => {
            check_publish_trust(z, key.as_ref())?;
            z.publish_signed(&manifest, &weights, key.as_ref())?
        }
        Registry::Remote(z) => z.publish_signed(&manifest, &weights, key.as_ref())?,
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
    // A local release gets its card (a remote registry serves what its folder holds: write the
    // card locally with `zoo card` and upload the folder).
    if let (Registry::Local(z), PublishOutcome::Published) = (&registry, outcome) {
        let reference = Reference::parse(&format!("{}@{}", manifest.name, manifest.version))?;
        write_card(z, &z.load(&reference)?)?;
    }
    Ok(ExitCode::SUCCESS)
}
