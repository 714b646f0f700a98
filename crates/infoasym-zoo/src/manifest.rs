//! The release manifest (`manifest.toml`): everything needed to trust, check and re-implement a
//! default policy, with no code from us.

use crate::ZooError;
use infoasym_spec::{CategoricalArchitecture, InfoLayout, PolicyArchitecture};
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
    /// The walker it was trained on (physics defaults; absent for a first-person maze default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub walker: Option<WalkerRecord>,
    /// The discrete-action environment it was trained on (absent for a walker's default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub environment: Option<EnvironmentRecord>,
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

/// A discrete-action environment (the first-person maze of the V-trace experiments): what a
/// categorical default's actions mean.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentRecord {
    /// Always `first_person_maze`.
    pub kind: String,
    /// The action set (`lab648` or `human9`).
    pub action_set: String,
    /// Number of actions.
    pub actions: usize,
}

/// The categorical default's forward pass, in words (see `infoasym_spec::categorical`).
pub const CATEGORICAL_FORWARD_DOC: &str = "pi0 = softmax(logits). kind vector: logits = Vector.logits[0] (the input is ignored). Otherwise x = the selected observation (layout order); if the layout has an image group, replace its slice by the image encoder's features (as below, tensors <Kind>.torso.image.* in place of encoder.image.*). kind feed_forward: h = relu(x . FeedForward.hidden.weight + bias); logits = h . FeedForward.head.weight + bias. kind lstm, per step of an episode from c = h = 0 at its first step: for g in input, forget, output, cell: z_g = x . Lstm.core.<g>_gate.input_transform.weight + its bias + h . Lstm.core.<g>_gate.hidden_transform.weight + its bias; c = sigmoid(z_forget) * c + sigmoid(z_input) * tanh(z_cell); h = sigmoid(z_output) * tanh(c); logits = h . Lstm.head.weight + bias. Weights are f32, stored [in, out] (y = x W + b). The previous_action group is one-hot over the action set, all zero at an episode's first step.";

/// The network description.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArchitectureRecord {
    /// `gaussian_mlp` (an image group's ResNet, when there is one, is part of
    /// `policy.image_encoder`) or `categorical` (`categorical`).
    pub kind: String,
    /// `elu` (Gaussian) or `relu` (categorical).
    pub activation: String,
    /// The forward pass in words.
    pub forward: String,
    /// A Gaussian default: sizes, σ bounds and the exact input layout.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy: Option<PolicyArchitecture>,
    /// A categorical default: kind (vector, feed-forward, LSTM), layout, actions, hidden width.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub categorical: Option<CategoricalArchitecture>,
}

impl ArchitectureRecord {
    /// The record for a Gaussian `policy`.
    pub fn new(policy: PolicyArchitecture) -> Self {
        let forward = match policy.image_encoder {
            Some(_) => format!("{FORWARD_DOC}{IMAGE_FORWARD_DOC}"),
            None => FORWARD_DOC.into(),
        };
        ArchitectureRecord {
            kind: "gaussian_mlp".into(),
            activation: "elu".into(),
            forward,
            policy: Some(policy),
            categorical: None,
        }
    }

    /// The record for a categorical default.
    pub fn categorical(arch: CategoricalArchitecture) -> Self {
        let forward = match arch.image_encoder {
            Some(_) => format!("{CATEGORICAL_FORWARD_DOC}{IMAGE_FORWARD_DOC}"),
            None => CATEGORICAL_FORWARD_DOC.into(),
        };
        ArchitectureRecord {
            kind: "categorical".into(),
            activation: "relu".into(),
            forward,
            policy: None,
            categorical: Some(arch),
        }
    }

    /// Every tensor the weights file must hold, with its shape.
    pub fn tensor_shapes(&self) -> Vec<(String, Vec<usize>)> {
        match (&self.policy, &self.categorical) {
            (Some(p), _) => p.tensor_shapes(),
            (None, Some(c)) => c.tensor_shapes(),
            (None, None) => Vec::new(),
        }
    }

