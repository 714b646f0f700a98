//! An actor process (`infoasym actor --redis URL --run NAME`): read the run's description, build
//! the environment and policy, and loop: refresh parameters, play an episode, push each K-step
//! sequence (with behaviour log-probs and an idempotency id) to the run's stream.
//!
//! Guarantees. A sequence is sent with `MULTI; XADD; HINCRBY sent:<actor>; EXEC`, so the stream
//! and the actor's `sent` counter agree. On a connection error the actor reconnects and re-sends
//! the *same* message (same id), so a sequence whose first `EXEC` did reach the server appears
//! twice in the stream; the learner drops the second copy by id. An actor killed mid-episode
//! loses only the unsent part of that episode. Back-pressure: when `max_backlog` sequences are
//! sent but not yet consumed (the `sent` counter minus the learner's `consumed`), the actor waits
//! (polling every 20 ms) instead of adding, and counts each wait in `backpressure_waits:<actor>`;
//! it never drops a sequence.

use crate::keys::RunKeys;
use crate::wire::{EpisodeSummary, RunDescription, SequenceMessage, WIRE_VERSION};
use crate::{RemoteError, connect};
use infoasym_envs::{PhysicsEnv, TaskSpec};
use infoasym_learn::acting::{Acted, Actor};
use infoasym_learn::adder::SequenceAdder;
use infoasym_spec::{Affine, Env};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use redis::{Commands, Connection};
use std::time::{Duration, Instant};

/// How to run one actor.
#[derive(Debug, Clone)]
pub struct ActorOptions {
    /// The run's Redis (`redis://host:port/`, `rediss://` for TLS).
    pub redis: crate::RedisEndpoint,
    /// The run to act for.
    pub run: String,
    /// This actor's id (unique among the run's actors; reuse it when restarting an actor).
    pub id: String,
    /// Stop after this many episodes (otherwise when the learner says the run is done).
    pub max_episodes: Option<u64>,
    /// How long to wait for the learner to publish the run before giving up.
    pub wait_for_run: Duration,
}

/// What an actor did.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct ActorReport {
    /// Episodes played to the end.
    pub episodes: u64,
    /// Env steps taken.
    pub env_steps: u64,
    /// Sequences sent (re-sends after a reconnect included).
    pub sequences_sent: u64,
    /// Times the actor waited because the stream was full.
    pub backpressure_waits: u64,
    /// Reconnections after a dropped connection.
    pub reconnects: u64,
}

/// The actor's live parameters.
struct Params {
    version: Option<u64>,
    actor: Option<Actor>,
    warmup: bool,
}

struct Link {
    endpoint: crate::RedisEndpoint,
    con: Connection,
    keys: RunKeys,
    reconnects: u64,
}

impl Link {
    /// Runs `op`, reconnecting (with back-off, for up to a minute) when the connection drops.
    fn retry<T>(
        &mut self,
        mut op: impl FnMut(&mut Connection, &RunKeys) -> redis::RedisResult<T>,
    ) -> Result<T, RemoteError> {
        let started = Instant::now();
        loop {
            match op(&mut self.con, &self.keys) {
                Ok(v) => return Ok(v),
                Err(e)
                    if (e.is_io_error() || e.is_connection_dropped() || e.is_timeout())
                        && started.elapsed() < Duration::from_secs(60) =>
                {
                    std::thread::sleep(Duration::from_millis(200));
                    if let Ok(con) = connect(&self.endpoint) {
                        self.con = con;
                        self.reconnects += 1;
                    }
                }
                Err(e) => return Err(e.into()),
            }
        }
    }
}

