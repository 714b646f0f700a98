//! The training loop: actors and learner, metrics, checkpoints, resume.
//!
//! Work is organised in *rounds*: every actor plays one episode (actors step their environments
//! in parallel threads and share one batched forward pass), and the learner takes one update per
//! `env_steps_per_update` transitions. How acting and learning share a round:
//!
//! - *alternating* (`run.snapshot_every_env_steps = 0`, the default): one policy snapshot for the
//!   whole round, taken at its start; updates run as soon as transitions make them due, between
//!   the actors' steps;
//! - *concurrent* (`snapshot_every_env_steps = N`): the round is cut into segments of N env steps.
//!   During a segment the learner performs, beside the actors on rayon's pool, the updates that
//!   were due when the segment began, sampling the replay as it was then, while the actors act
//!   with a snapshot taken then; the segment's sequences enter replay when both sides are done.
//!   The policy acts one segment of updates behind.
//!
//! In both, what each side sees is fixed by counts (never by which thread got further), and every
//! random draw comes from seeded RNGs, so a run is deterministic for any number of actors and any
//! load, and a checkpoint at a round boundary (networks, optimiser states, RNGs, counters, env
//! steps not yet turned into updates, replay, metric offsets) resumes to exactly the curve of an
//! uninterrupted run.
//!
//! Deviation from the paper's distributed setup: actors and learner meet at fixed points instead of
//! running freely asynchronously (the remote mode, `infoasym-remote`, does the latter).

use crate::LearnError;
use crate::acting::Actor;
use crate::adder::SequenceAdder;
use crate::batch::Batch;
use crate::checkpoint;
use crate::config::{AgentConfig, RunConfig};
use crate::evaluation::{EvalLog, EvalRow, Evaluate, next_eval_at};
use crate::learning::{Learner, LearnerSetup, StepStats};
use crate::metrics::{MetricsLog, MetricsRow};
use crate::normalization::RunningMeanStd;
use crate::replay::Replay;
use crate::run_folder::{RunInfo, RunTotals, finish_run, save_learner_checkpoint};
use crate::weights::LoadedDefault;
use infoasym_envs::VecEnv;
use infoasym_spec::Env;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A training request.
pub struct TrainRequest<'a, E: Env> {
    /// Agent config.
    pub agent: AgentConfig,
    /// Run config.
    pub run: RunConfig,
    /// One environment per actor.
    pub envs: Vec<E>,
    /// Run folder.
    pub out: PathBuf,
    /// Continue from `out/checkpoint.bin`.
    pub resume: bool,
    /// A pretrained default for `frozen` / `finetune`.
    pub loaded_default: Option<LoadedDefault>,
    /// Recorded into `run.json`.
    pub provenance: serde_json::Value,
    /// Stop (as if killed, without a final checkpoint) after this many rounds: for tests.
    pub stop_after_rounds: Option<u64>,
    /// Called after every round (progress bars).
    pub on_round: Option<&'a mut dyn FnMut(&MetricsRow)>,
    /// Plays the periodic evaluations (`run.eval_every_env_steps`); required when they are on.
    pub evaluator: Option<Box<dyn Evaluate>>,
}

/// A ChaCha8 generator's exact position, for checkpoints.
#[derive(Debug, Clone, Serialize, Deserialize)]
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

#[derive(Debug, Clone, Serialize, Deserialize)]
struct LoopState {
    config: String,
    rounds: u64,
    env_steps: u64,
    episodes: u64,
    metric_rows: usize,
    pending_steps: usize,
    learner_step: u64,
    learner_rng: RngState,
    actor_rng: RngState,
    /// Running observation statistics (`normalize_observations`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    obs_stats: Option<RunningMeanStd>,
    /// Rows of `eval.csv` the checkpoint covers.
    #[serde(default)]
    eval_rows: usize,
}

fn config_fingerprint(agent: &AgentConfig, run: &RunConfig) -> String {
    let mut r = run.clone();
    r.total_env_steps = 0; // a resumed run may extend its budget
    serde_json::to_string(&(agent, r)).unwrap_or_default()
}

