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
use infoasym_zoo::trust::TrustPolicy;
use infoasym_zoo::{LocalZoo, Reference, ZooIndex};
use std::path::PathBuf;
use std::sync::OnceLock;
use std::time::Duration;

/// How this process reaches and trusts registries: the binary's global `--trust`,
/// `--allow-unsigned` and `--ca-cert` flags, set once at start-up (every command that loads a
/// default goes through [`Registry::open`], so none can forget them). Unset, the environment's
/// (`INFOASYM_TRUSTED_KEYS`, `INFOASYM_ALLOW_UNSIGNED`, `SSL_CERT_FILE`) apply alone. Child
/// processes (`compare --jobs N`) inherit the environment, not these flags.
#[derive(Debug, Clone, Default)]
pub struct RegistryOptions {
    /// Trusted publisher keys: `.pub` files, folders of them, or base64 keys.
    pub trust: Vec<String>,
    /// Load unsigned or untrusted releases where a trust list is configured (with a warning).
    pub allow_unsigned: bool,
    /// A private CA's PEM file for HTTPS registries (and `rediss://`).
    pub ca_cert: Option<PathBuf>,
}

static OPTIONS: OnceLock<RegistryOptions> = OnceLock::new();

/// Sets this process's [`RegistryOptions`] (once; later calls are refused).
pub fn set_registry_options(options: RegistryOptions) -> anyhow::Result<()> {
    OPTIONS.set(options).map_err(|_| anyhow::anyhow!("registry options are set once per process"))
}

/// This process's [`RegistryOptions`] (defaults where unset).
pub fn registry_options() -> RegistryOptions {
    OPTIONS.get().cloned().unwrap_or_default()
}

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
    /// `http(s)://...` is remote, anything else a folder; loads are checked against this
    /// process's trust list ([`RegistryOptions`]; a local zoo adds its own `trusted_keys/`).
    pub fn open(spec: &str, cache: &Option<PathBuf>) -> anyhow::Result<Self> {
        let options = registry_options();
        let trust = TrustPolicy::from_args(&options.trust, options.allow_unsigned)?;
        if spec.starts_with("http://") || spec.starts_with("https://") {
            let cache = cache.clone().unwrap_or_else(default_cache);
            let remote = RemoteZoo::new(spec, cache, Duration::from_secs(10), options.ca_cert.as_deref())?;
            Ok(Registry::Remote(remote.with_trust(trust)))
        } else {
            Ok(Registry::Local(LocalZoo::open(spec).with_trust(trust)))
        }
    }

    /// The trust policy loads are checked against.
    pub fn trust_policy(&self) -> anyhow::Result<TrustPolicy> {
        Ok(match self {
            Registry::Local(z) => z.trust_policy()?,
            Registry::Remote(z) => z.trust_policy().clone(),
        })
    }

    /// The registry's index.
    pub fn index(&self) -> anyhow::Result<ZooIndex> {
        Ok(match self {
            Registry::Local(z) => z.index()?,
            Registry::Remote(z) => z.index()?,
        })
    }

    /// Resolves and verifies a release; says on stderr when it loads without a trusted
    /// signature (the policy allowed it: no trust list, or `--allow-unsigned`).
    pub fn load(&self, r: &Reference) -> anyhow::Result<LoadedRelease> {
        let rel = match self {
            Registry::Local(z) => z.load(r)?,
            Registry::Remote(z) => z.pull(r)?,
        };
        if let Some(w) = rel.signer.warning(&format!("{}@{}", rel.release.name, rel.release.version)) {
            eprintln!("warning: {w}");
        }
        Ok(rel)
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
