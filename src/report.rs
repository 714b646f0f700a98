//! The text of a comparison's report, for either learner: per-arm interquartile means with
//! their intervals, each arm against the baseline (bootstrap and Welch intervals, the exact U
//! test and its floor, Fisher's test on the seeds that reached the task), the ordering under
//! test, the per-seed table, the chance lines, the training-round table, and what a comparison
//! keeps under `results/` (and takes back from there in a fresh checkout). Figures are drawn by
//! the CLI (`cli/plot.rs`); nothing here plots.

use crate::comparison::{ChanceLine, ComparisonSpec, SeedStats, VariantSummary};
use crate::statistics::{
    Estimate, bootstrap, bootstrap_difference, fisher_exact, iqm, mann_whitney_p, mann_whitney_p_floor, mann_whitney_u,
    mean, welch_difference,
};
use anyhow::Context;
use std::fmt::Write as _;
use std::path::Path;

/// An env-step count as the report and the figures' axes print it: 50k, 1.2M.
pub fn steps_label(x: f64) -> String {
    let a = x.abs();
    let trim = |v: f64| {
        let s = format!("{v:.1}");
        s.strip_suffix(".0").map(str::to_owned).unwrap_or(s)
    };
    if a >= 1e6 {
        format!("{}M", trim(x / 1e6))
    } else if a >= 1e3 {
        format!("{}k", trim(x / 1e3))
    } else {
        format!("{x:.0}")
    }
}

/// [`steps_label`] of a count.
pub fn steps_label_u64(x: u64) -> String {
    steps_label(x as f64)
}

