//! Remote registries over HTTP: the served layout is a local zoo's, so any static file host
//! serves pulls. Pulls have timeouts, retries with exponential back-off, sha256 verification and
//! a local cache that is re-verified on every hit; publishing PUTs blobs, then the index, to a
//! WebDAV-style endpoint. Errors name the URL, the status and the remedy.

use crate::manifest::Manifest;
use crate::reference::Reference;
use crate::signing::{SIGNATURE, SigningKey};
use crate::store::{
    AliasHistory, LoadedRelease, MANIFEST, PublishOutcome, Release, WEIGHTS, ZooIndex, atomic_write, verify_release,
};
use crate::trust::TrustPolicy;
use crate::{ZooError, sha256_hex};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// A registry at an HTTP(S) URL.
pub struct RemoteZoo {
    base: String,
    cache: PathBuf,
    client: reqwest::blocking::Client,
    /// Attempts per request (≥ 1).
    pub attempts: u32,
    /// First back-off delay; doubles per retry.
    pub backoff: Duration,
    /// What pulls are checked against (never the registry's own `trusted_keys/`).
    trust: TrustPolicy,
}

/// The default cache folder: `$XDG_CACHE_HOME/infoasym/zoo` or `~/.cache/infoasym/zoo`.
pub fn default_cache() -> PathBuf {
    let base = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
        .unwrap_or_else(|| PathBuf::from(".cache"));
    base.join("infoasym").join("zoo")
}

enum Failure {
    Status(u16),
    Transport(String),
    /// The body is larger than the limit for that file: not retried.
    TooLarge(String),
    /// The TLS handshake failed (problem, remedy): not retried.
    Tls(String, String),
}

/// Largest index or alias history accepted, bytes (a zoo of thousands of releases is ~1 MB).
pub const MAX_INDEX_BYTES: u64 = 4 * 1024 * 1024;
/// Largest manifest accepted, bytes.
pub const MAX_MANIFEST_BYTES: u64 = 1024 * 1024;

/// Why a document that should be a zoo index is not one, with what to check.
fn not_an_index(url: &str, bytes: &[u8], why: &str) -> ZooError {
    let head = String::from_utf8_lossy(&bytes[..bytes.len().min(512)]).trim_start().to_ascii_lowercase();
    let looks_like = if head.starts_with("<!doctype html") || head.starts_with("<html") || head.starts_with('<') {
        "an HTML/XML page"
    } else if std::str::from_utf8(bytes).is_err() {
        "binary data"
    } else {
        "a TOML document that is not a zoo index"
    };
    ZooError::Http {
        method: "GET",
        url: url.into(),
        detail: format!("the server answered with {looks_like} ({} bytes), not a zoo index: {why}", bytes.len()),
        remedy: "check that --registry is the zoo's root URL, the folder that holds index.toml (a login page, a proxy or a web UI in front of it answers with HTML)".into(),
    }
}

impl RemoteZoo {
    /// A client for `base` (e.g. `https://host/zoo`), caching under `cache`. HTTPS trusts the
    /// system's CAs (or `SSL_CERT_FILE`'s) and `ca_cert`'s (a private CA's PEM file); pulls are
    /// checked against the environment's trust list until [`RemoteZoo::with_trust`] sets one.
    pub fn new(base: &str, cache: PathBuf, timeout: Duration, ca_cert: Option<&Path>) -> Result<Self, ZooError> {
        let tls = infoasym_spec::tls::client_config(ca_cert).map_err(|e| ZooError::Tls {
            url: base.into(),
            problem: e.to_string(),
            remedy: "fix the CA file (PEM), or leave --ca-cert out to trust the system's CAs".into(),
        })?;
        let client = reqwest::blocking::Client::builder()
            .timeout(timeout)
            .connect_timeout(timeout)
            .tls_backend_preconfigured(tls)
            .build()
            .map_err(|e| ZooError::Http {
                method: "GET",
                url: base.into(),
                detail: e.to_string(),
                remedy: "check the URL".into(),
            })?;
        Ok(RemoteZoo {
            base: base.trim_end_matches('/').to_string(),
            cache,
            client,
            attempts: 3,
            backoff: Duration::from_millis(200),
            trust: TrustPolicy::from_args(&[], false)?,
        })
    }

