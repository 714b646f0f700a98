//! `infoasym env list` and `infoasym env rollout`.

use crate::flags::{EnvCommand, RolloutArgs, RolloutPolicy};
use anyhow::Context;
use infoasym::evaluation::run_episodes;
use infoasym_envs::{PhysicsEnv, TaskSpec, registry};
use infoasym_spec::Env;
use rand::{Rng, SeedableRng};
use serde::Serialize;
use std::process::ExitCode;
use std::time::Instant;

/// Runs an `env` subcommand.
pub fn run(cmd: EnvCommand) -> anyhow::Result<ExitCode> {
    match cmd {
        EnvCommand::List { json, tasks } => list(json, &tasks),
        EnvCommand::Rollout(args) => rollout(&args),
    }
}

/// One task file, as `env list` shows it.
#[derive(Debug, Serialize)]
struct TaskFileRow {
    /// The file, as found under the tasks folder.
    file: String,
    /// Walker name, or `first_person` for a maze seen through its camera.
    walker: String,
    /// Task kind.
    task: String,
    /// `continuous` (one value per actuator) or `discrete`.
    action_kind: &'static str,
    /// Actuators, or discrete actions.
    actions: usize,
    /// Episode length in control steps.
    max_steps: usize,
    /// Observation groups (an image group carries its shape).
    groups: Vec<infoasym_spec::GroupLayout>,
}

/// Every task file under `dir` (recursively, sorted), leaving out experiment specs and oracle
/// MDPs, which are not environments.
fn task_files(dir: &std::path::Path) -> anyhow::Result<Vec<std::path::PathBuf>> {
    let mut found = Vec::new();
    let mut pending = vec![dir.to_path_buf()];
    while let Some(d) = pending.pop() {
        let entries = std::fs::read_dir(&d).with_context(|| format!("reading {}", d.display()))?;
        for entry in entries {
            let path = entry.with_context(|| format!("reading {}", d.display()))?.path();
            let skipped = path.file_name().is_some_and(|n| n == "experiments" || n == "oracle");
            if path.is_dir() && !skipped {
                pending.push(path);
            } else if path.extension().is_some_and(|e| e == "toml") {
                found.push(path);
            }
        }
    }
    found.sort();
    Ok(found)
}

/// What one task file describes: its environment is built once, so the groups and action
/// counts are the ones training would see.
fn describe_file(path: &std::path::Path) -> anyhow::Result<TaskFileRow> {
    let file = path.display().to_string();
    if is_first_person(path) {
        use infoasym_envs::first_person::{FirstPersonMaze, MazeTaskSpec};
        use infoasym_spec::DiscreteEnv;
        let spec = MazeTaskSpec::load(path)?;
        let task = serde_json::to_value(spec.task)?.as_str().unwrap_or("maze").to_string();
        let max_steps = spec.episode_steps;
        let env = FirstPersonMaze::new(spec)?;
        let groups = env.observation_spec().groups.clone();
        return Ok(TaskFileRow {
            file,
            walker: "first_person".into(),
            task,
            action_kind: "discrete",
            actions: env.num_actions(),
            max_steps,
            groups,
        });
    }
    let spec = TaskSpec::load(path)?;
    let env = PhysicsEnv::new(&spec)?;
    Ok(TaskFileRow {
        file,
        walker: spec.walker.name().into(),
        task: spec.task.kind().into(),
        action_kind: "continuous",
        actions: env.action_spec().names.len(),
        max_steps: env.max_steps(),
        groups: env.observation_spec().groups.clone(),
    })
}

/// `proprio:41 task:12 egocentric_camera:16x16x3`.
fn group_list(groups: &[infoasym_spec::GroupLayout]) -> String {
    let one = |g: &infoasym_spec::GroupLayout| match &g.image {
        Some(i) => format!("{}:{}x{}x{}", g.group, i.height, i.width, i.channels),
        None => format!("{}:{}", g.group, g.dim),
    };
    groups.iter().map(one).collect::<Vec<_>>().join(" ")
}

fn list(json: bool, tasks: &std::path::Path) -> anyhow::Result<ExitCode> {
    let kinds = registry::describe_all().context("building the catalogue")?;
    // A missing tasks folder (the binary run outside a checkout) lists the kinds alone; a task
    // file that does not load is named, the others still listed, and the exit status says so.
    let files = if tasks.is_dir() { task_files(tasks)? } else { Vec::new() };
    let mut rows = Vec::new();
    let mut broken = Vec::new();
    for path in &files {
        match describe_file(path) {
            Ok(row) => rows.push(row),
            Err(e) => broken.push(format!("{}: {e:#}", path.display())),
        }
    }
    if json {
        let all = serde_json::json!({ "task_files": rows, "kinds": kinds, "broken": broken });
        println!("{}", serde_json::to_string_pretty(&all)?);
    } else {
        if files.is_empty() {
            println!("(no task files: {} is not a folder; --tasks names one)\n", tasks.display());
        } else {
            println!("Task files under {} (infoasym env rollout FILE / an experiment's `task`):", tasks.display());
            println!("{:<58} {:<13} {:<27} {:>12} {:>6}  groups", "file", "walker", "task", "actions", "steps");
            for r in &rows {
                let actions = format!("{} {}", r.actions, if r.action_kind == "discrete" { "disc" } else { "cont" });
                println!(
                    "{:<58} {:<13} {:<27} {:>12} {:>6}  {}",
                    r.file,
                    r.walker,
                    r.task,
                    actions,
                    r.max_steps,
                    group_list(&r.groups)
                );
            }
            println!();
        }
        println!("Walker × task kinds with their default parameters (a task file sets any of them):");
        println!("{:<14} {:<28} {:>4} {:>7}  groups", "walker", "task", "act", "ctrl_dt");
        for d in kinds {
            println!(
                "{:<14} {:<28} {:>4} {:>7}  {}",
                d.walker,
                d.task,
                d.actions.len(),
                d.control_dt,
                group_list(&d.groups)
            );
        }
    }
    if broken.is_empty() {
        return Ok(ExitCode::SUCCESS);
    }
    for b in &broken {
        eprintln!("error: {b}");
    }
    Ok(ExitCode::from(2))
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

/// True for a first-person maze task file (a top-level `maze` table), which has discrete actions.
fn is_first_person(path: &std::path::Path) -> bool {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| toml::from_str::<toml::Table>(&t).ok())
        .is_some_and(|t| t.contains_key("maze"))
}

