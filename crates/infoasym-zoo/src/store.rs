//! The local zoo: `<root>/<name>/<version>/{manifest.toml, weights.safetensors, README.md}` (the
//! last a model card derived from the manifest), plus
//! `<root>/index.toml` (every release with its sha256s) and `<root>/aliases.toml` (append-only
//! alias history). The same layout is served over HTTP by [`crate::remote`].
//!
//! Publishing is atomic: files are written into a temporary folder, fsynced and renamed into
//! place, and the index is rewritten (temp + fsync + rename) last — readers only see releases in
//! the index, so a publish killed at any point leaves the zoo as before or fully updated.
//! Releases are immutable: the same bytes again is a no-op, different bytes are refused.

use crate::manifest::Manifest;
use crate::reference::{Reference, Selector, parse_version, validate_name};
use crate::signing::{SIGNATURE, Signature, SigningKey, sign_manifest};
use crate::strict::{self, Tensor};
use crate::trust::{Signer, TRUST_DIR, TrustPolicy};
use crate::{ZooError, sha256_hex};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

pub use crate::manifest::{CARD, MANIFEST, WEIGHTS};

/// One release in the index.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Release {
    /// Name.
    pub name: String,
    /// Version.
    pub version: String,
    /// sha256 of `weights.safetensors`.
    pub sha256: String,
    /// sha256 of `manifest.toml`.
    pub manifest_sha256: String,
    /// Walker.
    pub walker: String,
    /// Information set, e.g. `proprio+box`.
    pub info_set: String,
    /// The publisher's minisign signature over `manifest.toml` (the text of the release's
    /// `manifest.toml.minisig`), where the release is signed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub signature: Option<String>,
}

/// The manifest sha256 a model card says it describes: the `manifest_sha256:` line of its YAML
/// front matter.
pub fn card_manifest_sha256(card: &str) -> Option<&str> {
    let front = card.strip_prefix("---\n")?.split("\n---").next()?;
    front.lines().find_map(|l| l.strip_prefix("manifest_sha256:")).map(|v| v.trim().trim_matches('"'))
}

/// One alias assignment (the history is append-only; the last one per name+alias wins).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AliasEntry {
    /// Release name.
    pub name: String,
    /// Alias.
    pub alias: String,
    /// Version it points to.
    pub version: String,
    /// When it was set (RFC 3339 or seconds since the epoch).
    pub date: String,
}

/// `index.toml`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ZooIndex {
    /// Index schema version.
    #[serde(default = "one")]
    pub schema_version: u32,
    /// Releases.
    #[serde(default, rename = "release")]
    pub releases: Vec<Release>,
}

/// `aliases.toml`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AliasHistory {
    /// Every assignment ever made, in order.
    #[serde(default, rename = "alias")]
    pub entries: Vec<AliasEntry>,
}

fn one() -> u32 {
    1
}

impl ZooIndex {
    /// Parses index text.
    pub fn parse(text: &str, file: &str) -> Result<Self, ZooError> {
        toml::from_str(text).map_err(|e| ZooError::BadManifest { file: file.into(), why: e.to_string() })
    }

    /// Resolves a reference against this index and `aliases`.
    pub fn resolve(&self, r: &Reference, aliases: &AliasHistory, registry: &str) -> Result<Release, ZooError> {
        let mut candidates: Vec<(semver::Version, &Release)> = self
            .releases
            .iter()
            .filter(|rel| rel.name == r.name)
            .filter_map(|rel| semver::Version::parse(&rel.version).ok().map(|v| (v, rel)))
            .collect();
        candidates.sort_by(|a, b| a.0.cmp(&b.0));
        let not_found = || ZooError::NotFound {
            reference: r.to_string(),
            registry: registry.into(),
            available: if candidates.is_empty() {
                format!("no releases named {}", r.name)
            } else {
                candidates.iter().map(|(v, _)| v.to_string()).collect::<Vec<_>>().join(", ")
            },
        };
        let pick = match &r.selector {
            Selector::Latest => candidates.last().map(|c| c.1),
            Selector::Exact(v) => candidates.iter().find(|c| &c.0 == v).map(|c| c.1),
            Selector::Range(req) => candidates.iter().rev().find(|c| req.matches(&c.0)).map(|c| c.1),
            Selector::Alias(a) => {
                let target =
                    aliases.entries.iter().rev().find(|e| e.name == r.name && &e.alias == a).map(|e| e.version.clone());
                match target {
                    Some(v) => candidates.iter().find(|c| c.0.to_string() == v).map(|c| c.1),
                    None if a == "latest" => candidates.last().map(|c| c.1),
                    None => None,
                }
            }
        };
        pick.cloned().ok_or_else(not_found)
    }
}

