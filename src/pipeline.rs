//! Training one seed of an experiment, the way `infoasym train` and `infoasym compare` do it:
//! flags override the spec, the spec is validated again, a pretrained default is resolved with
//! every compatibility check and locked, one environment is built per actor, and the run records
//! its provenance. A library user describes the run as a [`TrainJob`] and gets the same run
//! folder the CLI would write.
//!
//! ```no_run
//! use infoasym::pipeline::TrainJob;
//! let job = TrainJob {
//!     default: Some("quadruped-mb-box@^1".into()),
//!     default_mode: Some(infoasym::learn::DefaultMode::Frozen),
//!     steps: Some(3000),
//!     ..TrainJob::new("tasks/experiments/quadruped_box_and_go_small.toml")
//! };
//! let info = job.prepare()?.train(None)?;
//! println!("{} learner steps", info.learner_steps);
//! # Ok::<(), anyhow::Error>(())
//! ```

use crate::defaults::load_default;
use crate::experiment::{ExperimentSpec, ResolvedExperiment};
use anyhow::{Context, bail};
use infoasym_envs::{PhysicsEnv, TaskSpec};
use infoasym_learn::run::folder::RunInfo;
use infoasym_learn::run::metrics::MetricsRow;
use infoasym_learn::trainer::{TrainRequest, train};
use infoasym_learn::{DefaultMode, LoadedDefault};
use std::path::PathBuf;

/// One training run: an experiment file and what overrides it.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainJob {
    /// Experiment file (`tasks/experiments/*.toml`).
    pub experiment: PathBuf,
    /// Run folder; `runs/<experiment stem>-seed<S>` when `None`.
    pub out: Option<PathBuf>,
    /// Seed; the experiment's first seed when `None`.
    pub seed: Option<u64>,
    /// Environment-step budget overriding the experiment's.
    pub steps: Option<u64>,
    /// Number of actors overriding the experiment's.
    pub actors: Option<usize>,
    /// Continue from the run folder's checkpoint.
    pub resume: bool,
    /// A zoo reference overriding the experiment's `default`.
    pub default: Option<String>,
    /// Default mode overriding the experiment's `agent.default_mode`.
    pub default_mode: Option<DefaultMode>,
    /// Registry the default is resolved in: a zoo folder or an http(s) URL.
    pub registry: String,
    /// Cache folder for a remote registry.
    pub cache: Option<PathBuf>,
}

impl TrainJob {
    /// The `infoasym train` arguments that run this job in another process (`compare --jobs`
    /// starts its children with them): every field becomes its flag, and the destructuring
    /// below stops compiling when a field is added without one, so nothing a job sets can be
    /// dropped on the way to a child. A default mode the CLI has no flag value for (`learned`,
    /// `expert`: they come from the experiment file) is an error rather than lost.
    pub fn to_args(&self) -> anyhow::Result<Vec<std::ffi::OsString>> {
        let TrainJob { experiment, out, seed, steps, actors, resume, default, default_mode, registry, cache } = self;
        let mut args: Vec<std::ffi::OsString> = vec!["train".into(), experiment.into()];
        let mut flag = |name: &str, value: std::ffi::OsString| {
            args.push(name.into());
            args.push(value);
        };
        if let Some(out) = out {
            flag("--out", out.into());
        }
        if let Some(seed) = seed {
            flag("--seed", seed.to_string().into());
        }
        if let Some(steps) = steps {
            flag("--steps", steps.to_string().into());
        }
        if let Some(actors) = actors {
            flag("--actors", actors.to_string().into());
        }
        if let Some(default) = default {
            flag("--default", default.into());
        }
        if let Some(mode) = default_mode {
            let value = match mode {
                DefaultMode::Frozen => "frozen",
                DefaultMode::Finetune => "finetune",
                DefaultMode::Learned | DefaultMode::Expert => {
                    bail!("default mode {mode:?} has no --default-mode flag: set agent.default_mode in the experiment")
                }
            };
            flag("--default-mode", value.into());
        }
        flag("--registry", registry.into());
        if let Some(cache) = cache {
            flag("--cache", cache.into());
        }
        if *resume {
            args.push("--resume".into());
        }
        Ok(args)
    }

