//! The report of a V-trace comparison: per-run result files kept under `results/`, a table of
//! each arm's area under the evaluation curve (interquartile mean over seeds, 95 % bootstrap
//! interval) and each arm against the uniform baseline (difference of means with its
//! interval, Mann–Whitney U, exact p, probability of improvement), and two figures: the
//! evaluation and training returns over env steps, and the vector default's marginal action
//! probabilities (the paper's forward bias) with its entropy.

use super::compare::iqm_line;
use crate::plot::{ArmLines, Panel, panel_figure};
use anyhow::Context;
use infoasym::comparison::trailing_mean;
use infoasym::report::{LATE_EVALS, VtraceHeading, VtraceSeed, vtrace_chance, vtrace_section};
use infoasym::statistics::mean;
use infoasym::vtrace_experiment::{LoadedExperiment, finished, run_dir};
use infoasym_learn::run::log::LogTable;
use infoasym_learn::vtrace::trainer::{ProbsRow, VtraceMetricsRow, VtraceSummary, tables};
use std::fmt::Write as _;
use std::path::Path;

/// The baseline arm every other is compared with.
const BASELINE: &str = "uniform";

struct Run {
    seed: u64,
    summary: VtraceSummary,
    /// (env steps, training return) rows of `metrics.csv` with episodes.
    train: Vec<(f64, f64)>,
    /// (env steps, H(π0)) rows of `metrics.csv`.
    default_entropy: Vec<(f64, f64)>,
    /// (env steps, H(π)) rows of `metrics.csv`: a learned default and the policy drift together.
    policy_entropy: Vec<(f64, f64)>,
    /// (env steps, probabilities) of the `default` rows of `probs.csv`.
    default_probs: Vec<(f64, Vec<f32>)>,
}

impl Run {
    /// Area under the evaluation curve: the mean evaluation return over the run's evaluations.
    fn auc(&self) -> f64 {
        mean(&self.summary.evals.iter().map(|e| f64::from(e.mean_return)).collect::<Vec<_>>())
    }

    fn final_return(&self) -> f64 {
        self.summary.evals.last().map_or(f64::NAN, |e| f64::from(e.mean_return))
    }

    /// Mean return of the last [`LATE_EVALS`] evaluations.
    fn late_return(&self) -> f64 {
        let evals = &self.summary.evals;
        let late = &evals[evals.len().saturating_sub(LATE_EVALS)..];
        mean(&late.iter().map(|e| f64::from(e.mean_return)).collect::<Vec<_>>())
    }

    /// The evaluation at 0 env steps (the seed's chance line), when the run made one.
    fn chance(&self) -> Option<f64> {
        self.summary.evals.first().filter(|e| e.env_steps == 0).map(|e| f64::from(e.mean_return))
    }
}

fn read_run(dir: &Path, seed: u64) -> anyhow::Result<Option<Run>> {
    let Some(summary) = finished(dir) else { return Ok(None) };
    // Typed rows, read by the header's column names: a column added to the log (as
    // `rho_below_one` was) cannot shift what the report reads.
    let metrics: Vec<VtraceMetricsRow> = LogTable::read(&dir.join(tables::METRICS), "V-trace metrics")?;
    let train = metrics
        .iter()
        .filter(|r| r.train_return.is_finite())
        .map(|r| (r.env_steps as f64, f64::from(r.train_return)))
        .collect();
    let default_entropy = metrics.iter().map(|r| (r.env_steps as f64, f64::from(r.default_entropy))).collect();
    let policy_entropy = metrics.iter().map(|r| (r.env_steps as f64, f64::from(r.policy_entropy))).collect();
    let probs_path = dir.join(tables::PROBS);
    let probs: Vec<ProbsRow> =
        if probs_path.exists() { LogTable::read(&probs_path, "V-trace action probabilities")? } else { Vec::new() };
    let default_probs =
        probs.iter().filter(|r| r.network == "default").map(|r| (r.env_steps as f64, r.values())).collect();
    Ok(Some(Run { seed, summary, train, default_entropy, policy_entropy, default_probs }))
}

/// A trailing mean over `k` points (training returns and entropies are noisy per 10 updates): the
/// comparisons' own [`trailing_mean`], on the y values.
fn smooth(points: &[(f64, f64)], k: usize) -> Vec<(f64, f64)> {
    let ys: Vec<f32> = points.iter().map(|p| p.1 as f32).collect();
    points.iter().zip(trailing_mean(&ys, k)).map(|(p, y)| (p.0, f64::from(y))).collect()
}

