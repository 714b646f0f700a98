//! The V-trace run loop: B actors unroll T steps with the latest agent, the learner updates on
//! the batch (and on replayed batches when `updates_per_batch` > 1), and every `eval_every`
//! environment steps the agent plays one episode in each of B held-out evaluation mazes.
//! Writes `metrics.csv` (per logged update), `eval.csv` (per evaluation), `probs.csv`
//! (the default's and the policy's action probabilities, for the marginal figure), the trained
//! `agent.safetensors`, a learned default's `default.safetensors` with its
//! `default_architecture.json` (`infoasym_spec::CategoricalArchitecture`) and `summary.json`
//! into the run folder; the summary is written last and atomically, so a run
//! with a summary is finished (the experiment runner skips it when resuming).

use super::actor::VtraceEnv;
use super::actor::{Actors, ActorsState, AgentPolicy, Unroll, unroll_bytes};
use super::builder::{Built, build};
use super::config::VtraceConfig;
use super::learning::{VtraceLearner, VtraceStats};
use super::losses::categorical::log_softmax_row;
use super::losses::policy_head::PolicyHead;
use super::networks::{AgentNet, DefaultNet, default_architecture};
use crate::LearnError;
use crate::run::budget::RunBudget;
use crate::run::log::LogTable;
use crate::session::RngState;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::path::Path;

/// Offset of evaluation episode seeds (held-out mazes: training never draws these).
pub const EVAL_SEED_OFFSET: u64 = 1 << 40;

/// One run's budget and schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VtraceRun {
    /// The agent.
    pub config: VtraceConfig,
    /// Seed of networks, actors and mazes.
    pub seed: u64,
    /// Env steps, evaluation cadence and episodes, checkpoint cadence (in collected batches; see
    /// [`train_with`]); flattened, so a run's JSON keeps its keys at the top level.
    #[serde(flatten)]
    pub budget: RunBudget,
    /// A default loaded from the zoo instead of a fresh one (its kind must be the config's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loaded_default: Option<LoadedCategoricalDefault>,
}

/// A categorical default from the zoo, as the regulariser of a new run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoadedCategoricalDefault {
    /// Where it came from (`name@version`).
    pub source: String,
    /// Its architecture (from the manifest).
    pub arch: infoasym_spec::CategoricalArchitecture,
    /// Held fixed (`true`) or trained on (`false`: fine-tuned).
    pub frozen: bool,
    /// The safetensors bytes (not written into summaries).
    #[serde(skip)]
    pub weights: Vec<u8>,
}

/// One evaluation.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct EvalRecord {
    /// Environment steps when it ran.
    pub env_steps: u64,
    /// Mean return over the evaluation episodes.
    pub mean_return: f32,
    /// Mean successes (goals reached) per episode.
    pub mean_successes: f32,
}

/// One row of a V-trace run's `metrics.csv` (every 10th update and the last): where the run
/// stood, then the last update's [`VtraceStats`] field for field (the CSV format has no nesting,
/// so the stats' columns are spelled out here; [`VtraceMetricsRow::new`] is the one place that
/// copies them).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct VtraceMetricsRow {
    /// Environment steps so far.
    pub env_steps: u64,
    /// Learner updates so far.
    pub updates: u64,
    /// Mean return of the training episodes finished since the last row (NaN: none).
    pub train_return: f32,
    /// How many there were.
    pub train_episodes: usize,
    pub pg_loss: f32,
    pub value_loss: f32,
    pub mean_kl: f32,
    pub policy_entropy: f32,
    pub default_entropy: f32,
    pub clipped_rho: f32,
    pub mean_target: f32,
    /// A column added after the first V-trace tables were kept: NaN where a table lacks it.
    #[serde(default = "not_logged")]
    pub rho_below_one: f32,
    /// A column added after the first V-trace tables were kept: NaN where a table lacks it.
    #[serde(default = "not_logged")]
    pub alpha: f32,
}

/// What a column a table predates reads as.
fn not_logged() -> f32 {
    f32::NAN
}

