//! What one environment step returns, and how an episode ended.

use serde::{Deserialize, Serialize};

/// How (or whether) an episode ended at this step.
///
/// The learner bootstraps from the next state on [`EpisodeEnd::Truncated`] (a time limit is not
/// part of the MDP) and does not on [`EpisodeEnd::Terminated`] or [`EpisodeEnd::Failed`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum EpisodeEnd {
    /// The episode continues.
    Running,
    /// A true terminal state: the walker fell, or the task was completed.
    Terminated,
    /// The time limit was reached.
    Truncated,
    /// The physics blew up (non-finite or runaway state); the observation is the last good one.
    Failed,
}

impl EpisodeEnd {
    /// True for any end of episode.
    pub fn is_end(self) -> bool {
        self != EpisodeEnd::Running
    }

    /// Discount multiplier for bootstrapping from the next state: 1 unless the state is terminal.
    pub fn bootstrap(self) -> f32 {
        match self {
            EpisodeEnd::Running | EpisodeEnd::Truncated => 1.0,
            EpisodeEnd::Terminated | EpisodeEnd::Failed => 0.0,
        }
    }
}

/// The result of one control step.
#[derive(Debug, Clone, PartialEq)]
pub struct StepResult {
    /// Observation after the step (the final observation when the episode ended).
    pub obs: Vec<f32>,
    /// Reward for the transition.
    pub reward: f32,
    /// Whether and how the episode ended.
    pub end: EpisodeEnd,
    /// True when the task's goal was achieved at this step (for success rates).
    pub success: bool,
}
