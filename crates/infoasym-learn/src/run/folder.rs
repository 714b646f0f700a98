//! A run folder: what a training run leaves on disk and how it is read back.
//!
//! `run.json` ([`RunInfo`]: configs, provenance, architectures, normalisation, totals),
//! `policy.safetensors` and `default.safetensors` (written atomically at the end of a run), and
//! `checkpoint.bin` (networks, optimiser states, replay and the loop's own state, sealed; see
//! [`crate::run::checkpoint`]). The local loop (`trainer.rs`) and the remote learner both end and
//! checkpoint runs through here; evaluation, publishing and comparisons read runs through here.

use crate::LearnError;
use crate::acting::Actor;
use crate::config::{AgentConfig, RunConfig};
use crate::learning::Learner;
use crate::replay::Replay;
use crate::run::checkpoint;
use crate::run::metrics::{MetricsLog, MetricsRow};
use infoasym_spec::{Affine, PolicyArchitecture};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// What a run folder's `run.json` records.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunInfo {
    /// Agent config.
    pub agent: AgentConfig,
    /// Run config.
    pub run: RunConfig,
    /// Caller-provided provenance: the resolved experiment and task specs, default lock, ...
    pub provenance: serde_json::Value,
    /// Actor architecture.
    pub policy_arch: PolicyArchitecture,
    /// Default-policy architecture.
    pub default_arch: Option<PolicyArchitecture>,
    /// The policy's input normalisation at the end of the run (`normalize_observations`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy_normalization: Option<Affine>,
    /// The default policy's input normalisation at the end of the run (what a release of it
    /// records in its manifest).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub default_normalization: Option<Affine>,
    /// Environment steps.
    pub env_steps: u64,
    /// Learner updates.
    pub learner_steps: u64,
    /// Episodes.
    pub episodes: u64,
    /// Whether the run reached `total_env_steps`.
    pub finished: bool,
    /// The last metrics row.
    pub last_metrics: Option<MetricsRow>,
}

/// What a finished run reports besides the learner's own state.
pub struct RunTotals {
    /// Agent config.
    pub agent: AgentConfig,
    /// Run config.
    pub run: RunConfig,
    /// Caller-provided provenance.
    pub provenance: serde_json::Value,
    /// Environment steps.
    pub env_steps: u64,
    /// Episodes.
    pub episodes: u64,
    /// The last metrics row of this process (else the log's last row is read).
    pub last_metrics: Option<MetricsRow>,
}

/// Ends a run: writes the policy and default weights and `run.json` (atomically), with each
/// network's input normalisation; returns the run info. Shared by the local and remote loops.
pub fn finish_run(out: &Path, learner: &Learner, totals: RunTotals) -> Result<RunInfo, LearnError> {
    write_artifacts(out, learner)?;
    let info = RunInfo {
        agent: totals.agent,
        run: totals.run,
        provenance: totals.provenance,
        policy_arch: learner.policy_arch.clone(),
        default_arch: learner.default_arch.clone(),
        policy_normalization: learner.policy_input()?.normalization,
        default_normalization: if learner.default_arch.is_some() {
            learner.default_input()?.normalization
        } else {
            None
        },
        env_steps: totals.env_steps,
        learner_steps: learner.step,
        episodes: totals.episodes,
        finished: true,
        last_metrics: totals.last_metrics.or_else(|| MetricsLog::read(out).ok().and_then(|r| r.last().cloned())),
    };
    let json = serde_json::to_vec_pretty(&info)
        .map_err(|e| LearnError::Encode { what: "run.json", message: e.to_string() })?;
    checkpoint::atomic_write(&out.join("run.json"), &json)?;
    Ok(info)
}

/// Writes a checkpoint (atomically): networks, optimiser states, the replay and the caller's
/// loop state (`state`, opaque bytes). [`read_learner_checkpoint`] reads it back.
pub fn save_learner_checkpoint(
    path: &Path,
    learner: &Learner,
    replay: &Replay,
    state: Vec<u8>,
) -> Result<(), LearnError> {
    let mut parts: BTreeMap<String, Vec<u8>> = learner.network_bytes()?.into_iter().collect();
    parts.extend(learner.optimizer_bytes()?);
    let mut blob = Vec::new();
    replay.write_to(&mut blob).map_err(|e| LearnError::io(path, e))?;
    parts.insert("replay".into(), blob);
    parts.insert("state".into(), state);
    checkpoint::write(path, &parts)
}

/// Restores `learner` from a checkpoint written by [`save_learner_checkpoint`]; returns the
/// replay and the loop-state bytes.
pub fn read_learner_checkpoint(path: &Path, learner: &mut Learner) -> Result<(Replay, Vec<u8>), LearnError> {
    let mut parts = checkpoint::read(path)?;
    let corrupt = |m: &str| LearnError::Corrupt { what: "checkpoint", path: path.to_path_buf(), message: m.into() };
    learner.restore(&parts)?;
    let blob = parts.remove("replay").ok_or_else(|| corrupt("no replay"))?;
    let replay = Replay::read_from(&mut blob.as_slice()).map_err(|e| corrupt(&format!("replay: {e}")))?;
    let state = parts.remove("state").ok_or_else(|| corrupt("no state"))?;
    Ok((replay, state))
}

/// Writes `policy.safetensors` and (when present) `default.safetensors`.
pub fn write_artifacts(out: &Path, learner: &Learner) -> Result<(), LearnError> {
    checkpoint::atomic_write(&out.join("policy.safetensors"), &learner.policy_bytes()?)?;
    if let Some(bytes) = learner.default_bytes()? {
        checkpoint::atomic_write(&out.join("default.safetensors"), &bytes)?;
    }
    Ok(())
}

/// Reads a run folder's `run.json`.
pub fn read_run_info(dir: &Path) -> Result<RunInfo, LearnError> {
    let path = dir.join("run.json");
    let text = std::fs::read(&path).map_err(|e| LearnError::io(&path, e))?;
    serde_json::from_slice(&text).map_err(|e| LearnError::Corrupt {
        what: "run info",
        path: path.clone(),
        message: e.to_string(),
    })
}

/// Loads a finished run's policy (and default policy) as actors for an environment with
/// observation layout `obs_spec` (checked against the layouts the networks were trained on).
pub fn load_run(
    dir: &Path,
    obs_spec: &infoasym_spec::ObservationSpec,
) -> Result<(RunInfo, Actor, Option<Actor>), LearnError> {
    let info = read_run_info(dir)?;
    let read = |name: &str| std::fs::read(dir.join(name)).map_err(|e| LearnError::io(dir.join(name), e));
    let arch = &info.policy_arch;
    let actor = Actor::from_weights(
        arch,
        &read("policy.safetensors")?,
        arch.layout.check_against(obs_spec)?,
        info.policy_normalization.clone(),
    )?;
    let default = match &info.default_arch {
        Some(arch) if dir.join("default.safetensors").exists() => Some(Actor::from_weights(
            arch,
            &read("default.safetensors")?,
            arch.layout.check_against(obs_spec)?,
            info.default_normalization.clone(),
        )?),
        _ => None,
    };
    Ok((info, actor, default))
}
