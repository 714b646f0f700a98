//! Command-line flags: one clap struct per subcommand.

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// Learned default policies with information asymmetry: environments, learner, zoo, oracle.
#[derive(Debug, Parser)]
#[command(name = "infoasym", version, about)]
pub struct Cli {
    /// The command.
    #[command(subcommand)]
    pub command: Command,
    /// Trust this publisher key for zoo releases: a minisign `.pub` file, a folder of them, or
    /// a base64 key (repeatable; also INFOASYM_TRUSTED_KEYS, `:`-separated). With a trust list,
    /// unsigned and untrusted releases are refused.
    #[arg(long, global = true, value_name = "KEY")]
    pub trust: Vec<String>,
    /// Load unsigned or untrusted releases even where a trust list is configured (a warning is
    /// printed; also INFOASYM_ALLOW_UNSIGNED=1).
    #[arg(long, global = true)]
    pub allow_unsigned: bool,
    /// A private CA's certificate (PEM) to trust for https:// registries and rediss:// (besides
    /// the system's; SSL_CERT_FILE replaces the system's).
    #[arg(long, global = true, value_name = "FILE")]
    pub ca_cert: Option<PathBuf>,
    /// Train image encoders through burn's composed convolution graph (NCHW) instead of the
    /// channels-last nodes (the default, 1.5–2× faster; not bit for bit the same sums). A run
    /// records `"convolutions": "burn"` in its provenance.
    #[arg(long, global = true)]
    pub burn_convolutions: bool,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Environments: list walkers and tasks, roll out a policy.
    #[command(subcommand)]
    Env(EnvCommand),
    /// Train one seed of an experiment.
    Train(TrainArgs),
    /// Evaluate a run with mean actions; record trajectories and KL.
    Eval(EvalArgs),
    /// Distil a default policy from a finished run's policy (offline, on the policy's own
    /// states); the output folder is a run folder `zoo publish` takes.
    Distil(DistilArgs),
    /// Run variants × seeds of an experiment (or a V-trace experiment's arms × seeds) and write
    /// a comparison report.
    Compare(CompareArgs),
    /// Exact tabular oracle for KL-regularised RL.
    Oracle(OracleArgs),
    /// The default-policy registry.
    #[command(subcommand)]
    Zoo(ZooCommand),
    /// The V-trace actor-critic on the first-person maze (discrete actions, recurrent agent,
    /// uniform / vector / feed-forward / LSTM defaults).
    #[command(subcommand)]
    Vtrace(VtraceCommand),
    /// An actor process for a remote run (`train … --redis URL`): pull parameters, act, push
    /// sequences through Redis.
    Actor(ActorArgs),
}

/// `infoasym actor`
#[derive(Debug, Args)]
pub struct ActorArgs {
    /// Redis URL, e.g. redis://127.0.0.1:6379/.
    #[arg(long)]
    pub redis: String,
    /// The run to act for (the learner's --run).
    #[arg(long)]
    pub run: String,
    /// This actor's id, unique among the run's actors (reuse it when restarting this actor).
    #[arg(long)]
    pub id: String,
    /// Stop after this many episodes (default: when the learner finishes).
    #[arg(long)]
    pub max_episodes: Option<u64>,
    /// Seconds to wait for the learner to publish the run before exiting with an error (the
    /// actor says what it waits for after 3 s); `--wait` is the older name.
    #[arg(long = "wait-timeout", alias = "wait", default_value_t = 120)]
    pub wait: u64,
}

/// `infoasym env ...`
#[derive(Debug, Subcommand)]
pub enum EnvCommand {
    /// Every task a user can run: the task files under `--tasks` (physics tasks with their
    /// camera group where they have one, first-person mazes with their discrete actions), then
    /// every walker × task kind with its default parameters.
    List {
        /// Print JSON (`{"task_files": [...], "kinds": [...]}`) instead of tables.
        #[arg(long)]
        json: bool,
        /// Folder of task files, searched recursively (experiment and oracle specs left out).
        #[arg(long, default_value = "tasks")]
        tasks: std::path::PathBuf,
    },
    /// Roll out a fixed policy and report returns, lengths, ends and throughput.
    Rollout(RolloutArgs),
}

