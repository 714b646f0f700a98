//! The learner side of a remote run (`infoasym train … --redis URL`): publish the run's
//! description and parameters, consume the sequence stream into the replay, update, publish
//! parameters every `publish_every` updates, checkpoint, and trim the stream behind checkpoints.
//!
//! Guarantees (what the tests check against a real server):
//! - *Idempotent redelivery*: a sequence is accepted once per id (actor, episode, index); each
//!   actor's ids increase, so the learner keeps one high-water mark per actor and counts anything
//!   at or below it as a duplicate.
//! - *Refusal*: an entry of another wire version, run (fingerprint: run name, agent config, task
//!   spec, walker definition), shape or with non-finite values is counted as refused and skipped.
//! - *Nothing lost across a learner kill*: the checkpoint holds the id of the last stream entry
//!   it reflects, and the stream is trimmed only up to that id after the checkpoint is on disk, so
//!   `--resume` re-reads every entry the killed learner had consumed after its last checkpoint.
//!   Hence, for the entries up to the learner's final position,
//!   `sent = accepted + duplicates + refused` exactly.
//!
//! Unlike the single-process mode, a remote run is not reproducible bit for bit: which sequences
//! arrive between two updates depends on the actors' timing.

use crate::keys::RunKeys;
use crate::wire::{RunDescription, SequenceMessage, WIRE_VERSION};
use crate::{RemoteError, connect};
use infoasym_learn::run::folder::RunInfo;
use infoasym_learn::run::metrics::MetricsRow;
use infoasym_learn::session::{RowEpisodes, Session, SessionSetup, UpdateTally, without_budget};
use infoasym_learn::{AgentConfig, Learner, LoadedDefault, RunConfig};
use infoasym_spec::ObservationSpec;
use redis::streams::{StreamReadOptions, StreamReadReply};
use redis::{Commands, Connection};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// How often a learner with no incoming sequences says it is waiting.
const IDLE_NOTICE: Duration = Duration::from_secs(30);

/// A remote training request.
pub struct RemoteTrainRequest<'a> {
    /// The run's Redis (`redis://host:port/`, `rediss://` for TLS).
    pub redis: crate::RedisEndpoint,
    /// Run name (Redis key prefix; actors join with `--run NAME`).
    pub run_name: String,
    /// Agent config.
    pub agent: AgentConfig,
    /// Run config (`actors` is ignored: actors are processes that join).
    pub run: RunConfig,
    /// The environment's observation layout and action width.
    pub obs_spec: ObservationSpec,
    /// Action width.
    pub action_dim: usize,
    /// The task spec as JSON (actors build their environment from it).
    pub task_spec: serde_json::Value,
    /// sha256 of the walker definition (part of the run's fingerprint).
    pub walker_sha256: String,
    /// Run folder.
    pub out: PathBuf,
    /// Continue from `out/checkpoint.bin`.
    pub resume: bool,
    /// A pretrained default for `frozen` / `finetune`.
    pub loaded_default: Option<LoadedDefault>,
    /// Recorded into `run.json`.
    pub provenance: serde_json::Value,
    /// Publish parameters every this many updates.
    pub publish_every: u64,
    /// Actors refresh parameters every this many env steps.
    pub refresh_env_steps: u64,
    /// Stream length at which actors wait.
    pub max_backlog: usize,
    /// A metrics row every this many received env steps.
    pub row_env_steps: u64,
    /// Give up (after a checkpoint, with [`RemoteError::Idle`]) when no stream entry has arrived
    /// for this long; `None` waits for actors indefinitely, saying so on stderr every 30 s.
    pub idle_timeout: Option<Duration>,
    /// Called after every metrics row.
    pub on_row: Option<&'a mut dyn FnMut(&MetricsRow)>,
}

/// Counters of the stream, kept in checkpoints and `remote.json`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StreamCounts {
    /// Sequences accepted into the replay.
    pub accepted: u64,
    /// Re-sent sequences dropped by id.
    pub duplicates: u64,
    /// Entries refused (other run or version, malformed, non-finite).
    pub refused: u64,
    /// The last stream entry consumed.
    pub last_id: String,
    /// Parameter versions published.
    pub publishes: u64,
    /// Sum over accepted sequences of (learner step at receipt − the sequence's parameter version).
    pub staleness_sum: u64,
}

/// The remote learner's own part of a checkpoint, saved beside the session's counters.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
struct StreamState {
    high_water: BTreeMap<String, (u64, u32)>,
    counts: StreamCounts,
}

