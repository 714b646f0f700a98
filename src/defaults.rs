//! Loading a published default policy for a task, with every compatibility check — the library
//! entry point the CLI's `--default` and `zoo` commands go through, so a Rust user who loads a
//! default gets the same refusals: walker name, walker definition hash (physics and layout), and
//! the input layout against the task's observation groups (which includes the information set:
//! a box default on a task without a `box` group is refused).
//!
//! ```no_run
//! use infoasym::defaults::load_default;
//! let task = infoasym::envs::TaskSpec::load("tasks/quadruped/move_box_and_go_small.toml".as_ref())?;
//! let (release, default) = load_default("zoo", &None, "quadruped-mb-box@^1", &task)?;
//! println!("{} reads {:?}", default.source, release.manifest.gaussian()?.layout);
//! # Ok::<(), anyhow::Error>(())
//! ```

use anyhow::bail;
use infoasym_envs::{PhysicsEnv, TaskSpec};
use infoasym_learn::LoadedDefault;
use infoasym_spec::Env;
use infoasym_zoo::remote::{RemoteZoo, default_cache};
use infoasym_zoo::store::LoadedRelease;
use infoasym_zoo::{LocalZoo, Reference, ZooIndex};
use std::path::PathBuf;
use std::time::Duration;

/// Resolves `reference` in `registry` (a zoo folder or an http(s) URL, pulled through `cache`),
/// verifies it (hashes, strict weights) and checks it fits `task`; returns the release and the
/// weights ready for [`infoasym_learn::LearnerSetup::loaded_default`].
pub fn load_default(
    registry: &str,
    cache: &Option<PathBuf>,
    reference: &str,
    task: &TaskSpec,
) -> anyhow::Result<(LoadedRelease, LoadedDefault)> {
    let rel = Registry::open(registry, cache)?.load(&Reference::parse(reference)?)?;
    check_fits(&rel, task)?;
    let source = format!("{}@{}", rel.release.name, rel.release.version);
    let default = LoadedDefault {
        arch: rel.manifest.gaussian()?.clone(),
        weights: rel.weights.clone(),
        normalization: rel.manifest.normalization.affine(),
        source,
    };
    Ok((rel, default))
}

/// A local folder or an HTTP registry.
pub enum Registry {
    /// A zoo folder.
    Local(LocalZoo),
    /// A remote registry.
    Remote(RemoteZoo),
}

impl Registry {
    /// `http(s)://...` is remote, anything else a folder.
    pub fn open(spec: &str, cache: &Option<PathBuf>) -> anyhow::Result<Self> {
        if spec.starts_with("http://") || spec.starts_with("https://") {
            let cache = cache.clone().unwrap_or_else(default_cache);
            Ok(Registry::Remote(RemoteZoo::new(spec, cache, Duration::from_secs(10))?))
        } else {
            Ok(Registry::Local(LocalZoo::open(spec)))
        }
    }

    /// The registry's index.
    pub fn index(&self) -> anyhow::Result<ZooIndex> {
        Ok(match self {
            Registry::Local(z) => z.index()?,
            Registry::Remote(z) => z.index()?,
        })
    }

    /// Resolves and verifies a release.
    pub fn load(&self, r: &Reference) -> anyhow::Result<LoadedRelease> {
        Ok(match self {
            Registry::Local(z) => z.load(r)?,
            Registry::Remote(z) => z.pull(r)?,
        })
    }
}

/// Checks a release against the task it will regularise: walker, walker definition, layout.
pub fn check_fits(rel: &LoadedRelease, task: &TaskSpec) -> anyhow::Result<()> {
    let env = PhysicsEnv::new(task)?;
    let m = &rel.manifest;
    let who = format!("{}@{}", m.name, m.version);
    let walker = m.walker_record()?;
    if walker.name != task.walker.name() {
        bail!("{who} was trained on walker `{}`; this task uses `{}`", walker.name, task.walker.name());
    }
    check_walker_definition(rel, env.walker_def())?;
    m.gaussian()?.layout.check_against(env.observation_spec()).map_err(|e| anyhow::anyhow!("{who}: {e}"))?;
    Ok(())
}

/// A release is only meaningful on the walker physics it was trained on: the manifest's walker
/// hash must be this build's.
pub fn check_walker_definition(rel: &LoadedRelease, def: &infoasym_envs::walkers::WalkerDef) -> anyhow::Result<()> {
    let m = &rel.manifest;
    let w = m.walker_record()?;
    let here = def.definition_sha256();
    if w.definition_sha256 != here {
        bail!(
            "{}@{} was trained on {} spec version {} (definition {}); this build's {} is spec version {} ({}): physics or layout changed — use a release trained on spec version {} (see `infoasym zoo list`) or retrain",
            m.name,
            m.version,
            w.name,
            w.spec_version,
            w.definition_sha256,
            w.name,
            def.spec_version,
            here,
            def.spec_version
        );
    }
    Ok(())
}
