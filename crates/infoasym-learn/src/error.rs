//! Learner errors; every message says what to do.

use std::path::PathBuf;
use thiserror::Error;

/// Why training, loading or checkpointing failed.
#[derive(Debug, Error)]
pub enum LearnError {
    /// A loss or gradient became NaN or infinite; the last good checkpoint is kept.
    #[error(
        "{loss} loss is {value} at learner step {step}; training stopped, the last good checkpoint is kept (lower the learning rates or alpha)"
    )]
    NonFinite {
        /// Which loss.
        loss: &'static str,
        /// Its value.
        value: f32,
        /// Learner step.
        step: u64,
    },
    /// The experiment or agent config is invalid.
    #[error("invalid agent config: {0}")]
    Config(String),
    /// An observation or action did not fit the spec.
    #[error(transparent)]
    Spec(#[from] infoasym_spec::SpecError),
    /// File I/O failed.
    #[error("{path}: {cause}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        cause: std::io::Error,
    },
    /// A checkpoint or weights file is malformed.
    #[error("corrupt {what} {path}: {message}")]
    Corrupt {
        /// What kind of file.
        what: &'static str,
        /// File.
        path: PathBuf,
        /// Details.
        message: String,
    },
    /// A periodic evaluation failed (the environment refused an action, a physics error).
    #[error("periodic evaluation at env step {env_steps}: {message}")]
    Evaluation {
        /// Env steps of the run.
        env_steps: u64,
        /// What went wrong.
        message: String,
    },
    /// Training stopped where the request asked it to (`TrainRequest::stop_after_rounds`, the
    /// tests' stand-in for a kill); the last checkpoint is on disk and `resume` continues.
    #[error("stopped after {rounds} rounds (stop_after_rounds); resume continues from the last checkpoint")]
    Stopped {
        /// Rounds completed.
        rounds: u64,
    },
    /// A checkpoint was written by a run with another agent or run config.
    #[error(
        "{path} was written with a different agent/run config; resume with the same experiment (only the step budget may change)"
    )]
    ResumeMismatch {
        /// The checkpoint.
        path: PathBuf,
    },
    /// Something this crate writes (run info, a metrics row, loop state) could not be encoded.
    #[error("encoding {what}: {message}")]
    Encode {
        /// What was being written.
        what: &'static str,
        /// The encoder's message.
        message: String,
    },
    /// An internal invariant failed: a bug, not bad input (please report it).
    #[error("internal error: {0}")]
    Internal(String),
    /// Loaded default-policy weights do not fit the network they are loaded into.
    #[error("default-policy weights do not fit: {0}")]
    Weights(String),
}

impl LearnError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        LearnError::Io { path: path.into(), cause: source }
    }
}