/// A release read and verified: manifest, raw weight bytes, parsed tensors.
#[derive(Debug, Clone)]
pub struct LoadedRelease {
    /// The index entry.
    pub release: Release,
    /// The manifest.
    pub manifest: Manifest,
    /// The exact weight bytes (sha256-verified).
    pub weights: Vec<u8>,
    /// The strictly parsed tensors.
    pub tensors: BTreeMap<String, Tensor>,
    /// Who vouches for it (the trust policy's verdict).
    pub signer: Signer,
}

/// What a publish did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PublishOutcome {
    /// A new release was added.
    Published,
    /// The same bytes were already published under that version: nothing changed.
    AlreadyPresent,
}

/// Verifies manifest and weights bytes of `release` and parses the weights strictly. The
/// signature is checked against `trust` before the manifest is parsed or a weight is read.
pub fn verify_release(
    release: &Release,
    manifest_bytes: &[u8],
    weights: Vec<u8>,
    label: &str,
    trust: &TrustPolicy,
) -> Result<LoadedRelease, ZooError> {
    let msha = sha256_hex(manifest_bytes);
    if msha != release.manifest_sha256 {
        return Err(ZooError::HashMismatch {
            file: format!("{label}/{MANIFEST}"),
            expected: release.manifest_sha256.clone(),
            actual: msha,
        });
    }
    let signer = trust.check(release, manifest_bytes)?;
    let text = std::str::from_utf8(manifest_bytes)
        .map_err(|_| ZooError::BadManifest { file: label.into(), why: "not UTF-8".into() })?;
    let manifest = Manifest::parse(text, &format!("{label}/{MANIFEST}"))?;
    // The index entry (and the folder named after it) must be what the manifest says it is.
    for (field, said, entry) in
        [("name", manifest.name.clone(), &release.name), ("version", manifest.version.to_string(), &release.version)]
    {
        if &said != entry {
            return Err(ZooError::BadManifest {
                file: format!("{label}/{MANIFEST}"),
                why: format!("{field}: the manifest says `{said}` but its folder and index entry say `{entry}`"),
            });
        }
    }
    let wsha = sha256_hex(&weights);
    for expected in [&release.sha256, &manifest.weights.sha256] {
        if &wsha != expected {
            return Err(ZooError::HashMismatch {
                file: format!("{label}/{WEIGHTS}"),
                expected: expected.clone(),
                actual: wsha,
            });
        }
    }
    if weights.len() as u64 != manifest.weights.bytes {
        return Err(ZooError::BadWeights {
            file: format!("{label}/{WEIGHTS}"),
            why: format!("{} bytes, manifest says {}", weights.len(), manifest.weights.bytes),
        });
    }
    let tensors = strict::load(&weights, &manifest.architecture.tensor_shapes(), &format!("{label}/{WEIGHTS}"))?;
    Ok(LoadedRelease { release: release.clone(), manifest, weights, tensors, signer })
}

/// Writes `bytes` to `path` atomically (see [`infoasym_spec::atomic::atomic_write`]).
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<(), ZooError> {
    infoasym_spec::atomic::atomic_write(path, bytes).map_err(|e| ZooError::io(path, e))
}

use infoasym_spec::atomic::sync_dir;

/// A zoo in a local folder.
#[derive(Debug, Clone)]
pub struct LocalZoo {
    root: PathBuf,
    /// The trust list and policy given by the caller (`--trust`, `--allow-unsigned`); `None`:
    /// read from the environment at each load.
    trust: Option<TrustPolicy>,
}