/// The loop's counters and file offsets, as a checkpoint carries them (all zero for a new run).
#[derive(Default)]
struct Progress {
    rounds: u64,
    env_steps: u64,
    episodes: u64,
    metric_rows: usize,
    pending: usize,
    eval_rows: usize,
}

/// Restores a run from its checkpoint at `path`: the learner (networks, optimisers, step, RNG,
/// running statistics), the actors' RNG and the replay; returns the loop's progress. A
/// checkpoint written under another agent or run config is refused.
fn resume_from(
    path: &Path,
    fingerprint: &str,
    agent: &AgentConfig,
    learner: &mut Learner,
    actor_rng: &mut ChaCha8Rng,
    replay: &mut Replay,
) -> Result<Progress, LearnError> {
    let parts = checkpoint::read(path)?;
    let corrupt = |m: String| LearnError::Corrupt { what: "checkpoint", path: path.to_path_buf(), message: m };
    let state: LoopState = serde_json::from_slice(parts.get("state").ok_or_else(|| corrupt("no state".into()))?)
        .map_err(|e| corrupt(e.to_string()))?;
    if state.config != fingerprint {
        return Err(LearnError::ResumeMismatch { path: path.to_path_buf() });
    }
    learner.restore(&parts)?;
    learner.step = state.learner_step;
    learner.rng = state.learner_rng.restore();
    *actor_rng = state.actor_rng.restore();
    learner.obs_stats = state.obs_stats;
    if agent.normalize_observations != learner.obs_stats.is_some() {
        return Err(corrupt("observation statistics do not match normalize_observations".into()));
    }
    let blob = parts.get("replay").ok_or_else(|| corrupt("no replay".into()))?;
    *replay = Replay::read_from(&mut blob.as_slice()).map_err(|e| corrupt(format!("replay: {e}")))?;
    Ok(Progress {
        rounds: state.rounds,
        env_steps: state.env_steps,
        episodes: state.episodes,
        metric_rows: state.metric_rows,
        pending: state.pending_steps,
        eval_rows: state.eval_rows,
    })
}