    /// The experiment as written: first seed, its own budget and default, registry `./zoo`.
    pub fn new(experiment: impl Into<PathBuf>) -> Self {
        TrainJob {
            experiment: experiment.into(),
            out: None,
            seed: None,
            steps: None,
            actors: None,
            resume: false,
            default: None,
            default_mode: None,
            registry: "zoo".into(),
            cache: None,
        }
    }

    /// Loads and validates the experiment with the overrides applied and resolves its default;
    /// nothing is written yet.
    pub fn prepare(&self) -> anyhow::Result<PreparedRun> {
        let mut resolved = ExperimentSpec::load(&self.experiment)?;
        let exp = &mut resolved.experiment;
        exp.run.seed = self.seed.unwrap_or(exp.seeds[0]);
        if let Some(n) = self.steps {
            exp.run.total_env_steps = n;
        }
        if let Some(n) = self.actors {
            exp.run.actors = n;
        }
        exp.validate()
            .map_err(|e| anyhow::anyhow!("experiment {} with the flags given: {e}", self.experiment.display()))?;
        let default = resolve_default(
            self.default.as_deref(),
            self.default_mode,
            exp,
            &self.registry,
            &self.cache,
            &resolved.task_spec,
        )?;
        let out = self.out.clone().unwrap_or_else(|| {
            let stem = self.experiment.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            PathBuf::from("runs").join(format!("{stem}-seed{}", exp.run.seed))
        });
        Ok(PreparedRun { resolved, out, default, resume: self.resume })
    }
}

/// A validated run, ready to train.
pub struct PreparedRun {
    /// The experiment with overrides applied and its task embedded (what the run records).
    pub resolved: ResolvedExperiment,
    /// The run folder.
    pub out: PathBuf,
    /// The resolved default: weights and the lock text written to `default.lock`.
    pub default: Option<(LoadedDefault, String)>,
    /// Continue from the checkpoint.
    pub resume: bool,
}

impl PreparedRun {
    /// Trains into [`PreparedRun::out`]; `on_round` is called after every round (progress).
    pub fn train(self, on_round: Option<&mut dyn FnMut(&MetricsRow)>) -> anyhow::Result<RunInfo> {
        let out = &self.out;
        std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
        if let Some((_, lock)) = &self.default {
            infoasym_spec::atomic::atomic_write(&out.join("default.lock"), lock.as_bytes())
                .context("writing default.lock")?;
        }
        let exp = &self.resolved.experiment;
        let envs = (0..exp.run.actors.max(1))
            .map(|_| PhysicsEnv::new(&self.resolved.task_spec))
            .collect::<Result<Vec<_>, _>>()?;
        let provenance = crate::provenance::record(&self.resolved, self.default.as_ref().map(|(_, l)| l.as_str()));
        let evaluator = crate::evaluation::TaskEvaluator {
            spec: self.resolved.task_spec.clone(),
            episodes: exp.run.eval_episodes(),
            seed: exp.run.eval_seed(),
        };
        Ok(train(TrainRequest {
            agent: exp.agent.clone(),
            run: exp.run.clone(),
            envs,
            out: out.clone(),
            resume: self.resume,
            loaded_default: self.default.map(|(d, _)| d),
            provenance,
            stop_after_rounds: None,
            on_round,
            evaluator: (exp.run.eval_every_env_steps > 0)
                .then(|| Box::new(evaluator) as Box<dyn infoasym_learn::run::evaluation::Evaluate>),
        })?)
    }
}