impl VtraceMetricsRow {
    /// The row of `stats` at `env_steps` / `updates`.
    pub fn new(env_steps: u64, updates: u64, train_return: f32, train_episodes: usize, stats: &VtraceStats) -> Self {
        let VtraceStats {
            pg_loss,
            value_loss,
            mean_kl,
            policy_entropy,
            default_entropy,
            clipped_rho,
            mean_target,
            rho_below_one,
            alpha,
        } = *stats;
        VtraceMetricsRow {
            env_steps,
            updates,
            train_return,
            train_episodes,
            pg_loss,
            value_loss,
            mean_kl,
            policy_entropy,
            default_entropy,
            clipped_rho,
            mean_target,
            rho_below_one,
            alpha,
        }
    }
}

/// One row of `probs.csv`: a network's mean action probabilities (the marginal figure).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ProbsRow {
    /// Environment steps when they were taken.
    pub env_steps: u64,
    /// `default` (the vector default's, at each evaluation) or `policy` (the agent's batch
    /// mean, every 50th update).
    pub network: String,
    /// The probabilities, space-separated, six decimals.
    pub probs: String,
}

impl ProbsRow {
    fn of(env_steps: u64, network: &str, p: &[f32]) -> Self {
        let text: Vec<String> = p.iter().map(|v| format!("{v:.6}")).collect();
        ProbsRow { env_steps, network: network.into(), probs: text.join(" ") }
    }

    /// The probabilities (unparsable entries skipped).
    pub fn values(&self) -> Vec<f32> {
        self.probs.split(' ').filter_map(|v| v.parse().ok()).collect()
    }
}

/// The three log tables of a V-trace run folder.
pub mod tables {
    /// Per logged update ([`super::VtraceMetricsRow`]).
    pub const METRICS: &str = "metrics.csv";
    /// Per evaluation ([`super::EvalRecord`]).
    pub const EVAL: &str = "eval.csv";
    /// Action probabilities ([`super::ProbsRow`]).
    pub const PROBS: &str = "probs.csv";
}

/// What a finished run reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VtraceSummary {
    /// The run.
    pub run: VtraceRun,
    /// Updates done.
    pub updates: u64,
    /// Every evaluation, in order.
    pub evals: Vec<EvalRecord>,
    /// Mean training-episode return over the last 10 % of the run's finished episodes (none
    /// when no training episode finished).
    pub final_train_return: Option<f32>,
    /// Wall-clock seconds.
    pub seconds: f64,
}

/// Plays one episode in each of `episodes` evaluation environments (seeds past
/// [`EVAL_SEED_OFFSET`], the same at every evaluation) and returns (mean return, mean successes).
#[allow(clippy::too_many_arguments)]
pub fn evaluate<E: VtraceEnv>(
    make_env: &dyn Fn() -> Result<E, LearnError>,
    head: PolicyHead,
    episodes: usize,
    agent: &AgentNet,
    default: Option<&DefaultNet>,
    policy_selector: &infoasym_spec::Selector,
    default_selector: &infoasym_spec::Selector,
    run_seed: u64,
) -> Result<(f32, f32), LearnError> {
    let envs = (0..episodes.max(1)).map(|_| make_env()).collect::<Result<Vec<_>, _>>()?;
    let recurrent = default.and_then(DefaultNet::recurrent_hidden);
    let mut actors = Actors::new(
        envs,
        head,
        EVAL_SEED_OFFSET + run_seed,
        agent.hidden(),
        recurrent,
        policy_selector.clone(),
        default_selector.clone(),
    );
    let mut policy = AgentPolicy::new(agent, policy_selector.clone(), episodes.max(1));
    let done = actors.play_first_episodes(&mut policy, 5_000_000)?;
    let k = done.len().max(1) as f32;
    Ok((
        done.iter().map(|e| e.episode_return).sum::<f32>() / k,
        done.iter().map(|e| e.successes as f32).sum::<f32>() / k,
    ))
}