/// Trains from remote actors until `run.total_env_steps` env steps have been received.
pub fn train_remote(mut req: RemoteTrainRequest<'_>) -> Result<(RunInfo, StreamCounts), RemoteError> {
    crate::keys::check_name("run", &req.run_name).map_err(RemoteError::Config)?;
    let (agent, run) = (req.agent.clone(), req.run.clone());
    if run.eval_every_env_steps > 0 {
        return Err(RemoteError::Config(
            "run.eval_every_env_steps: periodic evaluation runs in the local loop only; evaluate a remote run's policy with `infoasym eval`".into(),
        ));
    }
    if !req.obs_spec.images().is_empty() {
        return Err(RemoteError::Config(
            "task: the observation has an image group (a `[camera]` table); remote actors do not carry images yet — train it with the local loop".into(),
        ));
    }
    let obs_dim = req.obs_spec.dim();
    let agent_json = serde_json::to_string(&agent).map_err(|e| RemoteError::encode("agent config", e))?;
    let stream_fingerprint =
        RunDescription::fingerprint_of(&req.run_name, &agent_json, &req.task_spec.to_string(), &req.walker_sha256);
    let fingerprint =
        format!("{stream_fingerprint}|{}", serde_json::to_string(&without_budget(&run)).unwrap_or_default());
    let (mut session, saved) = Session::open::<StreamState>(SessionSetup {
        agent: agent.clone(),
        run: run.clone(),
        obs_spec: &req.obs_spec,
        action_dim: req.action_dim,
        loaded_default: req.loaded_default.as_ref(),
        out: &req.out,
        resume: req.resume,
        fingerprint,
    })?;
    let mut st = saved.unwrap_or_else(|| StreamState {
        counts: StreamCounts { last_id: "0-0".into(), ..StreamCounts::default() },
        ..StreamState::default()
    });
    let desc = RunDescription {
        wire_version: WIRE_VERSION,
        run: req.run_name.clone(),
        fingerprint: stream_fingerprint,
        task_spec: req.task_spec.clone(),
        walker_sha256: req.walker_sha256.clone(),
        policy_arch: session.learner.policy_arch.clone(),
        unroll: agent.unroll,
        obs_dim,
        action_dim: req.action_dim,
        seed: run.seed,
        refresh_env_steps: req.refresh_env_steps,
        max_backlog: req.max_backlog.max(1),
    };
    let keys = RunKeys::new(&req.run_name);
    let mut con = connect(&req.redis)?;
    if !req.resume {
        // A fresh run under a name used before starts from an empty stream and zero counters
        // (the per-actor episode counters stay: they only need to keep increasing).
        redis::cmd("DEL")
            .arg(&[&keys.config, &keys.params, &keys.sequences, &keys.stats, &keys.done])
            .query::<()>(&mut con)?;
    }
    let desc_json = serde_json::to_string(&desc).map_err(|e| RemoteError::encode("run description", e))?;
    con.set::<_, _, ()>(&keys.config, desc_json)?;
    con.del::<_, ()>(&keys.done)?;
    let warming = |s: &Session| s.counts.env_steps < s.run.warmup_env_steps;
    publish(&mut con, &keys, &session.learner, warming(&session))?;
    st.counts.publishes += 1;

    let every_row = req.row_env_steps.max(1);
    let mut window = Window::default();
    let mut row_started = Instant::now();
    let mut next_row = (session.counts.env_steps / every_row + 1) * every_row;
    let mut since_publish = 0u64;
    let mut last_row = None;
    let mut last_entry = Instant::now();
    let mut last_notice = Instant::now();
    while session.counts.env_steps < run.total_env_steps {
        let opts = StreamReadOptions::default().count(64).block(200);
        let reply: StreamReadReply = con.xread_options(&[&keys.sequences], &[&st.counts.last_id], &opts)?;
        let entries: Vec<_> = reply.keys.into_iter().flat_map(|k| k.ids).collect();
        if entries.is_empty() {
            let idle = last_entry.elapsed();
            if req.idle_timeout.is_some_and(|limit| idle >= limit) {
                session.save(&st)?;
                return Err(RemoteError::Idle { run: req.run_name.clone(), secs: idle.as_secs_f64() });
            }
            if last_notice.elapsed() >= IDLE_NOTICE {
                eprintln!(
                    "waiting for actors of run `{}`: nothing received for {:.0} s ({} of {} env steps so far); start one with `infoasym actor --redis URL --run {} --id ID`",
                    req.run_name,
                    idle.as_secs_f64(),
                    session.counts.env_steps,
                    run.total_env_steps,
                    req.run_name
                );
                last_notice = Instant::now();
            }
        } else {
            last_entry = Instant::now();
        }
        accept(entries, &desc, &mut session, &mut st, &mut window);
        let consumed = st.counts.accepted + st.counts.duplicates + st.counts.refused;
        con.hset::<_, _, _, ()>(&keys.stats, "consumed", consumed)?;
        for _ in 0..session.take_due() {
            session.hold_default_by_env_steps();
            session.update(&mut window.tally)?;
            since_publish += 1;
            if since_publish >= req.publish_every.max(1) {
                publish(&mut con, &keys, &session.learner, warming(&session))?;
                st.counts.publishes += 1;
                since_publish = 0;
            }
        }
        let finished = session.counts.env_steps >= run.total_env_steps;
        if session.counts.env_steps >= next_row || finished {
            next_row = (session.counts.env_steps / every_row + 1) * every_row;
            let round = session.counts.metric_rows as u64 + 1;
            let secs = row_started.elapsed().as_secs_f64().max(1e-9);
            let episodes = RowEpisodes { returns: &window.returns, successes: window.successes };
            let row = session.row(round, episodes, &window.tally, window.steps as f64 / secs);
            session.append_row(&row)?;
            if let Some(cb) = req.on_row.as_mut() {
                cb(&row);
            }
            last_row = Some(row);
            window = Window::default();
            row_started = Instant::now();
            if finished || round.is_multiple_of(run.checkpoint_every.max(1)) {
                session.save(&st)?;
                // Only entries the checkpoint already reflects may go.
                redis::cmd("XTRIM").arg(&keys.sequences).arg("MINID").arg(&st.counts.last_id).query::<()>(&mut con)?;
            }
        }
    }
    let out = session.out().to_path_buf();
    let info = session.finish(req.provenance.clone(), last_row)?;
    con.set::<_, _, ()>(&keys.done, 1)?;
    let counts = serde_json::to_vec_pretty(&st.counts).map_err(|e| RemoteError::encode("stream counts", e))?;
    infoasym_learn::run::checkpoint::atomic_write(&out.join("remote.json"), &counts)?;
    Ok((info, st.counts))
}

