//! Soft (KL-regularised) value iteration with a fixed default policy π0 (objective 1).
//!
//! V(s) = α log Σ_a π0(a|s) exp(Q(s,a)/α),  Q(s,a) = r(s,a) + γ Σ_s' P(s'|s,a) V(s'),
//! and the optimal policy is π(a|s) = π0(a|s) exp((Q(s,a) − V(s))/α). The Bellman operator is a
//! γ-contraction, so the iteration converges geometrically.

use crate::linalg::solve;
use crate::{OracleError, TabularMdp};

/// The optimum of objective (1) for a fixed π0.
#[derive(Debug, Clone)]
pub struct SoftSolution {
    /// Soft state values V*(s).
    pub values: Vec<f64>,
    /// Soft action values Q*(s,a).
    pub q: Vec<f64>,
    /// The optimal policy.
    pub policy: Vec<f64>,
    /// The objective Σ_s initial(s) V*(s).
    pub objective: f64,
    /// Iterations used.
    pub iterations: usize,
}

/// Runs soft value iteration until the sup-norm change is below `tol`.
pub fn soft_value_iteration(
    mdp: &TabularMdp,
    pi0: &[f64],
    alpha: f64,
    tol: f64,
    max_iter: usize,
) -> Result<SoftSolution, OracleError> {
    if !(alpha > 0.0 && alpha.is_finite()) {
        return Err(OracleError::Mdp(format!("alpha must be positive, got {alpha}")));
    }
    let (n, m) = (mdp.n_states, mdp.n_actions);
    let mut v = vec![0.0; n];
    let mut q = vec![0.0; n * m];
    let mut residual = f64::INFINITY;
    for it in 1..=max_iter {
        for s in 0..n {
            for a in 0..m {
                let ev: f64 = mdp.next(s, a).iter().zip(&v).map(|(p, x)| p * x).sum();
                q[mdp.sa(s, a)] = mdp.rewards[mdp.sa(s, a)] + mdp.gamma * ev;
            }
        }
        let new_v: Vec<f64> =
            (0..n).map(|s| soft_max(&q[s * m..(s + 1) * m], &pi0[s * m..(s + 1) * m], alpha)).collect();
        residual = new_v.iter().zip(&v).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        v = new_v;
        if residual < tol {
            let policy = greedy_soft_policy(&q, &v, pi0, alpha, n, m);
            let objective = mdp.initial.iter().zip(&v).map(|(p, x)| p * x).sum();
            return Ok(SoftSolution { values: v, q, policy, objective, iterations: it });
        }
    }
    Err(OracleError::NotConverged { method: "soft value iteration", iterations: max_iter, residual })
}

/// α log Σ_a π0(a) exp(q(a)/α), stable; actions with π0 = 0 are excluded.
fn soft_max(q: &[f64], pi0: &[f64], alpha: f64) -> f64 {
    let max = q.iter().zip(pi0).filter(|(_, p)| **p > 0.0).map(|(x, _)| *x).fold(f64::NEG_INFINITY, f64::max);
    let sum: f64 = q.iter().zip(pi0).filter(|(_, p)| **p > 0.0).map(|(x, p)| p * ((x - max) / alpha).exp()).sum();
    max + alpha * sum.ln()
}

fn greedy_soft_policy(q: &[f64], v: &[f64], pi0: &[f64], alpha: f64, n: usize, m: usize) -> Vec<f64> {
    let mut pi = vec![0.0; n * m];
    for s in 0..n {
        let row: Vec<f64> = (0..m).map(|a| pi0[s * m + a] * ((q[s * m + a] - v[s]) / alpha).exp()).collect();
        let total: f64 = row.iter().sum();
        for a in 0..m {
            pi[s * m + a] = row[a] / total;
        }
    }
    pi
}

/// Per-state KL[π(·|s) ‖ π0(·|s)] (0·log 0 = 0; +∞ where π puts mass where π0 has none).
pub fn kl_per_state(mdp: &TabularMdp, pi: &[f64], pi0: &[f64]) -> Vec<f64> {
    let m = mdp.n_actions;
    (0..mdp.n_states)
        .map(|s| {
            (0..m)
                .map(|a| {
                    let (p, q) = (pi[s * m + a], pi0[s * m + a]);
                    if p <= 0.0 {
                        0.0
                    } else if q <= 0.0 {
                        f64::INFINITY
                    } else {
                        p * (p / q).ln()
                    }
                })
                .sum()
        })
        .collect()
}

/// Regularised values of an arbitrary policy: V = r_π − α KL_π + γ P_π V (a linear solve).
pub fn evaluate(mdp: &TabularMdp, pi: &[f64], pi0: &[f64], alpha: f64) -> Result<Vec<f64>, OracleError> {
    let (n, m) = (mdp.n_states, mdp.n_actions);
    let kl = kl_per_state(mdp, pi, pi0);
    let mut a = vec![0.0; n * n];
    let mut b = vec![0.0; n];
    for s in 0..n {
        a[s * n + s] += 1.0;
        b[s] = -alpha * kl[s];
        for act in 0..m {
            let p = pi[s * m + act];
            b[s] += p * mdp.rewards[mdp.sa(s, act)];
            for (s2, t) in mdp.next(s, act).iter().enumerate() {
                a[s * n + s2] -= mdp.gamma * p * t;
            }
        }
    }
    solve(a, b, "policy evaluation")
}

/// The objective L(π, π0) = Σ_s initial(s) V^{π,π0}(s) (eq. 1 / eq. 3).
pub fn objective(mdp: &TabularMdp, pi: &[f64], pi0: &[f64], alpha: f64) -> Result<f64, OracleError> {
    let v = evaluate(mdp, pi, pi0, alpha)?;
    Ok(mdp.initial.iter().zip(&v).map(|(p, x)| p * x).sum())
}

/// Discounted state occupancy d(s) = Σ_t γ^t P(s_t = s) under π (sums to 1/(1−γ)).
pub fn state_occupancy(mdp: &TabularMdp, pi: &[f64]) -> Result<Vec<f64>, OracleError> {
    let (n, m) = (mdp.n_states, mdp.n_actions);
    // d = initial + γ P_πᵀ d  ⇔  (I − γ P_πᵀ) d = initial.
    let mut a = vec![0.0; n * n];
    for s in 0..n {
        a[s * n + s] += 1.0;
        for act in 0..m {
            let p = pi[s * m + act];
            for (s2, t) in mdp.next(s, act).iter().enumerate() {
                a[s2 * n + s] -= mdp.gamma * p * t;
            }
        }
    }
    solve(a, mdp.initial.clone(), "occupancy")
}
