//! Comparison specs (`tasks/experiments/compare_*.toml`): one base experiment, an optional
//! transfer task, seeds, and variants that differ in the regulariser and the default policy.
//! [`ComparisonSpec::plan`] writes one resolved experiment file per variant into the output
//! folder and lists the runs still to train as [`TrainJob`]s; [`summarise`] reads the finished
//! runs back into the report's numbers (final return, success, steps to threshold).

use crate::experiment::ExperimentSpec;
use crate::pipeline::TrainJob;
use anyhow::{Context, bail};
use infoasym_learn::run::metrics::{MetricsLog, MetricsRow};
use infoasym_learn::{DefaultMode, Regularization};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// A comparison file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComparisonSpec {
    /// Base experiment, relative to this file.
    pub experiment: PathBuf,
    /// Task file overriding the experiment's (relative to this file), e.g. the transfer target.
    #[serde(default)]
    pub task: Option<PathBuf>,
    /// Seeds, the same for every variant.
    pub seeds: Vec<u64>,
    /// Return threshold for "env steps to threshold".
    pub threshold: f32,
    /// Rounds averaged for the final return.
    #[serde(default = "default_final_rounds")]
    pub final_rounds: usize,
    /// Rounds in the trailing moving average the figures draw (1: raw rounds). Sparse tasks
    /// give a return of 0 or a reward per round, which unsmoothed is noise over noise.
    #[serde(default = "default_smooth_rounds")]
    pub smooth_rounds: usize,
    /// The variant the others are compared with (AUC difference, U test); the first when omitted.
    #[serde(default)]
    pub baseline: Option<String>,
    /// An ordering to test, best arm first (e.g. the paper's MB-box > MB-proprio > GTT >
    /// scratch): `summary.md` gives each adjacent pair's AUC difference, interval and U test.
    #[serde(default)]
    pub ordering: Vec<String>,
    /// The decision rule, stated before the runs (copied into `summary.md`).
    #[serde(default)]
    pub decision: Option<String>,
    /// Chance lines: zoo defaults (`name@version`) that act alone, mean actions, with no
    /// training, on the very episode list every run is evaluated on (`run.eval_seed` and
    /// `run.eval_episodes` of the base experiment with the first variant's overrides). What a default scores by itself is what a
    /// frozen arm starts from; each is drawn as a flat line in the figures and is a row of the
    /// summary, so an arm's gain is read against it rather than against zero.
    #[serde(default)]
    pub chance: Vec<String>,
    /// Variants.
    #[serde(rename = "variant")]
    pub variants: Vec<Variant>,
    /// The folder the spec was read from (paths resolve against it).
    #[serde(skip)]
    pub base: PathBuf,
}

fn default_final_rounds() -> usize {
    5
}

fn default_smooth_rounds() -> usize {
    10
}

/// Trailing moving average over up to `window` values (fewer at the start), so the curve keeps
/// its length and its first point.
pub fn trailing_mean(values: &[f32], window: usize) -> Vec<f32> {
    let w = window.max(1);
    let mut sum = 0.0f64;
    values
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            sum += f64::from(v);
            if i >= w {
                sum -= f64::from(values[i - w]);
            }
            (sum / (i + 1).min(w) as f64) as f32
        })
        .collect()
}

/// One variant: the base experiment with a different regulariser and/or default policy.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variant {
    /// Name of the variant (run folders are `<name>-seed<S>`).
    pub name: String,
    /// Regularisation scheme overriding the experiment's.
    #[serde(default)]
    pub regularization: Option<Regularization>,
    /// A zoo reference to regularise towards.
    #[serde(default)]
    pub default: Option<String>,
    /// How the default is used (`frozen`, `finetune`; `learned` / `expert` without a reference).
    #[serde(default)]
    pub default_mode: Option<DefaultMode>,
    /// Agent settings overriding the base experiment's (`agent = { target_kl = 2.0 }`): any
    /// field of the experiment's `[agent]` table, checked as the experiment is.
    #[serde(default)]
    pub agent: Option<toml::Table>,
    /// Run settings overriding the base experiment's (`run = { env_steps_per_update = 2 }`).
    #[serde(default)]
    pub run: Option<toml::Table>,
}

