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
    /// Parses a line of `metrics.csv` (16 columns, or 17 with `alpha`).
    fn from_csv(line: &str) -> Result<Self, String> {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if f.len() != 16 && f.len() != 17 {
            return Err(format!("expected 16 or 17 fields, got {}", f.len()));
        }
        let u = |i: usize| f[i].parse::<u64>().map_err(|e| format!("field {}: {e}", i + 1));
        let x = |i: usize| f[i].parse::<f32>().map_err(|e| format!("field {}: {e}", i + 1));
        Ok(MetricsRow {
            round: u(0)?,
            env_steps: u(1)?,
            learner_steps: u(2)?,
            transitions_processed: u(3)?,
            episodes: u(4)?,
            episode_return: x(5)?,
            success_rate: x(6)?,
            mean_kl: x(7)?,
            default_entropy: x(8)?,
            policy_entropy: x(9)?,
            critic_loss: x(10)?,
            policy_loss: x(11)?,
            default_loss: x(12)?,
            q_target: x(13)?,
            env_steps_per_second: x(14)?,
            updates_per_second: x(15)?,
            alpha: if f.len() == 17 { x(16)? } else { f32::NAN },
        })
    }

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
        let json = serde_json::to_string(row)
            .map_err(|e| LearnError::Encode { what: "metrics row", message: e.to_string() })?;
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

    /// Reads all rows back from `metrics.jsonl`, or from `metrics.csv` where only the table was
    /// kept (a comparison's committed `results/`).
    pub fn read(dir: &Path) -> Result<Vec<MetricsRow>, LearnError> {
        let path = dir.join("metrics.jsonl");
        if !path.exists() && dir.join("metrics.csv").exists() {
            return Self::read_csv(&dir.join("metrics.csv"));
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

    fn read_csv(path: &Path) -> Result<Vec<MetricsRow>, LearnError> {
        let text = std::fs::read_to_string(path).map_err(|e| LearnError::io(path, e))?;
        let corrupt = |m: String| LearnError::Corrupt { what: "metrics", path: path.to_path_buf(), message: m };
        let mut lines = text.lines();
        match lines.next() {
            Some(h) if h.starts_with("round,env_steps,") => {}
            other => return Err(corrupt(format!("header is {other:?}"))),
        }
        lines
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
            .map(|(i, l)| MetricsRow::from_csv(l).map_err(|e| corrupt(format!("line {}: {e}", i + 2))))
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
