//! The learner's side of a run, one type for both run loops: the local loop (`trainer.rs`),
//! whose actors are threads of this process, and the remote learner (`infoasym-remote`), whose
//! actors send sequences through Redis. A [`Session`] owns what every loop keeps — the learner,
//! the replay, the counters (env steps, episodes, env steps not yet turned into updates, metrics
//! rows) and the metrics log — and does what every loop does with them: open fresh or resume from
//! a checkpoint written under the same fingerprint, turn env steps into due updates, write
//! metrics rows, checkpoint, and finish the run folder. Where transitions come from, and the
//! loop's own state (the local rounds and actors' RNG; the remote stream's high-water marks),
//! stay in the loop: that state rides in the checkpoint beside the session's, saved and restored
//! with it as one.

use crate::LearnError;
use crate::batch::Batch;
use crate::config::{AgentConfig, RunConfig};
use crate::learning::{Learner, LearnerSetup, StepStats};
use crate::normalization::RunningMeanStd;
use crate::packing::ObsPacking;
use crate::replay::Replay;
use crate::run::folder::{RunInfo, RunTotals, finish_run, read_learner_checkpoint, save_learner_checkpoint};
use crate::run::metrics::{MetricsLog, MetricsRow};
use crate::weights::LoadedDefault;
use infoasym_spec::ObservationSpec;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A ChaCha8 generator's exact position, for checkpoints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RngState {
    seed: [u8; 32],
    stream: u64,
    word_pos: u128,
}

impl RngState {
    /// The state of `rng`.
    pub fn of(rng: &ChaCha8Rng) -> Self {
        RngState { seed: rng.get_seed(), stream: rng.get_stream(), word_pos: rng.get_word_pos() }
    }

    /// A generator at exactly this state.
    pub fn restore(&self) -> ChaCha8Rng {
        let mut rng = ChaCha8Rng::from_seed(self.seed);
        rng.set_stream(self.stream);
        rng.set_word_pos(self.word_pos);
        rng
    }
}

/// What a session is opened with.
pub struct SessionSetup<'a> {
    /// Agent config.
    pub agent: AgentConfig,
    /// Run config.
    pub run: RunConfig,
    /// The environment's observation layout.
    pub obs_spec: &'a ObservationSpec,
    /// Action width.
    pub action_dim: usize,
    /// A pretrained default for `frozen` / `finetune`.
    pub loaded_default: Option<&'a LoadedDefault>,
    /// Run folder (created if missing).
    pub out: &'a Path,
    /// Continue from `out/checkpoint.bin`.
    pub resume: bool,
    /// What the checkpoint must have been written under to be resumed: the configs (less the
    /// env-step budget, which a resumed run may extend) and, remotely, the stream's run.
    pub fingerprint: String,
}

/// The checkpoint's file name in the run folder.
pub const CHECKPOINT: &str = "checkpoint.bin";

/// The counters every loop keeps and checkpoints (all zero for a new run).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counts {
    /// Env steps taken (local) or received (remote).
    pub env_steps: u64,
    /// Episodes finished.
    pub episodes: u64,
    /// Env steps not yet turned into updates.
    pub pending: usize,
    /// Rows of `metrics.csv` written.
    pub metric_rows: usize,
}

/// The session's part of a checkpoint's `state`: one JSON object with the loop's own fields
/// beside these. Older checkpoints named two counters after their loop (`pending_steps`,
/// `rows`); they resume too.
#[derive(Debug, Serialize, Deserialize)]
struct SavedSession {
    config: String,
    env_steps: u64,
    episodes: u64,
    #[serde(alias = "pending_steps")]
    pending: usize,
    #[serde(alias = "rows")]
    metric_rows: usize,
    learner_step: u64,
    learner_rng: RngState,
    /// Running observation statistics (`normalize_observations`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    obs_stats: Option<RunningMeanStd>,
}

/// Updates performed since the last metrics row: summed statistics, count and time spent.
#[derive(Default)]
pub struct UpdateTally {
    /// Field-by-field sum of the updates' statistics.
    pub sum: StepStats,
    /// Updates performed.
    pub updates: u32,
    /// Seconds spent in them.
    pub secs: f64,
}

/// The episodes a metrics row covers.
pub struct RowEpisodes<'a> {
    /// Their returns.
    pub returns: &'a [f32],
    /// How many succeeded.
    pub successes: usize,
}

/// The learner's side of a run. See the module documentation.
pub struct Session {
    /// The learner.
    pub learner: Learner,
    /// The replay.
    pub replay: Replay,
    /// The counters.
    pub counts: Counts,
    /// Agent config.
    pub agent: AgentConfig,
    /// Run config.
    pub run: RunConfig,
    packing: ObsPacking,
    action_dim: usize,
    fingerprint: String,
    out: PathBuf,
    log: MetricsLog,
}

