//! What a run records about how it was made: the resolved experiment (task embedded), git commit
//! and dirty flag, crate versions, date.

use crate::experiment::ResolvedExperiment;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status.success().then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// The provenance JSON stored in `run.json` (and later in zoo manifests).
pub fn record(resolved: &ResolvedExperiment, default_lock: Option<&str>) -> serde_json::Value {
    let commit = git(&["rev-parse", "HEAD"]).unwrap_or_else(|| "unknown".into());
    let dirty = git(&["status", "--porcelain", "--untracked-files=no"]).map(|s| !s.is_empty());
    let date = git(&["log", "-1", "--format=%cI"]).unwrap_or_default();
    serde_json::json!({
        "experiment": resolved.experiment,
        "experiment_source": resolved.source,
        "task_spec": resolved.task_spec,
        "git_commit": commit,
        "git_dirty": dirty,
        "commit_date": date,
        "infoasym_version": env!("CARGO_PKG_VERSION"),
        "crates": { "burn": "0.22.1", "rapier3d": "0.36.1" },
        "default_lock": default_lock,
    })
}