    /// The input layout the network reads.
    pub fn layout(&self) -> Option<&InfoLayout> {
        self.policy.as_ref().map(|p| &p.layout).or(self.categorical.as_ref().map(|c| &c.layout))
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

impl WeightsRecord {
    /// The record of `bytes` stored as the release's `weights.safetensors`.
    pub fn for_weights(bytes: &[u8]) -> Self {
        WeightsRecord {
            file: "weights.safetensors".into(),
            bytes: bytes.len() as u64,
            sha256: crate::sha256_hex(bytes),
        }
    }
}

impl Manifest {
    /// The Gaussian policy architecture, or an error naming this release for a categorical one.
    pub fn gaussian(&self) -> Result<&PolicyArchitecture, ZooError> {
        self.architecture.policy.as_ref().ok_or_else(|| ZooError::Incompatible {
            reference: format!("{}@{}", self.name, self.version),
            why: format!(
                "it is a {} default (discrete actions); walkers' tasks take gaussian_mlp defaults — use it with `infoasym vtrace`",
                self.architecture.kind
            ),
        })
    }

    /// The walker record, or an error naming this release for a non-walker default.
    pub fn walker_record(&self) -> Result<&WalkerRecord, ZooError> {
        self.walker.as_ref().ok_or_else(|| ZooError::Incompatible {
            reference: format!("{}@{}", self.name, self.version),
            why: "it was trained on a first-person maze, not on a walker".into(),
        })
    }

    /// What the default acts in: the walker's name or the environment's kind.
    pub fn subject(&self) -> String {
        match (&self.walker, &self.environment) {
            (Some(w), _) => w.name.clone(),
            (None, Some(e)) => format!("{}/{}", e.kind, e.action_set),
            (None, None) => String::new(),
        }
    }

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
        let a = &self.architecture;
        match (&self.walker, &self.environment, a.kind.as_str()) {
            (Some(w), None, "gaussian_mlp") => {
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
                if a.activation != "elu" {
                    return Err(format!(
                        "architecture.activation: `{}` is not supported for gaussian_mlp (only `elu`)",
                        a.activation.escape_default()
                    ));
                }
                let (Some(p), None) = (&a.policy, &a.categorical) else {
                    return Err("architecture: a gaussian_mlp release has a `policy` table and no `categorical`".into());
                };
                p.validate().map_err(|e| format!("architecture.policy.{e}"))?;
                self.normalization.validate(p.layout.dim())?;
            }
            (None, Some(env), "categorical") => {
                if env.kind != "first_person_maze" {
                    return Err(format!(
                        "environment.kind: `{}` is not supported (only `first_person_maze`)",
                        env.kind.escape_default()
                    ));
                }
                let expected = match env.action_set.as_str() {
                    "lab648" => 648,
                    "human9" => 9,
                    other => {
                        return Err(format!(
                            "environment.action_set: `{}` is not supported (lab648 or human9)",
                            other.escape_default()
                        ));
                    }
                };
                if env.actions != expected {
                    return Err(format!(
                        "environment.actions: {} for action set {} (it has {expected})",
                        env.actions, env.action_set
                    ));
                }
                if a.activation != "relu" {
                    return Err(format!(
                        "architecture.activation: `{}` is not supported for categorical (only `relu`)",
                        a.activation.escape_default()
                    ));
                }
                let (None, Some(c)) = (&a.policy, &a.categorical) else {
                    return Err("architecture: a categorical release has a `categorical` table and no `policy`".into());
                };
                c.validate().map_err(|e| format!("architecture.categorical.{e}"))?;
                if c.actions != env.actions {
                    return Err(format!(
                        "architecture.categorical.actions: {} but the environment has {} actions",
                        c.actions, env.actions
                    ));
                }
                if self.normalization.kind != "none" {
                    return Err("normalization.kind: a categorical default reads raw inputs (`none`)".into());
                }
                self.normalization.validate(c.layout.dim())?;
            }
            (_, _, kind) if kind != "gaussian_mlp" && kind != "categorical" => {
                return Err(format!(
                    "architecture.kind: `{}` is not supported (gaussian_mlp or categorical)",
                    kind.escape_default()
                ));
            }
            (_, _, kind) => {
                return Err(format!(
                    "a {kind} release names exactly one of `walker` (gaussian_mlp) or `environment` (categorical)"
                ));
            }
        }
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
