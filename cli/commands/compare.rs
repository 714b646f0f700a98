//! `infoasym compare <comparison.toml>`: variants × seeds of one experiment (resumable), then a
//! report folder: per-run curves (CSV, in each run folder), a summary table (steps to a return
//! threshold, final return mean ± sd, success rate), return-vs-transitions plots (PNG and SVG,
//! mean ± sd bands over seeds) and a markdown summary.

use crate::experiment::ExperimentSpec;
use crate::flags::{CompareArgs, DefaultArgs, DefaultModeArg, TrainArgs};
use crate::plot::{self, Series};
use anyhow::{Context, bail};
use infoasym_learn::metrics::{MetricsLog, MetricsRow};
use serde::Deserialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// A comparison file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Comparison {
    /// Base experiment, relative to this file.
    experiment: PathBuf,
    /// Task file overriding the experiment's (relative to this file), e.g. the transfer target.
    #[serde(default)]
    task: Option<PathBuf>,
    /// Seeds.
    seeds: Vec<u64>,
    /// Return threshold for "steps to threshold".
    threshold: f32,
    /// Rounds averaged for the final return.
    #[serde(default = "default_final_rounds")]
    final_rounds: usize,
    /// Variants.
    #[serde(rename = "variant")]
    variants: Vec<Variant>,
}

fn default_final_rounds() -> usize {
    5
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Variant {
    name: String,
    #[serde(default)]
    regularization: Option<infoasym_learn::Regularization>,
    #[serde(default)]
    default: Option<String>,
    #[serde(default)]
    default_mode: Option<String>,
}

struct Summary {
    name: String,
    final_mean: f32,
    final_sd: f32,
    success: f32,
    steps_to_threshold: Vec<Option<u64>>,
    curves: Vec<Vec<MetricsRow>>,
}

fn mean_sd(v: &[f32]) -> (f32, f32) {
    let n = v.len().max(1) as f32;
    let m = v.iter().sum::<f32>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f32>() / (n - 1.0).max(1.0);
    (m, var.sqrt())
}

/// Runs `compare`.
pub fn run(args: CompareArgs) -> anyhow::Result<ExitCode> {
    let text = std::fs::read_to_string(&args.spec).with_context(|| format!("reading {}", args.spec.display()))?;
    let cmp: Comparison =
        toml::from_str(&text).with_context(|| format!("malformed comparison file {}", args.spec.display()))?;
    if cmp.seeds.is_empty() || cmp.variants.is_empty() {
        bail!("{}: `seeds` and `variant` must not be empty", args.spec.display());
    }
    let base = args.spec.parent().unwrap_or(Path::new("."));
    let mut exp = ExperimentSpec::load(&base.join(&cmp.experiment))?.experiment;
    if let Some(task) = &cmp.task {
        exp.task = std::fs::canonicalize(base.join(task)).with_context(|| format!("task file {}", task.display()))?;
    } else {
        exp.task =
            std::fs::canonicalize(base.join(&cmp.experiment).parent().unwrap_or(Path::new(".")).join(&exp.task))?;
    }
    let out = args.out.clone().unwrap_or_else(|| {
        PathBuf::from("runs").join(args.spec.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default())
    });
    std::fs::create_dir_all(&out)?;
    // Pass 1: every unfinished run, trained in this process or in `--jobs` child processes.
    let mut pending = Vec::new();
    for v in &cmp.variants {
        let mut e = exp.clone();
        if let Some(r) = v.regularization {
            e.agent.regularization = r;
        }
        e.default = v.default.clone();
        let spec_path = out.join(format!("{}.toml", v.name));
        std::fs::write(&spec_path, toml::to_string(&e)?)?;
        let mode = match v.default_mode.as_deref() {
            None => None,
            Some("frozen") => Some(DefaultModeArg::Frozen),
            Some("finetune") => Some(DefaultModeArg::Finetune),
            Some(other) => bail!("variant {}: default_mode must be frozen or finetune, got {other}", v.name),
        };
        for &seed in &cmp.seeds {
            let dir = out.join(format!("{}-seed{seed}", v.name));
            let done = infoasym_learn::trainer::read_run_info(&dir).map(|i| i.finished).unwrap_or(false);
            if !done {
                pending.push(TrainArgs {
                    experiment: spec_path.clone(),
                    out: Some(dir.clone()),
                    seed: Some(seed),
                    steps: args.steps,
                    actors: None,
                    resume: dir.join("checkpoint.bin").exists(),
                    default: DefaultArgs { reference: v.default.clone(), mode },
                    registry: args.registry.clone(),
                    cache: None,
                });
            }
        }
    }
    if args.jobs <= 1 {
        for run in pending {
            println!("== {}", run.out.as_deref().unwrap_or(Path::new("?")).display());
            crate::commands::train::run(run)?;
        }
    } else {
        train_in_processes(pending, args.jobs)?;
    }
    // Pass 2: the report.
    let mut summaries = Vec::new();
    for v in &cmp.variants {
        let mut curves = Vec::new();
        for &seed in &cmp.seeds {
            curves.push(MetricsLog::read(&out.join(format!("{}-seed{seed}", v.name)))?);
        }
        let finals: Vec<f32> = curves
            .iter()
            .map(|c| {
                let tail = &c[c.len().saturating_sub(cmp.final_rounds)..];
                tail.iter().map(|r| r.episode_return).sum::<f32>() / tail.len().max(1) as f32
            })
            .collect();
        let success: Vec<f32> = curves
            .iter()
            .map(|c| {
                let tail = &c[c.len().saturating_sub(cmp.final_rounds)..];
                tail.iter().map(|r| r.success_rate).sum::<f32>() / tail.len().max(1) as f32
            })
            .collect();
        let steps_to_threshold = curves
            .iter()
            .map(|c| {
                // First round whose 3-round moving average reaches the threshold.
                (2..c.len())
                    .find(|&i| {
                        (c[i].episode_return + c[i - 1].episode_return + c[i - 2].episode_return) / 3.0 >= cmp.threshold
                    })
                    .map(|i| c[i].transitions_processed)
            })
            .collect();
        let (final_mean, final_sd) = mean_sd(&finals);
        summaries.push(Summary {
            name: v.name.clone(),
            final_mean,
            final_sd,
            success: mean_sd(&success).0,
            steps_to_threshold,
            curves,
        });
    }
    report(&out, &cmp, &summaries)?;
    Ok(ExitCode::SUCCESS)
}

/// Trains `runs` as `infoasym train` child processes, `jobs` at a time, each logging to
/// `<run folder>.log`. A run that fails stops the comparison once the others have finished
/// (their checkpoints make a rerun resume them).
fn train_in_processes(runs: Vec<TrainArgs>, jobs: usize) -> anyhow::Result<()> {
    let exe = std::env::current_exe().context("locating the infoasym binary")?;
    let mut queue = runs.into_iter();
    let mut running: Vec<(PathBuf, std::process::Child)> = Vec::new();
    let mut failed = Vec::new();
    loop {
        while running.len() < jobs {
            let Some(run) = queue.next() else { break };
            let dir = run.out.clone().context("a comparison run has a folder")?;
            let log_path = dir.with_extension("log");
            let log = std::fs::File::create(&log_path).with_context(|| format!("creating {}", log_path.display()))?;
            let mut cmd = std::process::Command::new(&exe);
            cmd.arg("train").arg(&run.experiment).arg("--out").arg(&dir).arg("--registry").arg(&run.registry);
            if let Some(seed) = run.seed {
                cmd.arg("--seed").arg(seed.to_string());
            }
            if let Some(steps) = run.steps {
                cmd.arg("--steps").arg(steps.to_string());
            }
            if run.resume {
                cmd.arg("--resume");
            }
            if let Some(reference) = &run.default.reference {
                cmd.arg("--default").arg(reference);
            }
            if let Some(mode) = run.default.mode {
                cmd.arg("--default-mode").arg(match mode {
                    DefaultModeArg::Frozen => "frozen",
                    DefaultModeArg::Finetune => "finetune",
                });
            }
            println!("== {} (log {})", dir.display(), log_path.display());
            let child = cmd
                .stdout(log.try_clone()?)
                .stderr(log)
                .spawn()
                .with_context(|| format!("starting {}", exe.display()))?;
            running.push((log_path, child));
        }
        if running.is_empty() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(500));
        let mut still = Vec::new();
        for (log, mut child) in running {
            match child.try_wait()? {
                Some(status) if !status.success() => failed.push(format!("{} ({status})", log.display())),
                Some(_) => {}
                None => still.push((log, child)),
            }
        }
        running = still;
    }
    if !failed.is_empty() {
        bail!("{} run(s) failed; see {}", failed.len(), failed.join(", "));
    }
    Ok(())
}