/// The base experiment with a variant's `agent` / `run` tables laid over its own (field by
/// field), then read back as an experiment, so an unknown or ill-typed field is an error naming
/// the variant and the field.
fn with_overrides(exp: &ExperimentSpec, v: &Variant) -> anyhow::Result<ExperimentSpec> {
    if v.agent.is_none() && v.run.is_none() {
        return Ok(exp.clone());
    }
    let mut table = toml::Table::try_from(exp).context("serialising the base experiment")?;
    for (key, over) in [("agent", &v.agent), ("run", &v.run)] {
        let Some(over) = over else { continue };
        let section = table.entry(key).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        let toml::Value::Table(section) = section else { bail!("base experiment: `{key}` is not a table") };
        for (k, val) in over {
            section.insert(k.clone(), val.clone());
        }
    }
    let e: ExperimentSpec =
        table.try_into().map_err(|e: toml::de::Error| anyhow::anyhow!("agent/run overrides: {}", e.message()))?;
    Ok(e)
}

impl ComparisonSpec {
    /// Reads and checks a comparison file (seeds and variants present, names unique, a default
    /// reference exactly when the mode loads one).
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let mut spec: ComparisonSpec =
            toml::from_str(&text).with_context(|| format!("malformed comparison file {}", path.display()))?;
        if spec.seeds.is_empty() || spec.variants.is_empty() {
            bail!("{}: `seeds` and `variant` must not be empty", path.display());
        }
        for (i, v) in spec.variants.iter().enumerate() {
            // The name becomes the run folders `<name>-seed<S>` under `--out`.
            infoasym_spec::names::check_name("variant name", &v.name)
                .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
            if spec.variants[..i].iter().any(|w| w.name == v.name) {
                bail!("{}: variant name {:?} is used twice", path.display(), v.name);
            }
            // A variant's own reference needs a mode that loads it; a loading mode without a
            // reference may take the base experiment's (checked when the plan resolves it).
            let loads = matches!(v.default_mode, Some(DefaultMode::Frozen | DefaultMode::Finetune));
            if v.default.is_some() && !loads {
                bail!(
                    "{}: variant {}: `default` (a zoo reference) needs `default_mode = \"frozen\"|\"finetune\"`",
                    path.display(),
                    v.name
                );
            }
        }
        if let Some(b) = &spec.baseline
            && !spec.variants.iter().any(|v| &v.name == b)
        {
            bail!("{}: baseline {b:?} is not one of the variants", path.display());
        }
        if let Some(o) = spec.ordering.iter().find(|o| !spec.variants.iter().any(|v| &v.name == *o)) {
            bail!("{}: ordering names {o:?}, which is not one of the variants", path.display());
        }
        for reference in &spec.chance {
            infoasym_zoo::Reference::parse(reference)
                .map_err(|e| anyhow::anyhow!("{}: chance line {reference:?}: {e}", path.display()))?;
        }
        if spec.ordering.len() == 1 {
            bail!("{}: ordering needs at least two arms (best first)", path.display());
        }
        spec.base = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        Ok(spec)
    }

    /// The base experiment with the comparison's task, its task path made absolute.
    fn base_experiment(&self) -> anyhow::Result<ExperimentSpec> {
        let exp_path = self.base.join(&self.experiment);
        let mut exp = ExperimentSpec::load(&exp_path)?.experiment;
        let task = match &self.task {
            Some(task) => self.base.join(task),
            None => exp_path.parent().unwrap_or(Path::new(".")).join(&exp.task),
        };
        exp.task = std::fs::canonicalize(&task).with_context(|| format!("task file {}", task.display()))?;
        Ok(exp)
    }

    /// The base experiment with variant `v`'s overrides, regulariser and default, validated.
    fn variant_experiment(&self, exp: &ExperimentSpec, v: &Variant) -> anyhow::Result<ExperimentSpec> {
        let mut e = with_overrides(exp, v)?;
        if let Some(r) = v.regularization {
            e.agent.regularization = r;
        }
        if let Some(mode) = v.default_mode {
            e.agent.default_mode = mode;
        }
        // The variant's own reference, else the base experiment's when the variant's mode loads
        // one (a top-level `default = …` is every loading variant's default); a variant whose
        // mode loads none (a baseline, a learned default) runs without it.
        let loads = matches!(e.agent.default_mode, DefaultMode::Frozen | DefaultMode::Finetune)
            && e.agent.regularization.uses_default();
        e.default = match (&v.default, loads) {
            (Some(own), _) => Some(own.clone()),
            (None, true) => exp.default.clone(),
            (None, false) => None,
        };
        if loads && e.default.is_none() {
            bail!(
                "default_mode {:?} needs a pretrained default: set `default = \"name@version\"` in the variant or in the base experiment",
                e.agent.default_mode
            );
        }
        e.validate().map_err(|err| anyhow::anyhow!("{err}"))?;
        Ok(e)
    }

    /// Writes `<out>/<variant>.toml` (the base experiment with the variant's regulariser and
    /// default) for every variant and returns the runs not yet finished (seed by seed), resuming
    /// those with a checkpoint. `steps` overrides every run's budget; `registry` resolves the
    /// defaults. Every variant is checked before anything is written: one error lists every
    /// variant whose overrides or settings are refused. [`ComparisonSpec::check`] then checks
    /// what only loading can (defaults against the task).
    pub fn plan(&self, out: &Path, steps: Option<u64>, registry: &str) -> anyhow::Result<Vec<TrainJob>> {
        let exp = self.base_experiment()?;
        let mut problems = Vec::new();
        let mut experiments = Vec::new();
        for v in &self.variants {
            match self.variant_experiment(&exp, v) {
                Ok(e) => experiments.push(e),
                Err(err) => problems.push(format!("variant {}: {err:#}", v.name)),
            }
        }
        self.refuse_if_any(&problems)?;
        std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
        let mut jobs = Vec::new();
        for (v, e) in self.variants.iter().zip(experiments) {
            let spec_path = out.join(format!("{}.toml", v.name));
            infoasym_spec::atomic::atomic_write(&spec_path, toml::to_string(&e)?.as_bytes())
                .with_context(|| format!("writing {}", spec_path.display()))?;
            for &seed in &self.seeds {
                let dir = self.run_dir(out, v, seed);
                let done = infoasym_learn::run::folder::read_run_info(&dir).map(|i| i.finished).unwrap_or(false);
                if !done {
                    jobs.push(TrainJob {
                        out: Some(dir.clone()),
                        seed: Some(seed),
                        steps,
                        resume: dir.join("checkpoint.bin").exists(),
                        registry: registry.into(),
                        ..TrainJob::new(spec_path.clone())
                    });
                }
            }
        }
        // Seed by seed across the variants (seed 0 of every arm, then seed 1, …): a comparison
        // cut short by the end of a session then has the same seeds in every arm.
        let position = |j: &TrainJob| self.seeds.iter().position(|&s| Some(s) == j.seed).unwrap_or(usize::MAX);
        jobs.sort_by_key(position);
        Ok(jobs)
    }

    /// Prepares one run of every variant among `jobs` as training would — experiment and task
    /// loaded, flags applied, the default resolved in the registry and checked against the task
    /// (walker, spec version, observation groups, architecture) — without training or writing
    /// anything; one error lists every variant that would fail, so a typo in the last variant does
    /// not cost the earlier variants' compute.
    pub fn check(&self, jobs: &[TrainJob]) -> anyhow::Result<()> {
        let mut problems = Vec::new();
        let mut seen = std::collections::BTreeSet::new();
        for job in jobs {
            if !seen.insert(job.experiment.clone()) {
                continue;
            }
            if let Err(err) = job.prepare() {
                let name = job.experiment.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
                problems.push(format!("variant {name}: {err:#}"));
            }
        }
        self.refuse_if_any(&problems)?;
        Ok(())
    }

    /// Takes finished runs back from a comparison's kept results (`compare --results DIR`, e.g.
    /// committed under `results/` by an earlier session) wherever `out` lacks them: their
    /// `run.json`, `eval.csv` and `metrics.csv` are copied into the run folder, so the run is not
    /// trained again and the report reads it as before. Unfinished runs kept nothing to resume
    /// from (checkpoints are never kept) and are left to train. Returns how many were restored.
    pub fn restore_kept(&self, out: &Path, kept: &Path) -> anyhow::Result<usize> {
        let mut restored = 0;
        for v in &self.variants {
            for &seed in &self.seeds {
                let dir = self.run_dir(out, v, seed);
                let from = kept.join(dir.file_name().unwrap_or_default());
                let finished =
                    |d: &Path| infoasym_learn::run::folder::read_run_info(d).map(|i| i.finished).unwrap_or(false);
                if !crate::report::restore_run(&from, &dir, finished)? {
                    continue;
                }
                restored += 1;
            }
        }
        Ok(restored)
    }

    /// One error listing every problem found, or nothing when there is none.
    fn refuse_if_any(&self, problems: &[String]) -> anyhow::Result<()> {
        if problems.is_empty() {
            return Ok(());
        }
        bail!("{}: {} problem(s), nothing trained:\n  {}", self.base.display(), problems.len(), problems.join("\n  "))
    }

    /// The run folder of `variant` and `seed`.
    pub fn run_dir(&self, out: &Path, variant: &Variant, seed: u64) -> PathBuf {
        out.join(format!("{}-seed{seed}", variant.name))
    }
}