impl Session {
    /// Builds the learner and replay; resumed, restores them (networks, optimisers, step, RNG,
    /// running statistics, replay) and the counters from `out/checkpoint.bin`, and returns the
    /// loop's own state `X` saved beside them. A checkpoint written under another fingerprint
    /// is refused ([`LearnError::ResumeMismatch`]).
    pub fn open<X: DeserializeOwned>(setup: SessionSetup<'_>) -> Result<(Session, Option<X>), LearnError> {
        let SessionSetup { agent, run, obs_spec, action_dim, loaded_default, out, resume, fingerprint } = setup;
        std::fs::create_dir_all(out).map_err(|e| LearnError::io(out, e))?;
        let mut learner =
            Learner::new(agent.clone(), LearnerSetup { obs_spec, action_dim, loaded_default, seed: run.seed })?;
        let mut replay = Replay::new(run.replay_capacity);
        let path = out.join(CHECKPOINT);
        let (counts, extra) = if resume {
            let (counts, extra) = resume_into(&path, &fingerprint, &agent, &mut learner, &mut replay)?;
            (counts, Some(extra))
        } else {
            (Counts::default(), None)
        };
        // Opened once the counters are known: opening keeps only the rows a checkpoint covers.
        let log = MetricsLog::open(out, counts.metric_rows)?;
        let packing = ObsPacking::of(obs_spec);
        let session = Session {
            learner,
            replay,
            counts,
            agent,
            run,
            packing,
            action_dim,
            fingerprint,
            out: out.to_path_buf(),
            log,
        };
        Ok((session, extra))
    }

    /// The run folder.
    pub fn out(&self) -> &Path {
        &self.out
    }

    /// Holds the default (no distillation step) while fewer than `default_freeze_env_steps`
    /// env steps have been taken, and releases it after: the one place the rule lives, for
    /// the local loops and the remote learner alike. Called before each round of updates.
    pub fn hold_default_by_env_steps(&mut self) {
        self.learner.hold_default = self.counts.env_steps < self.agent.default_freeze_env_steps;
    }

    /// Turns pending env steps into the number of updates now due (see [`due_updates`]).
    pub fn take_due(&mut self) -> usize {
        due_updates(&mut self.counts.pending, self.replay.transitions(), &self.run)
    }

    /// One update on a batch sampled from the replay with the learner's RNG, tallied.
    pub fn update(&mut self, tally: &mut UpdateTally) -> Result<StepStats, LearnError> {
        let shape = self.shape();
        update_once(&mut self.learner, &self.replay, &shape, tally)
    }

    /// The shapes batches are built with.
    pub fn shape(&self) -> BatchShape {
        BatchShape {
            batch_size: self.agent.batch_size,
            packing: self.packing.clone(),
            action_dim: self.action_dim,
            discount: self.agent.discount,
        }
    }

    /// The metrics row `round` over `episodes` and the updates in `tally`, at the counters and
    /// learner step now; `env_steps_per_second` is the loop's own measure.
    pub fn row(
        &self,
        round: u64,
        episodes: RowEpisodes<'_>,
        tally: &UpdateTally,
        env_steps_per_second: f64,
    ) -> MetricsRow {
        let n = episodes.returns.len().max(1) as f32;
        let u = tally.updates.max(1) as f32;
        let s = &tally.sum;
        MetricsRow {
            round,
            env_steps: self.counts.env_steps,
            learner_steps: self.learner.step,
            transitions_processed: self.learner.step * (self.agent.batch_size * self.agent.unroll) as u64,
            episodes: self.counts.episodes,
            episode_return: episodes.returns.iter().sum::<f32>() / n,
            success_rate: episodes.successes as f32 / n,
            mean_kl: s.mean_kl / u,
            default_entropy: s.default_entropy / u,
            policy_entropy: s.policy_entropy / u,
            critic_loss: s.critic_loss / u,
            policy_loss: s.policy_loss / u,
            default_loss: s.default_loss / u,
            q_target: s.q_target / u,
            env_steps_per_second: env_steps_per_second as f32,
            updates_per_second: if tally.secs > 0.0 { (tally.updates as f64 / tally.secs) as f32 } else { 0.0 },
            alpha: s.alpha / u,
        }
    }

    /// Appends `row` to `metrics.csv` / `metrics.jsonl`.
    pub fn append_row(&mut self, row: &MetricsRow) -> Result<(), LearnError> {
        self.log.append(row)?;
        self.counts.metric_rows += 1;
        Ok(())
    }

    /// Writes `out/checkpoint.bin` atomically: networks, optimisers, replay, and one state
    /// object holding the session's counters, step and RNG with the loop's own `extra` fields.
    pub fn save<X: Serialize>(&self, extra: &X) -> Result<(), LearnError> {
        let enc = |e: serde_json::Error| LearnError::Encode { what: "training state", message: e.to_string() };
        let own = SavedSession {
            config: self.fingerprint.clone(),
            env_steps: self.counts.env_steps,
            episodes: self.counts.episodes,
            pending: self.counts.pending,
            metric_rows: self.counts.metric_rows,
            learner_step: self.learner.step,
            learner_rng: RngState::of(&self.learner.rng),
            obs_stats: self.learner.obs_stats.clone(),
        };
        let serde_json::Value::Object(mut state) = serde_json::to_value(&own).map_err(enc)? else {
            return Err(LearnError::Internal("the session state is not a JSON object".into()));
        };
        match serde_json::to_value(extra).map_err(enc)? {
            serde_json::Value::Object(fields) => state.extend(fields),
            serde_json::Value::Null => {}
            _ => return Err(LearnError::Internal("a loop's checkpoint state must be a JSON object".into())),
        }
        let bytes = serde_json::to_vec(&state).map_err(enc)?;
        save_learner_checkpoint(&self.out.join(CHECKPOINT), &self.learner, &self.replay, bytes)
    }