    /// The same registry, checking pulls against `policy`.
    pub fn with_trust(mut self, policy: TrustPolicy) -> Self {
        self.trust = policy;
        self
    }

    /// The policy pulls are checked against.
    pub fn trust_policy(&self) -> &TrustPolicy {
        &self.trust
    }

    fn url(&self, path: &str) -> String {
        format!("{}/{}", self.base, path)
    }

    /// One GET, reading at most `limit` bytes of body (a larger body is refused unread).
    fn once(&self, url: &str, limit: u64) -> Result<Vec<u8>, Failure> {
        use std::io::Read;
        let resp = self.client.get(url).send().map_err(|e| match infoasym_spec::tls::explain(&e) {
            Some((problem, remedy)) => Failure::Tls(problem, remedy),
            None => Failure::Transport(describe(&e)),
        })?;
        let status = resp.status();
        if !status.is_success() {
            return Err(Failure::Status(status.as_u16()));
        }
        let declared = resp.content_length();
        let too_large =
            |n: u64| Failure::TooLarge(format!("the body is {n} bytes, more than the {limit} this file may have"));
        if let Some(n) = declared
            && n > limit
        {
            return Err(too_large(n));
        }
        let mut body = Vec::new();
        resp.take(limit + 1)
            .read_to_end(&mut body)
            .map_err(|e| Failure::Transport(format!("reading the body: {e}")))?;
        if body.len() as u64 > limit {
            return Err(Failure::TooLarge(format!("the body runs past the {limit} bytes this file may have")));
        }
        if let Some(n) = declared
            && n != body.len() as u64
        {
            return Err(Failure::Transport(format!("body has {} bytes but Content-Length says {n}", body.len())));
        }
        Ok(body)
    }

    /// GET with retries, the body bounded by `limit` bytes; `Ok(None)` on 404 when `optional`.
    fn fetch(&self, path: &str, optional: bool, limit: u64) -> Result<Option<Vec<u8>>, ZooError> {
        let url = self.url(path);
        let mut delay = self.backoff;
        let mut last = String::new();
        for attempt in 1..=self.attempts.max(1) {
            match self.once(&url, limit) {
                Ok(b) => return Ok(Some(b)),
                Err(Failure::TooLarge(detail)) => {
                    return Err(ZooError::Http {
                        method: "GET",
                        url,
                        detail,
                        remedy: "the registry serves something other than this zoo file: check the URL (nothing was read past the limit)".into(),
                    });
                }
                Err(Failure::Tls(problem, remedy)) => return Err(ZooError::Tls { url, problem, remedy }),
                Err(Failure::Status(404)) if optional => return Ok(None),
                Err(Failure::Status(s)) if (400..500).contains(&s) => {
                    return Err(ZooError::Http {
                        method: "GET",
                        url,
                        detail: format!("HTTP {s}"),
                        remedy: if s == 404 {
                            "no such file in the registry: check the name and version with `infoasym zoo list --registry <URL>`".into()
                        } else {
                            "the registry refused the request (check access rights)".into()
                        },
                    });
                }
                Err(Failure::Status(s)) => last = format!("HTTP {s} after {attempt} attempts"),
                Err(Failure::Transport(t)) => last = format!("{t} after {attempt} attempts"),
            }
            if attempt < self.attempts {
                std::thread::sleep(delay);
                delay *= 2;
            }
        }
        Err(ZooError::Http {
            method: "GET",
            url,
            detail: last,
            remedy: "the registry is down or unreachable: check the URL and the server, retry later, or use a local zoo (--registry zoo)".into(),
        })
    }

    /// The registry's index.
    pub fn index(&self) -> Result<ZooIndex, ZooError> {
        let bytes = self.fetch("index.toml", false, MAX_INDEX_BYTES)?.unwrap_or_default();
        self.parse_index(&bytes)
    }