/// How a remote run (actors in other processes, through Redis) is wired.
#[derive(Debug, Clone)]
pub struct RemoteOptions {
    /// The run's Redis (`redis://host:port/`, `rediss://` for TLS).
    pub redis: infoasym_remote::RedisEndpoint,
    /// Run name (actors join with `infoasym actor --run NAME`).
    pub run_name: String,
    /// Publish parameters every this many updates.
    pub publish_every: u64,
    /// Actors refresh their parameters every this many env steps.
    pub refresh_env_steps: u64,
    /// Stream length (sequences) at which actors wait.
    pub max_backlog: usize,
    /// Stop (checkpointed, with an error) after this long without any sequence; `None` waits.
    pub idle_timeout: Option<std::time::Duration>,
}

impl PreparedRun {
    /// Trains from remote actors (see `infoasym_remote::learner`) into [`PreparedRun::out`];
    /// `on_row` is called after every metrics row. Returns the run info and the stream counts.
    pub fn train_remote(
        self,
        remote: &RemoteOptions,
        on_row: Option<&mut dyn FnMut(&MetricsRow)>,
    ) -> anyhow::Result<(RunInfo, infoasym_remote::learner::StreamCounts)> {
        let out = &self.out;
        // Reach Redis before touching the run folder: a wrong password, a TLS-only server or
        // an untrusted certificate fails here, with nothing written and nothing lost.
        infoasym_remote::connect(&remote.redis)?;
        std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
        if let Some((_, lock)) = &self.default {
            infoasym_spec::atomic::atomic_write(&out.join("default.lock"), lock.as_bytes())
                .context("writing default.lock")?;
        }
        let exp = &self.resolved.experiment;
        let env = PhysicsEnv::new(&self.resolved.task_spec)?;
        let provenance = crate::provenance::record(&self.resolved, self.default.as_ref().map(|(_, l)| l.as_str()));
        use infoasym_spec::Env;
        Ok(infoasym_remote::learner::train_remote(infoasym_remote::learner::RemoteTrainRequest {
            redis: remote.redis.clone(),
            run_name: remote.run_name.clone(),
            agent: exp.agent.clone(),
            run: exp.run.clone(),
            obs_spec: env.observation_spec().clone(),
            action_dim: env.action_spec().dim(),
            task_spec: serde_json::to_value(&self.resolved.task_spec)?,
            walker_sha256: env.walker_def().definition_sha256(),
            out: out.clone(),
            resume: self.resume,
            loaded_default: self.default.map(|(d, _)| d),
            provenance,
            publish_every: remote.publish_every,
            refresh_env_steps: remote.refresh_env_steps,
            max_backlog: remote.max_backlog,
            idle_timeout: remote.idle_timeout,
            row_env_steps: 500,
            on_row,
        })?)
    }
}

/// Resolves the default a run regularises towards: `reference` (else the experiment's
/// `default`) in `registry`, with every compatibility check against `task`; `mode` (else the
/// experiment's `agent.default_mode`) must then be `frozen` or `finetune`. Writes both into `exp`
/// so that the run records what it used; returns the weights and the lock text.
pub fn resolve_default(
    reference: Option<&str>,
    mode: Option<DefaultMode>,
    exp: &mut ExperimentSpec,
    registry: &str,
    cache: &Option<PathBuf>,
    task: &TaskSpec,
) -> anyhow::Result<Option<(LoadedDefault, String)>> {
    if let Some(mode) = mode {
        exp.agent.default_mode = mode;
    }
    let Some(text) = reference.map(str::to_owned).or_else(|| exp.default.clone()) else { return Ok(None) };
    if !matches!(exp.agent.default_mode, DefaultMode::Frozen | DefaultMode::Finetune) {
        bail!("--default {text} needs --default-mode frozen|finetune (or default_mode in the experiment)");
    }
    let (rel, loaded) = load_default(registry, cache, &text, task)?;
    let lock = format!(
        "# resolved by infoasym train; the weights loaded into this run\n[[default]]\nreference = \"{text}\"\nrelease = \"{}@{}\"\nsha256 = \"{}\"\nregistry = \"{registry}\"\n",
        rel.release.name, rel.release.version, rel.release.sha256
    );
    exp.default = Some(text);
    Ok(Some((loaded, lock)))
}