    /// Writes the run's artifacts and `run.json`.
    pub fn finish(
        self,
        provenance: serde_json::Value,
        last_metrics: Option<MetricsRow>,
    ) -> Result<RunInfo, LearnError> {
        let totals = RunTotals {
            agent: self.agent,
            run: self.run,
            provenance,
            env_steps: self.counts.env_steps,
            episodes: self.counts.episodes,
            last_metrics,
        };
        finish_run(&self.out, &self.learner, totals)
    }
}

/// Restores `learner` and `replay` from the checkpoint at `path` and returns the counters and
/// the loop's own state saved there.
fn resume_into<X: DeserializeOwned>(
    path: &Path,
    fingerprint: &str,
    agent: &AgentConfig,
    learner: &mut Learner,
    replay: &mut Replay,
) -> Result<(Counts, X), LearnError> {
    let corrupt = |m: String| LearnError::Corrupt { what: "checkpoint", path: path.to_path_buf(), message: m };
    let (restored, bytes) = read_learner_checkpoint(path, learner)?;
    let value: serde_json::Value = serde_json::from_slice(&bytes).map_err(|e| corrupt(e.to_string()))?;
    let saved: SavedSession = serde_json::from_value(value.clone()).map_err(|e| corrupt(e.to_string()))?;
    if saved.config != fingerprint {
        return Err(LearnError::ResumeMismatch { path: path.to_path_buf() });
    }
    let extra: X = serde_json::from_value(value).map_err(|e| corrupt(e.to_string()))?;
    learner.step = saved.learner_step;
    learner.rng = saved.learner_rng.restore();
    learner.obs_stats = saved.obs_stats;
    if agent.normalize_observations != learner.obs_stats.is_some() {
        return Err(corrupt("observation statistics do not match normalize_observations".into()));
    }
    *replay = restored;
    let counts = Counts {
        env_steps: saved.env_steps,
        episodes: saved.episodes,
        pending: saved.pending,
        metric_rows: saved.metric_rows,
    };
    Ok((counts, extra))
}

/// Turns pending env steps into updates: one per `env_steps_per_update` once replay holds
/// `min_replay` transitions; before that, at most one update's worth of steps is kept pending.
pub fn due_updates(pending: &mut usize, transitions: usize, run: &RunConfig) -> usize {
    let mut due = 0;
    while *pending >= run.env_steps_per_update && transitions >= run.min_replay.max(1) {
        *pending -= run.env_steps_per_update;
        due += 1;
    }
    if transitions < run.min_replay {
        *pending = (*pending).min(run.env_steps_per_update);
    }
    due
}

/// The shapes a batch is built with.
#[derive(Debug, Clone)]
pub struct BatchShape {
    batch_size: usize,
    packing: ObsPacking,
    action_dim: usize,
    discount: f32,
}

impl BatchShape {
    /// Observation width.
    pub fn obs_dim(&self) -> usize {
        self.packing.obs_dim()
    }

    /// How observations are stored (images as bytes).
    pub fn packing(&self) -> &ObsPacking {
        &self.packing
    }

    /// Action width.
    pub fn action_dim(&self) -> usize {
        self.action_dim
    }
}

/// One update of `learner` on a batch sampled from `replay` with the learner's RNG, tallied. A
/// free function over the learner and the replay, not a method of the session, so the
/// concurrent schedule can lend them to the two sides of a `rayon::join`.
pub fn update_once(
    learner: &mut Learner,
    replay: &Replay,
    shape: &BatchShape,
    tally: &mut UpdateTally,
) -> Result<StepStats, LearnError> {
    let t0 = Instant::now();
    let batch = {
        let (policy_input, default_input) = (learner.policy_input()?, learner.default_input()?);
        let seqs = replay.sample(shape.batch_size, &mut learner.rng);
        Batch::build_packed(&seqs, &shape.packing, shape.action_dim, shape.discount, &policy_input, &default_input)?
    };
    let s = learner.update(&batch)?;
    tally.secs += t0.elapsed().as_secs_f64();
    tally.sum.accumulate(&s);
    tally.updates += 1;
    Ok(s)
}

/// A fingerprint of the configs a checkpoint may be resumed under: everything but the env-step
/// budget (a resumed run may extend it).
pub fn config_fingerprint(agent: &AgentConfig, run: &RunConfig) -> String {
    serde_json::to_string(&(agent, without_budget(run))).unwrap_or_default()
}

/// `run` less its env-step budget: what a checkpoint's fingerprint covers of it.
pub fn without_budget(run: &RunConfig) -> RunConfig {
    RunConfig { total_env_steps: 0, ..run.clone() }
}
