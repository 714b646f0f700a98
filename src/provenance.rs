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

/// Which learner made a run: recorded in every run's provenance, so a run folder says what
/// reads it back (SVG(0)'s `run.json`, V-trace's `summary.json`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Learner {
    /// KL-regularised SVG(0) with Retrace (continuous control).
    Svg0,
    /// The V-trace actor-critic (discrete or continuous actions, the maze tasks).
    Vtrace,
}

impl Learner {
    /// The name recorded.
    pub fn name(self) -> &'static str {
        match self {
            Learner::Svg0 => "svg0",
            Learner::Vtrace => "vtrace",
        }
    }
}

/// What every run records about the code that made it: the binary's build commit, whether its
/// tracked files differed from it, the commit's date, the checkout's commit at the start of the
/// run (which differs when a binary built from one commit runs in a checkout of another: a
/// note on stderr says so), the versions, the learner, and `"convolutions": "burn"` where the
/// image encoders trained through burn's composed graph.
fn build_fields(learner: Learner) -> serde_json::Map<String, serde_json::Value> {
    let checkout = git(&["rev-parse", "HEAD"]);
    if let Some(c) = checkout.as_deref().filter(|c| *c != BUILD_COMMIT) {
        eprintln!(
            "note: this binary was built from commit {BUILD_COMMIT} but runs in a checkout at {c}; the run records the build's commit"
        );
    }
    let mut map = serde_json::Map::new();
    map.insert("git_commit".into(), BUILD_COMMIT.into());
    map.insert("git_dirty".into(), git_dirty().into());
    map.insert("commit_date".into(), BUILD_COMMIT_DATE.into());
    map.insert("checkout_commit".into(), checkout.into());
    map.insert("infoasym_version".into(), CRATE_VERSIONS[0].1.into());
    map.insert(
        "crates".into(),
        serde_json::json!({ CRATE_VERSIONS[1].0: CRATE_VERSIONS[1].1, CRATE_VERSIONS[2].0: CRATE_VERSIONS[2].1 }),
    );
    map.insert("learner".into(), learner.name().into());
    // Recorded only off the default (`--burn-convolutions`), so that runs without an image
    // encoder, and vision runs on the default path, record what they always did.
    if !infoasym_learn::fused_torso::conv_fusion() {
        map.insert("convolutions".into(), "burn".into());
    }
    map
}

fn git_dirty() -> Option<bool> {
    match BUILD_DIRTY {
        "true" => Some(true),
        "false" => Some(false),
        _ => None,
    }
}

/// The provenance JSON stored in an SVG(0) run's `run.json` (and later in zoo manifests): the
/// resolved experiment with its task, the default's lock, and the build fields (commit, dirty flag, checkout, versions, learner).
pub fn record(resolved: &ResolvedExperiment, default_lock: Option<&str>) -> serde_json::Value {
    let mut value = serde_json::json!({
        "experiment": resolved.experiment,
        "experiment_source": resolved.source,
        "task_spec": resolved.task_spec,
        "default_lock": default_lock,
    });
    if let Some(o) = value.as_object_mut() {
        o.extend(build_fields(Learner::Svg0));
    }
    value
}

/// The provenance JSON of a V-trace run (`provenance.json`, what `vtrace publish` reads): the
/// experiment and task as tables, the run (arm config, seed, budget), and the same build fields as [`record`].
pub fn record_vtrace(
    experiment: &impl serde::Serialize,
    source: &std::path::Path,
    task: &impl serde::Serialize,
    run: &impl serde::Serialize,
) -> anyhow::Result<serde_json::Value> {
    let mut map = build_fields(Learner::Vtrace);
    map.insert("experiment".into(), serde_json::to_value(experiment)?);
    map.insert("experiment_source".into(), source.display().to_string().into());
    map.insert("task_spec".into(), serde_json::to_value(task)?);
    map.insert("run".into(), serde_json::to_value(run)?);
    Ok(serde_json::Value::Object(map))
}

/// A resumed run's provenance: what it recorded at its start, with the resuming build appended
/// under `resumed_by` (a run finished by two builds says so).
pub fn note_resume(kept: &mut serde_json::Value) {
    if let Some(o) = kept.as_object_mut() {
        let by = o.entry("resumed_by").or_insert_with(|| serde_json::json!([]));
        if let Some(list) = by.as_array_mut() {
            list.push(serde_json::json!({ "git_commit": BUILD_COMMIT, "git_dirty": git_dirty() }));
        }
    }
}
