//! V-trace experiments on the first-person maze (`tasks/experiments/vtrace/*.toml`): one task,
//! one shared agent, and arms that differ in the default policy — the paper's DMLab comparison
//! (uniform baseline vs vector, feed-forward and LSTM defaults). A run is one arm × one seed;
//! `infoasym vtrace compare` runs the missing ones (a run folder with `summary.json` is finished), so an
//! interrupted comparison resumes where it stopped.
//!
//! ```toml
//! task = "../../first_person/explore_goal_locations_small.toml"  # relative to this file
//! seeds = [0, 1, 2, 3, 4]
//! env_steps = 200000
//! eval_every = 20000
//! [agent]                       # infoasym_learn::vtrace::VtraceConfig, shared by every arm
//! alpha = 0.01
//! [arms.uniform]                # each arm overrides the agent's default (and optionally α)
//! default = { kind = "uniform" }
//! [arms.vector]                 # α held at a KL of 0.5 nats/step by the shared controller
//! default = { kind = "vector" }
//! target_kl = 0.5
//! ```

use anyhow::{Context, bail};
use infoasym_envs::first_person::{FirstPersonMaze, MazeTaskSpec};
use infoasym_learn::LearnError;
use infoasym_learn::run::budget::RunBudget;
use infoasym_learn::vtrace::config::{DefaultConfig, VtraceConfig};
use infoasym_learn::vtrace::trainer::{LoadedCategoricalDefault, TrainControl, VtraceRun, VtraceSummary, train_with};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One arm: what differs from the shared agent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmSpec {
    /// The default policy.
    pub default: DefaultConfig,
    /// α, when the arm has its own (with `target_kl`, the dual's starting point).
    #[serde(default)]
    pub alpha: Option<f32>,
    /// Hold this arm's KL[π ‖ π0] at this many nats per step (the shared α controller's dual
    /// step), as the paper tuned α per arm.
    #[serde(default)]
    pub target_kl: Option<f32>,
    /// The dual step's size for this arm's `target_kl`.
    #[serde(default)]
    pub alpha_lr: Option<f64>,
    /// A categorical default from the zoo (`name@version`) to start the arm's default from;
    /// the arm's `default` must describe the same network.
    #[serde(default)]
    pub from: Option<String>,
    /// With `from`: `frozen` (held fixed) or `finetune` (trained on).
    #[serde(default)]
    pub mode: Option<LoadMode>,
}

/// How a loaded default is used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LoadMode {
    /// Held fixed.
    Frozen,
    /// Trained on.
    Finetune,
}

/// A V-trace experiment file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VtraceExperiment {
    /// The first-person task file, relative to the experiment file.
    pub task: PathBuf,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// Environment steps per run.
    pub env_steps: u64,
    /// Evaluate every this many environment steps.
    pub eval_every: u64,
    /// Episodes per evaluation (one in each of this many held-out mazes).
    #[serde(default = "default_eval_episodes")]
    pub eval_episodes: usize,
    /// The shared agent.
    #[serde(default)]
    pub agent: VtraceConfig,
    /// The arms, by name.
    pub arms: BTreeMap<String, ArmSpec>,
    /// The registry arms' `from` defaults come from (a zoo folder or an http(s) URL).
    #[serde(default = "default_registry")]
    pub registry: String,
    /// A checkpoint every this many collected batches (0: never), so a killed run resumes
    /// where it stopped, bit for bit.
    #[serde(default = "default_checkpoint_every")]
    pub checkpoint_every: u64,
}

fn default_checkpoint_every() -> u64 {
    100
}

fn default_registry() -> String {
    "zoo".into()
}

fn default_eval_episodes() -> usize {
    16
}

/// A loaded experiment with its resolved task.
#[derive(Debug, Clone)]
pub struct LoadedExperiment {
    /// The experiment's name (its file stem).
    pub name: String,
    /// The spec.
    pub spec: VtraceExperiment,
    /// The task.
    pub task: MazeTaskSpec,
    /// The task file.
    pub task_path: PathBuf,
    /// The experiment file.
    pub source: PathBuf,
}