/// A variant's numbers over its seeds.
#[derive(Debug, Clone)]
pub struct VariantSummary {
    /// Variant name.
    pub name: String,
    /// Final return (mean of the last `final_rounds` rounds), mean over seeds.
    pub final_mean: f32,
    /// ... and its standard deviation over seeds.
    pub final_sd: f32,
    /// Success rate over the last `final_rounds` rounds, mean over seeds.
    pub success: f32,
    /// Per seed: env steps when the 3-round moving average of the training return first reached
    /// the threshold (env steps, not learner transitions, so that it reads on the same axis as
    /// the evaluation curves).
    pub steps_to_threshold: Vec<Option<u64>>,
    /// Per seed: the metric rows.
    pub curves: Vec<Vec<MetricsRow>>,
}

/// Mean and sample standard deviation.
pub fn mean_sd(v: &[f32]) -> (f32, f32) {
    let n = v.len().max(1) as f32;
    let m = v.iter().sum::<f32>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f32>() / (n - 1.0).max(1.0);
    (m, var.sqrt())
}

/// Reads every variant's finished runs under `out`.
pub fn summarise(spec: &ComparisonSpec, out: &Path) -> anyhow::Result<Vec<VariantSummary>> {
    let tail_mean = |c: &[MetricsRow], f: fn(&MetricsRow) -> f32| {
        let tail = &c[c.len().saturating_sub(spec.final_rounds)..];
        tail.iter().map(f).sum::<f32>() / tail.len().max(1) as f32
    };
    let mut summaries = Vec::new();
    for v in &spec.variants {
        let curves = spec
            .seeds
            .iter()
            .map(|&s| spec.run_dir(out, v, s))
            .filter(|d| d.join("metrics.jsonl").exists() || d.join("metrics.csv").exists())
            .map(|d| MetricsLog::read(&d))
            .collect::<Result<Vec<_>, _>>()?;
        let finals: Vec<f32> = curves.iter().map(|c| tail_mean(c, |r| r.episode_return)).collect();
        let success: Vec<f32> = curves.iter().map(|c| tail_mean(c, |r| r.success_rate)).collect();
        let steps_to_threshold = curves
            .iter()
            .map(|c| {
                (2..c.len())
                    .find(|&i| {
                        (c[i].episode_return + c[i - 1].episode_return + c[i - 2].episode_return) / 3.0
                            >= spec.threshold
                    })
                    .map(|i| c[i].env_steps)
            })
            .collect();
        let (final_mean, final_sd) = mean_sd(&finals);
        summaries.push(VariantSummary {
            name: v.name.clone(),
            final_mean,
            final_sd,
            success: mean_sd(&success).0,
            steps_to_threshold,
            curves,
        });
    }
    Ok(summaries)
}

