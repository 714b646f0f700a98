//! `infoasym compare <comparison.toml>`: variants × seeds of one experiment (resumable), then a
//! report folder: per-run curves (CSV, in each run folder), a summary table (steps to a return
//! threshold, final return mean ± sd, success rate), return- and success-vs-transitions plots
//! (PNG and SVG; each seed's curve a trailing moving average over `smooth_rounds` rounds, then
//! mean ± sd bands over seeds) and a markdown summary.

use crate::flags::CompareArgs;
use crate::plot::{self, Series};
use anyhow::{Context, bail};
use infoasym::comparison::{ComparisonSpec, VariantSummary, mean_sd, summarise, trailing_mean};
use infoasym::learn::metrics::MetricsRow;
use infoasym::pipeline::TrainJob;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// One column of a metrics row, as a figure draws it.
type Metric = fn(&MetricsRow) -> f32;

/// Runs `compare`.
pub fn run(args: CompareArgs) -> anyhow::Result<ExitCode> {
    let cmp = ComparisonSpec::load(&args.spec)?;
    let out = args.out.clone().unwrap_or_else(|| {
        PathBuf::from("runs").join(args.spec.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default())
    });
    // Pass 1: every unfinished run, trained in this process or in `--jobs` child processes.
    let pending = cmp.plan(&out, args.steps, &args.registry)?;
    if args.jobs <= 1 {
        for job in pending {
            println!("== {}", job.out.as_deref().unwrap_or(Path::new("?")).display());
            crate::commands::train::train_job(job)?;
        }
    } else {
        train_in_processes(pending, args.jobs)?;
    }
    // Pass 2: the report.
    let summaries = summarise(&cmp, &out)?;
    report(&out, &cmp, &summaries)?;
    Ok(ExitCode::SUCCESS)
}

/// Trains `runs` as `infoasym train` child processes, `jobs` at a time, each logging to
/// `<run folder>.log`. A run that fails stops the comparison once the others have finished
/// (their checkpoints make a rerun resume them).
fn train_in_processes(runs: Vec<TrainJob>, jobs: usize) -> anyhow::Result<()> {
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

fn report(out: &Path, cmp: &ComparisonSpec, summaries: &[VariantSummary]) -> anyhow::Result<()> {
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
    let w = cmp.smooth_rounds.max(1);
    let smoothing = if w > 1 { format!(", moving average over {w} rounds") } else { String::new() };
    let figures: [(&str, &str, Metric); 2] =
        [("returns", "episode return", |r| r.episode_return), ("success", "success rate", |r| r.success_rate)];
    for (file, what, metric) in figures {
        let series: Vec<Series> = summaries
            .iter()
            .map(|s| {
                let n = s.curves.iter().map(Vec::len).min().unwrap_or(0);
                let smoothed: Vec<Vec<f32>> =
                    s.curves.iter().map(|c| trailing_mean(&c[..n].iter().map(metric).collect::<Vec<_>>(), w)).collect();
                let mut points = Vec::with_capacity(n);
                let mut band = Vec::with_capacity(n);
                for i in 0..n {
                    let vals: Vec<f32> = smoothed.iter().map(|c| c[i]).collect();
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
                &out.join(format!("{file}.{ext}")),
                &format!("{what}{smoothing} (mean ± sd over seeds)"),
                "transitions processed by the learner",
                what,
                &series,
            )?;
        }
    }
    println!("wrote {}/{{summary.md,summary.csv,returns.png,returns.svg,success.png,success.svg}}", out.display());
    Ok(())
}