    /// Parses a fetched index, saying so plainly when the server sent something else.
    fn parse_index(&self, bytes: &[u8]) -> Result<ZooIndex, ZooError> {
        let url = self.url("index.toml");
        let text = std::str::from_utf8(bytes).map_err(|_| not_an_index(&url, bytes, "not UTF-8"))?;
        ZooIndex::parse(text, &url).map_err(|e| match e {
            ZooError::BadManifest { why, .. } => not_an_index(&url, bytes, why.lines().next().unwrap_or("")),
            other => other,
        })
    }

    /// The registry's alias history (none if absent).
    pub fn aliases(&self) -> Result<AliasHistory, ZooError> {
        match self.fetch("aliases.toml", true, MAX_INDEX_BYTES)? {
            Some(b) => toml::from_str(&String::from_utf8_lossy(&b))
                .map_err(|e| ZooError::BadManifest { file: self.url("aliases.toml"), why: e.to_string() }),
            None => Ok(AliasHistory::default()),
        }
    }

    fn cache_dir(&self, rel: &Release) -> PathBuf {
        let host = sha256_hex(self.base.as_bytes());
        self.cache.join(&host[..16]).join(&rel.name).join(&rel.version)
    }

    /// Resolves `r`, then loads it from the verified cache or downloads, verifies and caches it.
    pub fn pull(&self, r: &Reference) -> Result<LoadedRelease, ZooError> {
        let rel = self.index()?.resolve(r, &self.aliases()?, &self.base)?;
        let dir = self.cache_dir(&rel);
        if dir.join(WEIGHTS).exists() && dir.join(MANIFEST).exists() {
            let m = std::fs::read(dir.join(MANIFEST)).map_err(|e| ZooError::io(dir.join(MANIFEST), e))?;
            let w = std::fs::read(dir.join(WEIGHTS)).map_err(|e| ZooError::io(dir.join(WEIGHTS), e))?;
            // A cache hit is verified like a download: a bad cache entry is refused, not used.
            return verify_release(&rel, &m, w, &dir.display().to_string(), &self.trust).map_err(|e| match e {
                ZooError::HashMismatch { file, expected, actual } => ZooError::HashMismatch {
                    file: format!("{file} (cached; delete {} to download again)", dir.display()),
                    expected,
                    actual,
                },
                other => other,
            });
        }
        let prefix = format!("{}/{}", rel.name, rel.version);
        let m = self.fetch(&format!("{prefix}/{MANIFEST}"), false, MAX_MANIFEST_BYTES)?.unwrap_or_default();
        // The weights may be exactly as long as the (index-verified) manifest says, no longer.
        let weights_limit = self.weights_limit(&rel, &m, &prefix)?;
        let w = self.fetch(&format!("{prefix}/{WEIGHTS}"), false, weights_limit)?.unwrap_or_default();
        let loaded = verify_release(&rel, &m, w, &self.url(&prefix), &self.trust)?;
        std::fs::create_dir_all(&dir).map_err(|e| ZooError::io(&dir, e))?;
        atomic_write(&dir.join(WEIGHTS), &loaded.weights)?;
        atomic_write(&dir.join(MANIFEST), &m)?;
        Ok(loaded)
    }

    /// The manifest's weights byte count, once the manifest is known to be the index's.
    fn weights_limit(&self, rel: &Release, manifest: &[u8], prefix: &str) -> Result<u64, ZooError> {
        let file = format!("{}/{MANIFEST}", self.url(prefix));
        let sha = sha256_hex(manifest);
        if sha != rel.manifest_sha256 {
            return Err(ZooError::HashMismatch { file, expected: rel.manifest_sha256.clone(), actual: sha });
        }
        let text = std::str::from_utf8(manifest)
            .map_err(|_| ZooError::BadManifest { file: file.clone(), why: "not UTF-8".into() })?;
        Ok(Manifest::parse(text, &file)?.weights.bytes)
    }