/// Per-arm numbers of the statistics section: a name, how it is computed from a seed's row.
type SeedMetric = (&'static str, fn(&SeedStats) -> f64);

/// The last entry, the untrained policy's evaluation, is what a pre-stated "a baseline that
/// learns" check compares the final return against (V1b, V2); it comes last so that the other
/// columns keep their bootstrap seeds.
const ARM_METRICS: [SeedMetric; 9] = [
    ("AUC of eval success", |s| s.auc),
    ("final eval success (last 3)", |s| s.final_success),
    ("final eval return (last 3)", |s| s.final_return),
    ("training successes", |s| s.successes as f64),
    ("training successes ≤ 20k", |s| s.successes_20k as f64),
    ("distance walked at 10k (m)", |s| s.distance_10k),
    ("final KL (nats/step)", |s| s.final_kl),
    ("final policy σ (from H(π))", |s| s.final_sigma),
    ("eval return at 0 env steps", |s| {
        s.evals.first().filter(|e| e.env_steps == 0).map_or(f64::NAN, |e| f64::from(e.outcome.mean_return))
    }),
];

fn fmt_estimate(e: &Estimate) -> String {
    e.to_text(3)
}

fn fmt_steps(s: Option<u64>) -> String {
    s.map_or("—".into(), steps_label_u64)
}

/// The AUC-difference cells of one arm against another: `difference [interval] | U | p | P(better)`.
pub fn difference_cells(arm: &[SeedStats], other: &[SeedStats], seed: u64) -> String {
    let auc = |s: &[SeedStats]| -> Vec<f64> { s.iter().map(|r| r.auc).filter(|x| x.is_finite()).collect() };
    let reached = |s: &[SeedStats]| (s.iter().filter(|r| r.steps_to_half.is_some()).count(), s.len());
    difference_of(&auc(arm), &auc(other), Some([reached(arm), reached(other)]), seed)
}

/// The difference cells of values `a` against `b` (one per seed, either learner): `bootstrap
/// difference of means [interval] | Welch's t interval | U | exact p | P(better) | Fisher`, the
/// last from `reached` ((seeds that reached the task, seeds) of each side; `—` without it).
/// "interval excludes 0" is said only where the bootstrap interval and the exact test agree (a
/// percentile bootstrap over five seeds is too narrow on its own).
pub fn difference_of(a: &[f64], b: &[f64], reached: Option<[(usize, usize); 2]>, seed: u64) -> String {
    if a.is_empty() || b.is_empty() {
        return "— | — | — | — | — | — |".into();
    }
    let d = bootstrap_difference(a, b, mean, seed);
    let welch = welch_difference(a, b);
    let u = mann_whitney_u(a, b);
    let p_value = mann_whitney_p(a, b);
    let p = p_value.map_or("—".into(), |p| format!("{p:.3}"));
    let pb = u / (a.len() * b.len()) as f64;
    let verdict =
        if d.excludes_zero() && p_value.is_some_and(|p| p < 0.05) { " (interval excludes 0, p < 0.05)" } else { "" };
    let fisher = reached.map_or("—".into(), |[(ra, na), (rb, nb)]| {
        format!("{ra}/{na} vs {rb}/{nb} (p {:.3})", fisher_exact(ra, na, rb, nb))
    });
    format!("{}{verdict} | {} | {u} | {p} | {pb:.2} | {fisher} |", fmt_estimate(&d), fmt_estimate(&welch))
}

/// The header of a [`difference_cells`] table whose first column is `first`.
pub fn difference_header(first: &str) -> String {
    difference_header_of(first, "AUC difference")
}

/// The header of a [`difference_of`] table of `what` (e.g. "final eval return difference").
pub fn difference_header_of(first: &str, what: &str) -> String {
    format!(
        "| {first} | {what} (bootstrap) | {what} (Welch t) | U | p (exact) | P(better) | reached eval success 0.5 (Fisher p) |\n|---|---|---|---|---|---|---|"
    )
}

/// The smallest p the exact U test can give with these arms' seed counts.
pub fn p_floor_note(n: usize, m: usize) -> String {
    mann_whitney_p_floor(n, m).map_or(String::new(), |f| {
        // Four decimals would print 10 vs 10's floor (1.1e-5) as 0.0000, which reads as p = 0.
        let f = if f < 1e-3 { format!("{f:.1e}") } else { format!("{f:.4}") };
        format!(" With {n} against {m} seeds the exact test's smallest possible p is {f}.")
    })
}

/// The decision rule, the per-arm interquartile means, each arm against the baseline, the
/// ordering under test (if any) and the per-seed table.
pub fn statistics_section(
    md: &mut String,
    cmp: &ComparisonSpec,
    table: &[(String, Vec<SeedStats>)],
) -> anyhow::Result<()> {
    let all_runs = table;
    writeln!(md, "# Comparison\n")?;
    if let Some(rule) = &cmp.decision {
        writeln!(md, "**Decision rule (stated before the runs):** {}\n", rule.trim())?;
    }
    let budget = table.iter().flat_map(|(_, s)| s.iter().map(|r| r.env_steps)).max().unwrap_or(0);
    let started: usize = table.iter().map(|(_, s)| s.len()).sum();
    let finished: usize = table.iter().map(|(_, s)| s.iter().filter(|r| r.finished).count()).sum();
    writeln!(
        md,
        "Seeds {:?}; {finished} of {} runs finished, {started} started (furthest at {} env steps). \
         Evaluation: mean actions on a fixed episode list shared by every run. Intervals: 95 % percentile bootstrap over seeds.\n",
        cmp.seeds,
        cmp.seeds.len() * cmp.variants.len(),
        budget
    )?;
    // Arm statistics over finished runs only: an unfinished run's AUC covers part of the budget.
    let done: Vec<(String, Vec<SeedStats>)> =
        table.iter().map(|(n, s)| (n.clone(), s.iter().filter(|r| r.finished).cloned().collect())).collect();
    let table = done.as_slice();
    if finished < started {
        writeln!(md, "Arm statistics below are over finished runs only; the per-seed table has every started run.\n")?;
    }
    write!(md, "| arm | finished seeds |")?;
    for (name, _) in ARM_METRICS {
        write!(md, " {name} (IQM) |")?;
    }
    writeln!(md, " eval success ≥ 0.5 | first training success (median) |")?;
    writeln!(md, "|{}", "---|".repeat(ARM_METRICS.len() + 4))?;
    for (k, (arm, seeds)) in table.iter().enumerate() {
        write!(md, "| {arm} | {} |", seeds.len())?;
        for (j, (_, f)) in ARM_METRICS.iter().enumerate() {
            let v: Vec<f64> = seeds.iter().map(f).filter(|x| x.is_finite()).collect();
            write!(md, " {} |", fmt_estimate(&bootstrap(&v, iqm, 1000 + (k * 16 + j) as u64)))?;
        }
        let reached = seeds.iter().filter(|s| s.steps_to_half.is_some()).count();
        let mut firsts: Vec<u64> = seeds.iter().filter_map(|s| s.first_success).collect();
        firsts.sort_unstable();
        // Lower median, runs that never succeeded counted as the largest values.
        let mid = seeds.len().saturating_sub(1) / 2;
        let median = (mid < firsts.len()).then(|| firsts[mid]);
        writeln!(
            md,
            " {reached} of {} by {} | {} |",
            seeds.len(),
            steps_label_u64(seeds.iter().map(|s| s.env_steps).max().unwrap_or(0)),
            fmt_steps(median)
        )?;
    }
    let base_name = cmp.baseline.clone().unwrap_or_else(|| cmp.variants[0].name.clone());
    if let Some((_, base)) = table.iter().find(|(n, _)| *n == base_name) {
        writeln!(
            md,
            "\n## Against the baseline ({base_name})\n\nAUC difference = mean AUC of the arm − mean AUC of the baseline, 95 % bootstrap interval \
             (each arm's seeds redrawn on their own) and Welch's t interval; U = Mann–Whitney U of the arm's AUCs against the baseline's, with its exact two-sided p; \
             P(better) = U / (n·m); the seeds that reached evaluation success 0.5 within the budget, with Fisher's exact test.{}\n",
            p_floor_note(cmp.seeds.len(), cmp.seeds.len())
        )?;
        writeln!(md, "{}", difference_header("arm"))?;
        for (k, (arm, seeds)) in table.iter().enumerate().filter(|(_, (n, _))| *n != base_name) {
            writeln!(md, "| {arm} | {}", difference_cells(seeds, base, 5000 + k as u64))?;
        }
        // Where no arm succeeds, success says nothing; a rule may then read the return instead
        // (the vision specs' "not testable at this budget" clause), so it is always reported.
        writeln!(
            md,
            "\nThe same on the final evaluation return (mean of the last three evaluations), against the baseline's:\n"
        )?;
        writeln!(md, "{}", difference_header_of("arm", "final eval return difference"))?;
        let final_return =
            |s: &[SeedStats]| -> Vec<f64> { s.iter().map(|r| r.final_return).filter(|x| x.is_finite()).collect() };
        for (k, (arm, seeds)) in table.iter().enumerate().filter(|(_, (n, _))| *n != base_name) {
            writeln!(
                md,
                "| {arm} | {}",
                difference_of(&final_return(seeds), &final_return(base), None, 6000 + k as u64)
            )?;
        }
    }
    let arm = |name: &String| table.iter().find(|(n, _)| n == name).map(|(_, s)| s.as_slice());
    if !cmp.ordering.is_empty() {
        writeln!(
            md,
            "\n## The ordering {}\n\nEach arm against the next: AUC difference (the first − the second), 95 % bootstrap interval, exact U test; \
             the ordering holds where every pair's bootstrap interval lies above 0 with p < 0.05.\n",
            cmp.ordering.join(" > ")
        )?;
        writeln!(md, "{}", difference_header("pair"))?;
        for (k, pair) in cmp.ordering.windows(2).enumerate() {
            let cells = match (arm(&pair[0]), arm(&pair[1])) {
                (Some(a), Some(b)) => difference_cells(a, b, 7000 + k as u64),
                _ => "— | — | — | — | — | — |".into(),
            };
            writeln!(md, "| {} > {} | {cells}", pair[0], pair[1])?;
        }
    }
    writeln!(
        md,
        "\n## Per seed\n\n| arm | seed | env steps | AUC | eval success ≥ 0.5 at | first training success | training successes (≤ 20k) | distance at 10k (m) | final KL | final eval return | final eval success |\n|---|---|---|---|---|---|---|---|---|---|---|"
    )?;
    for (arm, seeds) in all_runs {
        for s in seeds {
            writeln!(
                md,
                "| {arm} | {} | {}{} | {:.3} | {} | {} | {} ({}) | {:.2} | {:.2} | {:.2} | {:.2} |",
                s.seed,
                s.env_steps,
                if s.finished { "" } else { " (running)" },
                s.auc,
                fmt_steps(s.steps_to_half),
                fmt_steps(s.first_success),
                s.successes,
                s.successes_20k,
                s.distance_10k,
                s.final_kl,
                s.final_return,
                s.final_success
            )?;
        }
    }
    writeln!(md)?;
    Ok(())
}

/// The chance lines: what each default scores acting alone on the same evaluation episodes,
/// with no training — the level a frozen arm starts from, against which its gain is read.
pub fn chance_section(md: &mut String, chance: &[ChanceLine]) -> anyhow::Result<()> {
    if chance.is_empty() {
        return Ok(());
    }
    writeln!(
        md,
        "## Chance lines\n\nEach default acting alone (mean actions, no training) on the evaluation episodes every run \
         is evaluated on ({} episodes, seed {}): drawn as a flat dashed line in the evaluation figure.\n",
        chance[0].episodes, chance[0].seed
    )?;
    writeln!(
        md,
        "| default alone | eval success | eval return | distance walked (m) |
|---|---|---|---|"
    )?;
    for c in chance {
        writeln!(md, "| {} | {:.3} | {:.2} | {:.2} |", c.reference, c.success_rate, c.mean_return, c.mean_distance)?;
    }
    writeln!(md)?;
    Ok(())
}

/// The training-round table (sampled actions, one episode per actor per round) into `md`;
/// returns the same rows as `summary.csv`.
pub fn training_section(md: &mut String, cmp: &ComparisonSpec, summaries: &[VariantSummary]) -> anyhow::Result<String> {
    writeln!(
        md,
        "## Training rounds\n\nSampled actions, one episode per actor per round. Final return = mean episode return of the last {} rounds; threshold {}.\n",
        cmp.final_rounds, cmp.threshold
    )?;
    writeln!(
        md,
        "| variant | final return (mean ± sd) | success | env steps to threshold (per seed) |\n|---|---|---|---|"
    )?;
    let mut csv = String::from("variant,final_return_mean,final_return_sd,success_rate,env_steps_to_threshold\n");
    for s in summaries {
        if s.curves.is_empty() {
            // No finished run: no mean to print (an empty mean would read as −0.00).
            writeln!(md, "| {} | — (no finished runs) | — | — |", s.name)?;
            writeln!(csv, "{},,,,", s.name)?;
            continue;
        }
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
    }
    Ok(csv)
}

/// Copies what a comparison keeps into `dir`: each run's `eval.csv` and `metrics.csv` (as
/// `<run>/`), the variants' resolved specs and the summary. Never checkpoints or weights.
pub fn keep_results(out: &Path, cmp: &ComparisonSpec, dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let copy = |from: &Path, to: &Path| -> anyhow::Result<()> {
        crate::spec::atomic::atomic_copy(from, to)
            .with_context(|| format!("copying {} to {}", from.display(), to.display()))?;
        Ok(())
    };
    for file in ["summary.md", "summary.csv"] {
        copy(&out.join(file), &dir.join(file))?;
    }
    if out.join("chance.json").exists() {
        copy(&out.join("chance.json"), &dir.join("chance.json"))?;
    }
    for v in &cmp.variants {
        let spec = out.join(format!("{}.toml", v.name));
        copy(&spec, &dir.join(format!("{}.toml", v.name)))?;
        for &seed in &cmp.seeds {
            keep_run(&cmp.run_dir(out, v, seed), dir)?;
        }
    }
    println!("kept the per-run tables and the summary in {}", dir.display());
    Ok(())
}

/// What a comparison keeps of each run, whichever learner made it (SVG(0): `run.json`, which
/// holds its provenance, `eval.csv`, `metrics.csv`; V-trace: `summary.json`, `eval.csv`,
/// `metrics.csv`, `probs.csv` and `provenance.json`, the commit and settings that made it):
/// tables, summaries and provenance, never weights or checkpoints.
pub const KEPT_TABLES: [&str; 6] =
    ["eval.csv", "metrics.csv", "run.json", "probs.csv", "summary.json", "provenance.json"];

/// Copies one run's tables ([`KEPT_TABLES`], whichever exist) into
/// `dir/<run folder name>/`, each through an atomic write, so that `restore_kept` can take a
/// finished run back in a fresh checkout. Called as each run finishes and again by the report.
pub fn keep_run(run: &Path, dir: &Path) -> anyhow::Result<()> {
    let name = run.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    let files: Vec<&str> = KEPT_TABLES.into_iter().filter(|f| run.join(f).exists()).collect();
    if files.is_empty() {
        return Ok(());
    }
    std::fs::create_dir_all(dir.join(&name)).with_context(|| format!("creating {}", dir.join(&name).display()))?;
    for f in files {
        let to = dir.join(&name).join(f);
        crate::spec::atomic::atomic_copy(&run.join(f), &to)
            .with_context(|| format!("copying {} to {}", run.join(f).display(), to.display()))?;
    }
    Ok(())
}

/// One seed of a V-trace arm, as its report reads it.
pub struct VtraceSeed {
    /// The seed.
    pub seed: u64,
    /// Area under the evaluation curve: the mean evaluation return over the run's evaluations.
    pub auc: f64,
    /// The last evaluation's return.
    pub final_return: f64,
    /// Mean return of the last [`LATE_EVALS`] evaluations: late performance that does not hang
    /// on one noisy evaluation (D1's decision rule reads it).
    pub late_return: f64,
    /// Mean training return over the last 10 % of the run's episodes.
    pub final_train_return: Option<f32>,
    /// The evaluation at 0 env steps, when the run has one. Before any update the policy is
    /// uniform up to its initialisation and so is every default, so this is what the default
    /// alone scores on the run's held-out mazes: the seed's chance line.
    pub chance: Option<f64>,
}

/// Evaluations averaged into a run's "final" figures, either learner's: [`VtraceSeed::late_return`]
/// and SVG(0)'s final evaluation return and success.
pub const LATE_EVALS: usize = 3;

/// The chance line of each seed (its 0-step evaluation), from the first arm that has one: arms
/// of a seed evaluate the same mazes, so their 0-step evaluations agree unless an arm's
/// initialisation differs (then each arm's own is still what its `late − chance` reads).
pub fn vtrace_chance(arms: &[(String, Vec<VtraceSeed>)]) -> Vec<(u64, f64)> {
    let mut out: Vec<(u64, f64)> = Vec::new();
    for r in arms.iter().flat_map(|(_, runs)| runs) {
        if let Some(c) = r.chance
            && !out.iter().any(|(s, _)| *s == r.seed)
        {
            out.push((r.seed, c));
        }
    }
    out.sort_by_key(|(s, _)| *s);
    out
}

/// What a V-trace report's header says about the experiment.
pub struct VtraceHeading<'a> {
    /// The experiment's name.
    pub name: &'a str,
    /// Actions in the task's action set.
    pub actions: usize,
    /// The task file.
    pub task: &'a Path,
    /// Env steps per run, evaluation cadence, episodes per evaluation.
    pub env_steps: u64,
    /// Env steps between evaluations.
    pub eval_every: u64,
    /// Held-out mazes per evaluation.
    pub eval_episodes: usize,
}