/// Trains and returns the run info written to `out/run.json`.
pub fn train<E: Env>(mut req: TrainRequest<'_, E>) -> Result<RunInfo, LearnError> {
    let (agent, run) = (req.agent.clone(), req.run.clone());
    if req.envs.is_empty() {
        return Err(LearnError::Config("at least one actor (environment) is needed".into()));
    }
    std::fs::create_dir_all(&req.out).map_err(|e| LearnError::io(&req.out, e))?;
    let obs_spec = req.envs[0].observation_spec().clone();
    let action_dim = req.envs[0].action_spec().dim();
    let obs_dim = obs_spec.dim();
    let mut learner = Learner::new(
        agent.clone(),
        LearnerSetup { obs_spec: &obs_spec, action_dim, loaded_default: req.loaded_default.as_ref(), seed: run.seed },
    )?;
    let mut replay = Replay::new(run.replay_capacity);
    let mut actor_rng = ChaCha8Rng::seed_from_u64(run.seed ^ 0xAC70);
    if run.eval_every_env_steps > 0 && req.evaluator.is_none() {
        return Err(LearnError::Config("run.eval_every_env_steps is set but no evaluator was given".into()));
    }
    let ckpt_path = req.out.join("checkpoint.bin");
    let fingerprint = config_fingerprint(&agent, &run);
    let progress = if req.resume {
        resume_from(&ckpt_path, &fingerprint, &agent, &mut learner, &mut actor_rng, &mut replay)?
    } else {
        Progress::default()
    };
    let Progress { mut rounds, mut env_steps, mut episodes, mut metric_rows, mut pending, mut eval_rows } = progress;
    let log = MetricsLog::open(&req.out, metric_rows)?;
    let eval_log = match req.evaluator.as_deref_mut() {
        Some(evaluator) if run.eval_every_env_steps > 0 => {
            let eval_log = EvalLog::open(&req.out, eval_rows)?;
            if eval_rows == 0 {
                // The untrained policy: every evaluation curve starts at env step 0.
                eval_log.append(&evaluate_now(evaluator, &learner, env_steps)?)?;
                eval_rows += 1;
            }
            Some(eval_log)
        }
        _ => None,
    };
    let n = req.envs.len();
    let threads = n.min(std::thread::available_parallelism().map_or(1, |c| c.get()));
    let mut envs = if run.snapshot_every_env_steps > 0 {
        // Concurrent: actors and learner share rayon's pool (see the loop below).
        VecEnv::sharing_pool(std::mem::take(&mut req.envs), run.seed)
    } else {
        VecEnv::new(std::mem::take(&mut req.envs), run.seed, threads)
    };
    let mut last_row = None;

    while env_steps < run.total_env_steps {
        if req.stop_after_rounds.is_some_and(|r| rounds >= r) {
            return Err(LearnError::Stopped { rounds });
        }
        let started = Instant::now();
        let ctx = ActingContext {
            warmup_env_steps: run.warmup_env_steps,
            action_dim,
            keep_observations: learner.obs_stats.is_some(),
        };
        let mut actors = RoundActors::reset(&mut envs, rounds, agent.unroll, obs_dim, action_dim);
        for o in &actors.obs {
            learner.observe(o);
        }
        let shape = BatchShape { batch_size: agent.batch_size, obs_dim, action_dim, discount: agent.discount };
        let mut tally = UpdateTally::default();
        let mut counters = Counters { env_steps: &mut env_steps, episodes: &mut episodes, pending: &mut pending };
        let mut work = RoundWork {
            learner: &mut learner,
            replay: &mut replay,
            actor_rng: &mut actor_rng,
            counters: &mut counters,
            tally: &mut tally,
            ctx: &ctx,
            shape: &shape,
            agent: &agent,
            run: &run,
        };
        let act_secs = if run.snapshot_every_env_steps == 0 {
            work.alternating(&mut actors)?;
            None
        } else {
            Some(work.concurrent(&mut actors)?)
        };
        let round_steps = actors.steps;
        let (returns, successes) = (actors.returns, actors.successes);
        let (stats_sum, updates, update_time) = (tally.sum, tally.updates, tally.secs);
        rounds += 1;
        let secs = started.elapsed().as_secs_f64().max(1e-9);
        let timing = RoundTiming { round_steps, secs, act_secs, update_secs: update_time };
        let counts = (rounds, env_steps, episodes);
        let row = round_row(&learner, &agent, counts, (&returns, &successes), &stats_sum, updates, &timing);
        log.append(&row)?;
        metric_rows += 1;
        if let Some(cb) = req.on_round.as_mut() {
            cb(&row);
        }
        last_row = Some(row);
        let done = env_steps >= run.total_env_steps;
        let every = run.eval_every_env_steps;
        if let (Some(eval_log), Some(evaluator)) = (&eval_log, req.evaluator.as_deref_mut()) {
            // Due when this round crossed a multiple of `every` (or the run ends); on resume the
            // schedule follows from the checkpoint's env steps alone.
            if done || env_steps >= next_eval_at(env_steps - round_steps, every) {
                eval_log.append(&evaluate_now(evaluator, &learner, env_steps)?)?;
                eval_rows += 1;
            }
        }
        let stopping = req.stop_after_rounds.is_some_and(|r| rounds >= r);
        if (done || rounds.is_multiple_of(run.checkpoint_every.max(1))) && !stopping {
            let state = LoopState {
                config: fingerprint.clone(),
                rounds,
                env_steps,
                episodes,
                metric_rows,
                pending_steps: pending,
                learner_step: learner.step,
                learner_rng: RngState::of(&learner.rng),
                actor_rng: RngState::of(&actor_rng),
                obs_stats: learner.obs_stats.clone(),
                eval_rows,
            };
            save_checkpoint(&ckpt_path, &learner, &replay, &state)?;
        }
    }
    finish_run(
        &req.out,
        &learner,
        RunTotals { agent, run, provenance: req.provenance.clone(), env_steps, episodes, last_metrics: last_row },
    )
}

