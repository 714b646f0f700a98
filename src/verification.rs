//! Re-running a release's recorded evaluation (`zoo verify --eval`) and acting with a release's
//! default alone (`zoo behaviour`): a release's default as an actor on its source task or
//! another, and the replay compared with what the manifest recorded.

use crate::defaults::check_walker_definition;
use crate::evaluation::evaluate;
use infoasym_envs::{PhysicsEnv, TaskSpec};
use infoasym_learn::acting::Actor;
use infoasym_spec::Env;
use infoasym_zoo::manifest::Manifest;
use infoasym_zoo::store::LoadedRelease;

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

/// What re-running a release's recorded evaluation gave.
#[derive(Debug, Clone, PartialEq)]
pub enum EvaluationReplay {
    /// Re-run on this build: the mean return against the recorded one.
    Replayed {
        /// Mean return of the replayed episodes.
        replayed: f32,
        /// The manifest's recorded mean return.
        recorded: f32,
        /// The manifest's tolerance on the difference.
        tolerance: f32,
    },
    /// Not re-run: the release was trained on another walker definition (it keeps its
    /// integrity and stays loadable where the walker matches, but this build's physics cannot
    /// reproduce its evaluation). The reason, naming both definitions.
    Superseded(String),
}

impl EvaluationReplay {
    /// Whether the replay is within the recorded tolerance (a superseded release is neither
    /// verified nor failed).
    pub fn verified(&self) -> Option<bool> {
        match self {
            EvaluationReplay::Replayed { replayed, recorded, tolerance } => {
                Some((replayed - recorded).abs() <= *tolerance)
            }
            EvaluationReplay::Superseded(_) => None,
        }
    }
}

/// Re-runs the evaluation protocol a release's manifest declares (source task, episodes, seed,
/// mean actions) and returns it beside the recorded figure.
pub fn replay_evaluation(rel: &LoadedRelease) -> anyhow::Result<EvaluationReplay> {
    let m = &rel.manifest;
    if m.architecture.categorical.is_some() {
        return crate::vtrace_publish::replay_categorical(rel);
    }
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
