//! Command-line flags: one clap struct per subcommand.

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// Learned default policies with information asymmetry: environments, learner, zoo, oracle.
#[derive(Debug, Parser)]
#[command(name = "infoasym", version, about)]
pub struct Cli {
    /// The command.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Environments: list walkers and tasks, roll out a policy.
    #[command(subcommand)]
    Env(EnvCommand),
    /// Exact tabular oracle for KL-regularised RL.
    Oracle(OracleArgs),
}

/// `infoasym env ...`
#[derive(Debug, Subcommand)]
pub enum EnvCommand {
    /// Walkers, tasks and observation groups with their dims.
    List {
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Roll out a fixed policy and report returns, lengths, ends and throughput.
    Rollout(RolloutArgs),
}

/// A fixed rollout policy.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum RolloutPolicy {
    /// Uniform random actions in [-1, 1].
    Random,
    /// All-zero actions.
    Zero,
}

/// `infoasym env rollout`
#[derive(Debug, Args)]
pub struct RolloutArgs {
    /// Task file (e.g. tasks/quadruped/go_to_k_targets.toml).
    pub task: PathBuf,
    /// Policy to roll out.
    #[arg(long, value_enum, default_value = "random")]
    pub policy: RolloutPolicy,
    /// Number of episodes.
    #[arg(long, default_value_t = 5)]
    pub episodes: usize,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// `infoasym oracle`
#[derive(Debug, Args)]
pub struct OracleArgs {
    /// Oracle spec (e.g. tasks/oracle/gridworld.toml).
    pub spec: PathBuf,
    /// Folder for the PNG heatmaps (default: next to nothing — `oracle-out/`).
    #[arg(long, default_value = "oracle-out")]
    pub out: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}
