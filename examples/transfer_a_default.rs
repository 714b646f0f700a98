//! The design card's second use, from Rust: load a shipped default (with every compatibility
//! check) and train a KL-regularised agent on a new box task with it frozen as π0, for a small
//! budget; then report what the trained policy does. `cargo run --release --example
//! transfer_a_default` (about a minute).

use infoasym::defaults::load_default;
use infoasym::envs::{PhysicsEnv, TaskSpec};
use infoasym::learn::trainer::{TrainRequest, train};
use infoasym::learn::{AgentConfig, DefaultMode, RunConfig};

fn main() -> anyhow::Result<()> {
    let root = env!("CARGO_MANIFEST_DIR");
    let task = TaskSpec::load(format!("{root}/tasks/quadruped/move_box_and_go_small.toml").as_ref())?;
    // Refused here, with the reason, if the release does not fit the task (walker, physics,
    // observation groups): try "ball-gtt-proprio@^2".
    let (release, default) = load_default(&format!("{root}/zoo"), &None, "quadruped-mb-box@^1", &task)?;
    println!("loaded {} ({} inputs)", default.source, release.manifest.gaussian()?.input_dim());

    let agent = AgentConfig {
        default_mode: DefaultMode::Frozen,
        actor_sizes: vec![64, 64],
        critic_sizes: vec![128, 128],
        default_sizes: vec![64, 64],
        task_encoder: 16,
        batch_size: 32,
        sigma_min: 0.3,
        lr_actor: 1e-3,
        lr_critic: 1e-3,
        lr_default: 1e-3,
        target_period: 50,
        default_target_period: 50,
        value_samples: 2,
        ..AgentConfig::default()
    };
    let run = RunConfig { total_env_steps: 3000, env_steps_per_update: 1, min_replay: 1000, ..RunConfig::default() };
    let envs = (0..run.actors).map(|_| PhysicsEnv::new(&task)).collect::<Result<Vec<_>, _>>()?;
    let out = tempfile::tempdir()?;
    let info = train(TrainRequest {
        agent,
        run,
        envs,
        out: out.path().to_path_buf(),
        resume: false,
        loaded_default: Some(default),
        provenance: serde_json::json!({ "example": "transfer_a_default" }),
        stop_after_rounds: None,
        on_round: None,
        evaluator: None,
    })?;
    let last = info.last_metrics.as_ref().map(|m| (m.episode_return, m.mean_kl));
    println!(
        "trained {} env steps, {} learner steps; last round (return, KL[π‖π0]) = {last:?}",
        info.env_steps, info.learner_steps
    );
    Ok(())
}