/// A fixed rollout policy.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum RolloutPolicy {
    /// Uniform random actions in [-1, 1].
    Random,
    /// All-zero actions.
    Zero,
}

/// `infoasym env rollout`
#[derive(Debug, Args)]
pub struct RolloutArgs {
    /// Task file (e.g. tasks/quadruped/go_to_k_targets.toml).
    pub task: PathBuf,
    /// Policy to roll out.
    #[arg(long, value_enum, default_value = "random")]
    pub policy: RolloutPolicy,
    /// Number of episodes.
    #[arg(long, default_value_t = 5)]
    pub episodes: usize,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Write a 3-D replay of the episodes to this HTML page (opens in a browser, offline).
    #[arg(long)]
    pub html: Option<PathBuf>,
    /// Write what the walker's camera sees in the first episode to this PNG (a strip of frames;
    /// tasks with a `[camera]` table).
    #[arg(long)]
    pub frames: Option<PathBuf>,
    /// Every how many control steps a frame goes into the strip.
    #[arg(long, default_value_t = 10)]
    pub frame_every: usize,
}

/// `infoasym oracle`
#[derive(Debug, Args)]
pub struct OracleArgs {
    /// Oracle spec (e.g. tasks/oracle/gridworld.toml).
    pub spec: PathBuf,
    /// Folder for the PNG heatmaps (default: next to nothing — `oracle-out/`).
    #[arg(long, default_value = "oracle-out")]
    pub out: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// `infoasym train`
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Experiment file (e.g. tasks/experiments/ball_shaped.toml).
    pub experiment: PathBuf,
    /// Run folder (default runs/<experiment>-seed<S>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Seed (default: the experiment's first seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Environment-step budget.
    #[arg(long)]
    pub steps: Option<u64>,
    /// Parallel actors.
    #[arg(long)]
    pub actors: Option<usize>,
    /// Continue a killed run from its checkpoint (same curves, appended).
    #[arg(long)]
    pub resume: bool,
    #[command(flatten)]
    pub default: DefaultArgs,
    #[command(flatten)]
    pub zoo: RegistryArgs,
    #[command(flatten)]
    pub remote: RemoteArgs,
}

/// Where releases come from: `--registry` (a zoo folder or an http(s) URL, default `./zoo`) and
/// `--cache` (where a remote registry's downloads are kept and re-verified). Every command that
/// reads the zoo takes these two, declared once here.
#[derive(Debug, Args, Clone)]
pub struct RegistryArgs {
    /// Registry: a zoo folder or an http(s) URL.
    #[arg(long, default_value = "zoo")]
    pub registry: String,
    /// Cache folder for a remote registry.
    #[arg(long)]
    pub cache: Option<PathBuf>,
}

/// Remote actors: learn from `infoasym actor` processes through Redis instead of local actors.
#[derive(Debug, Args, Clone)]
pub struct RemoteArgs {
    /// Redis URL (e.g. redis://127.0.0.1:6379/): learn from remote actors through it.
    #[arg(long)]
    pub redis: Option<String>,
    /// Run name for the actors' --run (default: the run folder's name).
    #[arg(long, requires = "redis")]
    pub run: Option<String>,
    /// Publish parameters every this many updates.
    #[arg(long, default_value_t = 50, requires = "redis")]
    pub publish_every: u64,
    /// Actors refresh parameters every this many env steps.
    #[arg(long, default_value_t = 100, requires = "redis")]
    pub refresh_env_steps: u64,
    /// Stream length (sequences) at which actors wait instead of adding.
    #[arg(long, default_value_t = 100, requires = "redis")]
    pub max_backlog: usize,
    /// Give up after this many seconds without a sequence from any actor (the learner's state is
    /// checkpointed first; --resume continues). Default: wait, saying so every 30 s.
    #[arg(long, value_name = "SECONDS", requires = "redis")]
    pub idle_timeout: Option<f64>,
}