/// The batch-mean action probabilities of `agent` (and of the default) on an unroll's
/// observations: what the marginal figure reads for a state-dependent network.
fn mean_probs(logits: &[f32], actions: usize) -> Vec<f32> {
    let rows = logits.len() / actions.max(1);
    let mut out = vec![0.0; actions];
    for r in 0..rows {
        for (o, lp) in out.iter_mut().zip(log_softmax_row(&logits[r * actions..(r + 1) * actions])) {
            *o += lp.exp() / rows as f32;
        }
    }
    out
}

/// How a call to [`train_with`] runs beside the run's own settings.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TrainControl {
    /// Continue from `out/checkpoint.bin` (a run without one starts afresh).
    pub resume: bool,
    /// Stop (with [`LearnError::Stopped`]) after this many batches in this call: the tests'
    /// stand-in for a kill; the last checkpoint stays on disk.
    pub stop_after_batches: Option<u64>,
}

/// The loop's own state in a checkpoint (the learner's and the actors' are beside it).
#[derive(Debug, Serialize, Deserialize)]
struct LoopState {
    /// The run the checkpoint belongs to, less its env-step budget (which a resumed run may
    /// extend): a checkpoint of another run is refused.
    fingerprint: String,
    env_steps: u64,
    next_eval: u64,
    batches: u64,
    evals: Vec<EvalRecord>,
    episodes: Vec<f32>,
    pending: Vec<f32>,
    rng: RngState,
    /// Data rows of each CSV the checkpoint covers (rows written after it are dropped on resume).
    rows: [usize; 3],
    seconds: f64,
    replay: usize,
}

/// The checkpoint's file name in a V-trace run folder.
pub const CHECKPOINT: &str = "checkpoint.bin";

fn fingerprint(run: &VtraceRun) -> Result<String, LearnError> {
    let mut v = serde_json::to_value(run).map_err(|e| LearnError::Config(e.to_string()))?;
    if let Some(o) = v.as_object_mut() {
        o.remove("env_steps");
    }
    Ok(v.to_string())
}

/// Runs `run` with environments from `make_env`, writing into `out` (created). `progress` is
/// called with the environment steps done after every update.
pub fn train<E: VtraceEnv>(
    make_env: &dyn Fn() -> Result<E, LearnError>,
    run: &VtraceRun,
    out: &Path,
    progress: &mut dyn FnMut(u64),
) -> Result<VtraceSummary, LearnError> {
    train_with(make_env, run, out, TrainControl::default(), progress)
}

