//! Metrics: one row per round, appended to `metrics.jsonl` and `metrics.csv` in the run folder.
//! On resume both files are cut back to the rows the checkpoint covers, then appended to, so a
//! killed-and-resumed run has one continuous curve.

use crate::LearnError;
use crate::run::log::LogTable;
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

    /// A plain f32: serde_json writes a non-finite one as `null`, the CSV tables as `NaN`.
    pub fn serialize<S: Serializer>(v: &f32, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_f32(*v)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f32, D::Error> {
        Ok(Option::<f32>::deserialize(d)?.unwrap_or(f32::NAN))
    }
}

/// What the metrics table is called in errors.
const WHAT: &str = "metrics";

/// The two metric files of a run.
pub struct MetricsLog {
    jsonl: PathBuf,
    csv: LogTable<MetricsRow>,
}

impl MetricsLog {
    /// Opens the log in `dir`, keeping only the first `keep` rows (0 for a fresh run).
    pub fn open(dir: &Path, keep: usize) -> Result<Self, LearnError> {
        let jsonl = dir.join("metrics.jsonl");
        let text = std::fs::read_to_string(&jsonl).unwrap_or_default();
        let mut out: String = text.lines().take(keep).collect::<Vec<_>>().join("\n");
        if !out.is_empty() {
            out.push('\n');
        }
        crate::run::checkpoint::atomic_write(&jsonl, out.as_bytes())?;
        Ok(MetricsLog { jsonl, csv: LogTable::open(&dir.join("metrics.csv"), WHAT, keep)? })
    }

    /// Appends a row to both files.
    pub fn append(&self, row: &MetricsRow) -> Result<(), LearnError> {
        let json = serde_json::to_string(row)
            .map_err(|e| LearnError::Encode { what: "metrics row", message: e.to_string() })?;
        let mut f = std::fs::OpenOptions::new()
            .append(true)
            .create(true)
            .open(&self.jsonl)
            .map_err(|e| LearnError::io(&self.jsonl, e))?;
        writeln!(f, "{json}").map_err(|e| LearnError::io(&self.jsonl, e))?;
        self.csv.append(row)
    }

    /// Reads all rows back from `metrics.jsonl`, or from `metrics.csv` where only the table was
    /// kept (a comparison's committed `results/`).
    pub fn read(dir: &Path) -> Result<Vec<MetricsRow>, LearnError> {
        let path = dir.join("metrics.jsonl");
        if !path.exists() && dir.join("metrics.csv").exists() {
            return LogTable::read(&dir.join("metrics.csv"), WHAT);
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_whose_table_alone_was_kept_reads_back_the_same_rows() {
        let dir = tempfile::tempdir().expect("tempdir");
        let log = MetricsLog::open(dir.path(), 0).expect("open");
        let rows: Vec<MetricsRow> = (1..4)
            .map(|i| MetricsRow {
                round: i,
                env_steps: 400 * i,
                learner_steps: 300 * i,
                episode_return: 1.5 * i as f32,
                success_rate: 0.5,
                mean_kl: f32::NAN,
                alpha: 0.01,
                ..MetricsRow::default()
            })
            .collect();
        for r in &rows {
            log.append(r).expect("append");
        }
        std::fs::remove_file(dir.path().join("metrics.jsonl")).expect("remove");
        let back = MetricsLog::read(dir.path()).expect("read csv");
        assert_eq!(back.len(), 3);
        assert_eq!((back[2].env_steps, back[2].episode_return, back[2].alpha), (1200, 4.5, 0.01));
        assert!(back[1].mean_kl.is_nan());
        std::fs::write(dir.path().join("metrics.csv"), "round,env_steps\n1,2\n").expect("write");
        assert!(MetricsLog::read(dir.path()).is_err());
    }
}