/// What one run of a comparison measured, from its `eval.csv` and `metrics.csv` (the per-seed
/// table of `summary.md`). Evaluation fields are NaN / `None` for runs without evaluations.
#[derive(Debug, Clone)]
pub struct SeedStats {
    /// The run's seed.
    pub seed: u64,
    /// Env steps the run has reached.
    pub env_steps: u64,
    /// Whether the run has finished its budget.
    pub finished: bool,
    /// Area under the evaluation success curve over [0, budget] (trapezoids; normalised by the
    /// budget, so 1 is success from the first step; an unfinished run counts up to where it is,
    /// normalised by the same budget).
    pub auc: f64,
    /// Env steps at the first evaluation with success ≥ 0.5 (`None`: not by the budget).
    pub steps_to_half: Option<u64>,
    /// Env steps at the first training episode with a success.
    pub first_success: Option<u64>,
    /// Training episodes with a success, in all.
    pub successes: u64,
    /// ... in the first 20k env steps.
    pub successes_20k: u64,
    /// Distance walked per evaluation episode at the first evaluation at or after 10k env steps.
    pub distance_10k: f64,
    /// KL[π‖π0] per step in the last evaluation.
    pub final_kl: f64,
    /// Mean evaluation return of the last three evaluations.
    pub final_return: f64,
    /// Mean evaluation success of the last three evaluations.
    pub final_success: f64,
    /// The evaluation rows.
    pub evals: Vec<infoasym_learn::run::evaluation::EvalRow>,
    /// The policy's σ over training, (env steps, σ), from each round's mean H(π): the geometric
    /// mean over the action dimensions of a diagonal Gaussian with that entropy,
    /// σ = exp(H/d − ½ ln 2πe) — what shows whether an entropy baseline sits at σ_max.
    pub sigma: Vec<(u64, f64)>,
    /// The last σ of [`SeedStats::sigma`] (NaN without one).
    pub final_sigma: f64,
}