/// Loading a pretrained default policy.
#[derive(Debug, Args, Clone)]
pub struct DefaultArgs {
    /// Zoo reference: `name`, `name@1.2.0`, `name@^1`, `name@latest`.
    #[arg(long = "default")]
    pub reference: Option<String>,
    /// How to use it.
    #[arg(long = "default-mode", value_enum)]
    pub mode: Option<DefaultModeArg>,
}

/// `--default-mode`.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum DefaultModeArg {
    /// Loaded, never updated.
    Frozen,
    /// Loaded, then trained.
    Finetune,
}

impl From<DefaultModeArg> for infoasym_learn::DefaultMode {
    fn from(mode: DefaultModeArg) -> Self {
        match mode {
            DefaultModeArg::Frozen => infoasym_learn::DefaultMode::Frozen,
            DefaultModeArg::Finetune => infoasym_learn::DefaultMode::Finetune,
        }
    }
}

/// `infoasym eval`
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Run folder.
    pub run_dir: PathBuf,
    /// Episodes.
    #[arg(long, default_value_t = 10)]
    pub episodes: usize,
    /// Seed of the evaluation episodes.
    #[arg(long, default_value_t = 1000)]
    pub seed: u64,
    /// Write per-step position, KL[π‖π0] and the action (a0, a1, …) to this CSV (and a PNG
    /// beside it; on tasks with a camera also `<name>_camera.png`, what the policy saw in the
    /// first episode).
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Write a 3-D replay of the episodes (with KL[π‖π0] under the scene) to this HTML page.
    #[arg(long)]
    pub html: Option<PathBuf>,
}

