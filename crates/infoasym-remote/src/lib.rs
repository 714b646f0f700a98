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

use std::path::PathBuf;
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

/// Where a remote run's Redis is, and which CA to trust for `rediss://`.
#[derive(Debug, Clone)]
pub struct RedisEndpoint {
    /// `redis://[user:password@]host:port/[db]` or `rediss://…` (TLS).
    pub url: String,
    /// A private CA's PEM file for `rediss://` (without it: the system's roots, or
    /// `SSL_CERT_FILE`'s).
    pub ca_cert: Option<PathBuf>,
}

impl RedisEndpoint {
    /// An endpoint trusting the system's roots.
    pub fn new(url: impl Into<String>) -> Self {
        RedisEndpoint { url: url.into(), ca_cert: None }
    }

    /// The URL with its password replaced by `***`: what logs and errors print.
    pub fn shown(&self) -> String {
        redact(&self.url)
    }

    /// Whether the URL asks for TLS.
    pub fn tls(&self) -> bool {
        self.url.starts_with("rediss://")
    }
}

/// `url` with the password of its `user:password@` part replaced by `***`.
pub fn redact(url: &str) -> String {
    let Some((scheme, rest)) = url.split_once("://") else { return url.to_string() };
    let authority_end = rest.find('/').unwrap_or(rest.len());
    match rest[..authority_end].rfind('@') {
        Some(at) => {
            let userinfo = &rest[..at];
            let user = userinfo.split_once(':').map_or(userinfo, |(u, _)| u);
            let hidden = if userinfo.contains(':') { format!("{user}:***") } else { "***".to_string() };
            format!("{scheme}://{hidden}{}", &rest[at..])
        }
        None => url.to_string(),
    }
}

/// Connects with TCP_NODELAY (requests are small and latency-bound; redis-cli does the same),
/// a 5 s connect and 30 s read timeout (a blocked `XREAD` waits at most 200 ms). `rediss://`
/// speaks TLS (rustls on ring), trusting `ca_cert` where given. Failures say which of the usual
/// causes it is (wrong password, TLS-only server, untrusted or expired certificate, nothing
/// listening), never with the password in them.
pub fn connect(endpoint: &RedisEndpoint) -> Result<redis::Connection, RemoteError> {
    use redis::IntoConnectionInfo;
    let shown = endpoint.shown();
    let bad =
        |e: redis::RedisError| RemoteError::Config(format!("`{}` is not a Redis URL: {e}", shown.escape_default()));
    let info = endpoint
        .url
        .as_str()
        .into_connection_info()
        .map_err(bad)?
        .set_tcp_settings(redis::io::tcp::TcpSettings::default().set_nodelay(true));
    let client = match (&endpoint.ca_cert, endpoint.tls()) {
        (Some(path), true) => {
            infoasym_spec::tls::install_provider();
            let pem = std::fs::read(path).map_err(|e| RemoteError::Io(path.display().to_string(), e))?;
            infoasym_spec::tls::parse_ca_pem(&pem, path).map_err(|e| RemoteError::Config(e.to_string()))?;
            redis::Client::build_with_tls(info, redis::TlsCertificates { client_tls: None, root_cert: Some(pem) })
                .map_err(bad)?
        }
        (None, true) => {
            infoasym_spec::tls::install_provider();
            redis::Client::open(info).map_err(bad)?
        }
        (_, false) => redis::Client::open(info).map_err(bad)?,
    };
    let failure = |e: redis::RedisError| RemoteError::Config(connect_failure(&shown, endpoint.tls(), &e));
    let mut con = client.get_connection_with_timeout(Duration::from_secs(5)).map_err(failure)?;
    con.set_read_timeout(Some(Duration::from_secs(30)))?;
    con.set_write_timeout(Some(Duration::from_secs(30)))?;
    // One round trip now, so that a server that takes the TCP connection but not the protocol
    // (TLS-only, or a password it was not given) fails here rather than in the first command.
    redis::cmd("PING").query::<String>(&mut con).map_err(failure)?;
    Ok(con)
}

/// Why a connection failed, in words, with what to do.
fn connect_failure(shown: &str, tls: bool, e: &redis::RedisError) -> String {
    let text = e.to_string();
    if text.contains("WRONGPASS") || text.contains("invalid password") || text.contains("invalid username-password") {
        return format!(
            "Redis at {shown} refused the credentials (wrong user or password): check the `user:password@` part of the URL"
        );
    }
    if text.contains("NOAUTH") || text.contains("Authentication required") {
        return format!("Redis at {shown} requires a password: give it in the URL, e.g. redis://:PASSWORD@host:port/");
    }
    if tls
        && let Some((problem, remedy)) =
            infoasym_spec::tls::explain(e).or_else(|| infoasym_spec::tls::explain_message(&text))
    {
        return format!("TLS to Redis at {shown}: {problem}; {remedy}");
    }
    if e.kind() == redis::ErrorKind::Io
        && let Some(io) = std::error::Error::source(e).and_then(|s| s.downcast_ref::<std::io::Error>())
        && io.kind() == std::io::ErrorKind::ConnectionRefused
    {
        return format!("cannot reach Redis at {shown}: connection refused (is redis-server running there?)");
    }
    if !tls && (e.is_connection_dropped() || e.is_io_error() || e.is_unrecoverable_error()) {
        return format!(
            "Redis at {shown} closed the connection during the handshake ({text}): if that server is TLS-only, connect with rediss:// (and --ca-cert FILE for a private CA)"
        );
    }
    format!("cannot reach Redis at {shown}: {text} (is redis-server running there?)")
}

#[cfg(test)]
mod tests {
    use super::redact;

    #[test]
    fn passwords_never_reach_a_log_line() {
        assert_eq!(redact("redis://:s3cret@127.0.0.1:6379/"), "redis://:***@127.0.0.1:6379/");
        assert_eq!(redact("rediss://learner:s3cret@host:6380/0"), "rediss://learner:***@host:6380/0");
        assert_eq!(redact("redis://token@host/"), "redis://***@host/");
        assert_eq!(redact("redis://127.0.0.1:6379/"), "redis://127.0.0.1:6379/");
        assert_eq!(redact("not a url"), "not a url");
    }
}
