//! Which publishers a loader trusts, and the policy for releases they did not sign.
//!
//! A trust list is a set of minisign public keys, gathered from (all that apply):
//! - a local zoo's own `trusted_keys/` folder (`*.pub`; the shipped `zoo/trusted_keys/` names the
//!   project's publisher). A remote registry's folder is never read: a registry cannot vouch for
//!   itself;
//! - `--trust KEY` (a `.pub` file, a folder of them, or a base64 key), repeatable;
//! - [`TRUSTED_KEYS_ENV`], the same entries separated by `:`.
//!
//! Policy: where a trust list is configured (at least one key), a release that is unsigned or
//! signed by a key outside the list is refused, unless `--allow-unsigned` (or
//! [`ALLOW_UNSIGNED_ENV`]`=1`) overrides that; where none is, it loads with a warning. A signature
//! that fails to verify against a trusted key is refused always: that is tampering, not policy.

use crate::ZooError;
use crate::signing::{KeyId, Signature, VerifyingKey};
use crate::store::Release;
use std::path::Path;

/// A local zoo's trust folder, beside its index.
pub const TRUST_DIR: &str = "trusted_keys";
/// Extra trusted keys: `.pub` files, folders of them, or base64 keys, separated by `:`.
pub const TRUSTED_KEYS_ENV: &str = "INFOASYM_TRUSTED_KEYS";
/// `1` loads unsigned and untrusted releases even where a trust list is configured (warning).
pub const ALLOW_UNSIGNED_ENV: &str = "INFOASYM_ALLOW_UNSIGNED";

/// A key in a trust list, and where it came from (for messages).
#[derive(Debug, Clone)]
pub struct TrustedKey {
    /// The key.
    pub key: VerifyingKey,
    /// The file, `--trust`, or the environment variable it came from.
    pub source: String,
}

/// A trust list and what to do with releases outside it.
#[derive(Debug, Clone, Default)]
pub struct TrustPolicy {
    /// Trusted publisher keys.
    pub keys: Vec<TrustedKey>,
    /// Load unsigned or untrusted releases (with a warning) even where keys are configured.
    pub allow_unsigned: bool,
}

/// Who vouches for a loaded release.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Signer {
    /// Signed by a trusted key, and the signature verified.
    Trusted {
        /// The key's id.
        key_id: String,
        /// Where that key was trusted from.
        source: String,
    },
    /// Signed by a key outside the trust list (the signature could not be checked).
    Untrusted {
        /// The key's id.
        key_id: String,
    },
    /// No signature.
    Unsigned,
}

impl Signer {
    /// A one-line account for `zoo verify` and `zoo list`.
    pub fn describe(&self) -> String {
        match self {
            Signer::Trusted { key_id, source } => format!("signed by {key_id} (trusted: {source})"),
            Signer::Untrusted { key_id } => format!("signed by {key_id} (not a trusted key)"),
            Signer::Unsigned => "unsigned".into(),
        }
    }

    /// What to warn about a release loaded without a trusted signature, if anything.
    pub fn warning(&self, release: &str) -> Option<String> {
        match self {
            Signer::Trusted { .. } => None,
            other => Some(format!(
                "{release} is {}: its origin is not checked (configure a trust list: a zoo's {TRUST_DIR}/ folder, --trust KEY or {TRUSTED_KEYS_ENV})",
                other.describe()
            )),
        }
    }
}

impl TrustPolicy {
    /// Keys from `--trust` entries and [`TRUSTED_KEYS_ENV`], and the override from
    /// `allow_unsigned` or [`ALLOW_UNSIGNED_ENV`].
    pub fn from_args(entries: &[String], allow_unsigned: bool) -> Result<Self, ZooError> {
        let mut policy = TrustPolicy {
            keys: vec![],
            allow_unsigned: allow_unsigned || std::env::var(ALLOW_UNSIGNED_ENV).is_ok_and(|v| v == "1"),
        };
        for entry in entries {
            policy.add_entry(entry, "--trust")?;
        }
        if let Ok(list) = std::env::var(TRUSTED_KEYS_ENV) {
            for entry in list.split(':').filter(|e| !e.trim().is_empty()) {
                policy.add_entry(entry.trim(), TRUSTED_KEYS_ENV)?;
            }
        }
        Ok(policy)
    }

    /// Adds a key file, every `*.pub` in a folder, or a base64 key.
    pub fn add_entry(&mut self, entry: &str, via: &str) -> Result<(), ZooError> {
        let path = Path::new(entry);
        if path.is_dir() {
            self.add_dir(path)
        } else if path.is_file() {
            self.push(VerifyingKey::read(path)?, path.display().to_string());
            Ok(())
        } else {
            let key = VerifyingKey::parse(entry, &format!("{via} {entry}")).map_err(|_| ZooError::BadKey {
                key: format!("{via} {entry}"),
                why: "neither a file, a folder of .pub files, nor a minisign public key".into(),
            })?;
            self.push(key, via.to_string());
            Ok(())
        }
    }

    /// Adds every `*.pub` in `dir` (a missing folder adds nothing).
    pub fn add_dir(&mut self, dir: &Path) -> Result<(), ZooError> {
        let entries = match std::fs::read_dir(dir) {
            Ok(e) => e,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
            Err(e) => return Err(ZooError::io(dir, e)),
        };
        let mut files: Vec<_> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "pub"))
            .collect();
        files.sort();
        for f in files {
            self.push(VerifyingKey::read(&f)?, f.display().to_string());
        }
        Ok(())
    }

    fn push(&mut self, key: VerifyingKey, source: String) {
        if !self.keys.iter().any(|k| k.key.id == key.id) {
            self.keys.push(TrustedKey { key, source });
        }
    }

    /// Whether a trust list is configured (at least one key).
    pub fn configured(&self) -> bool {
        !self.keys.is_empty()
    }

    fn trusted(&self, id: KeyId) -> Option<&TrustedKey> {
        self.keys.iter().find(|k| k.key.id == id)
    }

    /// Applies the policy to `release` given its manifest bytes (verified here, before anything
    /// else of the release is read).
    pub fn check(&self, release: &Release, manifest: &[u8]) -> Result<Signer, ZooError> {
        let label = format!("{}@{}", release.name, release.version);
        let signer = match &release.signature {
            None => Signer::Unsigned,
            Some(text) => {
                let sig = Signature::parse(text, &label)?;
                match self.trusted(sig.key_id) {
                    Some(k) => {
                        sig.verify(&k.key, manifest, &release.name, &release.version)?;
                        Signer::Trusted { key_id: k.key.id.to_string(), source: k.source.clone() }
                    }
                    None => Signer::Untrusted { key_id: sig.key_id.to_string() },
                }
            }
        };
        if !matches!(signer, Signer::Trusted { .. }) && self.configured() && !self.allow_unsigned {
            return Err(ZooError::Untrusted {
                release: label,
                signer: signer.describe(),
                trusted: self
                    .keys
                    .iter()
                    .map(|k| format!("{} ({})", k.key.id, k.source))
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
        Ok(signer)
    }
}
