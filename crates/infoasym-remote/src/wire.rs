//! The wire format: what a learner publishes about its run, and one K-step sequence as the
//! fields of a Redis stream entry.
//!
//! Every sequence carries the wire version and the run's fingerprint (a sha256 over the run
//! name, agent config, task spec and walker definition), and is checked on receipt: a sequence
//! from another run, another walker or another layout is refused and counted, never learned
//! from. The arrays travel as little-endian f32 with their shape in a header, so a decoder checks
//! every length against the run before it allocates.

use infoasym_learn::adder::Sequence;
use infoasym_spec::PolicyArchitecture;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::HashMap;

/// Version of this format; a reader refuses any other.
pub const WIRE_VERSION: u32 = 1;

/// What a learner publishes once per run (`infoasym:<run>:config`) for actors to build their
/// environment and policy from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunDescription {
    /// [`WIRE_VERSION`] of the learner.
    pub wire_version: u32,
    /// Run name.
    pub run: String,
    /// sha256 (hex) identifying the run; every sequence must carry it.
    pub fingerprint: String,
    /// The task spec, as the envs crate serialises it.
    pub task_spec: serde_json::Value,
    /// sha256 of the learner's walker definition (an actor whose build simulates a different
    /// walker refuses to start).
    pub walker_sha256: String,
    /// The acting policy's architecture and input layout.
    pub policy_arch: PolicyArchitecture,
    /// Sequence length K.
    pub unroll: usize,
    /// Full observation width.
    pub obs_dim: usize,
    /// Action width.
    pub action_dim: usize,
    /// The run's seed (actors derive their episode seeds from it and their id).
    pub seed: u64,
    /// Actors refresh their parameters every this many env steps (and at every episode start).
    pub refresh_env_steps: u64,
    /// Stream length at which actors wait before adding (back-pressure).
    pub max_backlog: usize,
}

impl RunDescription {
    /// The fingerprint of a run: sha256 over its name, agent config, task spec and walker hash.
    pub fn fingerprint_of(run: &str, agent_json: &str, task_json: &str, walker_sha256: &str) -> String {
        let mut h = Sha256::new();
        for part in [run, agent_json, task_json, walker_sha256] {
            h.update((part.len() as u64).to_le_bytes());
            h.update(part.as_bytes());
        }
        h.finalize().iter().map(|b| format!("{b:02x}")).collect()
    }
}

/// How an episode ended, carried by its last sequence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeSummary {
    /// Undiscounted return.
    pub episode_return: f32,
    /// Whether the task reported success.
    pub success: bool,
}

/// One sequence as an actor sends it.
#[derive(Debug, Clone, PartialEq)]
pub struct SequenceMessage {
    /// The sending actor's id.
    pub actor: String,
    /// The actor's episode number (unique per actor id, increasing, across restarts).
    pub episode: u64,
    /// Index of the sequence within the episode.
    pub index: u32,
    /// Parameter version the actor acted with (learner steps).
    pub params_version: u64,
    /// The run's fingerprint.
    pub fingerprint: String,
    /// Present on an episode's last sequence.
    pub end: Option<EpisodeSummary>,
    /// The transitions.
    pub sequence: Sequence,
}

/// Why a stream entry was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WireError {
    /// A field is missing or not what it should be.
    #[error("stream entry: {0}")]
    Malformed(String),
    /// Written by another wire version.
    #[error("stream entry: wire version {got}, this build reads {WIRE_VERSION}")]
    Version {
        /// The entry's version.
        got: String,
    },
    /// Written for another run (or walker, or layout).
    #[error("stream entry from another run (fingerprint {got}…, this run {expected}…)")]
    OtherRun {
        /// First 12 hex digits of the entry's fingerprint.
        got: String,
        /// First 12 hex digits of this run's.
        expected: String,
    },
}

impl SequenceMessage {
    /// The idempotency key: the same sequence re-sent (a reconnecting actor) has the same id.
    pub fn id(&self) -> String {
        format!("{}:{}:{}", self.actor, self.episode, self.index)
    }

