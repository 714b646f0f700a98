//! `infoasym vtrace train` and `infoasym vtrace compare`.

use crate::flags::{VtraceCommand, VtraceCompareArgs, VtraceTrainArgs};
use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use infoasym::vtrace_experiment::{LoadedExperiment, finished, run_dir};
use std::path::PathBuf;
use std::process::ExitCode;

/// Runs a `vtrace` subcommand.
pub fn run(cmd: VtraceCommand) -> anyhow::Result<ExitCode> {
    match cmd {
        VtraceCommand::Train(args) => train(&args),
        VtraceCommand::Compare(args) => compare(&args),
    }
}

fn bar(total: u64, label: String) -> ProgressBar {
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template("{msg} {bar:30} {pos}/{len} env steps ({per_sec}, eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_message(label);
    bar
}

fn train(args: &VtraceTrainArgs) -> anyhow::Result<ExitCode> {
    let exp = LoadedExperiment::load(&args.experiment)?;
    let seed = args.seed.unwrap_or(exp.spec.seeds[0]);
    let mut run = exp.run(&args.arm, seed)?;
    if let Some(s) = args.steps {
        run.budget.env_steps = s;
    }
    let out = args.out.clone().unwrap_or_else(|| run_dir(&PathBuf::from("runs").join(&exp.name), &args.arm, seed));
    let progress = bar(run.budget.env_steps, format!("{} seed {seed}", args.arm));
    let summary = exp.train(&run, &out, args.resume, &mut |s| progress.set_position(s))?;
    progress.finish_and_clear();
    let last = summary.evals.last().map_or(f32::NAN, |e| e.mean_return);
    println!(
        "{}: {} updates in {:.0} s; final eval return {last:.2}, late training return {}; wrote {}",
        args.arm,
        summary.updates,
        summary.seconds,
        summary.final_train_return.map_or("—".into(), |v| format!("{v:.2}")),
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Runs the missing arm × seed runs as `infoasym vtrace train --resume` child processes, `jobs`
/// at a time (each single-threaded, logging to `<run>.log`; a run killed mid-way continues from
/// its checkpoint), then writes the report.
pub fn compare(args: &VtraceCompareArgs) -> anyhow::Result<ExitCode> {
    let exp = LoadedExperiment::load(&args.experiment)?;
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from("runs").join(&exp.name));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    // Finished runs an earlier session kept (a fresh checkout has no run folders) are not
    // trained again.
    if let Some(kept) = args.results.as_ref().filter(|d| d.exists()) {
        let mut n = 0;
        for &seed in &exp.spec.seeds {
            for arm in exp.spec.arms.keys() {
                let dir = run_dir(&out, arm, seed);
                let from = kept.join(dir.file_name().unwrap_or_default());
                n += usize::from(infoasym::report::restore_run(&from, &dir, |d| finished(d).is_some())?);
            }
        }
        if n > 0 {
            println!("restored {n} finished run(s) from {}", kept.display());
        }
    }
    if !args.report_only {
        let mut queue: Vec<(String, u64)> = Vec::new();
        // Seed-major order: with a budget cut short, every arm has the same seeds done.
        if let Some(bad) = args.seeds.iter().flatten().find(|s| !exp.spec.seeds.contains(s)) {
            anyhow::bail!("--seeds: {bad} is not one of the experiment's seeds {:?}", exp.spec.seeds);
        }
        let wanted = |s: &u64| args.seeds.as_ref().is_none_or(|w| w.contains(s));
        for &seed in exp.spec.seeds.iter().filter(|s| wanted(s)) {
            for arm in exp.spec.arms.keys() {
                if finished(&run_dir(&out, arm, seed)).is_none() {
                    queue.push((arm.clone(), seed));
                }
            }
        }
        println!("{} of {} runs to train", queue.len(), exp.spec.seeds.len() * exp.spec.arms.len());
        let children = queue
            .into_iter()
            .map(|(arm, seed)| {
                let mut a: Vec<std::ffi::OsString> =
                    vec!["vtrace".into(), "train".into(), args.experiment.clone().into()];
                a.extend([
                    "--arm".into(),
                    arm.clone().into(),
                    "--seed".into(),
                    seed.to_string().into(),
                    "--out".into(),
                ]);
                a.push(run_dir(&out, &arm, seed).into());
                // A run killed mid-way (a checkpoint, no summary) continues where it stopped.
                a.push("--resume".into());
                super::compare::ChildRun {
                    label: format!("{arm} seed {seed}"),
                    log: out.join(format!("{arm}-seed{seed}.log")),
                    args: a,
                    single_threaded: true,
                    keep: args.results.as_ref().map(|k| (run_dir(&out, &arm, seed), k.clone())),
                }
            })
            .collect();
        super::compare::run_children(children, args.jobs)?;
    }
    let results = args.results.clone().unwrap_or_else(|| out.join("report"));
    let figures = args.figures.clone().unwrap_or_else(|| results.clone());
    let report = super::vtrace_report::write(&exp, &out, &results, &figures)?;
    println!("{report}");
    Ok(ExitCode::SUCCESS)
}