/// Runs one actor until the learner finishes the run (or `max_episodes`).
pub fn run_actor(opts: &ActorOptions) -> Result<ActorReport, RemoteError> {
    crate::keys::check_name("run", &opts.run).map_err(RemoteError::Config)?;
    crate::keys::check_name("actor id", &opts.id).map_err(RemoteError::Config)?;
    let keys = RunKeys::new(&opts.run);
    let mut link = Link { endpoint: opts.redis.clone(), con: connect(&opts.redis)?, keys, reconnects: 0 };
    let desc = wait_for_description(&mut link, opts)?;
    let task: TaskSpec = serde_json::from_value(desc.task_spec.clone())
        .map_err(|e| RemoteError::Config(format!("the run's task spec does not parse on this build: {e}")))?;
    let mut env = PhysicsEnv::new(&task)?;
    let walker = env.walker_def().definition_sha256();
    if walker != desc.walker_sha256 {
        return Err(RemoteError::Config(format!(
            "this build's {} definition (sha256 {}…) is not the learner's ({}…): build the actor from the learner's version",
            task.walker.name(),
            &walker[..12],
            desc.walker_sha256.chars().take(12).collect::<String>()
        )));
    }
    if !env.observation_spec().images().is_empty() {
        return Err(RemoteError::Config("task: remote actors do not carry image observations yet".into()));
    }
    let (obs_dim, action_dim) = (env.observation_spec().dim(), env.action_spec().dim());
    if (obs_dim, action_dim) != (desc.obs_dim, desc.action_dim) {
        return Err(RemoteError::Config(format!(
            "this build's {} has {obs_dim} observations and {action_dim} actions; the run has {} and {}",
            task.walker.name(),
            desc.obs_dim,
            desc.action_dim
        )));
    }
    let selector = desc.policy_arch.layout.check_against(env.observation_spec())?;
    let id_seed = id_hash(&opts.id);
    let mut params = Params { version: None, actor: None, warmup: true };
    let mut report = ActorReport::default();
    while opts.max_episodes.is_none_or(|m| report.episodes < m) {
        if link.retry(|c, k| c.exists::<_, bool>(&k.done))? {
            break;
        }
        let episode: u64 = link.retry(|c, k| c.incr(k.episodes(&opts.id), 1))?;
        refresh(&mut link, &desc, &selector, &mut params)?;
        let mut obs = env.reset(infoasym_spec::atomic::episode_seed(desc.seed ^ id_seed, 0, episode));
        let mut rng = ChaCha8Rng::seed_from_u64(infoasym_spec::atomic::episode_seed(desc.seed ^ id_seed, 1, episode));
        let mut adder = SequenceAdder::new(desc.unroll, obs_dim, action_dim);
        let (mut ret, mut success, mut index, mut steps) = (0.0f32, false, 0u32, 0u64);
        loop {
            if steps > 0 && steps.is_multiple_of(desc.refresh_env_steps.max(1)) {
                refresh(&mut link, &desc, &selector, &mut params)?;
            }
            let acted = act(&params, &obs, action_dim, &mut rng)?;
            let r = env.step(&acted.action)?;
            ret += r.reward;
            success |= r.success;
            steps += 1;
            let ended = r.end.is_end();
            if let Some(sequence) = adder.add(&obs, &acted.action, acted.log_mu, r.reward, &r.obs, r.end) {
                let message = SequenceMessage {
                    actor: opts.id.clone(),
                    episode,
                    index,
                    params_version: params.version.unwrap_or(0),
                    fingerprint: desc.fingerprint.clone(),
                    end: ended.then_some(EpisodeSummary { episode_return: ret, success }),
                    sequence,
                };
                send(&mut link, &desc, &message, &opts.id, &mut report)?;
                index += 1;
            }
            obs = r.obs;
            if ended {
                break;
            }
        }
        report.episodes += 1;
        report.env_steps += steps;
    }
    report.reconnects = link.reconnects;
    Ok(report)
}

/// After this long without a run description the actor says on stderr what it waits for.
const ANNOUNCE_WAIT: Duration = Duration::from_secs(3);