/// [`train`], resumable: every `run.budget.checkpoint_every` batches the learner (networks, optimiser
/// states, α's dual), the actors (LSTM states, RNG, each environment's episode so far), the
/// replayed batches and the loop's counters go into `out/checkpoint.bin` (atomically, sealed);
/// with `control.resume` a run continues from there and reproduces the uninterrupted run bit
/// for bit (its logs are cut back to what the checkpoint covers and continue).
pub fn train_with<E: VtraceEnv>(
    make_env: &dyn Fn() -> Result<E, LearnError>,
    run: &VtraceRun,
    out: &Path,
    control: TrainControl,
    progress: &mut dyn FnMut(u64),
) -> Result<VtraceSummary, LearnError> {
    let start = std::time::Instant::now();
    run.config.validate().map_err(LearnError::Config)?;
    std::fs::create_dir_all(out).map_err(|source| LearnError::Io { path: out.into(), cause: source })?;
    let cfg = &run.config;
    let envs = (0..cfg.batch).map(|_| make_env()).collect::<Result<Vec<_>, _>>()?;
    let Built { mut learner, mut actors, head, policy_selector, default_selector } =
        build(cfg, envs, run.seed, run.loaded_default.as_ref())?;
    let actions = head.outputs();
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| LearnError::Io { path: path.clone(), cause: source }
    };
    let print = fingerprint(run)?;
    let checkpoint_path = out.join(CHECKPOINT);
    let mut replay: VecDeque<Unroll> = VecDeque::with_capacity(cfg.replay);
    let mut rng = ChaCha8Rng::seed_from_u64(run.seed ^ 0x005E_ED0F_4E91);
    let (mut env_steps, mut next_eval, mut batches) = (0u64, 0u64, 0u64);
    let mut evals = Vec::new();
    let mut episodes: Vec<f32> = Vec::new();
    let mut pending: Vec<f32> = Vec::new();
    let mut rows = [0usize; 3];
    let mut seconds_before = 0.0;
    let resumed = control.resume && checkpoint_path.exists();
    if resumed {
        let parts = crate::run::checkpoint::read(&checkpoint_path)?;
        let get = |k: &str| parts.get(k).ok_or_else(|| LearnError::Weights(format!("checkpoint lacks `{k}`")));
        let state: LoopState =
            serde_json::from_slice(get("loop")?).map_err(|e| LearnError::Weights(format!("loop: {e}")))?;
        if state.fingerprint != print {
            return Err(LearnError::ResumeMismatch { path: checkpoint_path.clone() });
        }
        learner.restore(&parts)?;
        let actors_state: ActorsState =
            serde_json::from_slice(get("actors")?).map_err(|e| LearnError::Weights(format!("actors: {e}")))?;
        actors.restore(actors_state)?;
        for i in 0..state.replay {
            replay.push_back(unroll_bytes::decode(get(&format!("replay/{i:04}"))?)?);
        }
        rng = state.rng.restore();
        (env_steps, next_eval, batches) = (state.env_steps, state.next_eval, state.batches);
        (evals, episodes, pending, rows, seconds_before) =
            (state.evals, state.episodes, state.pending, state.rows, state.seconds);
    }
    let keep = |i: usize| if resumed { rows[i] } else { 0 };
    let metrics = LogTable::<VtraceMetricsRow>::open(&out.join(tables::METRICS), "V-trace metrics", keep(0))?;
    let eval_csv = LogTable::<EvalRecord>::open(&out.join(tables::EVAL), "V-trace evaluations", keep(1))?;
    let probs_csv = LogTable::<ProbsRow>::open(&out.join(tables::PROBS), "V-trace action probabilities", keep(2))?;
    let per_batch = (cfg.unroll * cfg.batch) as u64;
    let mut batches_here = 0u64;
    loop {
        if env_steps >= next_eval || env_steps >= run.budget.env_steps {
            let agent = learner.agent();
            let default = learner.default_net();
            let (mean_return, mean_successes) = evaluate(
                make_env,
                head,
                run.budget.eval_episodes,
                &agent,
                default.as_ref(),
                &policy_selector,
                &default_selector,
                run.seed,
            )?;
            let record = EvalRecord { env_steps, mean_return, mean_successes };
            eval_csv.append(&record)?;
            rows[1] += 1;
            evals.push(record);
            next_eval += run.budget.eval_every.max(per_batch);
            if let Some(p) = learner.vector_default_probs() {
                probs_csv.append(&ProbsRow::of(env_steps, "default", &p))?;
                rows[2] += 1;
            }
            if env_steps >= run.budget.env_steps {
                break;
            }
        }
        let agent = learner.agent();
        let default = learner.default_net();
        let (unroll, finished) = actors.unroll(&agent, default.as_ref(), cfg.unroll)?;
        env_steps += per_batch;
        for e in &finished {
            episodes.push(e.episode_return);
            pending.push(e.episode_return);
        }
        let mut stats: VtraceStats = learner.update(&unroll)?;
        if replay.len() == cfg.replay {
            replay.pop_front();
        }
        replay.push_back(unroll);
        for _ in 1..cfg.updates_per_batch {
            let pick = rng.random_range(0..replay.len());
            stats = learner.update(&replay[pick])?;
        }
        let updates = learner.steps();
        if updates.is_multiple_of(10) || env_steps >= run.budget.env_steps {
            let (ret, k) = if pending.is_empty() {
                (f32::NAN, 0)
            } else {
                (pending.iter().sum::<f32>() / pending.len() as f32, pending.len())
            };
            pending.clear();
            metrics.append(&VtraceMetricsRow::new(env_steps, updates, ret, k, &stats))?;
            rows[0] += 1;
            if updates.is_multiple_of(50) && head.is_categorical() {
                let last = &replay[replay.len() - 1];
                let x = rows_of(&learner, last)?;
                probs_csv.append(&ProbsRow::of(env_steps, "policy", &mean_probs(&x, actions)))?;
                rows[2] += 1;
            }
        }
        progress(env_steps);
        batches += 1;
        batches_here += 1;
        if run.budget.checkpoint_every > 0
            && batches.is_multiple_of(run.budget.checkpoint_every)
            && env_steps < run.budget.env_steps
        {
            let state = LoopState {
                fingerprint: print.clone(),
                env_steps,
                next_eval,
                batches,
                evals: evals.clone(),
                episodes: episodes.clone(),
                pending: pending.clone(),
                rng: RngState::of(&rng),
                rows,
                seconds: seconds_before + start.elapsed().as_secs_f64(),
                replay: replay.len(),
            };
            let enc = |e: serde_json::Error| LearnError::Weights(e.to_string());
            let mut parts = learner.checkpoint_parts()?;
            parts.insert("loop".into(), serde_json::to_vec(&state).map_err(enc)?);
            parts.insert("actors".into(), serde_json::to_vec(&actors.state()).map_err(enc)?);
            for (i, u) in replay.iter().enumerate() {
                parts.insert(format!("replay/{i:04}"), unroll_bytes::encode(u));
            }
            crate::run::checkpoint::write(&checkpoint_path, &parts)?;
        }
        if control.stop_after_batches == Some(batches_here) {
            return Err(LearnError::Stopped { rounds: batches_here });
        }
    }
    // The trained networks, for evaluation and for publishing the default, written atomically
    // (temp, fsync, rename), and the default's description (what a third party re-implements).
    let save = |name: &str, bytes: Vec<u8>| crate::run::checkpoint::atomic_write(&out.join(name), &bytes);
    save("agent.safetensors", crate::weights::module_bytes(&learner.agent())?)?;
    if let Some(d) = learner.default_net() {
        save("default.safetensors", crate::weights::module_bytes(&d)?)?;
        let layout = default_selector.layout();
        // Only categorical defaults have a manifest description (a Gaussian V-trace default's
        // weights are kept, not yet publishable).
        let arch = default_architecture(cfg.default.kind, &layout, &cfg.encoder, cfg.default.hidden, actions)
            .filter(|_| head.is_categorical());
        if let Some(arch) = arch {
            let text = serde_json::to_string_pretty(&arch).map_err(|e| LearnError::Config(e.to_string()))?;
            save("default_architecture.json", text.into_bytes())?;
        }
    }
    let tail = (episodes.len() / 10).max(1).min(episodes.len());
    let final_train_return =
        (!episodes.is_empty()).then(|| episodes[episodes.len() - tail..].iter().sum::<f32>() / tail as f32);
    let summary = VtraceSummary {
        run: run.clone(),
        updates: learner.steps(),
        evals,
        final_train_return,
        seconds: seconds_before + start.elapsed().as_secs_f64(),
    };
    let text = serde_json::to_string_pretty(&summary).map_err(|e| LearnError::Config(e.to_string()))?;
    // The summary last: a run folder with one is finished.
    save("summary.json", text.into_bytes())?;
    // A finished run needs no checkpoint (its replayed batches are the largest file it has).
    if checkpoint_path.exists() {
        std::fs::remove_file(&checkpoint_path).map_err(io(&checkpoint_path))?;
    }
    Ok(summary)
}

/// The agent's logits on an unroll's observations (plain device), `[(T+1)·B·A]`.
fn rows_of(learner: &VtraceLearner, u: &Unroll) -> Result<Vec<f32>, LearnError> {
    learner.plain_logits(u)
}