/// Per-seed statistics of one run folder (`budget` in env steps, `actors` per round).
pub fn seed_stats(dir: &Path, seed: u64, budget: u64, actors: usize) -> anyhow::Result<SeedStats> {
    let rows = MetricsLog::read(dir)?;
    let evals =
        if dir.join("eval.csv").exists() { infoasym_learn::run::evaluation::EvalLog::read(dir)? } else { Vec::new() };
    let info = infoasym_learn::run::folder::read_run_info(dir).ok();
    let finished = info.as_ref().is_some_and(|i| i.finished);
    let sigma: Vec<(u64, f64)> = match info.as_ref().map(|i| i.policy_arch.action_dim).filter(|&d| d > 0) {
        Some(d) => rows
            .iter()
            .filter(|r| r.policy_entropy.is_finite() && r.learner_steps > 0)
            .map(|r| (r.env_steps, sigma_of_entropy(f64::from(r.policy_entropy), d)))
            .collect(),
        None => Vec::new(),
    };
    let env_steps = rows.last().map_or(0, |r| r.env_steps);
    let successes_in = |until: u64| -> u64 {
        rows.iter().filter(|r| r.env_steps <= until).map(|r| (r.success_rate * actors as f32).round() as u64).sum()
    };
    let mut auc = 0.0;
    for w in evals.windows(2) {
        let (x0, x1) = (w[0].env_steps.min(budget) as f64, w[1].env_steps.min(budget) as f64);
        auc += (x1 - x0) * f64::from(w[0].outcome.success_rate + w[1].outcome.success_rate) / 2.0;
    }
    let tail = &evals[evals.len().saturating_sub(crate::report::LATE_EVALS)..];
    let tail_mean = |f: fn(&infoasym_learn::run::evaluation::EvalRow) -> f32| -> f64 {
        if tail.is_empty() { f64::NAN } else { tail.iter().map(|r| f64::from(f(r))).sum::<f64>() / tail.len() as f64 }
    };
    Ok(SeedStats {
        seed,
        env_steps,
        finished,
        auc: if evals.len() >= 2 { auc / budget.max(1) as f64 } else { f64::NAN },
        steps_to_half: evals.iter().find(|r| r.outcome.success_rate >= 0.5).map(|r| r.env_steps),
        first_success: rows.iter().find(|r| r.success_rate > 0.0).map(|r| r.env_steps),
        successes: successes_in(u64::MAX),
        successes_20k: successes_in(20_000),
        distance_10k: evals
            .iter()
            .find(|r| r.env_steps >= 10_000)
            .map_or(f64::NAN, |r| f64::from(r.outcome.mean_distance)),
        final_kl: evals.last().map_or(f64::NAN, |r| f64::from(r.outcome.mean_kl)),
        final_return: tail_mean(|r| r.outcome.mean_return),
        final_success: tail_mean(|r| r.outcome.success_rate),
        evals,
        final_sigma: sigma.last().map_or(f64::NAN, |s| s.1),
        sigma,
    })
}

/// The σ of a `d`-dimensional diagonal Gaussian with entropy `h` nats (the geometric mean of its
/// σᵢ): H = Σᵢ (½ ln 2πe + ln σᵢ).
pub fn sigma_of_entropy(h: f64, d: usize) -> f64 {
    (h / d as f64 - 0.5 * (2.0 * std::f64::consts::PI * std::f64::consts::E).ln()).exp()
}

