//! The release manifest (`manifest.toml`): everything needed to trust, check and re-implement a
//! default policy, with no code from us.

use crate::ZooError;
use infoasym_spec::PolicyArchitecture;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Manifest file name inside a release folder.
pub const MANIFEST: &str = "manifest.toml";
/// Weights file name inside a release folder (the only `weights.file` a manifest may name). Here,
/// beside the manifest that checks it, so the store and the manifest do not import each other.
pub const WEIGHTS: &str = "weights.safetensors";
/// Model card file name inside a release folder: written from the manifest, it records the
/// manifest's sha256 so `zoo verify` can tell that it describes this release.
pub const CARD: &str = "README.md";

/// The manifest schema this build reads and writes.
pub const SCHEMA_VERSION: u32 = 1;

/// The forward pass, in words, for implementers in other languages.
pub const FORWARD_DOC: &str = "x = selected observation (layout order; [1.0] if the layout is empty). \
If normalization.kind = affine: x[i] = clamp((x[i] - shift[i]) * scale[i], -clip, clip) for every input i, in f32 (kind none: x unchanged). \
If task_encoder > 0 and the layout has a task group, replace that slice by elu(task . encoder.task.weight + encoder.task.bias). \
For each hidden layer i: h = elu(h . mlp.layers.i.weight + mlp.layers.i.bias). o = h . head.weight + head.bias (2A values). \
mean = tanh(o[0..A]); std = sigma_min + (sigma_max - sigma_min) * sigmoid(o[A..2A]). \
Weights are f32, stored [in, out] (y = x W + b); elu(x) = x if x > 0 else exp(x) - 1.";

/// The image encoder's forward pass, in words; appended to [`FORWARD_DOC`] for a network whose
/// layout has an image group (`policy.image_encoder` set).
pub const IMAGE_FORWARD_DOC: &str = " If the layout has an image group (its `image` = H, W, C; values 0-255, row-major HWC), \
replace that slice, before the hidden layers, by the image encoder's features: x = pixels / 255 laid out [C, H, W]; \
for each stage s with image_encoder.channels[s] = C': x = conv3x3(x, encoder.image.stages.s.conv) (stride 1, zero padding 1, \
weights [out, in, 3, 3], cross-correlation, plus bias); x = max-pool 3x3 stride 2 with TensorFlow SAME padding \
(output ceil(H/2); total padding p = max((ceil(H/2) - 1) * 2 + 3 - H, 0), floor(p/2) before and the rest after, padded with -inf); \
then image_encoder.blocks times: x = x + conv3x3(relu(conv3x3(relu(x), ...blocks.b.conv0)), ...blocks.b.conv1). \
Then features = relu(relu(x) flattened in [C', H', W'] order . encoder.image.linear.weight + encoder.image.linear.bias).";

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
    /// Always `gaussian_mlp` (an image group's ResNet, when there is one, is part of
    /// `policy.image_encoder`).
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
        let forward = match policy.image_encoder {
            Some(_) => format!("{FORWARD_DOC}{IMAGE_FORWARD_DOC}"),
            None => FORWARD_DOC.into(),
        };
        ArchitectureRecord { kind: "gaussian_mlp".into(), activation: "elu".into(), forward, policy }
    }
}

/// Observation normalisation in front of the network: `none` (raw inputs), or `affine` — the
/// frozen running statistics of the run that trained it (`agent.normalize_observations`):
/// x' = clamp((x − shift) · scale, −clip, clip) per input of the layout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Normalization {
    /// `none` or `affine`.
    pub kind: String,
    /// Per-input shift (the running mean).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub shift: Vec<f32>,
    /// Per-input scale (1 / running standard deviation).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub scale: Vec<f32>,
    /// Symmetric clip of the normalised input (`affine` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clip: Option<f32>,
}

impl Normalization {
    /// The record of a network that reads `affine` (or raw inputs for `None`).
    pub fn of(affine: Option<&infoasym_spec::Affine>) -> Self {
        match affine {
            None => Normalization { kind: "none".into(), shift: vec![], scale: vec![], clip: None },
            Some(a) => Normalization {
                kind: "affine".into(),
                shift: a.shift.clone(),
                scale: a.scale.clone(),
                clip: Some(a.clip),
            },
        }
    }

