//! Metrics: one row per round, appended to `metrics.jsonl` and `metrics.csv` in the run folder.
//! On resume both files are cut back to the rows the checkpoint covers, then appended to, so a
//! killed-and-resumed run has one continuous curve.

use crate::LearnError;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// One row of the learning curve.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MetricsRow {
    /// Round (one episode per actor).
    pub round: u64,
    /// Environment steps so far.
    pub env_steps: u64,
    /// Learner updates so far.
    pub learner_steps: u64,
    /// Transitions processed by the learner (updates × B × K), the paper's x-axis.
    pub transitions_processed: u64,
    /// Episodes finished so far.
    pub episodes: u64,
    /// Mean return of this round's episodes.
    #[serde(with = "nullable_f32")]
    pub episode_return: f32,
    /// Fraction of this round's episodes with a success.
    #[serde(with = "nullable_f32")]
    pub success_rate: f32,
    /// Mean KL[π‖π0] over this round's updates.
    #[serde(with = "nullable_f32")]
    pub mean_kl: f32,
    /// Mean entropy of π0.
    #[serde(with = "nullable_f32")]
    pub default_entropy: f32,
    /// Mean entropy of π.
    #[serde(with = "nullable_f32")]
    pub policy_entropy: f32,
    /// Mean critic loss.
    #[serde(with = "nullable_f32")]
    pub critic_loss: f32,
    /// Mean actor loss.
    #[serde(with = "nullable_f32")]
    pub policy_loss: f32,
    /// Mean default-policy loss.
    #[serde(with = "nullable_f32")]
    pub default_loss: f32,
    /// Mean Retrace target.
    #[serde(with = "nullable_f32")]
    pub q_target: f32,
    /// Environment steps per second in this round (wall clock; not reproducible).
    #[serde(with = "nullable_f32")]
    pub env_steps_per_second: f32,
    /// Learner updates per second in this round (wall clock; not reproducible).
    #[serde(with = "nullable_f32")]
    pub updates_per_second: f32,
    /// Mean α of this round's updates (the dual variable's with `target_kl`); rows written
    /// before the column existed read as NaN.
    #[serde(default = "nan", with = "nullable_f32")]
    pub alpha: f32,
}

fn nan() -> f32 {
    f32::NAN
}

/// JSON has no NaN: metrics that do not apply (e.g. the KL of a run without a default policy)
/// are written as `null` and read back as NaN.
pub(crate) mod nullable_f32 {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f32, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() { s.serialize_f32(*v) } else { s.serialize_none() }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f32, D::Error> {
        Ok(Option::<f32>::deserialize(d)?.unwrap_or(f32::NAN))
    }
}

const CSV_HEADER: &str = "round,env_steps,learner_steps,transitions_processed,episodes,episode_return,success_rate,mean_kl,default_entropy,policy_entropy,critic_loss,policy_loss,default_loss,q_target,env_steps_per_second,updates_per_second,alpha";

impl MetricsRow {
    fn csv(&self) -> String {
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            self.round,
            self.env_steps,
            self.learner_steps,
            self.transitions_processed,
            self.episodes,
            self.episode_return,
            self.success_rate,
            self.mean_kl,
            self.default_entropy,
            self.policy_entropy,
            self.critic_loss,
            self.policy_loss,
            self.default_loss,
            self.q_target,
            self.env_steps_per_second,
            self.updates_per_second,
            self.alpha
        )
    }
}

/// The two metric files of a run.
pub struct MetricsLog {
    jsonl: PathBuf,
    csv: PathBuf,
}

impl MetricsLog {
    /// Opens the log in `dir`, keeping only the first `keep` rows (0 for a fresh run).
    pub fn open(dir: &Path, keep: usize) -> Result<Self, LearnError> {
        let log = MetricsLog { jsonl: dir.join("metrics.jsonl"), csv: dir.join("metrics.csv") };
        let cut = |path: &Path, keep_lines: usize, header: Option<&str>| -> Result<(), LearnError> {
            let text = std::fs::read_to_string(path).unwrap_or_default();
            let mut lines: Vec<&str> = text.lines().take(keep_lines).collect();
            if let (Some(h), true) = (header, lines.is_empty()) {
                lines.push(h);
            }
            let mut out = lines.join("\n");
            if !out.is_empty() {
                out.push('\n');
            }
            crate::checkpoint::atomic_write(path, out.as_bytes())
        };
        cut(&log.jsonl, keep, None)?;
        cut(&log.csv, keep + 1, Some(CSV_HEADER))?;
        Ok(log)
    }

    /// Appends a row to both files.
    pub fn append(&self, row: &MetricsRow) -> Result<(), LearnError> {
        let json = serde_json::to_string(row).map_err(|e| LearnError::Config(e.to_string()))?;
        for (path, line) in [(&self.jsonl, json), (&self.csv, row.csv())] {
            let mut f = std::fs::OpenOptions::new()
                .append(true)
                .create(true)
                .open(path)
                .map_err(|e| LearnError::io(path, e))?;
            writeln!(f, "{line}").map_err(|e| LearnError::io(path, e))?;
        }
        Ok(())
    }

    /// Reads all rows back from `metrics.jsonl`.
    pub fn read(dir: &Path) -> Result<Vec<MetricsRow>, LearnError> {
        let path = dir.join("metrics.jsonl");
        let text = std::fs::read_to_string(&path).map_err(|e| LearnError::io(&path, e))?;
        text.lines()
            .map(|l| {
                serde_json::from_str(l).map_err(|e| LearnError::Corrupt {
                    what: "metrics",
                    path: path.clone(),
                    message: e.to_string(),
                })
            })
            .collect()
    }
}
