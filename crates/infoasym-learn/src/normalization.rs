//! Running observation normalisation (`agent.normalize_observations`), as in SimBa, BRO and MR.Q:
//! every observation an actor receives updates a running mean and variance per input; networks
//! read clip((x − mean) / √(var + ε), ±10).
//!
//! The replay stores raw observations, so a batch is always normalised with the statistics of
//! the moment it is used, and actors use the statistics of their snapshot. The statistics are
//! accumulated in f64 (Welford) in the order the trainer sees observations, so a run stays
//! deterministic and a checkpoint (which stores them exactly) resumes to the same numbers.
//! Published defaults freeze them into their manifest (`normalization.kind = "affine"`).

use infoasym_spec::{Affine, Selector, SpecError};
use serde::{Deserialize, Serialize};

/// Inputs are clipped to this many standard deviations (Stable-Baselines3's `VecNormalize`).
pub const CLIP: f32 = 10.0;
/// Added to the variance before the square root, so a constant input maps to 0, not NaN.
pub const EPSILON: f64 = 1e-8;

/// Per-input running mean and variance over every observation seen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunningMeanStd {
    count: u64,
    mean: Vec<f64>,
    m2: Vec<f64>,
}

impl RunningMeanStd {
    /// No observations yet, `dim` inputs.
    pub fn new(dim: usize) -> Self {
        RunningMeanStd { count: 0, mean: vec![0.0; dim], m2: vec![0.0; dim] }
    }

    /// Observations seen.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Adds one observation (Welford's update).
    pub fn observe(&mut self, x: &[f32]) {
        self.count += 1;
        let n = self.count as f64;
        for ((m, m2), &v) in self.mean.iter_mut().zip(self.m2.iter_mut()).zip(x) {
            let d = f64::from(v) - *m;
            *m += d / n;
            *m2 += d * (f64::from(v) - *m);
        }
    }

    /// The normalisation these statistics define now; the identity (clipped) before the first
    /// observation.
    pub fn affine(&self) -> Affine {
        let n = self.count.max(1) as f64;
        let scale = if self.count == 0 {
            vec![1.0; self.mean.len()]
        } else {
            self.m2.iter().map(|m2| (1.0 / (m2 / n + EPSILON).sqrt()) as f32).collect()
        };
        Affine { shift: self.mean.iter().map(|&m| m as f32).collect(), scale, clip: CLIP }
    }
}

/// What one network reads: its information set's groups, then (optionally) its normalisation.
#[derive(Debug, Clone, PartialEq)]
pub struct NetworkInput {
    /// The groups, in layout order.
    pub selector: Selector,
    /// Applied to the selected vector; `None` reads raw observations.
    pub normalization: Option<Affine>,
}

impl NetworkInput {
    /// Raw (unnormalised) input.
    pub fn raw(selector: Selector) -> Self {
        NetworkInput { selector, normalization: None }
    }

    /// Width of the network's input (≥ 1: an empty information set reads a constant 1).
    pub fn dim(&self) -> usize {
        self.selector.dim().max(1)
    }

    /// Appends the network's input for the full observation `obs` to `out`.
    pub fn write(&self, obs: &[f32], out: &mut Vec<f32>) -> Result<(), SpecError> {
        if self.selector.dim() == 0 {
            out.push(1.0);
            return Ok(());
        }
        let start = out.len();
        self.selector.select_into(obs, out)?;
        if let Some(norm) = &self.normalization {
            norm.apply(&mut out[start..]);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn running_statistics_match_the_two_pass_formula() {
        let xs: [[f32; 2]; 4] = [[1.0, 10.0], [2.0, 10.0], [4.0, 10.0], [9.0, 10.0]];
        let mut rms = RunningMeanStd::new(2);
        for x in &xs {
            rms.observe(x);
        }
        let a = rms.affine();
        let mean = 4.0f64;
        let var = xs.iter().map(|x| (f64::from(x[0]) - mean).powi(2)).sum::<f64>() / 4.0;
        assert!((f64::from(a.shift[0]) - mean).abs() < 1e-6);
        assert!((f64::from(a.scale[0]) - 1.0 / (var + EPSILON).sqrt()).abs() < 1e-6);
        // A constant input is shifted to exactly 0 (and clipped, not infinite, if it ever moves).
        let mut x = [4.0, 10.0];
        a.apply(&mut x);
        assert_eq!(x[1], 0.0);
        let mut y = [4.0, 11.0];
        a.apply(&mut y);
        assert_eq!(y[1], CLIP);
    }

    #[test]
    fn no_observations_is_the_identity() {
        let mut x = [0.5, -3.0];
        RunningMeanStd::new(2).affine().apply(&mut x);
        assert_eq!(x, [0.5, -3.0]);
    }
}
