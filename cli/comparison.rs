//! Comparison specs (`tasks/experiments/compare_*.toml`): one base experiment, an optional
//! transfer task, seeds, and variants that differ in the regulariser and the default policy.
//! [`ComparisonSpec::plan`] writes one resolved experiment file per variant into the output
//! folder and lists the runs still to train as [`TrainJob`]s; [`summarise`] reads the finished
//! runs back into the report's numbers (final return, success, steps to threshold).

use crate::experiment::ExperimentSpec;
use crate::pipeline::TrainJob;
use anyhow::{Context, bail};
use infoasym_learn::metrics::{MetricsLog, MetricsRow};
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
    /// Return threshold for "transitions to threshold".
    pub threshold: f32,
    /// Rounds averaged for the final return.
    #[serde(default = "default_final_rounds")]
    pub final_rounds: usize,
    /// Rounds in the trailing moving average the figures draw (1: raw rounds). Sparse tasks
    /// give a return of 0 or a reward per round, which unsmoothed is noise over noise.
    #[serde(default = "default_smooth_rounds")]
    pub smooth_rounds: usize,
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
            if spec.variants[..i].iter().any(|w| w.name == v.name) {
                bail!("{}: variant name {:?} is used twice", path.display(), v.name);
            }
            let loads = matches!(v.default_mode, Some(DefaultMode::Frozen | DefaultMode::Finetune));
            if loads != v.default.is_some() {
                bail!(
                    "{}: variant {}: `default` (a zoo reference) and `default_mode = \"frozen\"|\"finetune\"` go together",
                    path.display(),
                    v.name
                );
            }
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

    /// Writes `<out>/<variant>.toml` (the base experiment with the variant's regulariser and
    /// default) for every variant and returns the runs not yet finished, resuming those with a
    /// checkpoint. `steps` overrides every run's budget; `registry` resolves the defaults.
    pub fn plan(&self, out: &Path, steps: Option<u64>, registry: &str) -> anyhow::Result<Vec<TrainJob>> {
        let exp = self.base_experiment()?;
        std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
        let mut jobs = Vec::new();
        for v in &self.variants {
            let mut e = exp.clone();
            if let Some(r) = v.regularization {
                e.agent.regularization = r;
            }
            if let Some(mode) = v.default_mode {
                e.agent.default_mode = mode;
            }
            e.default = v.default.clone();
            let spec_path = out.join(format!("{}.toml", v.name));
            std::fs::write(&spec_path, toml::to_string(&e)?)
                .with_context(|| format!("writing {}", spec_path.display()))?;
            for &seed in &self.seeds {
                let dir = self.run_dir(out, v, seed);
                let done = infoasym_learn::trainer::read_run_info(&dir).map(|i| i.finished).unwrap_or(false);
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
        Ok(jobs)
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
    /// Per seed: transitions processed when the 3-round moving average first reached the
    /// threshold.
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
        let curves =
            spec.seeds.iter().map(|&s| MetricsLog::read(&spec.run_dir(out, v, s))).collect::<Result<Vec<_>, _>>()?;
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
                    .map(|i| c[i].transitions_processed)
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

#[cfg(test)]
mod tests {
    use super::trailing_mean;

    #[test]
    fn trailing_mean_averages_the_last_window_values() {
        assert_eq!(trailing_mean(&[0.0, 2.0, 4.0, 6.0, 8.0], 2), vec![0.0, 1.0, 3.0, 5.0, 7.0]);
        assert_eq!(trailing_mean(&[0.0, 3.0, 6.0], 10), vec![0.0, 1.5, 3.0]);
        assert_eq!(trailing_mean(&[1.0, 5.0], 1), vec![1.0, 5.0]);
        assert!(trailing_mean(&[], 3).is_empty());
    }
}
