//! `infoasym train <experiment.toml>`: train one seed of an experiment, with a progress bar.

use crate::experiment::ExperimentSpec;
use crate::flags::TrainArgs;
use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use infoasym_envs::PhysicsEnv;
use infoasym_learn::metrics::MetricsRow;
use infoasym_learn::trainer::{TrainRequest, train};
use std::process::ExitCode;

/// Runs `train`.
pub fn run(args: TrainArgs) -> anyhow::Result<ExitCode> {
    let mut resolved = ExperimentSpec::load(&args.experiment)?;
    let exp = &mut resolved.experiment;
    if let Some(s) = args.seed {
        exp.run.seed = s;
    } else {
        exp.run.seed = exp.seeds[0];
    }
    if let Some(n) = args.steps {
        exp.run.total_env_steps = n;
    }
    if let Some(n) = args.actors {
        exp.run.actors = n;
    }
    exp.validate()
        .map_err(|e| anyhow::anyhow!("experiment {} with the flags given: {e}", args.experiment.display()))?;
    let loaded =
        crate::commands::zoo::resolve_default(&args.default, exp, &args.registry, &args.cache, &resolved.task_spec)?;
    let out = args.out.clone().unwrap_or_else(|| {
        let stem = args.experiment.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        std::path::PathBuf::from("runs").join(format!("{stem}-seed{}", exp.run.seed))
    });
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    if let Some((_, lock)) = &loaded {
        std::fs::write(out.join("default.lock"), lock).with_context(|| "writing default.lock")?;
    }
    let envs =
        (0..exp.run.actors.max(1)).map(|_| PhysicsEnv::new(&resolved.task_spec)).collect::<Result<Vec<_>, _>>()?;
    let total = exp.run.total_env_steps;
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
    let (agent, run) = (exp.agent.clone(), exp.run.clone());
    let provenance = crate::provenance::record(&resolved, loaded.as_ref().map(|(_, l)| l.as_str()));
    println!("training {} (seed {}) into {}", resolved.source, run.seed, out.display());
    let info = train(TrainRequest {
        agent,
        run,
        envs,
        out: out.clone(),
        resume: args.resume,
        loaded_default: loaded.map(|(d, _)| d),
        provenance,
        stop_after_rounds: None,
        on_round: Some(&mut on_round),
    })?;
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
