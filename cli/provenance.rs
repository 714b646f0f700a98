//! What a run records about how it was made: the resolved experiment (task embedded), git commit
//! and dirty flag, crate versions, date.

use crate::experiment::ResolvedExperiment;
use std::process::Command;

/// The versions a run and a manifest record: this crate's and the two pinned numerical
/// dependencies (burn, rapier3d) whose changes can change what a trained network does. Written
/// once here; `Cargo.toml` pins the same versions exactly.
pub const CRATE_VERSIONS: [(&str, &str); 3] =
    [("infoasym", env!("CARGO_PKG_VERSION")), ("burn", "0.22.1"), ("rapier3d", "0.36.1")];

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status.success().then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// The provenance JSON stored in `run.json` (and later in zoo manifests). The commit is read
/// when the run starts, from the working directory: a binary built from another commit records
/// the checkout's commit, not its own (run long jobs from a worktree at the binary's commit).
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
        "infoasym_version": CRATE_VERSIONS[0].1,
        "crates": { CRATE_VERSIONS[1].0: CRATE_VERSIONS[1].1, CRATE_VERSIONS[2].0: CRATE_VERSIONS[2].1 },
        "default_lock": default_lock,
    })
}