/// `infoasym distil`
#[derive(Debug, Args)]
pub struct DistilArgs {
    /// The teacher: a finished run folder (its policy and task).
    pub run_dir: PathBuf,
    /// The groups the distilled default reads, e.g. `proprio` or `proprio,box`.
    #[arg(long)]
    pub info: String,
    /// Output run folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Episodes the teacher plays (sampled actions) for demonstrations.
    #[arg(long, default_value_t = 200)]
    pub episodes: usize,
    /// Base seed of those episodes.
    #[arg(long, default_value_t = 4000)]
    pub episode_seed: u64,
    /// Adam updates.
    #[arg(long, default_value_t = 20000)]
    pub updates: usize,
    /// States per update.
    #[arg(long, default_value_t = 256)]
    pub batch_size: usize,
    /// Adam step size.
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    /// Seed of the default's initialisation and batch order.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// `infoasym zoo ...`
#[derive(Debug, Subcommand)]
pub enum ZooCommand {
    /// Releases in a registry.
    List {
        #[command(flatten)]
        zoo: RegistryArgs,
    },
    /// A release's model card (its README.md), or its manifest where it has no card.
    Show {
        /// Reference.
        reference: String,
        /// Print the manifest even where there is a card.
        #[arg(long)]
        manifest: bool,
        #[command(flatten)]
        zoo: RegistryArgs,
    },
    /// (Re)write a local release's model card from its manifest and a measurement of its
    /// behaviour acting alone (what `zoo publish` does for new releases).
    Card {
        /// Reference (or --all).
        reference: Option<String>,
        /// Every release in the zoo.
        #[arg(long)]
        all: bool,
        /// Zoo folder.
        #[arg(long, default_value = "zoo")]
        to: String,
    },
    /// Re-hash and strictly re-parse releases; with --eval, re-run their evaluation protocol.
    Verify {
        /// Reference (or --all).
        reference: Option<String>,
        /// Every release in the index.
        #[arg(long)]
        all: bool,
        /// Re-run the declared evaluation and compare with the recorded metrics.
        #[arg(long)]
        eval: bool,
        #[command(flatten)]
        zoo: RegistryArgs,
    },
    /// Publish a run's default policy.
    Publish(PublishArgs),
    /// Download and verify a release into the cache.
    Pull {
        /// Reference.
        reference: String,
        /// Registry URL.
        #[arg(long)]
        registry: String,
        /// Cache folder.
        #[arg(long)]
        cache: Option<PathBuf>,
    },
    /// Forward pass from manifest + weights: prints {"mean": [...], "std": [...]} for a
    /// Gaussian default, {"probs": [...], "marginals": {...}} for a categorical one.
    Infer {
        /// Reference.
        reference: String,
        /// Gaussian defaults: the selected observation (the manifest's input layout) as a JSON
        /// array; with `--image`, every group but the image.
        #[arg(long, required_unless_present = "previous_actions")]
        obs: Option<String>,
        /// Categorical defaults: the actions taken so far this episode, comma-separated (empty
        /// for the first step); an LSTM default reads them all in order, a feed-forward one the
        /// last.
        #[arg(long)]
        previous_actions: Option<String>,
        /// Categorical defaults that read `previous_reward`: the reward after each of those
        /// actions, comma-separated, one per previous action (required for such a default once
        /// an action was taken; the first step's previous reward is 0).
        #[arg(long)]
        previous_rewards: Option<String>,
        /// An RGB(A) PNG of the release's camera size, for a release that reads an image group
        /// (it fills that group's slice).
        #[arg(long)]
        image: Option<PathBuf>,
        #[command(flatten)]
        zoo: RegistryArgs,
    },
    /// What a release's default does acting alone (mean or sampled actions) on its source task
    /// or a given one, beside a uniformly random policy: return, success, distance walked, box
    /// displacement.
    Behaviour {
        /// Reference.
        reference: String,
        /// Episodes per policy.
        #[arg(long, default_value_t = 10)]
        episodes: usize,
        /// Seed of the episodes.
        #[arg(long, default_value_t = 2000)]
        seed: u64,
        /// Act with sampled actions (the default's full distribution, what the KL pulls the
        /// policy towards) instead of its mean.
        #[arg(long)]
        sampled: bool,
        /// A task file to act on instead of the release's source task (e.g. a transfer target:
        /// the default acts blind to the new task's goal, and its success is chance).
        #[arg(long)]
        task: Option<PathBuf>,
        /// Write a 3-D replay of the default's episodes to this HTML page.
        #[arg(long)]
        html: Option<PathBuf>,
        #[command(flatten)]
        zoo: RegistryArgs,
    },
    /// Make a publisher key pair: `<out>/<name>.key` (secret: keep it out of every repository)
    /// and `<out>/<name>.pub` (public: add it to a zoo's `trusted_keys/`). Minisign's format.
    Keygen {
        /// Folder to write the two files to.
        #[arg(long)]
        out: PathBuf,
        /// Key name (file stem), e.g. `infoasym-publisher`.
        #[arg(long)]
        name: String,
        /// Store the secret key unencrypted (minisign's -W). Otherwise it is encrypted with the
        /// password in INFOASYM_SIGNING_PASSWORD, or one asked for on the terminal.
        #[arg(long)]
        unencrypted: bool,
    },
    /// Sign an already published local release (its bytes do not change; the signature is
    /// added to its folder and its index entry).
    Sign {
        /// Reference (or --all).
        reference: Option<String>,
        /// Every unsigned release in the zoo.
        #[arg(long)]
        all: bool,
        /// The publisher's secret key (from `zoo keygen` or `minisign -G`).
        #[arg(long)]
        key: PathBuf,
        /// Zoo folder.
        #[arg(long, default_value = "zoo")]
        to: String,
    },
    /// Point an alias (e.g. `paper`) at a version; the history is kept.
    Alias {
        /// Release name.
        name: String,
        /// Alias.
        alias: String,
        /// Version.
        version: String,
        /// Zoo folder.
        #[arg(long, default_value = "zoo")]
        to: String,
    },
}

/// `infoasym zoo publish`
#[derive(Debug, Args)]
pub struct PublishArgs {
    /// Run folder (with run.json and default.safetensors).
    pub run_dir: PathBuf,
    /// Release name.
    #[arg(long)]
    pub name: String,
    /// Semantic version.
    #[arg(long)]
    pub version: String,
    /// Description.
    #[arg(long, default_value = "")]
    pub description: String,
    /// Zoo folder or WebDAV URL.
    #[arg(long, default_value = "zoo")]
    pub to: String,
    /// Episodes of the recorded evaluation.
    #[arg(long, default_value_t = 5)]
    pub eval_episodes: usize,
    /// Cache folder (remote publishes stage here).
    #[arg(long)]
    pub cache: Option<PathBuf>,
    /// Sign the release with this publisher secret key (from `zoo keygen`): the signature is
    /// written with the release, atomically.
    #[arg(long, value_name = "KEYFILE")]
    pub sign: Option<PathBuf>,
}

/// `infoasym compare`
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Comparison file (e.g. tasks/experiments/compare_ball_transfer.toml), or a V-trace
    /// experiment (tasks/experiments/vtrace/*.toml: its arms are compared as `vtrace compare`
    /// compares them).
    pub spec: PathBuf,
    /// Report folder (default runs/<comparison>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Override every run's environment-step budget.
    #[arg(long)]
    pub steps: Option<u64>,
    /// Registry for variants that load a default.
    #[arg(long, default_value = "zoo")]
    pub registry: String,
    /// Runs trained at once, each in its own `infoasym train` process (log beside its run
    /// folder). Every run is deterministic given its seed, so the report does not depend on it.
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Train nothing: report the runs as far as they have got (unfinished ones marked).
    #[arg(long)]
    pub report_only: bool,
    /// Copy each run's eval.csv, metrics.csv and run.json, the variants' specs and the summary
    /// here (e.g. results/<comparison>; small text files, never checkpoints).
    #[arg(long)]
    pub results: Option<PathBuf>,
    /// Copy the figures here as <comparison>-<figure>.png/svg (e.g. docs/figures).
    #[arg(long)]
    pub figures: Option<PathBuf>,
}