/// A V-trace comparison's tables into `md`: each arm's AUC and final evaluation return
/// (interquartile mean, bootstrap interval), each arm against `baseline` with the same cells
/// as an SVG(0) comparison's ([`difference_of`], the exact test's floor), and per-seed values.
/// `arms` in the report's order, the baseline first.
pub fn vtrace_section(
    md: &mut String,
    heading: &VtraceHeading<'_>,
    arms: &[(String, Vec<VtraceSeed>)],
    baseline: &str,
) -> anyhow::Result<()> {
    writeln!(
        md,
        "# {} — V-trace, {} actions\n\nTask `{}`; {} env steps per run, evaluation every {} (one episode in each of {} held-out mazes, sampled actions). \
         AUC = mean evaluation return over a run's evaluations. Statistics over seeds: interquartile mean with a 95 % percentile bootstrap interval.\n",
        heading.name,
        heading.actions,
        heading.task.display(),
        heading.env_steps,
        heading.eval_every,
        heading.eval_episodes
    )?;
    writeln!(
        md,
        "| arm | seeds | AUC (IQM) | final eval return (IQM) | last {LATE_EVALS} evaluations (IQM) | last {LATE_EVALS} − chance |\n|---|---|---|---|---|---|"
    )?;
    for (i, (name, runs)) in arms.iter().enumerate() {
        let auc: Vec<f64> = runs.iter().map(|r| r.auc).collect();
        let fin: Vec<f64> = runs.iter().map(|r| r.final_return).collect();
        let late: Vec<f64> = runs.iter().map(|r| r.late_return).collect();
        let chance: Vec<f64> = runs.iter().filter_map(|r| r.chance).collect();
        let above = if chance.len() == runs.len() && !runs.is_empty() {
            format!("{:+.2}", iqm(&late) - mean(&chance))
        } else {
            "—".into()
        };
        writeln!(
            md,
            "| {name} | {} | {} | {} | {} | {above} |",
            runs.len(),
            e2(&bootstrap(&auc, iqm, 7 + i as u64)),
            e2(&bootstrap(&fin, iqm, 17 + i as u64)),
            e2(&bootstrap(&late, iqm, 37 + i as u64))
        )?;
    }
    let chance = vtrace_chance(arms);
    if !chance.is_empty() {
        let cells: Vec<String> = chance.iter().map(|(s, c)| format!("s{s}: {c:.2}")).collect();
        let values: Vec<f64> = chance.iter().map(|(_, c)| *c).collect();
        writeln!(
            md,
            "\n**Chance line** — each seed's evaluation at 0 env steps, on the same held-out mazes before any update \
             (the policy uniform up to its initialisation, every default uniform: what the default alone scores): {}; \
             mean {:.2}. `last {LATE_EVALS} − chance` = the arm's IQM of its last {LATE_EVALS} evaluations − the mean \
             chance line of its seeds.",
            cells.join(", "),
            mean(&values)
        )?;
    }
    if let Some((_, base)) = arms.iter().find(|(n, _)| n == baseline) {
        let base_auc: Vec<f64> = base.iter().map(|r| r.auc).collect();
        let n = arms.iter().filter(|(n, _)| n != baseline).map(|(_, r)| r.len()).max().unwrap_or(0);
        writeln!(
            md,
            "\n## Against the baseline ({baseline})\n\nAUC difference = mean AUC of the arm − mean AUC of `{baseline}`, 95 % bootstrap interval \
             (each arm's seeds redrawn on their own) and Welch's t interval; U = Mann–Whitney U, with its exact two-sided p; P(better) = U / (n·m).{}\n",
            p_floor_note(n, base_auc.len())
        )?;
        writeln!(md, "{}", difference_header("arm"))?;
        for (i, (name, runs)) in arms.iter().enumerate().filter(|(_, (n, _))| n != baseline) {
            let auc: Vec<f64> = runs.iter().map(|r| r.auc).collect();
            writeln!(md, "| {name} | {}", difference_of(&auc, &base_auc, None, 28 + i as u64))?;
        }
    }
    writeln!(md, "\nPer seed (AUC / final eval return / late training return / chance line):\n")?;
    for (name, runs) in arms {
        let cells: Vec<String> = runs
            .iter()
            .map(|r| {
                format!(
                    "s{}: {:.1} / {:.1} / {} / {}",
                    r.seed,
                    r.auc,
                    r.final_return,
                    r.final_train_return.map_or("—".into(), |v| format!("{v:.1}")),
                    r.chance.map_or("—".into(), |v| format!("{v:.1}"))
                )
            })
            .collect();
        writeln!(md, "- **{name}**: {}", cells.join("; "))?;
    }
    Ok(())
}

