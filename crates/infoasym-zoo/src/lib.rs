//! The default-policy registry ("zoo"): versioned, checksummed, immutable releases of default
//! policies, loadable by anyone who can read TOML and safetensors.
//!
//! - [`manifest`]: what a release records (architecture with the exact input layout, provenance,
//!   evaluation protocol and metrics, walker definition hash, weights sha256);
//! - [`strict`]: a hostile-input safetensors loader (every check the format leaves to loaders);
//! - [`store`]: the on-disk layout `zoo/<name>/<version>/{manifest.toml, weights.safetensors}` with
//!   an index written last, atomic publishes and append-only aliases;
//! - [`reference`](mod@reference): `name`, `name@1.2.0`, `name@^1`, `name@latest`;
//! - [`remote`]: the same layout over HTTP (pull with retries and a verified cache; publish by PUT);
//! - [`signing`] / [`trust`]: minisign signatures over a release's manifest, and the trust list
//!   and policy a load checks them against;
//! - [`infer`]: the forward pass from manifest + weights alone (no burn), for cross-checks.

pub mod error;
pub mod infer;
pub mod manifest;
pub mod reference;
pub mod remote;
pub mod signing;
pub mod store;
pub mod strict;
pub mod trust;

pub use error::ZooError;
pub use manifest::Manifest;
pub use reference::Reference;
pub use store::{LocalZoo, Release, ZooIndex};

use sha2::{Digest, Sha256};

/// Lowercase hex sha256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}