impl LocalZoo {
    /// A zoo rooted at `root` (it need not exist until the first publish).
    pub fn open(root: impl Into<PathBuf>) -> Self {
        LocalZoo { root: root.into(), trust: None }
    }

    /// The same zoo, checking loads against `policy` (plus the zoo's own `trusted_keys/`).
    pub fn with_trust(mut self, policy: TrustPolicy) -> Self {
        self.trust = Some(policy);
        self
    }

    /// The policy loads are checked against: the caller's (or the environment's) keys and
    /// override, plus every key in `<root>/trusted_keys/`.
    pub fn trust_policy(&self) -> Result<TrustPolicy, ZooError> {
        let mut policy = match &self.trust {
            Some(p) => p.clone(),
            None => TrustPolicy::from_args(&[], false)?,
        };
        policy.add_dir(&self.root.join(TRUST_DIR))?;
        Ok(policy)
    }

    /// The release's `manifest.toml.minisig` as stored in its folder (for `zoo verify`, which
    /// checks that it is the index's signature; loads read the index's).
    pub fn signature_file(&self, rel: &Release) -> Result<Option<String>, ZooError> {
        let path = self.release_dir(&rel.name, &rel.version).join(SIGNATURE);
        match std::fs::read_to_string(&path) {
            Ok(text) => Ok(Some(text)),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(ZooError::io(path, e)),
        }
    }

    /// The root folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Reads the index. A folder without an index is an empty zoo; a folder that does not exist
    /// is an error ([`ZooError::NoRegistry`]), so a mistyped path is never "an empty zoo".
    pub fn index(&self) -> Result<ZooIndex, ZooError> {
        if !self.root.is_dir() {
            return Err(ZooError::NoRegistry { path: self.root.clone() });
        }
        self.index_or_empty()
    }