    /// The affine map this record describes (`None` for kind `none`). Call on validated
    /// manifests: an `affine` record without a clip reads as no clip at all.
    pub fn affine(&self) -> Option<infoasym_spec::Affine> {
        (self.kind == "affine").then(|| infoasym_spec::Affine {
            shift: self.shift.clone(),
            scale: self.scale.clone(),
            clip: self.clip.unwrap_or(f32::MAX),
        })
    }

    /// Checks the record against the input layout's width.
    fn validate(&self, dim: usize) -> Result<(), String> {
        match self.kind.as_str() {
            "none" if self.shift.is_empty() && self.scale.is_empty() && self.clip.is_none() => Ok(()),
            "none" => Err("normalization: kind `none` carries no shift, scale or clip".into()),
            "affine" => {
                if self.clip.is_none() {
                    return Err("normalization.clip: kind `affine` needs a clip".into());
                }
                self.affine().map_or(Ok(()), |a| a.validate(dim)).map_err(|e| format!("normalization: {e}"))
            }
            other => Err(format!(
                "normalization.kind: `{}` is not supported (only `none` and `affine`)",
                other.escape_default()
            )),
        }
    }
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
    /// For a default distilled offline from a trained policy (`infoasym distil`): the teacher
    /// run, the demonstrations and the distillation settings. The fields above describe the
    /// teacher's training.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distillation: Option<toml::Table>,
    /// The experiment file the training run was started from, as it was named (with
    /// `git_commit`, the command that reproduces it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub experiment_source: Option<String>,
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
        m.validate().map_err(bad)?;
        Ok(m)
    }

    /// The semantic checks a manifest that parses must still pass (every field with a legal
    /// range or that must agree with another); the error names the field. Run on every parse,
    /// so on every load, pull and verify.
    pub fn validate(&self) -> Result<(), String> {
        let w = &self.walker;
        if !infoasym_spec::WALKER_NAMES.contains(&w.name.as_str()) {
            return Err(format!(
                "walker.name: unknown walker `{}` (this build has {})",
                w.name.escape_default(),
                infoasym_spec::WALKER_NAMES.join(", ")
            ));
        }
        if w.spec_version == 0 {
            return Err("walker.spec_version: must be at least 1".into());
        }
        check_sha256("walker.definition_sha256", &w.definition_sha256)?;
        let a = &self.architecture;
        if a.kind != "gaussian_mlp" {
            return Err(format!(
                "architecture.kind: `{}` is not supported (only `gaussian_mlp`)",
                a.kind.escape_default()
            ));
        }
        if a.activation != "elu" {
            return Err(format!(
                "architecture.activation: `{}` is not supported (only `elu`)",
                a.activation.escape_default()
            ));
        }
        a.policy.validate().map_err(|e| format!("architecture.policy.{e}"))?;
        self.normalization.validate(a.policy.layout.dim())?;
        let e = &self.evaluation;
        if e.episodes == 0 {
            return Err("evaluation.episodes: must be at least 1".into());
        }
        if !e.mean_return.is_finite() {
            return Err(format!("evaluation.mean_return: {} is not a finite number", e.mean_return));
        }
        if !(0.0..=1.0).contains(&e.success_rate) {
            return Err(format!("evaluation.success_rate: {} is outside [0, 1]", e.success_rate));
        }
        if !(e.tolerance.is_finite() && e.tolerance >= 0.0) {
            return Err(format!("evaluation.tolerance: {} must be a finite number ≥ 0", e.tolerance));
        }
        let wr = &self.weights;
        if wr.file != WEIGHTS {
            return Err(format!(
                "weights.file: `{}` must be the plain file name `{}` next to the manifest (no folders, no `..`)",
                wr.file.escape_default(),
                WEIGHTS
            ));
        }
        if wr.bytes < 8 {
            return Err(format!("weights.bytes: {} is too small for a safetensors file", wr.bytes));
        }
        check_sha256("weights.sha256", &wr.sha256)
    }

    /// Serialises to TOML.
    pub fn to_toml(&self) -> Result<String, ZooError> {
        toml::to_string(self)
            .map_err(|e| ZooError::BadManifest { file: format!("{}@{}", self.name, self.version), why: e.to_string() })
    }
}

/// A sha256 as 64 lowercase hex digits.
fn check_sha256(field: &str, value: &str) -> Result<(), String> {
    if value.len() == 64 && value.bytes().all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b)) {
        Ok(())
    } else {
        Err(format!("{field}: `{}` is not a sha256 (64 lowercase hex digits)", value.escape_default()))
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
