//! Actors on other processes and machines, with Redis as the transport (the paper runs 32–256
//! actors against one learner; DeepMind's stack uses launchpad + reverb).
//!
//! - [`wire`]: the run description and the versioned, checked sequence format;
//! - [`keys`]: the Redis keys of a run;
//! - [`actor`]: an actor process (pull parameters, act, push sequences, back-pressure);
//! - [`learner`]: the learner's loop (consume the stream into the replay, publish parameters,
//!   checkpoint and resume without losing or duplicating sequences).
//!
//! The single-process mode (`infoasym-learn`'s trainer) stays the default and is untouched: it is
//! deterministic bit for bit, which a remote run cannot be.

pub mod actor;
pub mod keys;
pub mod learner;
pub mod wire;

use std::time::Duration;

/// What can go wrong in a remote run.
#[derive(Debug, thiserror::Error)]
pub enum RemoteError {
    /// Redis is unreachable or answered with an error.
    #[error("redis: {0}")]
    Redis(#[from] redis::RedisError),
    /// The run's configuration does not fit (wrong walker, version, names).
    #[error("{0}")]
    Config(String),
    /// The learner failed.
    #[error(transparent)]
    Learn(#[from] infoasym_learn::LearnError),
    /// An observation layout does not fit.
    #[error(transparent)]
    Spec(#[from] infoasym_spec::SpecError),
    /// No actor sent anything for the learner's idle timeout (its state is checkpointed; `--resume`
    /// continues once actors run).
    #[error(
        "no sequence from any actor of run `{run}` for {secs:.0} s (--idle-timeout); the learner's state is checkpointed, start actors with `infoasym actor --run {run}` and rerun with --resume"
    )]
    Idle {
        /// Run name.
        run: String,
        /// Seconds waited.
        secs: f64,
    },
    /// A file could not be written.
    #[error("{0}: {1}")]
    Io(String, std::io::Error),
    /// The actor's environment failed to build or to step.
    #[error(transparent)]
    Env(#[from] infoasym_envs::EnvError),
    /// Something this process built could not be encoded (a bug, not bad input).
    #[error("encoding the {what}: {message}")]
    Encode {
        /// What was being encoded.
        what: &'static str,
        /// The encoder's message.
        message: String,
    },
}

impl RemoteError {
    /// An [`RemoteError::Encode`] for `what`.
    pub fn encode(what: &'static str, e: impl std::fmt::Display) -> Self {
        RemoteError::Encode { what, message: e.to_string() }
    }
}

/// Connects with TCP_NODELAY (requests are small and latency-bound; redis-cli does the same),
/// a 5 s connect and 30 s read timeout (a blocked `XREAD` waits at most 200 ms).
pub fn connect(url: &str) -> Result<redis::Connection, RemoteError> {
    use redis::IntoConnectionInfo;
    let bad = |e: redis::RedisError| RemoteError::Config(format!("`{}` is not a Redis URL: {e}", url.escape_default()));
    let info = url
        .into_connection_info()
        .map_err(bad)?
        .set_tcp_settings(redis::io::tcp::TcpSettings::default().set_nodelay(true));
    let client = redis::Client::open(info).map_err(bad)?;
    let con = client.get_connection_with_timeout(Duration::from_secs(5)).map_err(|e| {
        RemoteError::Config(format!("cannot reach Redis at {url}: {e} (is redis-server running there?)"))
    })?;
    con.set_read_timeout(Some(Duration::from_secs(30)))?;
    con.set_write_timeout(Some(Duration::from_secs(30)))?;
    Ok(con)
}
