//! `infoasym compare <comparison.toml>`: variants × seeds of one experiment (resumable: a killed
//! comparison picks up each run where its checkpoint left it), then a report folder:
//! `summary.md` (the decision rule, per-arm interquartile means with 95 % bootstrap intervals,
//! each arm against the baseline, the per-seed table), `summary.csv`, and figures over env steps
//! (thin per-seed lines, bold interquartile mean, at most five arms a figure): evaluation success,
//! distance walked and KL from `eval.csv`, return and success from the training rounds.
//! `--results` and `--figures` copy the small files a comparison should keep (per-run
//! `eval.csv` / `metrics.csv`, the summary, the figures) to where they are committed.

use crate::flags::CompareArgs;
use crate::plot;
use anyhow::{Context, bail};
use infoasym::comparison::{
    ChanceLine, ComparisonSpec, SeedStats, VariantSummary, seed_table, summarise, trailing_mean,
};
use infoasym::learn::run::metrics::MetricsRow;
use infoasym::pipeline::TrainJob;
use infoasym::report;
use infoasym::spec::atomic::atomic_write;
use infoasym::statistics::iqm;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// One column of a metrics row, as a figure draws it.
type Metric = fn(&MetricsRow) -> f32;

/// True for a V-trace experiment (arms in an `[arms]` table, no `[[variant]]`): `compare`
/// runs it as `vtrace compare` does, so one command compares either learner's arms.
fn is_vtrace_experiment(path: &Path) -> bool {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| toml::from_str::<toml::Table>(&t).ok())
        .is_some_and(|t| t.contains_key("arms") && !t.contains_key("variant"))
}

