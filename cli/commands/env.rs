//! `infoasym env list` and `infoasym env rollout`.

use crate::flags::{EnvCommand, RolloutArgs, RolloutPolicy};
use anyhow::Context;
use infoasym_envs::{PhysicsEnv, TaskSpec, registry};
use infoasym_spec::{Env, EpisodeEnd};
use rand::{Rng, SeedableRng};
use serde::Serialize;
use std::process::ExitCode;
use std::time::Instant;

/// Runs an `env` subcommand.
pub fn run(cmd: EnvCommand) -> anyhow::Result<ExitCode> {
    match cmd {
        EnvCommand::List { json } => list(json),
        EnvCommand::Rollout(args) => rollout(&args),
    }
}

fn list(json: bool) -> anyhow::Result<ExitCode> {
    let all = registry::describe_all().context("building the catalogue")?;
    if json {
        println!("{}", serde_json::to_string_pretty(&all)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!("{:<14} {:<28} {:>4} {:>7}  groups", "walker", "task", "act", "ctrl_dt");
    for d in all {
        let groups: Vec<String> = d.groups.iter().map(|g| format!("{}:{}", g.group, g.dim)).collect();
        println!("{:<14} {:<28} {:>4} {:>7}  {}", d.walker, d.task, d.actions.len(), d.control_dt, groups.join(" "));
    }
    Ok(ExitCode::SUCCESS)
}

/// What `env rollout` reports.
#[derive(Debug, Serialize)]
pub struct RolloutReport {
    /// Task file.
    pub task: String,
    /// Per-episode returns.
    pub returns: Vec<f32>,
    /// Per-episode lengths in control steps.
    pub lengths: Vec<usize>,
    /// Episodes that reached a success.
    pub successes: usize,
    /// Episodes that ended in a termination (fall or task complete).
    pub terminations: usize,
    /// Episodes cut by the time limit.
    pub truncations: usize,
    /// Episodes ended by a physics blow-up.
    pub failures: usize,
    /// Control steps per second, resets included.
    pub env_steps_per_second: f64,
}

fn rollout(args: &RolloutArgs) -> anyhow::Result<ExitCode> {
    let spec = TaskSpec::load(&args.task)?;
    let mut env = PhysicsEnv::new(&spec)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(args.seed);
    let n = env.action_spec().dim();
    let mut report = RolloutReport {
        task: args.task.display().to_string(),
        returns: vec![],
        lengths: vec![],
        successes: 0,
        terminations: 0,
        truncations: 0,
        failures: 0,
        env_steps_per_second: 0.0,
    };
    let start = Instant::now();
    let mut steps = 0usize;
    for ep in 0..args.episodes {
        env.reset(infoasym_envs::vec_env::episode_seed(args.seed, 0, ep as u64));
        let (mut ret, mut len, mut success) = (0.0f32, 0usize, false);
        loop {
            let action: Vec<f32> = match args.policy {
                RolloutPolicy::Random => (0..n).map(|_| rng.random_range(-1.0..1.0)).collect(),
                RolloutPolicy::Zero => vec![0.0; n],
            };
            let r = env.step(&action)?;
            ret += r.reward;
            len += 1;
            success |= r.success;
            match r.end {
                EpisodeEnd::Running => continue,
                EpisodeEnd::Terminated => report.terminations += 1,
                EpisodeEnd::Truncated => report.truncations += 1,
                EpisodeEnd::Failed => report.failures += 1,
            }
            break;
        }
        steps += len;
        report.returns.push(ret);
        report.lengths.push(len);
        report.successes += usize::from(success);
    }
    report.env_steps_per_second = steps as f64 / start.elapsed().as_secs_f64();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        let mean = report.returns.iter().sum::<f32>() / report.returns.len().max(1) as f32;
        println!("task          {}", report.task);
        println!("episodes      {} (mean return {mean:.3})", report.returns.len());
        println!("returns       {:?}", report.returns);
        println!("lengths       {:?}", report.lengths);
        println!("success       {}", report.successes);
        println!(
            "ends          {} terminated, {} truncated, {} failed",
            report.terminations, report.truncations, report.failures
        );
        println!("env steps/s   {:.0}", report.env_steps_per_second);
    }
    Ok(ExitCode::SUCCESS)
}
