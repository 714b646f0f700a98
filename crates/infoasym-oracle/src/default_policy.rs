//! Learned default policies on an information set x^D.
//!
//! For fixed π, objective (3) is maximised over π0 by the occupancy-weighted average of π over
//! all states sharing x^D (eq. 4 — distillation of π into π0). Alternating "π ← optimum given
//! π0" (soft VI) with "π0 ← eq. 4" is coordinate ascent on (3): the objective never decreases.

use crate::soft_vi::{objective, soft_value_iteration, state_occupancy};
use crate::{OracleError, TabularMdp};
use serde::Serialize;

/// The closed-form optimal default (eq. 4), per class `[class][action]`.
///
/// Classes never visited under π get the uniform distribution (any choice is optimal there).
pub fn optimal_default(mdp: &TabularMdp, pi: &[f64], occupancy: &[f64]) -> Vec<f64> {
    let m = mdp.n_actions;
    let mut num = vec![0.0; mdp.n_classes * m];
    let mut den = vec![0.0; mdp.n_classes];
    for s in 0..mdp.n_states {
        let c = mdp.classes[s];
        den[c] += occupancy[s];
        for a in 0..m {
            num[c * m + a] += occupancy[s] * pi[s * m + a];
        }
    }
    for c in 0..mdp.n_classes {
        for a in 0..m {
            num[c * m + a] = if den[c] > 1e-300 { num[c * m + a] / den[c] } else { 1.0 / m as f64 };
        }
    }
    num
}

/// One iteration of the alternation.
#[derive(Debug, Clone, Serialize)]
pub struct AlternationStep {
    /// Iteration number (1-based).
    pub iteration: usize,
    /// L(π_k, π0_{k−1}) after the π step.
    pub objective_after_policy: f64,
    /// Occupancy-weighted mean KL[π_k ‖ π0_{k−1}] before the π0 step (per step): how far the
    /// policy still moves away from the default.
    pub kl_before_default_step: f64,
    /// L(π_k, π0_k) after the π0 step.
    pub objective_after_default: f64,
    /// Occupancy-weighted mean KL[π‖π0] after the π0 step (per step).
    pub expected_kl: f64,
}

/// The result of learning π0 alongside π.
#[derive(Debug, Clone)]
pub struct Alternation {
    /// Per-iteration record; objectives are non-decreasing.
    pub history: Vec<AlternationStep>,
    /// Final policy `[state][action]`.
    pub policy: Vec<f64>,
    /// Final default per state `[state][action]`.
    pub default: Vec<f64>,
    /// Final occupancy d(s).
    pub occupancy: Vec<f64>,
}

/// Alternates soft VI and eq. 4 for `iterations` rounds, starting from the uniform π0.
pub fn learn_default(mdp: &TabularMdp, alpha: f64, iterations: usize) -> Result<Alternation, OracleError> {
    let mut pi0 = mdp.uniform_policy();
    let mut history = Vec::with_capacity(iterations);
    let mut pi = pi0.clone();
    let mut d = state_occupancy(mdp, &pi)?;
    for iteration in 1..=iterations {
        let sol = soft_value_iteration(mdp, &pi0, alpha, 1e-12, 200_000)?;
        pi = sol.policy;
        let objective_after_policy = sol.objective;
        d = state_occupancy(mdp, &pi)?;
        let kl_before_default_step = crate::information::expected_kl(mdp, &pi, &pi0, &d);
        pi0 = mdp.expand_default(&optimal_default(mdp, &pi, &d));
        let objective_after_default = objective(mdp, &pi, &pi0, alpha)?;
        let expected_kl = crate::information::expected_kl(mdp, &pi, &pi0, &d);
        history.push(AlternationStep {
            iteration,
            objective_after_policy,
            kl_before_default_step,
            objective_after_default,
            expected_kl,
        });
    }
    Ok(Alternation { history, policy: pi, default: pi0, occupancy: d })
}
