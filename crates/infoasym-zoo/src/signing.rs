//! Signed releases, in minisign's format: a publisher signs a release's `manifest.toml` (which
//! records the release's name, version and the weights' sha256 and size) with an ed25519 key,
//! and the signature's trusted comment names the release and the manifest's sha256.
//!
//! Why the manifest and minisign: the manifest pins every byte of the release (its weights by
//! hash), so one signature over it covers the whole release; and minisign's files are what the
//! stock `minisign` tool reads, so a user can check a release without our code:
//! `minisign -Vm zoo/<name>/<version>/manifest.toml -p zoo/trusted_keys/<publisher>.pub`.
//!
//! A signature is only as good as the trust list it is checked against ([`crate::trust`]): a
//! registry that can rewrite weights and hashes can also re-sign them, with a key nobody trusts.

use crate::{ZooError, sha256_hex};
use minisign::{KeyPair, PublicKey, PublicKeyBox, SecretKey, SecretKeyBox, SignatureBox};
use std::fmt;
use std::io::Cursor;
use std::path::{Path, PathBuf};

/// Signature file name inside a release folder (minisign's default: the signed file + `.minisig`).
pub const SIGNATURE: &str = "manifest.toml.minisig";

/// The environment variable a key's password is read from (for scripts and CI; otherwise the
/// terminal is asked).
pub const PASSWORD_ENV: &str = "INFOASYM_SIGNING_PASSWORD";

/// A minisign key id: 8 bytes, shown as minisign shows it (16 hex digits of the little-endian
/// number).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct KeyId([u8; 8]);

impl KeyId {
    fn from_slice(bytes: &[u8]) -> Option<Self> {
        <[u8; 8]>::try_from(bytes).ok().map(KeyId)
    }
}

impl fmt::Display for KeyId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:016X}", u64::from_le_bytes(self.0))
    }
}

/// A public key and its id.
#[derive(Clone)]
pub struct VerifyingKey {
    /// The key's id (what a signature names).
    pub id: KeyId,
    key: PublicKey,
}

impl fmt::Debug for VerifyingKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "VerifyingKey({})", self.id)
    }
}

fn bad_key(source: &str, why: impl fmt::Display) -> ZooError {
    ZooError::BadKey { key: source.to_string(), why: why.to_string() }
}

impl VerifyingKey {
    /// Parses a minisign public key: the file's text (an `untrusted comment:` line, then the
    /// base64 key) or the base64 key alone (what `minisign -P` takes). `source` names it in
    /// errors.
    pub fn parse(text: &str, source: &str) -> Result<Self, ZooError> {
        let text = text.trim();
        let key = if text.starts_with("untrusted comment:") {
            PublicKeyBox::from_string(text).and_then(|b| b.into_public_key())
        } else {
            PublicKey::from_base64(text)
        }
        .map_err(|e| bad_key(source, format!("not a minisign public key ({e})")))?;
        let id = KeyId::from_slice(key.keynum()).ok_or_else(|| bad_key(source, "a key id is 8 bytes"))?;
        Ok(VerifyingKey { id, key })
    }

    /// Reads a public key file.
    pub fn read(path: &Path) -> Result<Self, ZooError> {
        let text = std::fs::read_to_string(path).map_err(|e| ZooError::io(path, e))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// The key as a minisign public key file's text.
    pub fn to_file_text(&self, comment: &str) -> Result<String, ZooError> {
        let b = self.key.to_box().map_err(|e| bad_key("public key", e))?;
        Ok(b.into_string().replacen("minisign public key", comment, 1))
    }

    /// The base64 key alone (`minisign -P <this>`, or `--trust <this>`).
    pub fn to_base64(&self) -> String {
        self.key.to_base64()
    }
}

/// A publisher's secret key, ready to sign.
pub struct SigningKey {
    secret: SecretKey,
    /// Its public half.
    pub public: VerifyingKey,
}

impl SigningKey {
    /// Reads a minisign secret key file. An encrypted key is opened with the password in
    /// [`PASSWORD_ENV`] or, without it, one asked for on the terminal.
    pub fn read(path: &Path) -> Result<Self, ZooError> {
        let source = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ZooError::io(path, e))?;
        let boxed = SecretKeyBox::from_string(&text).map_err(|e| bad_key(&source, e))?;
        let probe = boxed.clone().into_unencrypted_secret_key();
        let secret = match probe {
            Ok(sk) if !sk.is_encrypted() => sk,
            _ => {
                let password = std::env::var(PASSWORD_ENV).ok();
                boxed.into_secret_key(password).map_err(|e| {
                    bad_key(
                        &source,
                        format!("cannot open the secret key ({e}); is the password in {PASSWORD_ENV} right?"),
                    )
                })?
            }
        };
        let public = PublicKey::from_secret_key(&secret).map_err(|e| bad_key(&source, e))?;
        let id = KeyId::from_slice(public.keynum()).ok_or_else(|| bad_key(&source, "a key id is 8 bytes"))?;
        Ok(SigningKey { secret, public: VerifyingKey { id, key: public } })
    }
}

/// The files `zoo keygen` wrote.
#[derive(Debug, Clone)]
pub struct GeneratedKey {
    /// The secret key (keep it out of every repository).
    pub secret: PathBuf,
    /// The public key (commit it to a trust list).
    pub public: PathBuf,
    /// Its id.
    pub id: KeyId,
}

