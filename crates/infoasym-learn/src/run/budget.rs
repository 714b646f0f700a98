//! A run's budget and schedule, for either learner: how many environment steps it takes, how
//! often it is evaluated and on how many episodes, how often it checkpoints. V-trace's run holds
//! one ([`crate::vtrace::trainer::VtraceRun`]); SVG(0)'s `[run]` table is read into one by
//! [`crate::RunConfig::budget`] (its TOML keys stay the users' own, checked field by field, which
//! a flattened struct could not be). Progress bars, comparisons and both loops read a run's length
//! and cadence from here.

use serde::{Deserialize, Serialize};

/// How long a run goes and when it pauses to evaluate or checkpoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct RunBudget {
    /// Environment steps, all actors together.
    pub env_steps: u64,
    /// Env steps between periodic evaluations (0: SVG(0) never evaluates; V-trace evaluates at
    /// the start and the end only).
    pub eval_every: u64,
    /// Episodes per evaluation.
    #[serde(default = "default_eval_episodes")]
    pub eval_episodes: usize,
    /// A checkpoint every this many of the loop's own steps (SVG(0): rounds; V-trace: collected
    /// batches); 0: never.
    #[serde(default = "default_checkpoint_every")]
    pub checkpoint_every: u64,
}

/// V-trace's default: one episode in each of 16 held-out mazes.
fn default_eval_episodes() -> usize {
    16
}

/// V-trace's default: every 100 batches.
fn default_checkpoint_every() -> u64 {
    100
}
