//! The release manifest (`manifest.toml`): everything needed to trust, check and re-implement a
//! default policy, with no code from us.

use crate::ZooError;
use infoasym_spec::PolicyArchitecture;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The manifest schema this build reads and writes.
pub const SCHEMA_VERSION: u32 = 1;

/// The forward pass, in words, for implementers in other languages.
pub const FORWARD_DOC: &str = "x = selected observation (layout order; [1.0] if the layout is empty). \
If task_encoder > 0 and the layout has a task group, replace that slice by elu(task . encoder.task.weight + encoder.task.bias). \
For each hidden layer i: h = elu(h . mlp.layers.i.weight + mlp.layers.i.bias). o = h . head.weight + head.bias (2A values). \
mean = tanh(o[0..A]); std = sigma_min + (sigma_max - sigma_min) * sigmoid(o[A..2A]). \
Weights are f32, stored [in, out] (y = x W + b); elu(x) = x if x > 0 else exp(x) - 1.";

/// A release manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Manifest schema version.
    pub schema_version: u32,
    /// Release name.
    pub name: String,
    /// Semantic version.
    pub version: semver::Version,
    /// What it is.
    pub description: String,
    /// The walker it was trained on.
    pub walker: WalkerRecord,
    /// The network.
    pub architecture: ArchitectureRecord,
    /// Observation normalisation applied before the network.
    pub normalization: Normalization,
    /// The task it was trained on (embedded copy of the task spec).
    pub source_task: toml::Table,
    /// How it was made.
    pub provenance: Provenance,
    /// The declared evaluation protocol and the metrics it produced.
    pub evaluation: Evaluation,
    /// The weights file.
    pub weights: WeightsRecord,
}

/// The walker and a hash of its definition (physics and layouts change silently otherwise).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WalkerRecord {
    /// Walker name.
    pub name: String,
    /// Definition version.
    pub spec_version: u32,
    /// sha256 of the walker definition's canonical text.
    pub definition_sha256: String,
}

/// The network description.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArchitectureRecord {
    /// Always `gaussian_mlp`.
    pub kind: String,
    /// Always `elu`.
    pub activation: String,
    /// The forward pass in words.
    pub forward: String,
    /// Sizes, σ bounds and the exact input layout.
    pub policy: PolicyArchitecture,
}

impl ArchitectureRecord {
    /// The record for `policy`.
    pub fn new(policy: PolicyArchitecture) -> Self {
        ArchitectureRecord {
            kind: "gaussian_mlp".into(),
            activation: "elu".into(),
            forward: FORWARD_DOC.into(),
            policy,
        }
    }
}

/// Observation normalisation (none is used by this project's learner).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Normalization {
    /// `none`, or `affine` with per-input `shift` and `scale` (x' = (x − shift) · scale).
    pub kind: String,
    /// Per-input shift.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub shift: Vec<f32>,
    /// Per-input scale.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub scale: Vec<f32>,
}

/// How the release was produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    /// The resolved experiment spec itself (not a path).
    pub experiment: toml::Table,
    /// Training seed.
    pub seed: u64,
    /// Learner updates.
    pub learner_steps: u64,
    /// Environment steps.
    pub env_steps: u64,
    /// Git commit of the code that trained it.
    pub git_commit: String,
    /// Whether the working tree had uncommitted changes.
    pub git_dirty: bool,
    /// Crate versions.
    pub crate_versions: BTreeMap<String, String>,
    /// Date of the commit that trained it (RFC 3339), from `git log -1 --format=%cI`.
    pub date: String,
}

/// The evaluation protocol and its result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Evaluation {
    /// What is evaluated: `default_policy` acting alone with mean actions on the source task.
    pub protocol: String,
    /// Episodes.
    pub episodes: usize,
    /// Base seed of the evaluation episodes.
    pub seed: u64,
    /// Mean return.
    pub mean_return: f32,
    /// Success rate.
    pub success_rate: f32,
    /// Absolute tolerance on `mean_return` for `zoo verify --eval`.
    pub tolerance: f32,
}

/// The weights file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WeightsRecord {
    /// File name inside the release folder.
    pub file: String,
    /// Size in bytes.
    pub bytes: u64,
    /// sha256 (hex).
    pub sha256: String,
}

impl Manifest {
    /// Parses a manifest, refusing unknown schema versions with a clear message.
    pub fn parse(text: &str, file: &str) -> Result<Self, ZooError> {
        let bad = |why: String| ZooError::BadManifest { file: file.into(), why };
        let raw: toml::Table = toml::from_str(text).map_err(|e| bad(e.to_string()))?;
        match raw.get("schema_version").and_then(|v| v.as_integer()) {
            Some(v) if v == SCHEMA_VERSION as i64 => {}
            Some(v) => {
                return Err(bad(format!(
                    "schema_version {v} is not supported (this build reads {SCHEMA_VERSION}); upgrade infoasym"
                )));
            }
            None => return Err(bad("missing schema_version".into())),
        }
        let m: Manifest = toml::from_str(text).map_err(|e| bad(e.to_string()))?;
        crate::reference::validate_name(&m.name)?;
        Ok(m)
    }

    /// Serialises to TOML.
    pub fn to_toml(&self) -> Result<String, ZooError> {
        toml::to_string(self)
            .map_err(|e| ZooError::BadManifest { file: format!("{}@{}", self.name, self.version), why: e.to_string() })
    }
}

/// Converts JSON to a TOML value, dropping nulls (TOML has none).
pub fn json_to_toml(v: &serde_json::Value) -> Option<toml::Value> {
    use serde_json::Value as J;
    Some(match v {
        J::Null => return None,
        J::Bool(b) => toml::Value::Boolean(*b),
        J::Number(n) => match n.as_i64() {
            Some(i) => toml::Value::Integer(i),
            None => toml::Value::Float(n.as_f64().unwrap_or(f64::NAN)),
        },
        J::String(s) => toml::Value::String(s.clone()),
        J::Array(a) => toml::Value::Array(a.iter().filter_map(json_to_toml).collect()),
        J::Object(o) => {
            toml::Value::Table(o.iter().filter_map(|(k, v)| json_to_toml(v).map(|t| (k.clone(), t))).collect())
        }
    })
}