/// Writes a new key pair as `<dir>/<name>.key` (mode 0600) and `<dir>/<name>.pub`, refusing to
/// overwrite either. With `password`, the secret key is encrypted (minisign's scrypt box);
/// without, it is stored unencrypted (minisign's `-W`).
pub fn keygen(dir: &Path, name: &str, password: Option<String>) -> Result<GeneratedKey, ZooError> {
    crate::reference::validate_name(name)?;
    let (secret, public) = (dir.join(format!("{name}.key")), dir.join(format!("{name}.pub")));
    for p in [&secret, &public] {
        if p.exists() {
            return Err(bad_key(&p.display().to_string(), "exists already: keygen never overwrites a key"));
        }
    }
    let pair = match password {
        Some(p) => KeyPair::generate_encrypted_keypair(Some(p)),
        None => KeyPair::generate_unencrypted_keypair(),
    }
    .map_err(|e| bad_key("new key", e))?;
    let id = KeyId::from_slice(pair.pk.keynum()).ok_or_else(|| bad_key("new key", "a key id is 8 bytes"))?;
    let sk_text = pair
        .sk
        .to_box(Some(&format!("infoasym publisher secret key {id}")))
        .map_err(|e| bad_key("new key", e))?
        .into_string();
    let pk_text = VerifyingKey { id, key: pair.pk }.to_file_text(&format!("infoasym publisher public key ({name})"))?;
    std::fs::create_dir_all(dir).map_err(|e| ZooError::io(dir, e))?;
    write_private(&secret, sk_text.as_bytes())?;
    crate::store::atomic_write(&public, pk_text.as_bytes())?;
    Ok(GeneratedKey { secret, public, id })
}

/// Writes a secret key readable by its owner only (atomically, so a kill leaves no half key).
fn write_private(path: &Path, bytes: &[u8]) -> Result<(), ZooError> {
    use std::io::Write;
    #[cfg(unix)]
    use std::os::unix::fs::OpenOptionsExt;
    let tmp = path.with_extension("key.tmp");
    let mut opts = std::fs::OpenOptions::new();
    opts.write(true).create_new(true);
    #[cfg(unix)]
    opts.mode(0o600);
    let write = || -> std::io::Result<()> {
        let mut f = opts.open(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    };
    write().map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        ZooError::io(path, e)
    })
}

/// The trusted comment of a release's signature: what `minisign -V` prints, and what this crate
/// checks names the release being loaded.
pub fn trusted_comment(name: &str, version: &str, manifest_sha256: &str) -> String {
    format!("infoasym release {name}@{version} manifest_sha256:{manifest_sha256}")
}

/// Signs a release's manifest bytes; returns the `.minisig` file's text.
pub fn sign_manifest(key: &SigningKey, name: &str, version: &str, manifest: &[u8]) -> Result<String, ZooError> {
    let comment = trusted_comment(name, version, &sha256_hex(manifest));
    let untrusted = format!("signature from infoasym publisher key {}", key.public.id);
    minisign::sign(Some(&key.public.key), &key.secret, Cursor::new(manifest), Some(&comment), Some(&untrusted))
        .map(|b| b.into_string())
        .map_err(|e| bad_key("signing", e))
}

/// A parsed signature: the key it names and the comment it claims (both unverified until
/// [`Signature::verify`] succeeds).
pub struct Signature {
    boxed: SignatureBox,
    /// The id of the key that made it.
    pub key_id: KeyId,
}

impl fmt::Debug for Signature {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Signature(key {})", self.key_id)
    }
}

impl Signature {
    /// Parses a `.minisig` text; `what` names it in errors.
    pub fn parse(text: &str, what: &str) -> Result<Self, ZooError> {
        let bad = |why: String| ZooError::BadSignature { release: what.to_string(), why };
        let boxed = SignatureBox::from_string(text).map_err(|e| bad(format!("not a minisign signature ({e})")))?;
        let key_id = KeyId::from_slice(boxed.keynum()).ok_or_else(|| bad("a key id is 8 bytes".into()))?;
        Ok(Signature { boxed, key_id })
    }

    /// The trusted comment as written (unverified).
    pub fn claimed_comment(&self) -> String {
        self.boxed.trusted_comment().unwrap_or_default()
    }

    /// Checks the signature over `manifest` with `key`, then that its (now verified) trusted
    /// comment names this release: a signature copied from another release fails one or the other.
    pub fn verify(&self, key: &VerifyingKey, manifest: &[u8], name: &str, version: &str) -> Result<(), ZooError> {
        let release = format!("{name}@{version}");
        let bad = |why: String| ZooError::BadSignature { release: release.clone(), why };
        if minisign::verify(&key.key, &self.boxed, Cursor::new(manifest), true, false, false).is_err() {
            let claimed = self.claimed_comment();
            let of = claimed.strip_prefix("infoasym release ").and_then(|s| s.split(' ').next()).unwrap_or("?");
            return Err(bad(if of != release {
                format!(
                    "the signature does not match this release's manifest: it claims to be for {of} (a signature copied from another release?)"
                )
            } else {
                format!(
                    "the signature by key {} does not match this manifest: the manifest or the signature was altered",
                    key.id
                )
            }));
        }
        let expected = trusted_comment(name, version, &sha256_hex(manifest));
        let comment = self.claimed_comment();
        if comment != expected {
            return Err(bad(format!("the signed comment says `{comment}`, expected `{expected}`")));
        }
        Ok(())
    }
}