fn wait_for_description(link: &mut Link, opts: &ActorOptions) -> Result<RunDescription, RemoteError> {
    let started = Instant::now();
    let mut announced = false;
    loop {
        let text: Option<String> = link.retry(|c, k| c.get(&k.config))?;
        if let Some(text) = text {
            let desc: RunDescription = serde_json::from_str(&text)
                .map_err(|e| RemoteError::Config(format!("the run's description does not parse: {e}")))?;
            if desc.wire_version != WIRE_VERSION {
                return Err(RemoteError::Config(format!(
                    "run `{}` speaks wire version {}, this build {WIRE_VERSION}",
                    opts.run, desc.wire_version
                )));
            }
            return Ok(desc);
        }
        if started.elapsed() > opts.wait_for_run {
            return Err(RemoteError::Config(format!(
                "no learner has published run `{}` at {} within {:?}: start the learner with `infoasym train … --redis {} --run {}`, or check the run name (--wait-timeout sets how long to wait)",
                opts.run,
                opts.redis.shown(),
                opts.wait_for_run,
                opts.redis.shown(),
                opts.run
            )));
        }
        if !announced && started.elapsed() > ANNOUNCE_WAIT {
            // Silence here looks like a hang: say what the actor waits for, and for how long.
            eprintln!(
                "actor {}: waiting for a learner to publish run `{}` at {} (giving up after {:?}; --wait-timeout)",
                opts.id,
                opts.run,
                opts.redis.shown(),
                opts.wait_for_run
            );
            announced = true;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Loads new parameters when the learner has published a newer version.
fn refresh(
    link: &mut Link,
    desc: &RunDescription,
    selector: &infoasym_spec::Selector,
    params: &mut Params,
) -> Result<(), RemoteError> {
    let version: Option<u64> = link.retry(|c, k| c.hget(&k.params, "version"))?;
    let Some(version) = version else { return Ok(()) };
    if params.version == Some(version) {
        return Ok(());
    }
    let (v, policy, normalization, warmup): (Option<u64>, Vec<u8>, String, u8) = link.retry(|c, k| {
        redis::cmd("HMGET").arg(&k.params).arg(&["version", "policy", "normalization", "warmup"]).query(c)
    })?;
    let normalization: Option<Affine> = serde_json::from_str(&normalization)
        .map_err(|e| RemoteError::Config(format!("published normalisation does not parse: {e}")))?;
    params.actor = Some(Actor::from_weights(&desc.policy_arch, &policy, selector.clone(), normalization)?);
    params.version = v;
    params.warmup = warmup == 1;
    Ok(())
}

fn act(params: &Params, obs: &[f32], action_dim: usize, rng: &mut ChaCha8Rng) -> Result<Acted, RemoteError> {
    match (&params.actor, params.warmup) {
        (Some(actor), false) => Ok(actor.act(&[obs], rng, false)?.remove(0)),
        _ => {
            // Warm-up (or no parameters yet): uniform on [-1, 1]^A, log μ = −A·ln 2.
            let action: Vec<f32> = (0..action_dim).map(|_| rng.random_range(-1.0f32..=1.0)).collect();
            let log_mu = -(action_dim as f32) * std::f32::consts::LN_2;
            Ok(Acted { mean: vec![0.0; action_dim], std: vec![1.0; action_dim], action, log_mu })
        }
    }
}

fn send(
    link: &mut Link,
    desc: &RunDescription,
    message: &SequenceMessage,
    id: &str,
    report: &mut ActorReport,
) -> Result<(), RemoteError> {
    let fields = message.encode();
    loop {
        if link.retry(backlog)? < desc.max_backlog as u64 {
            break;
        }
        report.backpressure_waits += 1;
        link.retry(|c, k| c.hincr::<_, _, _, i64>(&k.stats, format!("backpressure_waits:{id}"), 1))?;
        if link.retry(|c, k| c.exists::<_, bool>(&k.done))? {
            return Ok(());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    link.retry(|c, k| add_sequence(c, k, &fields, id))?;
    report.sequences_sent += 1;
    Ok(())
}

/// Sequences sent but not yet consumed by the learner: all sent minus what the learner reports
/// it has consumed (the stream itself keeps consumed entries until the learner's next
/// checkpoint). An actor asks before every sequence and waits while it is at `max_backlog`.
pub fn backlog(con: &mut Connection, keys: &RunKeys) -> redis::RedisResult<u64> {
    let (sent, consumed): (Option<u64>, Option<u64>) =
        redis::cmd("HMGET").arg(&keys.stats).arg(&["sent", "consumed"]).query(con)?;
    Ok(sent.unwrap_or(0).saturating_sub(consumed.unwrap_or(0)))
}

/// The one transaction that sends a sequence: `MULTI; XADD; HINCRBY sent:<id>; HINCRBY sent;
/// EXEC`, so the stream and the counters never disagree (the remote bench times this call).
pub fn add_sequence(
    con: &mut Connection,
    keys: &RunKeys,
    fields: &[(&str, Vec<u8>)],
    id: &str,
) -> redis::RedisResult<()> {
    let mut xadd = redis::cmd("XADD");
    xadd.arg(&keys.sequences).arg("*");
    for (name, value) in fields {
        xadd.arg(*name).arg(value.as_slice());
    }
    redis::pipe()
        .atomic()
        .add_command(xadd)
        .ignore()
        .hincr(&keys.stats, format!("sent:{id}"), 1)
        .ignore()
        .hincr(&keys.stats, "sent", 1)
        .ignore()
        .query::<()>(con)
}

/// A stable 64-bit hash of an actor id (FNV-1a), so episode seeds depend on the id.
fn id_hash(id: &str) -> u64 {
    id.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3))
}
