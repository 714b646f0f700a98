//! Shared set-up of the learner crate's integration tests: a small agent and run on the fake
//! environment (`testing::PointGoal`).

#![allow(dead_code)]

use infoasym_learn::config::{AgentConfig, RunConfig};
use infoasym_learn::testing::PointGoal;
use infoasym_learn::trainer::TrainRequest;

/// Networks and batches small enough for many updates in a test.
pub fn small_agent() -> AgentConfig {
    AgentConfig {
        actor_sizes: vec![32, 32],
        critic_sizes: vec![64, 64],
        default_sizes: vec![32, 32],
        task_encoder: 8,
        batch_size: 16,
        unroll: 5,
        discount: 0.9,
        lr_actor: 1e-3,
        lr_critic: 1e-3,
        lr_default: 1e-3,
        target_period: 20,
        default_target_period: 20,
        value_samples: 2,
        alpha: 0.01,
        ..AgentConfig::default()
    }
}

/// A short single-actor run, checkpointing every 5 rounds.
pub fn small_run(total: u64) -> RunConfig {
    RunConfig {
        total_env_steps: total,
        actors: 1,
        env_steps_per_update: 2,
        min_replay: 100,
        replay_capacity: 100_000,
        checkpoint_every: 5,
        seed: 3,
        warmup_env_steps: 0,
        snapshot_every_env_steps: 0,
        eval_every_env_steps: 0,
        eval_episodes: None,
        eval_seed: None,
    }
}

/// A fresh (not resumed) training request on `envs`, writing to `out`.
pub fn request<'a>(
    agent: AgentConfig,
    run: RunConfig,
    out: &std::path::Path,
    envs: Vec<PointGoal>,
) -> TrainRequest<'a, PointGoal> {
    TrainRequest {
        agent,
        run,
        envs,
        out: out.to_path_buf(),
        resume: false,
        loaded_default: None,
        provenance: serde_json::json!({"test": true}),
        stop_after_rounds: None,
        on_round: None,
        evaluator: None,
    }
}
