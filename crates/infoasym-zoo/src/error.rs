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
    /// A key file or key string is unreadable (or keygen would overwrite one).
    #[error("key {key}: {why}")]
    BadKey {
        /// The file or argument.
        key: String,
        /// Why.
        why: String,
    },
    /// A release's signature is malformed or does not verify against the trusted key it names.
    #[error("refusing {release}: bad signature: {why}")]
    BadSignature {
        /// `name@version`.
        release: String,
        /// Why.
        why: String,
    },
    /// A trust list is configured and the release is unsigned or signed by a key outside it.
    #[error(
        "refusing {release}: it is {signer}, and the trust list ({trusted}) has no key for it; sign it (`zoo sign`), trust its publisher's key (--trust KEY), or load it anyway with --allow-unsigned"
    )]
    Untrusted {
        /// `name@version`.
        release: String,
        /// Who signed it (`unsigned`, `signed by <id> (not a trusted key)`).
        signer: String,
        /// The trusted keys and where they came from.
        trusted: String,
    },
    /// A TLS connection failed (the problem named: unknown issuer, expired, wrong host).
    #[error("{url}: {problem}; {remedy}")]
    Tls {
        /// URL.
        url: String,
        /// What is wrong with the certificate or the handshake.
        problem: String,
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
