//! Publishing a run's default policy: the manifest built from the run (architecture, layout,
//! walker hash, provenance, weights hash) and the evaluation protocol it is verified with —
//! constructed in this one place, whether `infoasym zoo publish` or a library user calls it.

use crate::evaluation::{evaluate, run_task_spec};
use crate::provenance::CRATE_VERSIONS;
use anyhow::Context;
use infoasym_envs::PhysicsEnv;
use infoasym_learn::acting::Actor;
use infoasym_spec::Env;
use infoasym_zoo::manifest::{
    ArchitectureRecord, Evaluation, Manifest, Normalization, Provenance, SCHEMA_VERSION, WeightsRecord, json_to_toml,
};
use std::path::Path;

/// Base seed of a published default's evaluation episodes. It is recorded in the manifest, and
/// `zoo verify --eval` replays exactly these episodes; kept apart from the training seeds (0, 1,
/// 2, ...) so that evaluation episodes are not training episodes.
pub const EVALUATION_SEED: u64 = 1000;

/// How far a re-run evaluation may drift from the recorded mean return and still verify: 5 % of
/// the return, at least 0.5. The episodes are replayed exactly, so on the same build the drift is
/// zero; the tolerance absorbs floating-point differences between machines (physics is chaotic:
/// a one-ulp change of an action can move an episode's return by a few units).
pub fn evaluation_tolerance(mean_return: f32) -> f32 {
    (0.05 * mean_return.abs()).max(0.5)
}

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
    let info = infoasym_learn::run_folder::read_run_info(run_dir)?;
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
