//! Zoo errors: each says which file, what was expected, what was found, and what to do.

use std::path::PathBuf;
use thiserror::Error;

/// Why a zoo operation failed.
#[derive(Debug, Error)]
pub enum ZooError {
    /// A name, version or reference is malformed.
    #[error("invalid {what} `{value}`: {why}")]
    Invalid {
        /// "name", "version", "reference", "alias".
        what: &'static str,
        /// The input.
        value: String,
        /// Why.
        why: String,
    },
    /// Nothing in the registry matches a reference.
    #[error("no release matches `{reference}` in {registry} (available: {available})")]
    NotFound {
        /// The reference.
        reference: String,
        /// The registry.
        registry: String,
        /// What is there for that name.
        available: String,
    },
    /// A file's sha256 differs from the recorded one.
    #[error(
        "sha256 mismatch for {file}: expected {expected}, got {actual}; the file is corrupt or was tampered with — delete it and pull again"
    )]
    HashMismatch {
        /// File.
        file: String,
        /// Recorded.
        expected: String,
        /// Computed.
        actual: String,
    },
    /// A safetensors file failed a strict check.
    #[error("refusing weights {file}: {why}")]
    BadWeights {
        /// File.
        file: String,
        /// Which check failed.
        why: String,
    },
    /// A manifest is malformed or of an unknown schema.
    #[error("bad manifest {file}: {why}")]
    BadManifest {
        /// File.
        file: String,
        /// Why.
        why: String,
    },
    /// Re-publishing an existing version with different bytes.
    #[error(
        "{name}@{version} already exists with different weights (sha256 {existing}); releases are immutable — publish a new version"
    )]
    Immutable {
        /// Name.
        name: String,
        /// Version.
        version: String,
        /// Existing weights sha256.
        existing: String,
    },
    /// A local registry folder that does not exist (only `publish` creates one).
    #[error("no zoo at {path}: the folder does not exist — check the --registry path (publishing to it creates it)")]
    NoRegistry {
        /// The folder.
        path: PathBuf,
    },
    /// Local I/O failed (disk full, read-only zoo, permissions).
    #[error("{path}: {cause}{}", hint(cause))]
    Io {
        /// File or folder.
        path: PathBuf,
        /// Cause.
        cause: std::io::Error,
    },
    /// An HTTP request failed.
    #[error("{method} {url} failed: {detail}; {remedy}")]
    Http {
        /// GET / PUT.
        method: &'static str,
        /// URL.
        url: String,
        /// Status or transport error.
        detail: String,
        /// What to do.
        remedy: String,
    },
    /// The default's layout or walker does not fit the task.
    #[error("{reference} does not fit this task: {why}")]
    Incompatible {
        /// The release.
        reference: String,
        /// The differences.
        why: String,
    },
}

fn hint(e: &std::io::Error) -> &'static str {
    match e.kind() {
        std::io::ErrorKind::PermissionDenied | std::io::ErrorKind::ReadOnlyFilesystem => {
            " (the zoo is read-only: publish to a writable folder with --to, nothing was changed)"
        }
        std::io::ErrorKind::StorageFull => " (disk full: nothing was published; free space and retry)",
        _ => "",
    }
}

impl ZooError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        ZooError::Io { path: path.into(), cause: source }
    }
}