/// Takes stream entries into the replay, in order, until the env-step budget is met (the rest
/// stay unread): each is decoded and checked against the run (refused if it does not fit),
/// dropped if its actor's high-water mark shows it was accepted before, else accepted.
fn accept(
    entries: Vec<redis::streams::StreamId>,
    desc: &RunDescription,
    session: &mut Session,
    st: &mut StreamState,
    window: &mut Window,
) {
    let obs_dim = desc.obs_dim;
    for entry in entries {
        if session.counts.env_steps >= session.run.total_env_steps {
            break; // the budget is met exactly, to one sequence
        }
        st.counts.last_id = entry.id.clone();
        let fields: HashMap<String, Vec<u8>> = entry
            .map
            .into_iter()
            .filter_map(|(k, v)| redis::from_redis_value::<Vec<u8>>(v).ok().map(|b| (k, b)))
            .collect();
        let message = match SequenceMessage::decode(&fields, desc) {
            Ok(m) => m,
            Err(e) => {
                if st.counts.refused < 10 {
                    eprintln!("refused stream entry {}: {e}", entry.id);
                }
                st.counts.refused += 1;
                continue;
            }
        };
        let key = (message.episode, message.index);
        if st.high_water.get(&message.actor).is_some_and(|&hw| key <= hw) {
            st.counts.duplicates += 1;
            continue;
        }
        st.high_water.insert(message.actor.clone(), key);
        st.counts.accepted += 1;
        st.counts.staleness_sum += session.learner.step.saturating_sub(message.params_version);
        let n = message.sequence.len();
        for t in 0..=n {
            session.learner.observe(&message.sequence.obs[t * obs_dim..(t + 1) * obs_dim]);
        }
        session.replay.insert(message.sequence);
        session.counts.env_steps += n as u64;
        session.counts.pending += n;
        window.steps += n as u64;
        if let Some(end) = message.end {
            session.counts.episodes += 1;
            window.returns.push(end.episode_return);
            window.successes += usize::from(end.success);
        }
    }
}

/// Publishes the current policy: version, weights, normalisation and the warm-up flag, in one
/// `HSET` (actors never see a version without its weights).
fn publish(con: &mut Connection, keys: &RunKeys, learner: &Learner, warmup: bool) -> Result<(), RemoteError> {
    let policy = learner.policy_bytes()?;
    let normalization = serde_json::to_string(&learner.policy_input()?.normalization)
        .map_err(|e| RemoteError::encode("normalisation", e))?;
    redis::cmd("HSET")
        .arg(&keys.params)
        .arg("version")
        .arg(learner.step)
        .arg("policy")
        .arg(policy)
        .arg("normalization")
        .arg(normalization)
        .arg("warmup")
        .arg(u8::from(warmup))
        .query::<()>(con)?;
    Ok(())
}

/// What one metrics row covers: env steps received, finished episodes, updates.
#[derive(Default)]
struct Window {
    steps: u64,
    returns: Vec<f32>,
    successes: usize,
    tally: UpdateTally,
}