    fn put(&self, path: &str, body: Vec<u8>) -> Result<(), ZooError> {
        let url = self.url(path);
        let resp = self.client.put(&url).body(body).send().map_err(|e| match infoasym_spec::tls::explain(&e) {
            Some((problem, remedy)) => ZooError::Tls { url: url.clone(), problem, remedy },
            None => ZooError::Http {
                method: "PUT",
                url: url.clone(),
                detail: describe(&e),
                remedy: "is the WebDAV endpoint up and writable?".into(),
            },
        })?;
        if !resp.status().is_success() {
            return Err(ZooError::Http {
                method: "PUT",
                url,
                detail: format!("HTTP {}", resp.status().as_u16()),
                remedy: "the server must accept PUT (WebDAV, with create_full_put_path) and be writable".into(),
            });
        }
        Ok(())
    }

    /// Publishes by PUT: weights, manifest, then the index last. Same immutability rules as a
    /// local zoo.
    pub fn publish(&self, manifest: &Manifest, weights: &[u8]) -> Result<PublishOutcome, ZooError> {
        self.publish_signed(manifest, weights, None)
    }

    /// [`RemoteZoo::publish`], signed by `key` where given: the signature is PUT after the
    /// manifest and travels in the index entry, which is PUT last.
    pub fn publish_signed(
        &self,
        manifest: &Manifest,
        weights: &[u8],
        key: Option<&SigningKey>,
    ) -> Result<PublishOutcome, ZooError> {
        let staging = tempdir_in(&self.cache)?;
        let local = crate::LocalZoo::open(&staging);
        // Validate exactly as a local publish would (names, sha, strict weights), and sign.
        local.publish_signed(manifest, weights, key)?;
        let mut index = match self.fetch("index.toml", true, MAX_INDEX_BYTES)? {
            Some(b) => self.parse_index(&b)?,
            None => ZooIndex { schema_version: 1, releases: vec![] },
        };
        let staged =
            local.index()?.releases.into_iter().next().ok_or_else(|| ZooError::BadManifest {
                file: "staging".into(),
                why: "staged release missing".into(),
            })?;
        let _ = std::fs::remove_dir_all(&staging);
        if let Some(existing) = index.releases.iter().find(|r| r.name == staged.name && r.version == staged.version) {
            if existing.sha256 == staged.sha256 {
                return Ok(PublishOutcome::AlreadyPresent);
            }
            return Err(ZooError::Immutable {
                name: staged.name,
                version: staged.version,
                existing: existing.sha256.clone(),
            });
        }
        let prefix = format!("{}/{}", staged.name, staged.version);
        self.put(&format!("{prefix}/{WEIGHTS}"), weights.to_vec())?;
        self.put(&format!("{prefix}/{MANIFEST}"), manifest.to_toml()?.into_bytes())?;
        if let Some(sig) = &staged.signature {
            self.put(&format!("{prefix}/{SIGNATURE}"), sig.clone().into_bytes())?;
        }
        index.releases.push(staged);
        let text = toml::to_string(&index)
            .map_err(|e| ZooError::BadManifest { file: "index.toml".into(), why: e.to_string() })?;
        self.put("index.toml", text.into_bytes())?;
        Ok(PublishOutcome::Published)
    }
}

fn tempdir_in(base: &std::path::Path) -> Result<PathBuf, ZooError> {
    let dir = base.join(format!(
        ".staging-{}-{}",
        std::process::id(),
        sha256_hex(format!("{:?}", std::time::SystemTime::now()).as_bytes()).get(..8).unwrap_or("0")
    ));
    std::fs::create_dir_all(&dir).map_err(|e| ZooError::io(&dir, e))?;
    Ok(dir)
}

fn describe(e: &reqwest::Error) -> String {
    if e.is_timeout() {
        "timed out".into()
    } else if e.is_connect() {
        "connection refused or host unreachable".into()
    } else {
        let mut s = e.to_string();
        let mut src = std::error::Error::source(e);
        while let Some(inner) = src {
            s.push_str(": ");
            s.push_str(&inner.to_string());
            src = inner.source();
        }
        s
    }
}
