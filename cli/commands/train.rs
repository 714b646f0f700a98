//! `infoasym train <experiment.toml>`: train one seed of an experiment, with a progress bar.

use crate::flags::TrainArgs;
use indicatif::{ProgressBar, ProgressStyle};
use infoasym::pipeline::{RemoteOptions, TrainJob};
use infoasym_learn::run::metrics::MetricsRow;
use std::process::ExitCode;

impl From<TrainArgs> for TrainJob {
    fn from(args: TrainArgs) -> Self {
        TrainJob {
            experiment: args.experiment,
            out: args.out,
            seed: args.seed,
            steps: args.steps,
            actors: args.actors,
            resume: args.resume,
            default: args.default.reference,
            default_mode: args.default.mode.map(Into::into),
            registry: args.zoo.registry,
            cache: args.zoo.cache,
        }
    }
}

/// Runs `train` (locally, or from remote actors with `--redis`).
pub fn run(args: TrainArgs) -> anyhow::Result<ExitCode> {
    match args.remote.redis.clone() {
        None => train_job(args.into()),
        Some(url) => train_remote(args, url),
    }
}

/// `train … --redis URL`: the learner of a remote run.
fn train_remote(args: TrainArgs, redis_url: String) -> anyhow::Result<ExitCode> {
    let remote = args.remote.clone();
    let prepared = TrainJob::from(args).prepare()?;
    let out = prepared.out.clone();
    let run_name = match remote.run {
        Some(r) => r,
        None => out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "run".into()),
    };
    let options = RemoteOptions {
        redis: infoasym_remote::RedisEndpoint {
            url: redis_url,
            ca_cert: infoasym::defaults::registry_options().ca_cert,
        },
        run_name: run_name.clone(),
        publish_every: remote.publish_every,
        refresh_env_steps: remote.refresh_env_steps,
        max_backlog: remote.max_backlog,
        idle_timeout: match remote.idle_timeout {
            Some(s) if !(s.is_finite() && s > 0.0) => {
                anyhow::bail!("--idle-timeout must be a positive number of seconds, not {s}")
            }
            s => s.map(std::time::Duration::from_secs_f64),
        },
    };
    let total = prepared.resolved.experiment.run.budget().env_steps;
    let bar = env_step_bar(total);
    let mut on_row = |row: &MetricsRow| {
        bar.set_position(row.env_steps.min(total));
        bar.set_message(format!(
            "return {:.2}  upd {}  {:.0} steps/s",
            row.episode_return, row.learner_steps, row.env_steps_per_second
        ));
    };
    println!(
        "learning {} (seed {}) into {} from actors of run `{run_name}` at {}",
        prepared.resolved.source,
        prepared.resolved.experiment.run.seed,
        out.display(),
        options.redis.shown()
    );
    let (info, counts) = prepared.train_remote(&options, Some(&mut on_row))?;
    bar.finish();
    crate::commands::eval::plot_curves(&out)?;
    println!(
        "done: {} env steps, {} learner steps, {} episodes; sequences accepted {}, duplicates {}, refused {}",
        info.env_steps, info.learner_steps, info.episodes, counts.accepted, counts.duplicates, counts.refused
    );
    println!(
        "wrote {}/{{run.json,remote.json,metrics.csv,metrics.jsonl,curves.png,policy.safetensors}}",
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Trains one job with a progress bar and writes the run's curve plot.
pub fn train_job(job: TrainJob) -> anyhow::Result<ExitCode> {
    let prepared = job.prepare()?;
    let out = prepared.out.clone();
    let total = prepared.resolved.experiment.run.budget().env_steps;
    let bar = env_step_bar(total);
    let mut on_round = |row: &MetricsRow| {
        bar.set_position(row.env_steps.min(total));
        bar.set_message(format!(
            "return {:.2}  success {:.2}  KL {:.3}  upd {}",
            row.episode_return, row.success_rate, row.mean_kl, row.learner_steps
        ));
    };
    println!(
        "training {} (seed {}) into {}",
        prepared.resolved.source,
        prepared.resolved.experiment.run.seed,
        out.display()
    );
    let info = prepared.train(Some(&mut on_round))?;
    bar.finish();
    crate::commands::eval::plot_curves(&out)?;
    if let Some(m) = &info.last_metrics {
        println!(
            "done: {} env steps, {} learner steps, {} episodes; last return {:.3}, success {:.2}",
            info.env_steps, info.learner_steps, info.episodes, m.episode_return, m.success_rate
        );
    }
    println!("wrote {}/{{run.json,metrics.csv,metrics.jsonl,curves.png,policy.safetensors}}", out.display());
    if out.join("eval.csv").exists() {
        println!("wrote {}/{{eval.csv,evaluation.png}} (periodic evaluation)", out.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// A progress bar over a run's env-step budget.
fn env_step_bar(total: u64) -> ProgressBar {
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} env steps  {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

#[cfg(test)]
mod tests {
    use crate::flags::{Cli, Command};
    use clap::Parser;
    use infoasym::learn::DefaultMode;
    use infoasym::pipeline::TrainJob;

    /// What `compare --jobs` hands a child: the child's flags parse back into the same job.
    fn round_trip(job: &TrainJob) -> TrainJob {
        let mut argv: Vec<std::ffi::OsString> = vec!["infoasym".into()];
        argv.extend(job.to_args().expect("expressible as flags"));
        match Cli::try_parse_from(argv).expect("the child's flags parse").command {
            Command::Train(args) => args.into(),
            other => panic!("not a train command: {other:?}"),
        }
    }

    #[test]
    fn a_train_job_survives_its_command_line_with_every_field_set() {
        let full = TrainJob {
            out: Some("runs/cmp/a-seed3".into()),
            seed: Some(3),
            steps: Some(1234),
            actors: Some(4),
            resume: true,
            default: Some("quadruped-gtt-proprio@^2".into()),
            default_mode: Some(DefaultMode::Finetune),
            registry: "http://127.0.0.1:9/zoo".into(),
            cache: Some("cache dir".into()),
            ..TrainJob::new("tasks/experiments/x y.toml")
        };
        assert_eq!(round_trip(&full), full);
        let frozen = TrainJob { default_mode: Some(DefaultMode::Frozen), ..TrainJob::new("e.toml") };
        assert_eq!(round_trip(&frozen), frozen);
        let plain = TrainJob::new("e.toml");
        assert_eq!(round_trip(&plain), plain);
    }

    #[test]
    fn a_mode_without_a_flag_is_an_error_not_dropped() {
        let job = TrainJob { default_mode: Some(DefaultMode::Expert), ..TrainJob::new("e.toml") };
        let err = job.to_args().unwrap_err().to_string();
        assert!(err.contains("agent.default_mode"), "{err}");
    }
}
