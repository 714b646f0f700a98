//! Errors of the environments crate; messages name the file and field at fault.

use std::path::PathBuf;
use thiserror::Error;

/// Why an environment could not be built or stepped.
#[derive(Debug, Error)]
pub enum EnvError {
    /// The task file could not be read.
    #[error("cannot read task file {path}: {cause}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        cause: std::io::Error,
    },
    /// The task file is not valid TOML or has a wrong, missing or unknown field.
    #[error("malformed task file {path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's message (it names the field and line).
        message: String,
    },
    /// A field has a value outside its allowed range.
    #[error("invalid task spec{}: field `{field}` {message}", .path.as_ref().map(|p| format!(" {}", p.display())).unwrap_or_default())]
    Invalid {
        /// The file, when the spec came from one.
        path: Option<PathBuf>,
        /// The dotted field name, e.g. `timing.control_dt`.
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// An action or observation did not fit the spec.
    #[error(transparent)]
    Spec(#[from] infoasym_spec::SpecError),
}