fn report(out: &Path, cmp: &Comparison, summaries: &[Summary]) -> anyhow::Result<()> {
    let mut md = String::new();
    writeln!(
        md,
        "# Comparison\n\nSeeds {:?}; final return = mean episode return of the last {} rounds; threshold {}.\n",
        cmp.seeds, cmp.final_rounds, cmp.threshold
    )?;
    writeln!(
        md,
        "| variant | final return (mean ± sd) | success | transitions to threshold (per seed) |\n|---|---|---|---|"
    )?;
    let mut csv = String::from("variant,final_return_mean,final_return_sd,success_rate,transitions_to_threshold\n");
    for s in summaries {
        let thr: Vec<String> =
            s.steps_to_threshold.iter().map(|t| t.map_or("never".into(), |v| v.to_string())).collect();
        writeln!(
            md,
            "| {} | {:.2} ± {:.2} | {:.2} | {} |",
            s.name,
            s.final_mean,
            s.final_sd,
            s.success,
            thr.join(", ")
        )?;
        writeln!(csv, "{},{},{},{},{}", s.name, s.final_mean, s.final_sd, s.success, thr.join(" "))?;
        println!(
            "{:<24} final {:>7.2} ± {:<6.2} success {:.2}  to threshold: {}",
            s.name,
            s.final_mean,
            s.final_sd,
            s.success,
            thr.join(", ")
        );
    }
    std::fs::write(out.join("summary.md"), &md)?;
    std::fs::write(out.join("summary.csv"), &csv)?;
    let series: Vec<Series> = summaries
        .iter()
        .map(|s| {
            let n = s.curves.iter().map(Vec::len).min().unwrap_or(0);
            let mut points = Vec::with_capacity(n);
            let mut band = Vec::with_capacity(n);
            for i in 0..n {
                let vals: Vec<f32> = s.curves.iter().map(|c| c[i].episode_return).collect();
                let (m, sd) = mean_sd(&vals);
                let x = s.curves[0][i].transitions_processed as f64;
                points.push((x, m as f64));
                band.push(((m - sd) as f64, (m + sd) as f64));
            }
            Series { label: s.name.clone(), points, band: Some(band) }
        })
        .collect();
    for ext in ["png", "svg"] {
        plot::line_chart(
            &out.join(format!("returns.{ext}")),
            "episode return (mean ± sd over seeds)",
            "transitions processed by the learner",
            "return",
            &series,
        )?;
    }
    println!("wrote {}/{{summary.md,summary.csv,returns.png,returns.svg}}", out.display());
    Ok(())
}