/// One round's acting and learning: what they change (the learner and replay, the actors' RNG,
/// the loop's counters, the round's update tally) and the settings they read. The two schedules
/// below are its two ways of sharing a round between acting and learning.
struct RoundWork<'w, 'c> {
    learner: &'w mut Learner,
    replay: &'w mut Replay,
    actor_rng: &'w mut ChaCha8Rng,
    counters: &'w mut Counters<'c>,
    tally: &'w mut UpdateTally,
    ctx: &'w ActingContext,
    shape: &'w BatchShape,
    agent: &'w AgentConfig,
    run: &'w RunConfig,
}

impl RoundWork<'_, '_> {
    /// Alternating (`snapshot_every_env_steps = 0`): one snapshot for the round; updates as soon
    /// as transitions make them due, between the actors' steps.
    fn alternating<E: Env>(&mut self, actors: &mut RoundActors<'_, E>) -> Result<(), LearnError> {
        let actor = self.learner.actor()?;
        while actors.running() {
            self.learner.hold_default = *self.counters.env_steps < self.agent.default_freeze_env_steps;
            let mut produced = Produced::default();
            actors.step(&actor, self.actor_rng, *self.counters.env_steps, self.ctx, &mut produced)?;
            produced.flush(self.replay, self.learner, self.counters);
            let due = due_updates(self.counters.pending, self.replay.transitions(), self.run);
            self.tally.run(self.learner, self.replay, due, self.shape)?;
        }
        Ok(())
    }

    /// Concurrent (`snapshot_every_env_steps = N`): per segment of N env steps, the learner
    /// performs the updates already due (on the replay as it is now) while the actors act with
    /// the parameters as they are now; the segment's data enters replay when both are done.
    /// Both sides are tasks of rayon's pool, the actors' environments too
    /// (`VecEnv::sharing_pool`): one thread per core takes whichever piece is waiting. A learner
    /// thread of its own beside the pool, and the environments on a pool of their own, kept 3–5
    /// threads busy on 2 cores, preempting the learner's pieces mid-way (utilisation of the 2
    /// cores 0.88–0.90 against 0.92–0.93 this way; bit for bit the same run). Returns the
    /// seconds the actors spent acting.
    fn concurrent<E: Env>(&mut self, actors: &mut RoundActors<'_, E>) -> Result<f64, LearnError> {
        let mut secs = 0.0f64;
        while actors.running() {
            let due = due_updates(self.counters.pending, self.replay.transitions(), self.run);
            let actor = self.learner.actor()?;
            let first_step = *self.counters.env_steps;
            self.learner.hold_default = first_step < self.agent.default_freeze_env_steps;
            let mut produced = Produced::default();
            let RoundWork { learner, replay, actor_rng, tally, ctx, shape, run, .. } = self;
            let (learned, acted) = rayon::join(
                || tally.run(learner, replay, due, shape),
                || {
                    let t0 = Instant::now();
                    let mut acted = Ok(());
                    while acted.is_ok() && actors.running() && produced.steps < run.snapshot_every_env_steps {
                        acted = actors.step(&actor, actor_rng, first_step + produced.steps, ctx, &mut produced);
                    }
                    secs += t0.elapsed().as_secs_f64();
                    acted
                },
            );
            learned?;
            acted?;
            produced.flush(self.replay, self.learner, self.counters);
        }
        Ok(secs)
    }
}

/// Wall-clock figures of one round, for the metrics row's two rates.
struct RoundTiming {
    round_steps: u64,
    secs: f64,
    /// Seconds spent acting, when acting ran beside learning (concurrent); else the round's
    /// time less the updates'.
    act_secs: Option<f64>,
    update_secs: f64,
}