fn e2(e: &Estimate) -> String {
    e.to_text(2)
}

/// Takes a finished run back from where a comparison kept it (`from`, e.g. committed under
/// `results/` by an earlier session) into its run folder `to`, when `to` is not finished and has
/// no checkpoint to resume: its [`KEPT_TABLES`] are copied (atomically), so the run is not
/// trained again and the report reads it as before. `finished` says whether a folder holds a
/// finished run (SVG(0): `run.json`'s flag; V-trace: a `summary.json`). Returns whether it did.
pub fn restore_run(from: &Path, to: &Path, finished: fn(&Path) -> bool) -> anyhow::Result<bool> {
    if finished(to) || !finished(from) || to.join("checkpoint.bin").exists() {
        return Ok(false);
    }
    std::fs::create_dir_all(to).with_context(|| format!("creating {}", to.display()))?;
    for file in KEPT_TABLES.into_iter().filter(|f| from.join(f).exists()) {
        crate::spec::atomic::atomic_copy(&from.join(file), &to.join(file))
            .with_context(|| format!("restoring {}", from.join(file).display()))?;
    }
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::{VtraceHeading, VtraceSeed, p_floor_note, vtrace_chance, vtrace_section};
    use std::path::Path;

    fn seed(seed: u64, late_return: f64, chance: Option<f64>) -> VtraceSeed {
        VtraceSeed { seed, auc: late_return, final_return: late_return, late_return, final_train_return: None, chance }
    }

    #[test]
    fn a_vtrace_report_states_each_seeds_chance_line_and_each_arms_late_return_against_it() {
        let arms = vec![
            ("uniform".to_string(), vec![seed(0, 4.0, Some(3.0)), seed(1, 2.0, Some(1.0))]),
            // The second arm lacks seed 0's 0-step evaluation: seed 0's line comes from the first arm.
            ("vector".to_string(), vec![seed(1, 5.0, Some(1.0)), seed(0, 6.0, None)]),
        ];
        assert_eq!(vtrace_chance(&arms), vec![(0, 3.0), (1, 1.0)]);
        let heading = VtraceHeading {
            name: "t",
            actions: 648,
            task: Path::new("t.toml"),
            env_steps: 100,
            eval_every: 10,
            eval_episodes: 4,
        };
        let mut md = String::new();
        vtrace_section(&mut md, &heading, &arms, "uniform").unwrap();
        // IQM of {4, 2} = 3, mean chance 2: +1.00; the vector arm has a seed without one: no value.
        assert!(md.contains("| uniform | 2 |") && md.contains("| +1.00 |"), "{md}");
        assert!(md.contains("s0: 3.00, s1: 1.00; mean 2.00."), "{md}");
        let vector_row = md.lines().find(|l| l.starts_with("| vector | 2 |")).unwrap();
        assert!(vector_row.ends_with("| — |"), "{vector_row}");
    }

    #[test]
    fn the_p_floor_is_printed_so_that_a_small_floor_does_not_read_as_zero() {
        // 2 / C(10, 5) = 0.0079; 2 / C(20, 10) = 1.08e-5, which four decimals print as 0.0000.
        assert!(p_floor_note(5, 5).contains("smallest possible p is 0.0079."), "{}", p_floor_note(5, 5));
        assert!(p_floor_note(10, 10).contains("smallest possible p is 1.1e-5."), "{}", p_floor_note(10, 10));
        assert_eq!(p_floor_note(0, 5), "");
    }
}