/// Runs `compare`.
pub fn run(args: CompareArgs) -> anyhow::Result<ExitCode> {
    if is_vtrace_experiment(&args.spec) {
        // The flags a V-trace experiment takes from its own file instead.
        if args.steps.is_some() {
            bail!("--steps: {} is a V-trace experiment; its budget is its `env_steps`", args.spec.display());
        }
        if args.registry != "zoo" {
            bail!(
                "--registry: {} is a V-trace experiment; its arms' registry is its `registry` field",
                args.spec.display()
            );
        }
        return crate::commands::vtrace::compare(&crate::flags::VtraceCompareArgs {
            experiment: args.spec,
            out: args.out,
            results: args.results,
            figures: args.figures,
            jobs: args.jobs,
            report_only: args.report_only,
            seeds: None,
        });
    }
    let cmp = ComparisonSpec::load(&args.spec)?;
    let out = args.out.clone().unwrap_or_else(|| {
        PathBuf::from("runs").join(args.spec.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default())
    });
    // Finished runs an earlier session kept (a fresh checkout has no run folders) are not
    // trained again.
    if let Some(kept) = args.results.as_ref().filter(|d| d.exists()) {
        let n = cmp.restore_kept(&out, kept)?;
        if n > 0 {
            println!("restored {n} finished run(s) from {}", kept.display());
        }
    }
    // Pass 1: every unfinished run, trained in this process or in `--jobs` child processes.
    let pending = cmp.plan(&out, args.steps, &args.registry)?;
    if !args.report_only {
        cmp.check(&pending)?;
    }
    if args.report_only {
        println!("{} run(s) unfinished; reporting what there is", pending.len());
    } else if args.jobs <= 1 {
        for job in pending {
            let dir = job.out.clone().context("a comparison run has a folder")?;
            println!("== {}", dir.display());
            crate::commands::train::train_job(job)?;
            if let Some(kept) = &args.results {
                report::keep_run(&dir, kept)?;
            }
        }
    } else {
        train_in_processes(pending, args.jobs, args.results.as_deref())?;
    }
    // Pass 2: the report, with each chance line (a default alone on the same episodes).
    let summaries = summarise(&cmp, &out)?;
    let table = seed_table(&cmp, &out)?;
    let chance = cmp.chance_lines(&args.registry)?;
    if !chance.is_empty() {
        atomic_write(&out.join("chance.json"), serde_json::to_string_pretty(&chance)?.as_bytes())?;
    }
    report(&out, &cmp, &summaries, &table, &chance)?;
    let name = args.spec.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    if let Some(dir) = &args.results {
        report::keep_results(&out, &cmp, dir)?;
    }
    if let Some(dir) = &args.figures {
        keep_figures(&out, &name, dir)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// Trains `runs` as `infoasym train` child processes, `jobs` at a time, each logging to
/// `<run folder>.log` and, with `kept`, keeping its tables there as soon as it finishes. A run
/// that fails stops the comparison once the others have finished (their checkpoints make a
/// rerun resume them).
fn train_in_processes(runs: Vec<TrainJob>, jobs: usize, kept: Option<&Path>) -> anyhow::Result<()> {
    let mut children = Vec::with_capacity(runs.len());
    for run in runs {
        let dir = run.out.clone().context("a comparison run has a folder")?;
        // Appended, not `with_extension`: a variant named `alpha-0.01` has a dot in its name.
        let mut log_name = dir.clone().into_os_string();
        log_name.push(".log");
        children.push(ChildRun {
            label: dir.display().to_string(),
            log: PathBuf::from(log_name),
            args: run.to_args()?,
            single_threaded: false,
            keep: kept.map(|k| (dir.clone(), k.to_path_buf())),
        });
    }
    run_children(children, jobs)
}

/// One child `infoasym` process of a comparison: what to print, where it logs, its arguments.
pub struct ChildRun {
    /// Printed when it starts.
    pub label: String,
    /// Its stdout and stderr.
    pub log: PathBuf,
    /// The arguments after the binary.
    pub args: Vec<std::ffi::OsString>,
    /// Run with `RAYON_NUM_THREADS=1` (unless the caller's environment sets it).
    pub single_threaded: bool,
    /// `(run folder, results folder)`: when it finishes, the run's tables are kept there at
    /// once (`keep_run`), so a session cut off later still keeps every run that finished.
    pub keep: Option<KeepInto>,
}

/// `(run folder, results folder)`: where a finished child run's tables are kept.
pub type KeepInto = (PathBuf, PathBuf);

/// Runs `children` as this binary's child processes, `jobs` at a time; fails, once all have
/// finished, naming every log of a failed one.
pub fn run_children(children: Vec<ChildRun>, jobs: usize) -> anyhow::Result<()> {
    let exe = std::env::current_exe().context("locating the infoasym binary")?;
    let mut queue = children.into_iter();
    let mut running: Vec<(PathBuf, Option<KeepInto>, std::process::Child)> = Vec::new();
    let mut failed = Vec::new();
    loop {
        while running.len() < jobs.max(1) {
            let Some(child) = queue.next() else { break };
            let log = std::fs::File::create(&child.log).with_context(|| format!("creating {}", child.log.display()))?;
            let mut cmd = std::process::Command::new(&exe);
            cmd.args(&child.args);
            if child.single_threaded && std::env::var_os("RAYON_NUM_THREADS").is_none() {
                cmd.env("RAYON_NUM_THREADS", "1");
            }
            println!("== {} (log {})", child.label, child.log.display());
            let process = cmd
                .stdout(log.try_clone()?)
                .stderr(log)
                .spawn()
                .with_context(|| format!("starting {}", exe.display()))?;
            running.push((child.log, child.keep, process));
        }
        if running.is_empty() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(500));
        let mut still = Vec::new();
        for (log, keep, mut child) in running {
            match child.try_wait()? {
                Some(status) if !status.success() => failed.push(format!("{} ({status})", log.display())),
                Some(_) => {
                    if let Some((run, kept)) = &keep {
                        report::keep_run(run, kept)?;
                    }
                }
                None => still.push((log, keep, child)),
            }
        }
        running = still;
    }
    if !failed.is_empty() {
        bail!("{} run(s) failed; see {}", failed.len(), failed.join(", "));
    }
    Ok(())
}

fn report(
    out: &Path,
    cmp: &ComparisonSpec,
    summaries: &[VariantSummary],
    table: &[(String, Vec<SeedStats>)],
    chance: &[ChanceLine],
) -> anyhow::Result<()> {
    let mut md = String::new();
    report::statistics_section(&mut md, cmp, table)?;
    report::chance_section(&mut md, chance)?;
    eval_figures(out, cmp, table, chance)?;
    sigma_figures(out, cmp, table)?;
    let csv = report::training_section(&mut md, cmp, summaries)?;
    for s in summaries {
        if s.curves.is_empty() {
            println!("{:<24} no finished runs", s.name);
            continue;
        }
        let thr: Vec<String> =
            s.steps_to_threshold.iter().map(|t| t.map_or("never".into(), |v| v.to_string())).collect();
        println!(
            "{:<24} final {:>7.2} ± {:<6.2} success {:.2}  to threshold: {}",
            s.name,
            s.final_mean,
            s.final_sd,
            s.success,
            thr.join(", ")
        );
    }
    atomic_write(&out.join("summary.md"), md.as_bytes())?;
    atomic_write(&out.join("summary.csv"), csv.as_bytes())?;
    let w = cmp.smooth_rounds.max(1);
    let smoothing = if w > 1 { format!("moving average over {w} rounds, ") } else { String::new() };
    let figures: [(&str, Metric); 2] =
        [("training episode return", |r| r.episode_return), ("training success rate", |r| r.success_rate)];
    for (g, group) in arm_groups(cmp, table).iter().enumerate() {
        let panels: Vec<plot::Panel> = figures
            .iter()
            .map(|(label, metric)| plot::Panel {
                y_label: (*label).into(),
                arms: group
                    .iter()
                    .filter_map(|&i| summaries.get(i))
                    .map(|s| {
                        let lines: Vec<Vec<(f64, f64)>> = s
                            .curves
                            .iter()
                            .map(|c| {
                                let y = trailing_mean(&c.iter().map(metric).collect::<Vec<_>>(), w);
                                c.iter().zip(y).map(|(r, y)| (r.env_steps as f64, f64::from(y))).collect()
                            })
                            .collect();
                        plot::ArmLines { label: s.name.clone(), summary: iqm_line(&lines), seeds: lines, dashed: false }
                    })
                    .collect(),
            })
            .collect();
        let stem = if g == 0 { "training".to_string() } else { format!("training-{}", g + 1) };
        for ext in ["png", "svg"] {
            plot::panel_figure(
                &out.join(format!("{stem}.{ext}")),
                &format!("Training rounds (sampled actions; {smoothing}thin = seeds, bold = interquartile mean)"),
                &panels,
            )?;
        }
    }
    println!("wrote {}/{{summary.md,summary.csv,eval,training,sigma}}.{{png,svg}}", out.display());
    Ok(())
}

/// Groups of at most five arms for the figures: the baseline in every group, the other arms
/// four at a time, in the spec's order.
fn arm_groups(cmp: &ComparisonSpec, table: &[(String, Vec<SeedStats>)]) -> Vec<Vec<usize>> {
    let base_name = cmp.baseline.clone().unwrap_or_else(|| cmp.variants[0].name.clone());
    let base = table.iter().position(|(n, _)| *n == base_name).unwrap_or(0);
    let others: Vec<usize> = (0..table.len()).filter(|&i| i != base).collect();
    if others.is_empty() {
        return vec![vec![base]];
    }
    others.chunks(4).map(|c| std::iter::once(base).chain(c.iter().copied()).collect()).collect()
}

/// `sigma.png`/`.svg` (and `sigma-2.png`, … for more than five arms): the policy's σ over
/// training, from each round's H(π) (`SeedStats::sigma`) — whether an entropy baseline learns or
/// sits at σ_max.
fn sigma_figures(out: &Path, cmp: &ComparisonSpec, table: &[(String, Vec<SeedStats>)]) -> anyhow::Result<()> {
    if table.iter().all(|(_, s)| s.iter().all(|r| r.sigma.is_empty())) {
        return Ok(());
    }
    for (g, group) in arm_groups(cmp, table).iter().enumerate() {
        let arms = group
            .iter()
            .map(|&i| {
                let (name, seeds) = &table[i];
                let lines: Vec<Vec<(f64, f64)>> =
                    seeds.iter().map(|s| s.sigma.iter().map(|&(x, y)| (x as f64, y)).collect()).collect();
                plot::ArmLines { label: name.clone(), summary: iqm_line(&lines), seeds: lines, dashed: false }
            })
            .collect();
        let panels = [plot::Panel { y_label: "policy σ (geometric mean, from H(π))".into(), arms }];
        let stem = if g == 0 { "sigma".to_string() } else { format!("sigma-{}", g + 1) };
        for ext in ["png", "svg"] {
            plot::panel_figure(
                &out.join(format!("{stem}.{ext}")),
                "Policy σ over training: thin = seeds, bold = IQM",
                &panels,
            )?;
        }
    }
    Ok(())
}

/// `eval.png`/`.svg` (and `eval-2.png`, … for more than five arms): evaluation success, distance
/// walked and KL over env steps, each chance line dashed.
fn eval_figures(
    out: &Path,
    cmp: &ComparisonSpec,
    table: &[(String, Vec<SeedStats>)],
    chance: &[ChanceLine],
) -> anyhow::Result<()> {
    if table.iter().all(|(_, s)| s.iter().all(|r| r.evals.is_empty())) {
        return Ok(());
    }
    type EvalMetric = fn(&infoasym::learn::run::evaluation::EvalRow) -> f32;
    type ChanceMetric = Option<fn(&ChanceLine) -> f32>;
    let metrics: [(&str, EvalMetric, ChanceMetric); 3] = [
        ("evaluation success", |r| r.outcome.success_rate, Some(|c| c.success_rate)),
        ("distance walked per episode (m)", |r| r.outcome.mean_distance, Some(|c| c.mean_distance)),
        ("KL[π‖π0] (nats/step)", |r| r.outcome.mean_kl, None),
    ];
    let end = table.iter().flat_map(|(_, s)| s.iter().flat_map(|r| r.evals.last())).map(|r| r.env_steps).max();
    let end = end.unwrap_or(0) as f64;
    for (g, group) in arm_groups(cmp, table).iter().enumerate() {
        let panels: Vec<plot::Panel> = metrics
            .iter()
            .map(|(label, f, chance_metric)| plot::Panel {
                y_label: (*label).into(),
                arms: group
                    .iter()
                    .map(|&i| {
                        let (name, seeds) = &table[i];
                        let lines: Vec<Vec<(f64, f64)>> = seeds
                            .iter()
                            .map(|s| s.evals.iter().map(|r| (r.env_steps as f64, f64::from(f(r)))).collect())
                            .collect();
                        plot::ArmLines { label: name.clone(), summary: iqm_line(&lines), seeds: lines, dashed: false }
                    })
                    .chain(chance.iter().filter_map(|c| {
                        let y = f64::from(chance_metric.as_ref()?(c));
                        Some(plot::ArmLines {
                            label: format!("chance: {} alone", c.reference),
                            summary: vec![(0.0, y), (end, y)],
                            seeds: Vec::new(),
                            dashed: true,
                        })
                    }))
                    .collect(),
            })
            .collect();
        let stem = if g == 0 { "eval".to_string() } else { format!("eval-{}", g + 1) };
        for ext in ["png", "svg"] {
            plot::panel_figure(
                &out.join(format!("{stem}.{ext}")),
                "Evaluation (mean actions, fixed episodes): thin = seeds, bold = interquartile mean",
                &panels,
            )?;
        }
    }
    Ok(())
}

/// The interquartile mean over seeds at each evaluation index all seeds have, at the seeds'
/// median env steps there (evaluations fall at the first round end past each multiple, so the
/// seeds' x differ by less than a round).
pub(crate) fn iqm_line(lines: &[Vec<(f64, f64)>]) -> Vec<(f64, f64)> {
    let n = lines.iter().map(Vec::len).min().unwrap_or(0);
    (0..n)
        .map(|i| {
            let mut xs: Vec<f64> = lines.iter().map(|l| l[i].0).collect();
            xs.sort_by(f64::total_cmp);
            let ys: Vec<f64> = lines.iter().map(|l| l[i].1).filter(|y| y.is_finite()).collect();
            (xs[xs.len() / 2], iqm(&ys))
        })
        .collect()
}

/// Copies the report's figures into `dir` as `<comparison>-<figure>.{png,svg}`.
fn keep_figures(out: &Path, name: &str, dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    for entry in std::fs::read_dir(out)? {
        let path = entry?.path();
        let is_figure = path.extension().is_some_and(|e| e == "png" || e == "svg");
        if let (true, Some(file)) = (is_figure, path.file_name()) {
            let to = dir.join(format!("{name}-{}", file.to_string_lossy()));
            infoasym::spec::atomic::atomic_copy(&path, &to).with_context(|| format!("copying {}", path.display()))?;
        }
    }
    println!("copied the figures to {}", dir.display());
    Ok(())
}