    /// The index, or an empty one where there is none yet (the folder may not exist): what a
    /// publish starts from.
    fn index_or_empty(&self) -> Result<ZooIndex, ZooError> {
        let p = self.root.join("index.toml");
        match std::fs::read_to_string(&p) {
            Ok(t) => ZooIndex::parse(&t, &p.display().to_string()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(ZooIndex { schema_version: 1, releases: vec![] }),
            Err(e) => Err(ZooError::io(p, e)),
        }
    }

    /// Reads the alias history.
    pub fn aliases(&self) -> Result<AliasHistory, ZooError> {
        let p = self.root.join("aliases.toml");
        match std::fs::read_to_string(&p) {
            Ok(t) => toml::from_str(&t)
                .map_err(|e| ZooError::BadManifest { file: p.display().to_string(), why: e.to_string() }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(AliasHistory::default()),
            Err(e) => Err(ZooError::io(p, e)),
        }
    }

    /// Resolves a reference to a release.
    pub fn resolve(&self, r: &Reference) -> Result<Release, ZooError> {
        self.index()?.resolve(r, &self.aliases()?, &self.root.display().to_string())
    }

    fn release_dir(&self, name: &str, version: &str) -> PathBuf {
        self.root.join(name).join(version)
    }

    /// Loads and fully verifies a release (every load re-hashes; sizes and names are never trusted).
    pub fn load(&self, r: &Reference) -> Result<LoadedRelease, ZooError> {
        let rel = self.resolve(r)?;
        self.load_release(&rel)
    }

    /// Loads and verifies a specific index entry.
    pub fn load_release(&self, rel: &Release) -> Result<LoadedRelease, ZooError> {
        let dir = self.release_dir(&rel.name, &rel.version);
        let m = std::fs::read(dir.join(MANIFEST)).map_err(|e| ZooError::io(dir.join(MANIFEST), e))?;
        let w = std::fs::read(dir.join(WEIGHTS)).map_err(|e| ZooError::io(dir.join(WEIGHTS), e))?;
        verify_release(rel, &m, w, &dir.display().to_string(), &self.trust_policy()?)
    }

    /// The release's model card (`README.md`), if it has one.
    pub fn card(&self, rel: &Release) -> Result<Option<String>, ZooError> {
        let path = self.release_dir(&rel.name, &rel.version).join(CARD);
        match std::fs::read_to_string(&path) {
            Ok(text) => Ok(Some(text)),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(ZooError::io(path, e)),
        }
    }

    /// Writes the release's model card atomically. The card is derived from the manifest (the
    /// release's identity — weights and manifest — never changes), so it may be rewritten; it
    /// must name this release's manifest sha256, or it is refused.
    pub fn write_card(&self, rel: &Release, text: &str) -> Result<(), ZooError> {
        let found = card_manifest_sha256(text);
        if found != Some(rel.manifest_sha256.as_str()) {
            return Err(ZooError::HashMismatch {
                file: format!("{}@{} {CARD}", rel.name, rel.version),
                expected: rel.manifest_sha256.clone(),
                actual: found.unwrap_or("(none)").to_string(),
            });
        }
        let dir = self.release_dir(&rel.name, &rel.version);
        if !dir.join(MANIFEST).exists() {
            return Err(ZooError::io(dir.join(MANIFEST), std::io::Error::from(std::io::ErrorKind::NotFound)));
        }
        atomic_write(&dir.join(CARD), text.as_bytes())
    }

    /// Publishes `manifest` + `weights` unsigned (the manifest's weights record must describe them).
    pub fn publish(&self, manifest: &Manifest, weights: &[u8]) -> Result<PublishOutcome, ZooError> {
        self.publish_signed(manifest, weights, None)
    }

    /// Publishes `manifest` + `weights`, signed by `key` where given: the signature is written
    /// with the release's files and entered in the index in the same index write, so a publish
    /// killed at any point leaves either no release or the signed one.
    pub fn publish_signed(
        &self,
        manifest: &Manifest,
        weights: &[u8],
        key: Option<&SigningKey>,
    ) -> Result<PublishOutcome, ZooError> {
        let (name, version) = (manifest.name.clone(), manifest.version.to_string());
        validate_name(&name)?;
        parse_version(&version)?;
        let sha = sha256_hex(weights);
        if manifest.weights.sha256 != sha || manifest.weights.bytes != weights.len() as u64 {
            return Err(ZooError::HashMismatch {
                file: "weights to publish".into(),
                expected: manifest.weights.sha256.clone(),
                actual: sha,
            });
        }
        strict::load(weights, &manifest.architecture.tensor_shapes(), "weights to publish")?;
        let manifest_text = manifest.to_toml()?;
        let signature = key.map(|k| sign_manifest(k, &name, &version, manifest_text.as_bytes())).transpose()?;
        let mut index = self.index_or_empty()?;
        if let Some(existing) = index.releases.iter().find(|r| r.name == name && r.version == version) {
            if existing.sha256 == sha {
                return Ok(PublishOutcome::AlreadyPresent);
            }
            return Err(ZooError::Immutable { name, version, existing: existing.sha256.clone() });
        }
        let parent = self.root.join(&name);
        std::fs::create_dir_all(&parent).map_err(|e| ZooError::io(&parent, e))?;
        let final_dir = self.release_dir(&name, &version);
        let tmp = parent.join(format!(".tmp-{version}-{}", std::process::id()));
        let write_tmp = || -> std::io::Result<()> {
            let _ = std::fs::remove_dir_all(&tmp);
            std::fs::create_dir(&tmp)?;
            let mut files = vec![(WEIGHTS, weights), (MANIFEST, manifest_text.as_bytes())];
            if let Some(sig) = &signature {
                files.push((SIGNATURE, sig.as_bytes()));
            }
            for (file, bytes) in files {
                let mut f = std::fs::File::create(tmp.join(file))?;
                f.write_all(bytes)?;
                f.sync_all()?;
            }
            sync_dir(&tmp);
            // A folder left by a publish killed before its index write is not a release: replace it.
            if final_dir.exists() {
                std::fs::remove_dir_all(&final_dir)?;
            }
            std::fs::rename(&tmp, &final_dir)?;
            sync_dir(&parent);
            Ok(())
        };
        if let Err(e) = write_tmp() {
            let _ = std::fs::remove_dir_all(&tmp);
            return Err(ZooError::io(&final_dir, e));
        }
        index.releases.push(Release {
            name,
            version,
            sha256: sha,
            manifest_sha256: sha256_hex(manifest_text.as_bytes()),
            walker: manifest.subject(),
            info_set: manifest
                .architecture
                .layout()
                .and_then(|l| l.info_set().ok())
                .map(|s| s.to_string())
                .unwrap_or_default(),
            signature,
        });
        index.releases.sort_by(|a, b| {
            (a.name.as_str(), semver::Version::parse(&a.version).ok())
                .cmp(&(b.name.as_str(), semver::Version::parse(&b.version).ok()))
        });
        self.write_index(&index)?;
        Ok(PublishOutcome::Published)
    }

    fn write_index(&self, index: &ZooIndex) -> Result<(), ZooError> {
        let text = toml::to_string(index)
            .map_err(|e| ZooError::BadManifest { file: "index.toml".into(), why: e.to_string() })?;
        atomic_write(&self.root.join("index.toml"), text.as_bytes())
    }

    /// Signs an already published release with `key` (the release's bytes do not change: its
    /// signature is added, like a card). The manifest is re-hashed against the index first. The
    /// `.minisig` file is written before the index: a kill between the two leaves the release
    /// unsigned (loads read the index's signature), and signing again completes it. A release has
    /// one signer: signing one that another key signed is refused; the same key again is a no-op.
    pub fn sign(&self, r: &Reference, key: &SigningKey) -> Result<(Release, PublishOutcome), ZooError> {
        let rel = self.resolve(r)?;
        let label = format!("{}@{}", rel.name, rel.version);
        if let Some(existing) = &rel.signature {
            let sig = Signature::parse(existing, &label)?;
            if sig.key_id == key.public.id {
                return Ok((rel, PublishOutcome::AlreadyPresent));
            }
            return Err(ZooError::BadSignature {
                release: label,
                why: format!(
                    "it is signed by key {} already; a release has one signer (publish a new version to sign it with {})",
                    sig.key_id, key.public.id
                ),
            });
        }
        let dir = self.release_dir(&rel.name, &rel.version);
        let manifest = std::fs::read(dir.join(MANIFEST)).map_err(|e| ZooError::io(dir.join(MANIFEST), e))?;
        let sha = sha256_hex(&manifest);
        if sha != rel.manifest_sha256 {
            return Err(ZooError::HashMismatch {
                file: format!("{}/{MANIFEST}", dir.display()),
                expected: rel.manifest_sha256.clone(),
                actual: sha,
            });
        }
        let text = sign_manifest(key, &rel.name, &rel.version, &manifest)?;
        atomic_write(&dir.join(SIGNATURE), text.as_bytes())?;
        let mut index = self.index()?;
        let entry =
            index.releases.iter_mut().find(|e| e.name == rel.name && e.version == rel.version).ok_or_else(|| {
                ZooError::BadManifest { file: "index.toml".into(), why: format!("{label} vanished while signing") }
            })?;
        entry.signature = Some(text);
        let signed = entry.clone();
        self.write_index(&index)?;
        Ok((signed, PublishOutcome::Published))
    }

    /// Points `name@alias` at `version` (appends to the history; versions never move).
    pub fn set_alias(&self, name: &str, alias: &str, version: &str, date: &str) -> Result<(), ZooError> {
        validate_name(alias)?;
        let r = Reference { name: name.into(), selector: Selector::Exact(parse_version(version)?) };
        self.resolve(&r)?;
        let mut hist = self.aliases()?;
        hist.entries.push(AliasEntry {
            name: name.into(),
            alias: alias.into(),
            version: version.into(),
            date: date.into(),
        });
        let text = toml::to_string(&hist)
            .map_err(|e| ZooError::BadManifest { file: "aliases.toml".into(), why: e.to_string() })?;
        atomic_write(&self.root.join("aliases.toml"), text.as_bytes())
    }
}
