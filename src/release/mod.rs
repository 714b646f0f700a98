//! A release's family, decided in this one place: **Gaussian** (an SVG(0) default on the walkers'
//! tasks, [`gaussian`]) or **categorical** (a V-trace default on the first-person maze,
//! [`categorical`]). Verification, model cards, `zoo infer` and `zoo list` ask [`Family::of`]
//! and call the family's own code, instead of each testing the manifest for itself.

pub mod card;
pub mod categorical;
pub mod gaussian;

use infoasym_spec::{CategoricalArchitecture, PolicyArchitecture};
use infoasym_zoo::manifest::Manifest;
use infoasym_zoo::store::LoadedRelease;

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

/// Which kind of default a release holds, with its architecture.
#[derive(Debug, Clone, Copy)]
pub enum Family<'a> {
    /// A diagonal Gaussian over continuous actions (SVG(0)).
    Gaussian(&'a PolicyArchitecture),
    /// A categorical distribution over discrete actions (V-trace).
    Categorical(&'a CategoricalArchitecture),
}

impl<'a> Family<'a> {
    /// The family of the release `m` describes (an error for a manifest with neither
    /// architecture, which the loader refuses before this is asked).
    pub fn of(m: &'a Manifest) -> anyhow::Result<Self> {
        match &m.architecture.categorical {
            Some(arch) => Ok(Family::Categorical(arch)),
            None => Ok(Family::Gaussian(m.gaussian()?)),
        }
    }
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

/// Re-runs the evaluation protocol a release's manifest declares and returns it beside the
/// recorded figure: mean actions on the source task for a Gaussian default, sampled actions on
/// the source maze for a categorical one.
pub fn replay_evaluation(rel: &LoadedRelease) -> anyhow::Result<EvaluationReplay> {
    match Family::of(&rel.manifest)? {
        Family::Gaussian(_) => gaussian::replay_evaluation(rel),
        Family::Categorical(_) => categorical::replay_categorical(rel),
    }
}

/// The release's model card (`README.md`): for a Gaussian default it measures what the default
/// does alone (mean and sampled actions beside random ones) and writes that in.
pub fn render_card(rel: &LoadedRelease) -> anyhow::Result<String> {
    use anyhow::Context;
    match Family::of(&rel.manifest)? {
        Family::Gaussian(_) => {
            card::render_card(rel, &card::measure_behaviour(rel)?).context("a Gaussian release renders a card")
        }
        Family::Categorical(_) => {
            categorical::render_categorical_card(rel).context("a categorical release renders a card")
        }
    }
}

/// What `zoo infer` is given: the selected observation (a Gaussian default), or the actions and
/// rewards so far this episode (a categorical one), and an image for a default that reads one.
#[derive(Debug, Clone, Default)]
pub struct InferInput {
    /// A Gaussian default's selected observation, as a JSON array (the image group left out
    /// when `image` gives it).
    pub obs: Option<String>,
    /// A categorical default: the actions taken so far this episode, comma-separated.
    pub previous_actions: Option<String>,
    /// A categorical default that reads `previous_reward`: the reward after each action.
    pub previous_rewards: Option<String>,
    /// A PNG for the image group.
    pub image: Option<std::path::PathBuf>,
}

/// The default's distribution for `input`, computed from the manifest and weights alone (no
/// burn): `{"mean", "std"}` for a Gaussian default, `{"probs", "marginals"}` for a categorical
/// one.
pub fn infer(rel: &LoadedRelease, input: &InferInput) -> anyhow::Result<serde_json::Value> {
    match Family::of(&rel.manifest)? {
        Family::Gaussian(arch) => gaussian::infer(rel, arch, input),
        Family::Categorical(arch) => categorical::infer(rel, arch, input),
    }
}