/// `env rollout` of a first-person maze: uniform random actions (`--policy random`) or
/// standing still (`--policy zero`, action "nothing pressed").
fn rollout_first_person(args: &RolloutArgs) -> anyhow::Result<ExitCode> {
    use infoasym_envs::first_person::{FirstPersonMaze, MazeTaskSpec};
    use infoasym_spec::DiscreteEnv;
    let spec = MazeTaskSpec::load(&args.task)?;
    let shape = spec.image();
    let mut env = FirstPersonMaze::new(spec)?;
    let n = env.num_actions();
    let still = (0..n)
        .find(|&i| env.spec().action_set.decode(i, 1) == infoasym_envs::first_person::LabAction::default())
        .unwrap_or(0);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(args.seed);
    let (mut returns, mut lengths, mut successes, mut terminations, mut truncations) = (vec![], vec![], 0, 0, 0);
    let mut frames = Vec::new();
    let start = Instant::now();
    for episode in 0..args.episodes {
        env.reset(args.seed.wrapping_add(episode as u64));
        if episode == 0 {
            frames.push(env.frame().to_vec());
        }
        let (mut ret, mut len, mut success) = (0.0, 0, false);
        loop {
            let a = match args.policy {
                RolloutPolicy::Random => rng.random_range(0..n),
                RolloutPolicy::Zero => still,
            };
            let out = env.step(a)?;
            ret += out.reward;
            len += 1;
            success |= out.success;
            if episode == 0 {
                frames.push(env.frame().to_vec());
            }
            if out.end.is_end() {
                terminations += usize::from(out.end == infoasym_spec::EpisodeEnd::Terminated);
                truncations += usize::from(out.end == infoasym_spec::EpisodeEnd::Truncated);
                break;
            }
        }
        returns.push(ret);
        lengths.push(len);
        successes += usize::from(success);
    }
    let seconds = start.elapsed().as_secs_f64();
    if let Some(path) = &args.frames {
        let n = infoasym::frames::write_strip(path, &frames, shape, args.frame_every, 64)?;
        eprintln!("wrote {} ({n} frames of episode 0)", path.display());
    }
    if args.html.is_some() {
        anyhow::bail!("--html replays need a physics task; a first-person maze has --frames");
    }
    let steps: usize = lengths.iter().sum();
    let report = RolloutReport {
        task: args.task.display().to_string(),
        returns,
        lengths,
        successes,
        terminations,
        truncations,
        failures: 0,
        env_steps_per_second: steps as f64 / seconds,
    };
    print_report(args, &report)
}

fn rollout(args: &RolloutArgs) -> anyhow::Result<ExitCode> {
    if is_first_person(&args.task) {
        return rollout_first_person(args);
    }
    let spec = TaskSpec::load(&args.task)?;
    let n = PhysicsEnv::new(&spec)?.action_spec().dim();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(args.seed);
    let act = |_: &[f32]| {
        Ok((
            match args.policy {
                RolloutPolicy::Random => (0..n).map(|_| rng.random_range(-1.0..1.0)).collect(),
                RolloutPolicy::Zero => vec![0.0; n],
            },
            f32::NAN,
        ))
    };
    let mut steps = Vec::new();
    let start = Instant::now();
    let recording = args.html.is_some() || args.frames.is_some();
    let eval = run_episodes(&spec, args.episodes, args.seed, act, recording.then_some(&mut steps))?;
    if let Some(path) = &args.frames {
        let n = infoasym::evaluation::write_camera_strip(path, &spec, &steps, args.frame_every)?;
        eprintln!("wrote {} ({n} camera frames of episode 0)", path.display());
    }
    if let Some(page) = &args.html {
        let title = format!("{} ({:?} actions)", args.task.display(), args.policy);
        infoasym::viewer::write_replay(page, &spec, &steps, &title)?;
        eprintln!("wrote {} (recording the replay slows the env steps/s below)", page.display());
    }
    let steps: usize = eval.lengths.iter().sum();
    let report = RolloutReport {
        task: args.task.display().to_string(),
        successes: (eval.success_rate * eval.episodes as f32).round() as usize,
        terminations: eval.ends.terminated,
        truncations: eval.ends.truncated,
        failures: eval.ends.failed,
        returns: eval.returns,
        lengths: eval.lengths,
        env_steps_per_second: steps as f64 / start.elapsed().as_secs_f64(),
    };
    print_report(args, &report)
}

fn print_report(args: &RolloutArgs, report: &RolloutReport) -> anyhow::Result<ExitCode> {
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