    /// The stream entry's fields.
    pub fn encode(&self) -> Vec<(&'static str, Vec<u8>)> {
        let s = &self.sequence;
        let k = s.mask.len();
        let obs_dim = s.obs.len().checked_div(k + 1).unwrap_or(0);
        let action_dim = s.actions.len().checked_div(k).unwrap_or(0);
        let mut data = Vec::with_capacity(12 + 4 * (s.obs.len() + s.actions.len() + 4 * k));
        for d in [k, obs_dim, action_dim] {
            data.extend_from_slice(&(d as u32).to_le_bytes());
        }
        for v in [&s.obs, &s.actions, &s.rewards, &s.bootstrap, &s.log_mu, &s.mask] {
            for x in v.iter() {
                data.extend_from_slice(&x.to_le_bytes());
            }
        }
        let mut fields = vec![
            ("v", WIRE_VERSION.to_string().into_bytes()),
            ("fp", self.fingerprint.clone().into_bytes()),
            ("actor", self.actor.clone().into_bytes()),
            ("episode", self.episode.to_string().into_bytes()),
            ("index", self.index.to_string().into_bytes()),
            ("pv", self.params_version.to_string().into_bytes()),
        ];
        if let Some(end) = self.end {
            fields.push(("ret", end.episode_return.to_string().into_bytes()));
            fields.push(("success", if end.success { b"1".to_vec() } else { b"0".to_vec() }));
        }
        fields.push(("data", data));
        fields
    }

    /// Decodes and checks an entry against the run: wire version, fingerprint, K, widths and
    /// finite values.
    pub fn decode(fields: &HashMap<String, Vec<u8>>, run: &RunDescription) -> Result<Self, WireError> {
        let text = |name: &str| -> Result<String, WireError> {
            let raw = fields.get(name).ok_or_else(|| WireError::Malformed(format!("no `{name}` field")))?;
            String::from_utf8(raw.clone()).map_err(|_| WireError::Malformed(format!("`{name}` is not UTF-8")))
        };
        let number = |name: &str| -> Result<u64, WireError> {
            text(name)?.parse().map_err(|_| WireError::Malformed(format!("`{name}` is not a number")))
        };
        let version = text("v")?;
        if version != WIRE_VERSION.to_string() {
            return Err(WireError::Version { got: version });
        }
        let fingerprint = text("fp")?;
        if fingerprint != run.fingerprint {
            let short = |s: &str| s.chars().take(12).collect::<String>();
            return Err(WireError::OtherRun { got: short(&fingerprint), expected: short(&run.fingerprint) });
        }
        let data = fields.get("data").ok_or_else(|| WireError::Malformed("no `data` field".into()))?;
        let sequence = decode_sequence(data, run.unroll, run.obs_dim, run.action_dim)?;
        let end = match fields.get("ret") {
            None => None,
            Some(_) => Some(EpisodeSummary {
                episode_return: text("ret")?
                    .parse()
                    .map_err(|_| WireError::Malformed("`ret` is not a number".into()))?,
                success: text("success")? == "1",
            }),
        };
        let index = u32::try_from(number("index")?).map_err(|_| WireError::Malformed("`index` too large".into()))?;
        Ok(SequenceMessage {
            actor: text("actor")?,
            episode: number("episode")?,
            index,
            params_version: number("pv")?,
            fingerprint,
            end,
            sequence,
        })
    }
}