/// The metrics row of one round: counters `(rounds, env_steps, episodes)`, the actors'
/// `(returns, successes)`, the mean of the round's update statistics.
fn round_row(
    learner: &Learner,
    agent: &AgentConfig,
    (rounds, env_steps, episodes): (u64, u64, u64),
    (returns, successes): (&[f32], &[bool]),
    stats_sum: &StepStats,
    updates: u32,
    timing: &RoundTiming,
) -> MetricsRow {
    let n = returns.len();
    let u = updates.max(1) as f32;
    MetricsRow {
        round: rounds,
        env_steps,
        learner_steps: learner.step,
        transitions_processed: learner.step * (agent.batch_size * agent.unroll) as u64,
        episodes,
        episode_return: returns.iter().sum::<f32>() / n as f32,
        success_rate: successes.iter().filter(|&&s| s).count() as f32 / n as f32,
        mean_kl: stats_sum.mean_kl / u,
        default_entropy: stats_sum.default_entropy / u,
        policy_entropy: stats_sum.policy_entropy / u,
        critic_loss: stats_sum.critic_loss / u,
        policy_loss: stats_sum.policy_loss / u,
        default_loss: stats_sum.default_loss / u,
        q_target: stats_sum.q_target / u,
        env_steps_per_second: (timing.round_steps as f64
            / timing.act_secs.unwrap_or(timing.secs - timing.update_secs).max(1e-9))
            as f32,
        updates_per_second: if timing.update_secs > 0.0 { (updates as f64 / timing.update_secs) as f32 } else { 0.0 },
        alpha: stats_sum.alpha / u,
    }
}

/// One periodic evaluation of the learner's current policy (and KL to its current default).
fn evaluate_now(evaluator: &mut dyn Evaluate, learner: &Learner, env_steps: u64) -> Result<EvalRow, LearnError> {
    let policy = learner.actor()?;
    let default = learner.default_actor()?;
    let outcome = evaluator
        .evaluate(&policy, default.as_ref())
        .map_err(|message| LearnError::Evaluation { env_steps, message })?;
    Ok(EvalRow { env_steps, learner_steps: learner.step, outcome })
}

/// What acting needs besides the actors themselves.
struct ActingContext {
    warmup_env_steps: u64,
    action_dim: usize,
    /// Whether observations are kept for the running statistics (`normalize_observations`).
    keep_observations: bool,
}

/// The actors of one round: each plays one episode from a seeded reset (episode r of its seed
/// sequence in round r), and one that finished waits for the others.
struct RoundActors<'e, E: Env> {
    envs: &'e mut VecEnv<E>,
    obs: Vec<Vec<f32>>,
    adders: Vec<SequenceAdder>,
    active: Vec<bool>,
    returns: Vec<f32>,
    successes: Vec<bool>,
    /// Env steps taken this round.
    steps: u64,
}

impl<'e, E: Env> RoundActors<'e, E> {
    fn reset(envs: &'e mut VecEnv<E>, round: u64, unroll: usize, obs_dim: usize, action_dim: usize) -> Self {
        let n = envs.len();
        let obs = envs.reset_to_episode(round);
        RoundActors {
            envs,
            obs,
            adders: (0..n).map(|_| SequenceAdder::new(unroll, obs_dim, action_dim)).collect(),
            active: vec![true; n],
            returns: vec![0.0; n],
            successes: vec![false; n],
            steps: 0,
        }
    }

    fn running(&self) -> bool {
        self.active.iter().any(|&a| a)
    }

    /// One step of every actor still in its episode (environments on the pool's threads, one
    /// batched forward pass); what it produced is appended to `out` in actor order.
    fn step(
        &mut self,
        actor: &Actor,
        rng: &mut ChaCha8Rng,
        env_steps: u64,
        ctx: &ActingContext,
        out: &mut Produced,
    ) -> Result<(), LearnError> {
        let idx: Vec<usize> = (0..self.envs.len()).filter(|&i| self.active[i]).collect();
        let views: Vec<&[f32]> = idx.iter().map(|&i| self.obs[i].as_slice()).collect();
        let acted = if env_steps < ctx.warmup_env_steps {
            uniform_actions(views.len(), ctx.action_dim, rng)
        } else {
            actor.act(&views, rng, false)?
        };
        let mut actions: Vec<Option<&[f32]>> = vec![None; self.envs.len()];
        for (&i, a) in idx.iter().zip(&acted) {
            actions[i] = Some(a.action.as_slice());
        }
        let mut results = self.envs.step_some(&actions)?;
        for (&i, a) in idx.iter().zip(&acted) {
            let r = results[i].take().ok_or_else(|| LearnError::Internal(format!("actor {i} was not stepped")))?;
            self.returns[i] += r.reward;
            self.successes[i] |= r.success;
            if let Some(seq) = self.adders[i].add(&self.obs[i], &a.action, a.log_mu, r.reward, &r.obs, r.end) {
                out.sequences.push(seq);
            }
            if ctx.keep_observations {
                out.observations.push(r.obs.clone());
            }
            if r.end.is_end() {
                self.active[i] = false;
                out.episodes += 1;
            }
            self.obs[i] = r.obs;
            self.steps += 1;
            out.steps += 1;
        }
        Ok(())
    }
}

