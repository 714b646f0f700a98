//! Experiment specs (`tasks/experiments/*.toml`): a task file, an agent config, a run config,
//! seeds, and optionally a pretrained default from the zoo. Flags override the file
//! (`settings` in uv's sense); the resolved spec — with the task spec embedded, not a path — is
//! what a run records.

use anyhow::{Context, bail};
use infoasym_envs::TaskSpec;
use infoasym_learn::{AgentConfig, RunConfig};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// An experiment file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentSpec {
    /// Task file, relative to the experiment file.
    pub task: PathBuf,
    /// Seeds to run (`train` uses the first unless `--seed` is given).
    #[serde(default = "default_seeds")]
    pub seeds: Vec<u64>,
    /// A zoo reference for `frozen` / `finetune` default modes, e.g. `gtt-proprio@^1`.
    #[serde(default)]
    pub default: Option<String>,
    /// Agent config.
    #[serde(default)]
    pub agent: AgentConfig,
    /// Run config.
    #[serde(default)]
    pub run: RunConfig,
}

fn default_seeds() -> Vec<u64> {
    vec![0]
}

/// A spec with its task loaded.
#[derive(Debug, Clone, Serialize)]
pub struct ResolvedExperiment {
    /// Where it came from.
    pub source: String,
    /// The experiment.
    pub experiment: ExperimentSpec,
    /// The embedded task spec.
    pub task_spec: TaskSpec,
}

impl ExperimentSpec {
    /// Checks every size, count and rate; the error names the field (`agent.actor_sizes[0]: ...`).
    pub fn validate(&self) -> Result<(), String> {
        self.agent.validate().map_err(|e| format!("agent.{e}"))?;
        self.run.validate(&self.agent).map_err(|e| format!("run.{e}"))
    }

    /// Reads an experiment file and the task file it names.
    pub fn load(path: &Path) -> anyhow::Result<ResolvedExperiment> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading experiment {}", path.display()))?;
        let experiment: ExperimentSpec =
            toml::from_str(&text).with_context(|| format!("malformed experiment file {}", path.display()))?;
        if experiment.seeds.is_empty() {
            bail!("experiment {}: `seeds` must list at least one seed", path.display());
        }
        experiment.validate().map_err(|e| anyhow::anyhow!("experiment {}: {e}", path.display()))?;
        let task_path = path.parent().unwrap_or(Path::new(".")).join(&experiment.task);
        let task_spec = TaskSpec::load(&task_path)?;
        Ok(ResolvedExperiment { source: path.display().to_string(), experiment, task_spec })
    }
}
