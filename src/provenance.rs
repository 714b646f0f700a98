//! What a run records about how it was made: the resolved experiment (task embedded), the commit
//! the binary was built from and whether its tracked files differed from that commit, crate
//! versions, date.

use crate::experiment::ResolvedExperiment;
use std::process::Command;

/// The versions a run and a manifest record: this crate's and the two pinned numerical
/// dependencies (burn, rapier3d) whose changes can change what a trained network does. Written
/// once here; `Cargo.toml` pins the same versions exactly.
pub const CRATE_VERSIONS: [(&str, &str); 3] =
    [("infoasym", env!("CARGO_PKG_VERSION")), ("burn", "0.22.1"), ("rapier3d", "0.36.1")];

/// The commit this binary was built from (`build.rs`), `unknown` outside a git checkout.
pub const BUILD_COMMIT: &str = env!("INFOASYM_BUILD_COMMIT");

/// Whether tracked files differed from [`BUILD_COMMIT`] when the binary was built
/// (`true`, `false` or `unknown`).
pub const BUILD_DIRTY: &str = env!("INFOASYM_BUILD_DIRTY");

/// The committer date of [`BUILD_COMMIT`].
pub const BUILD_COMMIT_DATE: &str = env!("INFOASYM_BUILD_COMMIT_DATE");

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status.success().then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// The provenance JSON stored in `run.json` (and later in zoo manifests). `git_commit` and
/// `git_dirty` describe the code that runs — the binary's build — and `checkout_commit` the
/// working directory's commit at the start of the run, which differs when a binary built from
/// one commit is run in a checkout of another (a note on stderr says so).
pub fn record(resolved: &ResolvedExperiment, default_lock: Option<&str>) -> serde_json::Value {
    let checkout = git(&["rev-parse", "HEAD"]);
    if let Some(c) = checkout.as_deref().filter(|c| *c != BUILD_COMMIT) {
        eprintln!(
            "note: this binary was built from commit {BUILD_COMMIT} but runs in a checkout at {c}; the run records the build's commit"
        );
    }
    serde_json::json!({
        "experiment": resolved.experiment,
        "experiment_source": resolved.source,
        "task_spec": resolved.task_spec,
        "git_commit": BUILD_COMMIT,
        "git_dirty": match BUILD_DIRTY { "true" => Some(true), "false" => Some(false), _ => None },
        "commit_date": BUILD_COMMIT_DATE,
        "checkout_commit": checkout,
        "infoasym_version": CRATE_VERSIONS[0].1,
        "crates": { CRATE_VERSIONS[1].0: CRATE_VERSIONS[1].1, CRATE_VERSIONS[2].0: CRATE_VERSIONS[2].1 },
        "default_lock": default_lock,
    })
}