/// `infoasym vtrace ...`
#[derive(Debug, Subcommand)]
pub enum VtraceCommand {
    /// Train one arm × seed of a V-trace experiment.
    Train(VtraceTrainArgs),
    /// Run every arm × seed of a V-trace experiment that has not finished, then write the
    /// comparison (tables, statistics, figures).
    Compare(VtraceCompareArgs),
}

/// `infoasym vtrace train`
#[derive(Debug, Args)]
pub struct VtraceTrainArgs {
    /// Experiment file (e.g. tasks/experiments/vtrace/explore_648.toml).
    pub experiment: PathBuf,
    /// The arm.
    #[arg(long)]
    pub arm: String,
    /// Seed (default: the experiment's first).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Environment-step budget (default: the experiment's).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Run folder (default runs/<experiment>/<arm>-seed<S>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Continue from the run folder's checkpoint (written every `checkpoint_every` batches),
    /// reproducing the uninterrupted run; a folder without one starts afresh.
    #[arg(long)]
    pub resume: bool,
}

/// `infoasym vtrace compare`
#[derive(Debug, Args)]
pub struct VtraceCompareArgs {
    /// Experiment file.
    pub experiment: PathBuf,
    /// Folder of the run folders (default runs/<experiment>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Where the small result files go (per-run eval CSVs, summary, report).
    #[arg(long)]
    pub results: Option<PathBuf>,
    /// Where the figures go (default: the results folder).
    #[arg(long)]
    pub figures: Option<PathBuf>,
    /// Runs at once (each single-threaded).
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Only write the report from finished runs; train nothing.
    #[arg(long)]
    pub report_only: bool,
    /// Train only these of the experiment's seeds now (comma-separated); the report still
    /// covers every finished run.
    #[arg(long, value_delimiter = ',')]
    pub seeds: Option<Vec<u64>>,
}
