//! The Redis keys of one run, all under `infoasym:<run>:`.

/// Key names for run `run`.
#[derive(Debug, Clone)]
pub struct RunKeys {
    /// JSON [`crate::wire::RunDescription`], written by the learner at start.
    pub config: String,
    /// Hash: `version` (learner steps), `policy` (safetensors), `normalization` (JSON), `warmup`.
    pub params: String,
    /// The stream of sequences (actors `XADD`, the learner `XREAD`s and trims at checkpoints).
    pub sequences: String,
    /// Hash of counters: `sent` (all actors) and `sent:<actor>`, `backpressure_waits:<actor>`,
    /// and the learner's `consumed` (entries it has read, as of its state).
    pub stats: String,
    /// Set to 1 by the learner when the run is finished; actors exit when they see it.
    pub done: String,
    prefix: String,
}

impl RunKeys {
    /// The keys of run `run`.
    pub fn new(run: &str) -> Self {
        let prefix = format!("infoasym:{run}:");
        RunKeys {
            config: format!("{prefix}config"),
            params: format!("{prefix}params"),
            sequences: format!("{prefix}sequences"),
            stats: format!("{prefix}stats"),
            done: format!("{prefix}done"),
            prefix,
        }
    }

    /// Counter of the episodes actor `actor` has started (`INCR` gives each a fresh number, also
    /// after the actor restarts).
    pub fn episodes(&self, actor: &str) -> String {
        format!("{}episodes:{actor}", self.prefix)
    }
}

/// Checks a run or actor name: it becomes part of Redis keys, sequence ids and (for runs) the
/// learner's run folder — the workspace's one rule for such names
/// ([`infoasym_spec::names::check_name`]).
pub fn check_name(what: &str, name: &str) -> Result<(), String> {
    infoasym_spec::names::check_name(what, name)
}
