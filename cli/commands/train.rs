//! `infoasym train <experiment.toml>`: train one seed of an experiment, with a progress bar.

use crate::flags::TrainArgs;
use indicatif::{ProgressBar, ProgressStyle};
use infoasym::pipeline::TrainJob;
use infoasym_learn::metrics::MetricsRow;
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
            registry: args.registry,
            cache: args.cache,
        }
    }
}

/// Runs `train`.
pub fn run(args: TrainArgs) -> anyhow::Result<ExitCode> {
    train_job(args.into())
}

/// Trains one job with a progress bar and writes the run's curve plot.
pub fn train_job(job: TrainJob) -> anyhow::Result<ExitCode> {
    let prepared = job.prepare()?;
    let out = prepared.out.clone();
    let total = prepared.resolved.experiment.run.total_env_steps;
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} env steps  {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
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
    Ok(ExitCode::SUCCESS)
}