/// Every started run of every variant: `(variant, per-seed statistics)`; seeds whose run has
/// not started are left out (a comparison may be reported part way).
pub fn seed_table(spec: &ComparisonSpec, out: &Path) -> anyhow::Result<Vec<(String, Vec<SeedStats>)>> {
    let mut table = Vec::new();
    for v in &spec.variants {
        let vexp = ExperimentSpec::load(&out.join(format!("{}.toml", v.name)))?.experiment;
        let mut seeds = Vec::new();
        for &s in &spec.seeds {
            let dir = spec.run_dir(out, v, s);
            if dir.join("metrics.jsonl").exists() || dir.join("metrics.csv").exists() {
                let budget = infoasym_learn::run::folder::read_run_info(&dir)
                    .map(|i| i.run.budget().env_steps)
                    .unwrap_or(vexp.run.budget().env_steps);
                seeds.push(seed_stats(&dir, s, budget, vexp.run.actors)?);
            }
        }
        table.push((v.name.clone(), seeds));
    }
    Ok(table)
}

#[cfg(test)]
mod tests {

    #[test]
    fn a_gaussians_sigma_comes_back_from_its_entropy() {
        // The pilot's targets: H = 8 (½ ln 2πe + ln σ) = 4.02 / 7.26 / 9.57 nats for σ 0.4 / 0.6 / 0.8.
        let h = |sigma: f64| 8.0 * (0.5 * (2.0 * std::f64::consts::PI * std::f64::consts::E).ln() + sigma.ln());
        for sigma in [0.4, 0.6, 0.8, 1.0] {
            assert!((sigma_of_entropy(h(sigma), 8) - sigma).abs() < 1e-12);
        }
        assert!((sigma_of_entropy(7.26, 8) - 0.6).abs() < 1e-3);
    }
    use super::{sigma_of_entropy, trailing_mean};

    #[test]
    fn trailing_mean_averages_the_last_window_values() {
        assert_eq!(trailing_mean(&[0.0, 2.0, 4.0, 6.0, 8.0], 2), vec![0.0, 1.0, 3.0, 5.0, 7.0]);
        assert_eq!(trailing_mean(&[0.0, 3.0, 6.0], 10), vec![0.0, 1.5, 3.0]);
        assert_eq!(trailing_mean(&[1.0, 5.0], 1), vec![1.0, 5.0]);
        assert!(trailing_mean(&[], 3).is_empty());
    }
}

/// What a zoo default scores acting alone on a comparison's evaluation episodes: the chance
/// line its frozen arm starts from.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ChanceLine {
    /// The default, `name@version` as resolved.
    pub reference: String,
    /// Episodes (the base experiment's `run.eval_episodes`).
    pub episodes: usize,
    /// Their base seed (`run.eval_seed`).
    pub seed: u64,
    /// Success rate with mean actions.
    pub success_rate: f32,
    /// Mean return.
    pub mean_return: f32,
    /// Distance walked per episode, metres.
    pub mean_distance: f32,
}

impl ComparisonSpec {
    /// Evaluates every default of `chance` alone (mean actions, no training) on the base
    /// experiment's task and evaluation episodes, through the same evaluator as every run's
    /// `eval.csv`; resolved in `registry`. Empty when the spec names none.
    pub fn chance_lines(&self, registry: &str) -> anyhow::Result<Vec<ChanceLine>> {
        use infoasym_learn::run::evaluation::Evaluate;
        if self.chance.is_empty() {
            return Ok(Vec::new());
        }
        // The episode list the runs are evaluated on: the first variant's (variants may override
        // `run.eval_episodes`; the seed is shared unless one overrides it too).
        let base = self.base_experiment()?;
        let exp = match self.variants.first() {
            Some(v) => self.variant_experiment(&base, v)?,
            None => base,
        };
        let task = infoasym_envs::TaskSpec::load(&exp.task)?;
        let reg = crate::defaults::Registry::open(registry, &None)?;
        let (episodes, seed) = (exp.run.eval_episodes(), exp.run.eval_seed());
        let mut out = Vec::new();
        for reference in &self.chance {
            let rel = reg
                .load(&infoasym_zoo::Reference::parse(reference)?)
                .with_context(|| format!("chance line {reference}"))?;
            let actor = crate::release::gaussian::default_actor(&rel, &task)
                .with_context(|| format!("chance line {reference} on {}", exp.task.display()))?;
            let mut evaluator = crate::evaluation::TaskEvaluator { spec: task.clone(), episodes, seed };
            let o = evaluator.evaluate(&actor, None).map_err(|e| anyhow::anyhow!("chance line {reference}: {e}"))?;
            out.push(ChanceLine {
                reference: format!("{}@{}", rel.release.name, rel.release.version),
                episodes,
                seed,
                success_rate: o.success_rate,
                mean_return: o.mean_return,
                mean_distance: o.mean_distance,
            });
        }
        Ok(out)
    }
}