fn decode_sequence(data: &[u8], k: usize, obs_dim: usize, action_dim: usize) -> Result<Sequence, WireError> {
    let header = |i: usize| -> Result<usize, WireError> {
        let b = data.get(4 * i..4 * i + 4).ok_or_else(|| WireError::Malformed("truncated header".into()))?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    };
    let shape = (header(0)?, header(1)?, header(2)?);
    if shape != (k, obs_dim, action_dim) {
        return Err(WireError::Malformed(format!(
            "sequence shape (K {}, obs {}, actions {}) is not this run's (K {k}, obs {obs_dim}, actions {action_dim})",
            shape.0, shape.1, shape.2
        )));
    }
    let lens = [(k + 1) * obs_dim, k * action_dim, k, k, k, k];
    let total: usize = lens.iter().sum();
    let body = &data[12..];
    if body.len() != 4 * total {
        return Err(WireError::Malformed(format!("sequence data has {} bytes, expected {}", body.len(), 4 * total)));
    }
    let mut values = body.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]));
    let mut take = |n: usize| -> Vec<f32> { values.by_ref().take(n).collect() };
    let s = Sequence {
        pixels: Vec::new(),
        obs: take(lens[0]),
        actions: take(lens[1]),
        rewards: take(lens[2]),
        bootstrap: take(lens[3]),
        log_mu: take(lens[4]),
        mask: take(lens[5]),
    };
    let all = [&s.obs, &s.actions, &s.rewards, &s.bootstrap, &s.log_mu, &s.mask];
    if all.iter().any(|v| v.iter().any(|x| !x.is_finite())) {
        return Err(WireError::Malformed("sequence holds a non-finite value".into()));
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use infoasym_spec::InfoLayout;

    fn run() -> RunDescription {
        RunDescription {
            wire_version: WIRE_VERSION,
            run: "r".into(),
            fingerprint: RunDescription::fingerprint_of("r", "{}", "{}", "abc"),
            task_spec: serde_json::json!({}),
            walker_sha256: "abc".into(),
            policy_arch: PolicyArchitecture {
                layout: InfoLayout { groups: vec![] },
                action_dim: 1,
                hidden: vec![4],
                task_encoder: 0,
                sigma_min: 0.1,
                sigma_max: 1.0,
                image_encoder: None,
            },
            unroll: 2,
            obs_dim: 3,
            action_dim: 1,
            seed: 0,
            refresh_env_steps: 100,
            max_backlog: 10,
        }
    }

    fn message(run: &RunDescription) -> SequenceMessage {
        SequenceMessage {
            actor: "a0".into(),
            episode: 7,
            index: 2,
            params_version: 40,
            fingerprint: run.fingerprint.clone(),
            end: Some(EpisodeSummary { episode_return: 1.5, success: true }),
            sequence: Sequence {
                pixels: Vec::new(),
                obs: (0..9).map(|i| i as f32 * 0.5).collect(),
                actions: vec![0.1, -0.2],
                rewards: vec![1.0, 0.5],
                bootstrap: vec![1.0, 0.0],
                log_mu: vec![-1.0, -2.0],
                mask: vec![1.0, 1.0],
            },
        }
    }

    fn fields(m: &SequenceMessage) -> HashMap<String, Vec<u8>> {
        m.encode().into_iter().map(|(k, v)| (k.to_string(), v)).collect()
    }

    #[test]
    fn round_trips_exactly() {
        let run = run();
        let m = message(&run);
        assert_eq!(SequenceMessage::decode(&fields(&m), &run).unwrap(), m);
        assert_eq!(m.id(), "a0:7:2");
    }

    #[test]
    fn refuses_other_runs_versions_shapes_and_nan() {
        let run = run();
        let m = message(&run);
        let other = SequenceMessage { fingerprint: "f".repeat(64), ..m.clone() };
        assert!(matches!(SequenceMessage::decode(&fields(&other), &run), Err(WireError::OtherRun { .. })));
        let mut f = fields(&m);
        f.insert("v".into(), b"2".to_vec());
        assert!(matches!(SequenceMessage::decode(&f, &run), Err(WireError::Version { .. })));
        let longer = RunDescription { unroll: 3, ..run.clone() };
        let err = SequenceMessage::decode(&fields(&m), &longer).unwrap_err().to_string();
        assert!(err.contains("K 2") && err.contains("K 3"), "{err}");
        let mut bad = m.clone();
        bad.sequence.rewards[0] = f32::NAN;
        assert!(SequenceMessage::decode(&fields(&bad), &run).unwrap_err().to_string().contains("non-finite"));
        let mut cut = fields(&m);
        cut.get_mut("data").unwrap().truncate(20);
        assert!(SequenceMessage::decode(&cut, &run).is_err());
        let mut none = fields(&m);
        none.remove("actor");
        assert!(SequenceMessage::decode(&none, &run).unwrap_err().to_string().contains("`actor`"));
    }
}