/// What actors produced since it was last flushed, in the order they produced it.
#[derive(Default)]
struct Produced {
    sequences: Vec<crate::adder::Sequence>,
    observations: Vec<Vec<f32>>,
    episodes: u64,
    steps: u64,
}

/// The loop's counters that acting advances.
struct Counters<'c> {
    env_steps: &'c mut u64,
    episodes: &'c mut u64,
    /// Env steps not yet turned into updates.
    pending: &'c mut usize,
}

impl Produced {
    /// Sequences into replay, observations into the running statistics, counters forward.
    fn flush(self, replay: &mut Replay, learner: &mut Learner, counters: &mut Counters<'_>) {
        for seq in self.sequences {
            replay.insert(seq);
        }
        for o in &self.observations {
            learner.observe(o);
        }
        *counters.env_steps += self.steps;
        *counters.episodes += self.episodes;
        *counters.pending += self.steps as usize;
    }
}

/// Turns pending env steps into updates: one per `env_steps_per_update` once replay holds
/// `min_replay` transitions; before that, at most one update's worth of steps is kept pending.
/// Shared by the local and the remote loop.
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
struct BatchShape {
    batch_size: usize,
    obs_dim: usize,
    action_dim: usize,
    discount: f32,
}

/// Updates performed in a round: summed statistics, count and time spent.
#[derive(Default)]
struct UpdateTally {
    sum: StepStats,
    updates: u32,
    secs: f64,
}

impl UpdateTally {
    /// `due` updates, each on a batch sampled from `replay` with the learner's RNG.
    fn run(
        &mut self,
        learner: &mut Learner,
        replay: &Replay,
        due: usize,
        shape: &BatchShape,
    ) -> Result<(), LearnError> {
        for _ in 0..due {
            let t0 = Instant::now();
            let batch = {
                let (policy_input, default_input) = (learner.policy_input()?, learner.default_input()?);
                let seqs = replay.sample(shape.batch_size, &mut learner.rng);
                Batch::build(&seqs, shape.obs_dim, shape.action_dim, shape.discount, &policy_input, &default_input)?
            };
            let s = learner.update(&batch)?;
            self.secs += t0.elapsed().as_secs_f64();
            self.sum.accumulate(&s);
            self.updates += 1;
        }
        Ok(())
    }
}

/// Warm-up actions: uniform on [-1, 1]^A, whose density is 2^−A (log μ = −A·ln 2).
fn uniform_actions(n: usize, action_dim: usize, rng: &mut ChaCha8Rng) -> Vec<crate::acting::Acted> {
    use rand::Rng;
    let log_mu = -(action_dim as f32) * std::f32::consts::LN_2;
    (0..n)
        .map(|_| {
            let action: Vec<f32> = (0..action_dim).map(|_| rng.random_range(-1.0f32..=1.0)).collect();
            crate::acting::Acted { mean: vec![0.0; action_dim], std: vec![1.0; action_dim], action, log_mu }
        })
        .collect()
}

fn save_checkpoint(path: &Path, learner: &Learner, replay: &Replay, state: &LoopState) -> Result<(), LearnError> {
    save_learner_checkpoint(
        path,
        learner,
        replay,
        serde_json::to_vec(state).map_err(|e| LearnError::Encode { what: "loop state", message: e.to_string() })?,
    )
}
