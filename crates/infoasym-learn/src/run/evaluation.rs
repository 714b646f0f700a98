//! Periodic evaluation inside training (`run.eval_every_env_steps`): the policy acts with mean
//! actions on a fixed list of episodes, and one row per evaluation goes to `eval.csv`.
//!
//! Why inside training: the training curve of a sparse task is one episode per actor per round
//! with sampled actions (a binomial of two), which cannot resolve the gaps a transfer comparison
//! is about; an evaluation on the same episodes for every run and arm can. The learner crate only
//! schedules and records; what an evaluation episode is (environment, distance walked, the box)
//! belongs to whoever builds the environments, through [`Evaluate`].

use crate::LearnError;
use crate::acting::Actor;
use crate::run::log::LogTable;
use crate::run::metrics::nullable_f32;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What one evaluation measured.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct EvalOutcome {
    /// Episodes played.
    pub episodes: usize,
    /// Mean return.
    pub mean_return: f32,
    /// Fraction of episodes with a success.
    pub success_rate: f32,
    /// Mean horizontal path length of the walker per episode, metres.
    pub mean_distance: f32,
    /// Mean horizontal box displacement per episode, metres (NaN without a box).
    #[serde(with = "nullable_f32")]
    pub mean_box_displacement: f32,
    /// Mean KL[π‖π0] over the evaluation's steps (NaN without a default).
    #[serde(with = "nullable_f32")]
    pub mean_kl: f32,
}

/// Plays the evaluation episodes for the trainer.
pub trait Evaluate {
    /// Evaluates `policy` with mean actions; `default` (when the run has one) gives the KL.
    /// An error's text is reported with the run's env steps
    /// ([`LearnError::Evaluation`]).
    fn evaluate(&mut self, policy: &Actor, default: Option<&Actor>) -> Result<EvalOutcome, String>;
}

/// One row of `eval.csv`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(into = "FlatEvalRow", from = "FlatEvalRow")]
pub struct EvalRow {
    /// Env steps of the run when it was evaluated.
    pub env_steps: u64,
    /// Learner updates by then.
    pub learner_steps: u64,
    /// The measurement.
    pub outcome: EvalOutcome,
}

/// [`EvalRow`] as its table stores it: one column per field (CSV has no nesting, and the
/// `csv` crate no `flatten`).
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
struct FlatEvalRow {
    env_steps: u64,
    learner_steps: u64,
    episodes: usize,
    mean_return: f32,
    success_rate: f32,
    mean_distance: f32,
    #[serde(with = "nullable_f32")]
    mean_box_displacement: f32,
    #[serde(with = "nullable_f32")]
    mean_kl: f32,
}

impl From<EvalRow> for FlatEvalRow {
    fn from(r: EvalRow) -> Self {
        let o = r.outcome;
        FlatEvalRow {
            env_steps: r.env_steps,
            learner_steps: r.learner_steps,
            episodes: o.episodes,
            mean_return: o.mean_return,
            success_rate: o.success_rate,
            mean_distance: o.mean_distance,
            mean_box_displacement: o.mean_box_displacement,
            mean_kl: o.mean_kl,
        }
    }
}

impl From<FlatEvalRow> for EvalRow {
    fn from(f: FlatEvalRow) -> Self {
        EvalRow {
            env_steps: f.env_steps,
            learner_steps: f.learner_steps,
            outcome: EvalOutcome {
                episodes: f.episodes,
                mean_return: f.mean_return,
                success_rate: f.success_rate,
                mean_distance: f.mean_distance,
                mean_box_displacement: f.mean_box_displacement,
                mean_kl: f.mean_kl,
            },
        }
    }
}

/// What the evaluation table is called in errors.
const WHAT: &str = "evaluation table";

/// A run's `eval.csv`.
pub struct EvalLog {
    table: LogTable<EvalRow>,
}

impl EvalLog {
    /// Opens `dir/eval.csv` keeping its first `keep` rows (what the checkpoint covers; 0 for a
    /// fresh run), so a resumed run has one continuous table.
    pub fn open(dir: &Path, keep: usize) -> Result<Self, LearnError> {
        Ok(EvalLog { table: LogTable::open(&dir.join("eval.csv"), WHAT, keep)? })
    }

    /// Appends a row.
    pub fn append(&self, row: &EvalRow) -> Result<(), LearnError> {
        self.table.append(row)
    }

    /// Reads every row of `dir/eval.csv`.
    pub fn read(dir: &Path) -> Result<Vec<EvalRow>, LearnError> {
        LogTable::read(&dir.join("eval.csv"), WHAT)
    }
}

/// When the next periodic evaluation is due: the first multiple of `every` above `env_steps`.
pub fn next_eval_at(env_steps: u64, every: u64) -> u64 {
    (env_steps / every + 1) * every
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(steps: u64, success: f32) -> EvalRow {
        EvalRow {
            env_steps: steps,
            learner_steps: steps / 2,
            outcome: EvalOutcome {
                episodes: 10,
                mean_return: 60.0 * success,
                success_rate: success,
                mean_distance: 3.5,
                mean_box_displacement: f32::NAN,
                mean_kl: 1.25,
            },
        }
    }

    #[test]
    fn rows_round_trip_and_a_reopened_log_keeps_what_it_is_told() {
        let dir = tempfile::tempdir().expect("tempdir");
        let log = EvalLog::open(dir.path(), 0).expect("open");
        for (i, s) in [0.0, 0.1, 0.3].into_iter().enumerate() {
            log.append(&row(i as u64 * 1000, s)).expect("append");
        }
        let back = EvalLog::read(dir.path()).expect("read");
        assert_eq!(back.len(), 3);
        assert_eq!(back[2].env_steps, 2000);
        assert_eq!(back[2].outcome.success_rate, 0.3);
        assert!(back[2].outcome.mean_box_displacement.is_nan());
        EvalLog::open(dir.path(), 2).expect("reopen");
        let kept = EvalLog::read(dir.path()).expect("read");
        assert_eq!(kept.len(), 2);
        // (NaN box displacement: compare the fields that have values.)
        assert_eq!(
            (kept[1].env_steps, kept[1].outcome.success_rate),
            (back[1].env_steps, back[1].outcome.success_rate)
        );
    }

    #[test]
    fn a_damaged_table_is_an_error_naming_its_line() {
        let dir = tempfile::tempdir().expect("tempdir");
        let header = LogTable::<EvalRow>::header().expect("header");
        std::fs::write(dir.path().join("eval.csv"), format!("{header}\n0,0,10,1,0.5,2,NaN,1\n5,x\n")).expect("write");
        let err = EvalLog::read(dir.path()).expect_err("damaged").to_string();
        assert!(err.contains("line: 3"), "{err}");
    }

    #[test]
    fn evaluations_fall_due_at_each_multiple() {
        assert_eq!(next_eval_at(0, 5000), 5000);
        assert_eq!(next_eval_at(4999, 5000), 5000);
        assert_eq!(next_eval_at(5000, 5000), 10000);
        assert_eq!(next_eval_at(5210, 5000), 10000);
    }
}