impl LoadedExperiment {
    /// Reads an experiment file and its task; every error names the file and field.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let value: toml::Value =
            toml::from_str(&text).with_context(|| format!("malformed experiment {}", path.display()))?;
        let spec: VtraceExperiment = serde_path_to_error::deserialize(value)
            .map_err(|e| anyhow::anyhow!("malformed experiment {}: {}: {}", path.display(), e.path(), e.inner()))?;
        if spec.seeds.is_empty() {
            bail!("experiment {}: field `seeds` is empty", path.display());
        }
        if spec.arms.is_empty() {
            bail!("experiment {}: field `arms` has no arm", path.display());
        }
        if spec.env_steps == 0 || spec.eval_every == 0 {
            bail!("experiment {}: `env_steps` and `eval_every` must be positive", path.display());
        }
        for (name, arm) in &spec.arms {
            if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
                bail!("experiment {}: arm name `{name}` must be letters, digits, `_` or `-`", path.display());
            }
            spec.arm_config(name, arm)
                .validate()
                .map_err(|e| anyhow::anyhow!("experiment {}: arm `{name}`: {e}", path.display()))?;
        }
        let task_path = path.parent().unwrap_or(Path::new(".")).join(&spec.task);
        let task = MazeTaskSpec::load(&task_path)?;
        let name = path.file_stem().map_or_else(|| "vtrace".into(), |s| s.to_string_lossy().into_owned());
        Ok(LoadedExperiment { name, spec, task, task_path, source: path.to_path_buf() })
    }

    /// The run of `arm` with `seed`.
    pub fn run(&self, arm: &str, seed: u64) -> anyhow::Result<VtraceRun> {
        let spec = self.spec.arms.get(arm).with_context(|| {
            format!("no arm `{arm}` (arms: {})", self.spec.arms.keys().cloned().collect::<Vec<_>>().join(", "))
        })?;
        let loaded_default = match (&spec.from, spec.mode) {
            (None, None) => None,
            (None, Some(_)) => bail!("arm `{arm}`: `mode` needs `from` (the zoo default to load)"),
            (Some(reference), mode) => {
                let rel = crate::defaults::Registry::open(&self.spec.registry, &None)?
                    .load(&infoasym_zoo::Reference::parse(reference)?)?;
                let arch = rel.manifest.architecture.categorical.clone().with_context(|| {
                    format!(
                        "arm `{arm}`: {reference} is a {} default, not a categorical one",
                        rel.manifest.architecture.kind
                    )
                })?;
                Some(LoadedCategoricalDefault {
                    source: format!("{}@{}", rel.release.name, rel.release.version),
                    arch,
                    frozen: mode.unwrap_or(LoadMode::Frozen) == LoadMode::Frozen,
                    weights: rel.weights.clone(),
                })
            }
        };
        Ok(VtraceRun {
            config: self.spec.arm_config(arm, spec),
            seed,
            budget: RunBudget {
                env_steps: self.spec.env_steps,
                eval_every: self.spec.eval_every,
                eval_episodes: self.spec.eval_episodes,
                checkpoint_every: self.spec.checkpoint_every,
            },
            loaded_default,
        })
    }

    /// Trains one run into `out`, first recording how it is made (`provenance.json`: the
    /// experiment and task as tables, the arm, the build's commit) for a later `vtrace publish`.
    /// With `resume`, a run with a checkpoint continues from it (its provenance kept, the
    /// resuming build's commit appended under `resumed_by`).
    pub fn train(
        &self,
        run: &VtraceRun,
        out: &Path,
        resume: bool,
        progress: &mut dyn FnMut(u64),
    ) -> anyhow::Result<VtraceSummary> {
        // Refused before anything is written, as `train` refuses it: a budget of 0 would run no
        // update and leave a run folder that reads as finished.
        if run.budget.env_steps == 0 {
            anyhow::bail!("the environment-step budget (`--steps` or run.env_steps) must be at least 1, got 0");
        }
        std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
        let resuming = resume && out.join(infoasym_learn::vtrace::trainer::CHECKPOINT).exists();
        let provenance_path = out.join("provenance.json");
        let kept = resuming
            .then(|| std::fs::read_to_string(&provenance_path).ok())
            .flatten()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
        let provenance = match kept {
            Some(mut kept) => {
                crate::provenance::note_resume(&mut kept);
                kept
            }
            None => crate::provenance::record_vtrace(&self.spec, &self.source, &self.task, run)?,
        };
        infoasym_spec::atomic::atomic_write(&provenance_path, serde_json::to_string_pretty(&provenance)?.as_bytes())
            .with_context(|| format!("writing {}/provenance.json", out.display()))?;
        let task = self.task.clone();
        let make = move || {
            FirstPersonMaze::new(task.clone())
                .map(infoasym_learn::vtrace::actor::Discrete)
                .map_err(|e| LearnError::Config(e.to_string()))
        };
        let control = TrainControl { resume, stop_after_batches: None };
        Ok(train_with(&make, run, out, control, progress)?)
    }
}

impl VtraceExperiment {
    fn arm_config(&self, _name: &str, arm: &ArmSpec) -> VtraceConfig {
        let mut c = self.agent.clone();
        c.default = arm.default.clone();
        if let Some(a) = arm.alpha {
            c.alpha = a;
        }
        if arm.target_kl.is_some() {
            c.target_kl = arm.target_kl;
        }
        if arm.alpha_lr.is_some() {
            c.alpha_lr = arm.alpha_lr;
        }
        c
    }
}

/// The run folder of `arm` × `seed` under `root`.
pub fn run_dir(root: &Path, arm: &str, seed: u64) -> PathBuf {
    root.join(format!("{arm}-seed{seed}"))
}

/// A finished run's summary, if the folder has one.
pub fn finished(dir: &Path) -> Option<VtraceSummary> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    serde_json::from_str(&text).ok()
}
