//! The Gaussian family (SVG(0) defaults on the walkers' tasks): publishing a run's default
//! policy — the manifest built from the run (architecture, layout, walker hash, provenance,
//! weights hash) and the evaluation protocol it is verified with, constructed in this one
//! place, whether `infoasym zoo publish` or a library user calls it — and the release's default
//! as an actor, with its recorded evaluation replayed.

use super::{EVALUATION_SEED, EvaluationReplay, evaluation_tolerance};
use crate::defaults::check_walker_definition;
use crate::evaluation::{evaluate, run_task_spec};
use crate::provenance::CRATE_VERSIONS;
use anyhow::Context;
use infoasym_envs::{PhysicsEnv, TaskSpec};
use infoasym_learn::acting::Actor;
use infoasym_spec::Env;
use infoasym_zoo::manifest::{
    ArchitectureRecord, Evaluation, Manifest, Normalization, Provenance, SCHEMA_VERSION, WeightsRecord, json_to_toml,
};
use infoasym_zoo::store::LoadedRelease;
use std::path::Path;

/// What a release is called and how thoroughly it is evaluated before publishing.
#[derive(Debug, Clone)]
pub struct ReleaseRequest<'a> {
    /// Release name, e.g. `quadruped-mb-box`.
    pub name: &'a str,
    /// Semantic version, e.g. `1.0.0`.
    pub version: &'a str,
    /// One line for `zoo list`.
    pub description: &'a str,
    /// Evaluation episodes (the default acting alone on its source task).
    pub evaluation_episodes: usize,
}

/// Builds the manifest for a finished run's default policy, running its evaluation protocol;
/// returns it with the weights' bytes, ready for `LocalZoo::publish` / `RemoteZoo::publish`.
pub fn manifest_for_run(run_dir: &Path, request: &ReleaseRequest<'_>) -> anyhow::Result<(Manifest, Vec<u8>)> {
    let info = infoasym_learn::run::folder::read_run_info(run_dir)?;
    let arch =
        info.default_arch.clone().context("this run has no default policy to publish (entropy schemes train none)")?;
    let weights = std::fs::read(run_dir.join("default.safetensors"))
        .with_context(|| format!("reading {}/default.safetensors", run_dir.display()))?;
    let task = run_task_spec(&info)?;
    let env = PhysicsEnv::new(&task)?;
    let selector = arch.layout.check_against(env.observation_spec())?;
    let actor = Actor::from_weights(&arch, &weights, selector, info.default_normalization.clone())?;
    let episodes = request.evaluation_episodes;
    let rep = evaluate(&task, &actor, None, episodes, EVALUATION_SEED, None)?;
    let prov = &info.provenance;
    let get_str = |k: &str| prov.get(k).and_then(|v| v.as_str()).unwrap_or("unknown").to_string();
    let table = |v: Option<&serde_json::Value>| match v.and_then(json_to_toml) {
        Some(toml::Value::Table(t)) => t,
        _ => toml::Table::new(),
    };
    let def = env.walker_def();
    let manifest = Manifest {
        schema_version: SCHEMA_VERSION,
        name: request.name.into(),
        version: infoasym_zoo::reference::parse_version(request.version)?,
        description: request.description.into(),
        walker: Some(infoasym_zoo::manifest::WalkerRecord {
            name: def.name.into(),
            spec_version: def.spec_version,
            definition_sha256: def.definition_sha256(),
        }),
        environment: None,
        architecture: ArchitectureRecord::new(arch),
        normalization: Normalization::of(info.default_normalization.as_ref()),
        source_task: table(prov.get("task_spec")),
        provenance: Provenance {
            experiment: table(prov.get("experiment")),
            seed: info.run.seed,
            learner_steps: info.learner_steps,
            env_steps: info.env_steps,
            git_commit: get_str("git_commit"),
            git_dirty: prov.get("git_dirty").and_then(|v| v.as_bool()).unwrap_or(true),
            crate_versions: CRATE_VERSIONS.iter().map(|(a, b)| (a.to_string(), b.to_string())).collect(),
            date: get_str("commit_date"),
            distillation: prov.get("distillation").map(|d| table(Some(d))),
            experiment_source: prov.get("experiment_source").and_then(|v| v.as_str()).map(str::to_string),
        },
        evaluation: Evaluation {
            protocol: "default policy acting alone, mean actions, on the source task; episode seeds from `seed`".into(),
            episodes,
            seed: EVALUATION_SEED,
            mean_return: rep.mean_return,
            success_rate: rep.success_rate,
            tolerance: evaluation_tolerance(rep.mean_return),
        },
        weights: WeightsRecord::for_weights(&weights),
    };
    Ok((manifest, weights))
}

/// The task a release was pretrained on, from its manifest's embedded copy.
pub fn source_task(manifest: &Manifest) -> anyhow::Result<TaskSpec> {
    manifest.gaussian()?;
    let text = toml::to_string(&manifest.source_task)?;
    Ok(TaskSpec::parse(&text, None)?)
}

/// A release's default policy as an actor for `task` (its layout checked against the task's
/// observations, its recorded input normalisation applied).
pub fn default_actor(rel: &LoadedRelease, task: &TaskSpec) -> anyhow::Result<Actor> {
    let env = PhysicsEnv::new(task)?;
    let arch = rel.manifest.gaussian()?;
    let selector = arch.layout.check_against(env.observation_spec())?;
    Ok(Actor::from_weights(arch, &rel.weights, selector, rel.manifest.normalization.affine())?)
}

/// Re-runs the evaluation protocol a Gaussian release's manifest declares (source task,
/// episodes, seed, mean actions) and returns it beside the recorded figure.
pub fn replay_evaluation(rel: &LoadedRelease) -> anyhow::Result<EvaluationReplay> {
    let m = &rel.manifest;
    let task = source_task(m)?;
    if let Err(e) = check_walker_definition(rel, PhysicsEnv::new(&task)?.walker_def()) {
        return Ok(EvaluationReplay::Superseded(format!("{e:#}")));
    }
    let actor = default_actor(rel, &task)?;
    let rep = evaluate(&task, &actor, None, m.evaluation.episodes, m.evaluation.seed, None)?;
    Ok(EvaluationReplay::Replayed {
        replayed: rep.mean_return,
        recorded: m.evaluation.mean_return,
        tolerance: m.evaluation.tolerance,
    })
}

/// `zoo infer` for a Gaussian default: its mean and σ for the selected observation, the image
/// (when the default reads one) spliced in at its offset.
pub fn infer(
    rel: &LoadedRelease,
    arch: &infoasym_spec::PolicyArchitecture,
    input: &super::InferInput,
) -> anyhow::Result<serde_json::Value> {
    let who = format!("{}@{}", rel.release.name, rel.release.version);
    let obs = input.obs.as_deref().context("--obs: this is a Gaussian default; give its selected observation")?;
    let mut obs: Vec<f32> = serde_json::from_str(obs).context("--obs must be a JSON array of numbers")?;
    if let Some(png) = &input.image {
        let Some((offset, shape)) = arch.image() else {
            anyhow::bail!("--image: {who} reads no image group");
        };
        let pixels = crate::frames::read_image(png, shape)?;
        if offset > obs.len() {
            anyhow::bail!("--obs has {} values; the groups before the image need {offset}", obs.len());
        }
        obs.splice(offset..offset, pixels);
    }
    let (mean, std) = infoasym_zoo::infer::infer(&rel.manifest, &rel.tensors, &obs)?;
    Ok(serde_json::json!({ "mean": mean, "std": std }))
}