/// Writes results, figures and `report.md`; returns the report's text.
pub fn write(exp: &LoadedExperiment, out: &Path, results: &Path, figures: &Path) -> anyhow::Result<String> {
    std::fs::create_dir_all(results).with_context(|| format!("creating {}", results.display()))?;
    std::fs::create_dir_all(figures).with_context(|| format!("creating {}", figures.display()))?;
    let mut arms: Vec<(String, Vec<Run>)> = Vec::new();
    for arm in exp.spec.arms.keys() {
        let mut runs = Vec::new();
        for &seed in &exp.spec.seeds {
            let dir = run_dir(out, arm, seed);
            if let Some(run) = read_run(&dir, seed)? {
                infoasym::report::keep_run(&dir, results)?;
                runs.push(run);
            }
        }
        arms.push((arm.clone(), runs));
    }
    // Baseline first.
    arms.sort_by_key(|(name, _)| name != BASELINE);
    let mut md = String::new();
    let actions = exp.task.action_set;
    let seeds: Vec<(String, Vec<VtraceSeed>)> = arms
        .iter()
        .map(|(name, runs)| {
            let seeds = runs
                .iter()
                .map(|r| VtraceSeed {
                    seed: r.seed,
                    auc: r.auc(),
                    final_return: r.final_return(),
                    late_return: r.late_return(),
                    final_train_return: r.summary.final_train_return,
                    chance: r.chance(),
                })
                .collect();
            (name.clone(), seeds)
        })
        .collect();
    let heading = VtraceHeading {
        name: &exp.name,
        actions: actions.len(),
        task: &exp.task_path,
        env_steps: exp.spec.env_steps,
        eval_every: exp.spec.eval_every,
        eval_episodes: exp.spec.eval_episodes,
    };
    vtrace_section(&mut md, &heading, &seeds, BASELINE)?;
    // Figure 1: evaluation and training returns.
    let lines = |f: &dyn Fn(&Run) -> Vec<(f64, f64)>| -> Vec<ArmLines> {
        arms.iter()
            .map(|(name, runs)| {
                let seeds: Vec<Vec<(f64, f64)>> = runs.iter().map(f).collect();
                ArmLines { label: name.clone(), summary: iqm_line(&seeds), seeds, dashed: false }
            })
            .collect()
    };
    // The chance line (mean over seeds of each seed's 0-step evaluation), flat and dashed.
    let chance = vtrace_chance(&seeds);
    let chance_line = (!chance.is_empty()).then(|| {
        let y = mean(&chance.iter().map(|(_, c)| *c).collect::<Vec<_>>());
        let end = exp.spec.env_steps as f64;
        ArmLines {
            label: "chance: 0-step evaluation".into(),
            summary: vec![(0.0, y), (end, y)],
            seeds: Vec::new(),
            dashed: true,
        }
    });
    let panels = vec![
        Panel {
            y_label: "evaluation return".into(),
            arms: lines(&|r: &Run| {
                r.summary.evals.iter().map(|e| (e.env_steps as f64, f64::from(e.mean_return))).collect()
            })
            .into_iter()
            .chain(chance_line)
            .collect(),
        },
        Panel { y_label: "training episode return".into(), arms: lines(&|r: &Run| smooth(&r.train, 5)) },
    ];
    let stem = format!("{}-returns", exp.name);
    for ext in ["png", "svg"] {
        panel_figure(
            &figures.join(format!("{stem}.{ext}")),
            &format!("{}: {} actions — thin = seeds, bold = interquartile mean", exp.name, actions.len()),
            &panels,
        )?;
    }
    writeln!(md, "\n![returns]({stem}.png)")?;
    // Figure 2: the vector default's marginals and entropy.
    if let Some((_, runs)) = arms.iter().find(|(n, _)| n == "vector")
        && runs.iter().any(|r| !r.default_probs.is_empty())
    {
        let marginal = |axis: usize, value: usize| -> Vec<Vec<(f64, f64)>> {
            runs.iter()
                .map(|r| r.default_probs.iter().map(|(s, p)| (*s, actions.marginals(p)[axis][value])).collect())
                .collect()
        };
        let picks = [("move forward", 3, 2), ("move backward", 3, 0), ("look level", 1, 1), ("no strafe", 2, 1)];
        let arms_m: Vec<ArmLines> = picks
            .iter()
            .filter(|(_, axis, _)| actions.len() == 648 || *axis == 3)
            .map(|(label, axis, value)| {
                let seeds = marginal(*axis, *value);
                ArmLines { label: (*label).into(), summary: iqm_line(&seeds), seeds, dashed: false }
            })
            .collect();
        let entropy = |label: &str, f: fn(&Run) -> &Vec<(f64, f64)>| {
            // Per-update values, the policy's noisy: a trailing mean over 10 updates' rows.
            let seeds: Vec<Vec<(f64, f64)>> = runs.iter().map(|r| smooth(f(r), 10)).collect();
            ArmLines { label: label.into(), summary: iqm_line(&seeds), seeds, dashed: false }
        };
        let panels = vec![
            Panel { y_label: "vector default: marginal probability".into(), arms: arms_m },
            Panel {
                y_label: "vector arm: entropy (nats)".into(),
                arms: vec![
                    entropy("H(π0), the default", |r| &r.default_entropy),
                    entropy("H(π), the policy", |r| &r.policy_entropy),
                ],
            },
        ];
        let stem = format!("{}-vector-default", exp.name);
        for ext in ["png", "svg"] {
            panel_figure(
                &figures.join(format!("{stem}.{ext}")),
                &format!("{}: the learned vector default over training (thin = seeds)", exp.name),
                &panels,
            )?;
        }
        let last: Vec<Vec<Vec<f64>>> =
            runs.iter().filter_map(|r| r.default_probs.last()).map(|(_, p)| actions.marginals(p)).collect();
        let avg = |axis: usize, v: usize| mean(&last.iter().map(|m| m[axis][v]).collect::<Vec<_>>());
        writeln!(
            md,
            "\nVector default at the end (mean over seeds): P(forward) {:.3}, P(backward) {:.3}, P(no move) {:.3}; uniform: 0.333 each.\n\n![vector default]({stem}.png)",
            avg(3, 2),
            avg(3, 0),
            avg(3, 1)
        )?;
    }
    infoasym::spec::atomic::atomic_write(&results.join("report.md"), md.as_bytes())
        .with_context(|| format!("writing {}", results.display()))?;
    Ok(md)
}
