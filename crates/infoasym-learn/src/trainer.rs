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
use crate::config::{AgentConfig, RunConfig};
use crate::learning::Learner;
use crate::packing::ObsPacking;
use crate::run::evaluation::{EvalLog, EvalRow, Evaluate, next_eval_at};
use crate::run::folder::RunInfo;
use crate::run::metrics::MetricsRow;
use crate::session::{RngState, RowEpisodes, Session, SessionSetup, UpdateTally, config_fingerprint, update_once};
use crate::weights::LoadedDefault;
use infoasym_envs::VecEnv;
use infoasym_spec::Env;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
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

/// The local loop's own part of a checkpoint, saved beside the session's counters.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct LoopState {
    rounds: u64,
    actor_rng: RngState,
    /// Rows of `eval.csv` the checkpoint covers.
    #[serde(default)]
    eval_rows: usize,
}

/// Trains and returns the run info written to `out/run.json`.
pub fn train<E: Env>(mut req: TrainRequest<'_, E>) -> Result<RunInfo, LearnError> {
    let (agent, run) = (req.agent.clone(), req.run.clone());
    if req.envs.is_empty() {
        return Err(LearnError::Config("at least one actor (environment) is needed".into()));
    }
    if run.eval_every_env_steps > 0 && req.evaluator.is_none() {
        return Err(LearnError::Config("run.eval_every_env_steps is set but no evaluator was given".into()));
    }
    let obs_spec = req.envs[0].observation_spec().clone();
    let action_dim = req.envs[0].action_spec().dim();
    let (mut session, saved) = Session::open::<LoopState>(SessionSetup {
        agent: agent.clone(),
        run: run.clone(),
        obs_spec: &obs_spec,
        action_dim,
        loaded_default: req.loaded_default.as_ref(),
        out: &req.out,
        resume: req.resume,
        fingerprint: config_fingerprint(&agent, &run),
    })?;
    let (mut rounds, mut actor_rng, mut eval_rows) = match saved {
        Some(s) => (s.rounds, s.actor_rng.restore(), s.eval_rows),
        None => (0, ChaCha8Rng::seed_from_u64(run.seed ^ 0xAC70), 0),
    };
    let eval_log = match req.evaluator.as_deref_mut() {
        Some(evaluator) if run.eval_every_env_steps > 0 => {
            let eval_log = EvalLog::open(&req.out, eval_rows)?;
            if eval_rows == 0 {
                // The untrained policy: every evaluation curve starts at env step 0.
                eval_log.append(&evaluate_now(evaluator, &session.learner, session.counts.env_steps)?)?;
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

    while session.counts.env_steps < run.budget().env_steps {
        if req.stop_after_rounds.is_some_and(|r| rounds >= r) {
            return Err(LearnError::Stopped { rounds });
        }
        let (row, round_steps) = play_round(&mut session, &mut envs, rounds, &mut actor_rng)?;
        rounds += 1;
        session.append_row(&row)?;
        if let Some(cb) = req.on_round.as_mut() {
            cb(&row);
        }
        last_row = Some(row);
        let env_steps = session.counts.env_steps;
        let done = env_steps >= run.budget().env_steps;
        let every = run.eval_every_env_steps;
        if let (Some(eval_log), Some(evaluator)) = (&eval_log, req.evaluator.as_deref_mut()) {
            // Due when this round crossed a multiple of `every` (or the run ends); on resume the
            // schedule follows from the checkpoint's env steps alone.
            if done || env_steps >= next_eval_at(env_steps - round_steps, every) {
                eval_log.append(&evaluate_now(evaluator, &session.learner, env_steps)?)?;
                eval_rows += 1;
            }
        }
        let stopping = req.stop_after_rounds.is_some_and(|r| rounds >= r);
        if (done || rounds.is_multiple_of(run.checkpoint_every.max(1))) && !stopping {
            session.save(&LoopState { rounds, actor_rng: RngState::of(&actor_rng), eval_rows })?;
        }
    }
    session.finish(req.provenance.clone(), last_row)
}

/// Plays round `round` (every actor one episode, the learner's due updates between or beside
/// their steps) and returns its metrics row and env steps.
fn play_round<E: Env>(
    session: &mut Session,
    envs: &mut VecEnv<E>,
    round: u64,
    actor_rng: &mut ChaCha8Rng,
) -> Result<(MetricsRow, u64), LearnError> {
    let started = Instant::now();
    let (agent, run) = (&session.agent, &session.run);
    let shape = session.shape();
    let ctx = ActingContext {
        warmup_env_steps: run.warmup_env_steps,
        action_dim: shape.action_dim(),
        keep_observations: session.learner.obs_stats.is_some(),
    };
    let concurrent = run.snapshot_every_env_steps > 0;
    let mut actors = RoundActors::reset(envs, round, agent.unroll, shape.packing(), shape.action_dim());
    for o in &actors.obs {
        session.learner.observe(o);
    }
    let mut tally = UpdateTally::default();
    let mut work = RoundWork { session, actor_rng, tally: &mut tally, ctx: &ctx };
    let act_secs = if concurrent {
        Some(work.concurrent(&mut actors)?)
    } else {
        work.alternating(&mut actors)?;
        None
    };
    let secs = started.elapsed().as_secs_f64().max(1e-9);
    // Acting's own time: measured beside learning (concurrent), else the round's less the updates'.
    let acting_secs = act_secs.unwrap_or(secs - tally.secs).max(1e-9);
    let successes = actors.successes.iter().filter(|&&s| s).count();
    let episodes = RowEpisodes { returns: &actors.returns, successes };
    let row = session.row(round + 1, episodes, &tally, actors.steps as f64 / acting_secs);
    Ok((row, actors.steps))
}

/// One round's acting and learning: the session they advance, the actors' RNG, the round's
/// update tally and what acting reads. The two schedules below are its two ways of sharing a
/// round between acting and learning.
struct RoundWork<'w> {
    session: &'w mut Session,
    actor_rng: &'w mut ChaCha8Rng,
    tally: &'w mut UpdateTally,
    ctx: &'w ActingContext,
}

impl RoundWork<'_> {
    /// Alternating (`snapshot_every_env_steps = 0`): one snapshot for the round; updates as soon
    /// as transitions make them due, between the actors' steps.
    fn alternating<E: Env>(&mut self, actors: &mut RoundActors<'_, E>) -> Result<(), LearnError> {
        let actor = self.session.learner.actor()?;
        let shape = self.session.shape();
        while actors.running() {
            let s = &mut *self.session;
            s.hold_default_by_env_steps();
            let mut produced = Produced::default();
            actors.step(&actor, self.actor_rng, s.counts.env_steps, self.ctx, &mut produced)?;
            produced.flush(s);
            for _ in 0..s.take_due() {
                update_once(&mut s.learner, &s.replay, &shape, self.tally)?;
            }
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
        let shape = self.session.shape();
        let segment = self.session.run.snapshot_every_env_steps;
        while actors.running() {
            let due = self.session.take_due();
            let actor = self.session.learner.actor()?;
            let first_step = self.session.counts.env_steps;
            self.session.hold_default_by_env_steps();
            let mut produced = Produced::default();
            let Session { learner, replay, .. } = &mut *self.session;
            let (actor_rng, tally, ctx) = (&mut *self.actor_rng, &mut *self.tally, self.ctx);
            let (learned, acted) = rayon::join(
                || -> Result<(), LearnError> {
                    for _ in 0..due {
                        update_once(learner, replay, &shape, tally)?;
                    }
                    Ok(())
                },
                || {
                    let t0 = Instant::now();
                    let mut acted = Ok(());
                    while acted.is_ok() && actors.running() && produced.steps < segment {
                        acted = actors.step(&actor, actor_rng, first_step + produced.steps, ctx, &mut produced);
                    }
                    secs += t0.elapsed().as_secs_f64();
                    acted
                },
            );
            learned?;
            acted?;
            produced.flush(self.session);
        }
        Ok(secs)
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
    fn reset(envs: &'e mut VecEnv<E>, round: u64, unroll: usize, packing: &ObsPacking, action_dim: usize) -> Self {
        let n = envs.len();
        let obs = envs.reset_to_episode(round);
        RoundActors {
            envs,
            obs,
            adders: (0..n).map(|_| SequenceAdder::packed(unroll, packing.clone(), action_dim)).collect(),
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

impl Produced {
    /// Sequences into replay, observations into the running statistics, counters forward.
    fn flush(self, session: &mut Session) {
        for seq in self.sequences {
            session.replay.insert(seq);
        }
        for o in &self.observations {
            session.learner.observe(o);
        }
        session.counts.env_steps += self.steps;
        session.counts.episodes += self.episodes;
        session.counts.pending += self.steps as usize;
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
