//! A tabular V-trace actor-critic with a learned default policy: the paper's section-4
//! objective Σ_t γᵗ(r_t − α·KL[π(·|s_t) ‖ π0(·|x^D_t)]) on a finite MDP, solved by the same
//! three pieces as the deep learner — a V-trace critic, a policy step along the V-trace
//! advantage, π0 distilled from π — so its fixed point can be checked against the exact oracle
//! (`infoasym-oracle`: soft value iteration alternated with eq. 4).
//!
//! Each iteration k, with π_k the current policy and the behaviour μ_k = π_{k−1} (the actors
//! run one policy behind the learner, so the importance weights ρ = π_k/μ_k are not 1 until the
//! end):
//! 1. *critic*: v = V + Σ_{t<K} M^t δ, the V-trace target of [`super::losses::vtrace`] in
//!    expectation over the behaviour's trajectories of K steps — δ(s) = Σ_a μ(a|s)·ρ̂(s,a)·
//!    (r̃(s,a) + γ·Σ_{s'} P(s'|s,a)·V(s') − V(s)), M(s,s') = γ·Σ_a μ(a|s)·c(s,a)·P(s'|s,a), with
//!    r̃ = r − α·KL[π_k(·|s) ‖ π0(·|s)] the regularised reward; then V ← v;
//! 2. *actor*: the natural-gradient (mirror-descent) step of the regularised objective along
//!    the V-trace advantage A(s,a) = r̃(s,a) + γ·Σ P·v − V(s), for every action (a tabular
//!    learner can take the expectation over actions exactly, so no ρ̄_pg weighting is needed):
//!    log π ← (1 − ηα)·log π + ηα·log π0 + η·A, renormalised;
//! 3. *default*: a mirror-descent (natural-gradient) step on the distillation loss
//!    Σ_s d_μ(s)·KL[π(·|s) ‖ π0(·|c(s))] with the behaviour's discounted occupancy d_μ:
//!    log π0(c) ← (1 − η_d)·log π0(c) + η_d·log π̄_c, renormalised, π̄_c the occupancy-weighted
//!    mean of π over class c (the loss's minimiser).
//!
//! The regulariser reads a target copy of π0, refreshed every P_d iterations (the deep learner's
//! default-target period): with P_d long enough for π to settle, this is the oracle's
//! alternation "π optimal given π0, then π0 ← eq. 4", and it finds the same one of the
//! objective's several fixed points (refreshing too often can settle on another, worse one: on
//! the two-goal gridworld P_d = 10 ends at 4.5995, P_d = 20 at the oracle's 4.6062). At a fixed point μ = π (so ρ = 1 and v is
//! the regularised value of π), π ∝ π0·exp(Q/α) and π0 is the occupancy-weighted mean of π on
//! each class: the oracle's conditions.

use super::losses::vtrace::VtraceParams;

/// A finite discounted MDP and the default policy's information classes (the oracle's
/// `TabularMdp`, borrowed, so this crate does not depend on the oracle).
#[derive(Debug, Clone, Copy)]
pub struct TabularProblem<'a> {
    /// States.
    pub n_states: usize,
    /// Actions.
    pub n_actions: usize,
    /// P(s'|s,a) at `[(s·A + a)·S + s']`.
    pub transitions: &'a [f64],
    /// r(s,a) at `[s·A + a]`.
    pub rewards: &'a [f64],
    /// The initial state distribution.
    pub initial: &'a [f64],
    /// γ.
    pub gamma: f64,
    /// The class x^D of each state: what the default sees.
    pub classes: &'a [usize],
    /// Number of classes.
    pub n_classes: usize,
}

/// The learner's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TabularConfig {
    /// α, the KL weight.
    pub alpha: f64,
    /// Iterations.
    pub iterations: usize,
    /// K: the length of the behaviour's trajectories the V-trace target looks along.
    pub unroll: usize,
    /// η of the actor step (ηα ≤ 1).
    pub actor_step: f64,
    /// η_d of the default's step (≤ 1).
    pub default_step: f64,
    /// V-trace's clipping.
    pub vtrace: VtraceParams,
    /// P_d: the regulariser reads a target copy of π0, refreshed from the distilled one every
    /// this many iterations (the deep learner's default-target period; 1 = no target).
    pub default_target_period: usize,
}

/// What the learner ends with.
#[derive(Debug, Clone)]
pub struct TabularSolution {
    /// π, `[state][action]`.
    pub policy: Vec<f64>,
    /// π0 per class, `[class][action]`.
    pub default_per_class: Vec<f64>,
    /// The critic V(s).
    pub values: Vec<f64>,
    /// max |Δπ| of the last iteration (how settled the learner is).
    pub last_change: f64,
}

impl TabularProblem<'_> {
    fn p(&self, s: usize, a: usize) -> &[f64] {
        let i = (s * self.n_actions + a) * self.n_states;
        &self.transitions[i..i + self.n_states]
    }

    /// Discounted occupancy d = (I − γ·P_μᵀ)⁻¹·initial of the behaviour `mu`.
    pub fn occupancy(&self, mu: &[f64]) -> Vec<f64> {
        let n = self.n_states;
        let mut m = vec![0.0; n * n];
        for i in 0..n {
            m[i * n + i] = 1.0;
        }
        for s in 0..n {
            for a in 0..self.n_actions {
                let w = self.gamma * mu[s * self.n_actions + a];
                if w == 0.0 {
                    continue;
                }
                for (s2, p) in self.p(s, a).iter().enumerate() {
                    // Row s2 of (I − γPᵀ) collects the flow into s2.
                    m[s2 * n + s] -= w * p;
                }
            }
        }
        solve(m, self.initial.to_vec())
    }
}

/// Gaussian elimination with partial pivoting (the systems are tiny and well conditioned:
/// I − γ·Pᵀ is strictly diagonally dominant by columns for γ < 1).
fn solve(mut m: Vec<f64>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for col in 0..n {
        let pivot = (col..n).max_by(|&i, &j| m[i * n + col].abs().total_cmp(&m[j * n + col].abs())).unwrap_or(col);
        if pivot != col {
            for k in 0..n {
                m.swap(col * n + k, pivot * n + k);
            }
            b.swap(col, pivot);
        }
        let d = m[col * n + col];
        for row in col + 1..n {
            let f = m[row * n + col] / d;
            if f == 0.0 {
                continue;
            }
            for k in col..n {
                m[row * n + k] -= f * m[col * n + k];
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = vec![0.0; n];
    for row in (0..n).rev() {
        let mut acc = b[row];
        for k in row + 1..n {
            acc -= m[row * n + k] * x[k];
        }
        x[row] = acc / m[row * n + row];
    }
    x
}

fn kl(p: &[f64], q: &[f64]) -> f64 {
    p.iter().zip(q).map(|(&a, &b)| if a > 0.0 { a * (a.ln() - b.ln()) } else { 0.0 }).sum()
}

fn normalise_log(logits: &mut [f64]) {
    let max = logits.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let z = logits.iter().map(|l| (l - max).exp()).sum::<f64>().ln() + max;
    for l in logits {
        *l -= z;
    }
}

/// Runs the learner from the uniform π and π0 and a zero critic.
pub fn learn(problem: &TabularProblem<'_>, config: &TabularConfig) -> TabularSolution {
    let (n, m) = (problem.n_states, problem.n_actions);
    let uniform = -(m as f64).ln();
    let mut log_pi = vec![uniform; n * m];
    let mut log_mu = log_pi.clone();
    let mut log_d = vec![uniform; problem.n_classes * m];
    let mut log_d_target = log_d.clone();
    let mut values = vec![0.0; n];
    let (alpha, gamma, vt) = (config.alpha, problem.gamma, config.vtrace);
    let mut last_change = f64::INFINITY;
    for iteration in 0..config.iterations {
        if iteration % config.default_target_period.max(1) == 0 {
            log_d_target.clone_from(&log_d);
        }
        let pi: Vec<f64> = log_pi.iter().map(|l| l.exp()).collect();
        let mu: Vec<f64> = log_mu.iter().map(|l| l.exp()).collect();
        let pi0 = |s: usize| -> &[f64] {
            let c = problem.classes[s];
            &log_d_target[c * m..(c + 1) * m]
        };
        // r̃(s) − r(s,a): the KL penalty of the state, the same for every action.
        let penalty: Vec<f64> = (0..n)
            .map(|s| {
                let p0: Vec<f64> = pi0(s).iter().map(|l| l.exp()).collect();
                alpha * kl(&pi[s * m..(s + 1) * m], &p0)
            })
            .collect();
        let one_step = |s: usize, a: usize, v: &[f64]| -> f64 {
            problem.rewards[s * m + a] - penalty[s]
                + gamma * problem.p(s, a).iter().zip(v).map(|(p, x)| p * x).sum::<f64>()
        };
        // 1. The critic's V-trace target in expectation over K-step behaviour trajectories.
        let rho = |s: usize, a: usize| (log_pi[s * m + a] - log_mu[s * m + a]).exp();
        let delta: Vec<f64> = (0..n)
            .map(|s| {
                (0..m).map(|a| mu[s * m + a] * rho(s, a).min(vt.clip_rho) * (one_step(s, a, &values) - values[s])).sum()
            })
            .collect();
        let mut term = delta.clone();
        let mut correction = delta;
        for _ in 1..config.unroll {
            let mut next = vec![0.0; n];
            for (s, out) in next.iter_mut().enumerate() {
                for a in 0..m {
                    let w = gamma * mu[s * m + a] * vt.lambda * rho(s, a).min(vt.clip_c);
                    if w != 0.0 {
                        *out += w * problem.p(s, a).iter().zip(&term).map(|(p, x)| p * x).sum::<f64>();
                    }
                }
            }
            for (c, x) in correction.iter_mut().zip(&next) {
                *c += x;
            }
            term = next;
        }
        let vs: Vec<f64> = values.iter().zip(&correction).map(|(v, c)| v + c).collect();
        // 2. The actor's mirror-descent step along the V-trace advantage.
        let mut new_log_pi = log_pi.clone();
        for s in 0..n {
            let row = &mut new_log_pi[s * m..(s + 1) * m];
            let p0 = pi0(s);
            for a in 0..m {
                let adv = one_step(s, a, &vs) - values[s];
                row[a] = (1.0 - config.actor_step * alpha) * log_pi[s * m + a]
                    + config.actor_step * alpha * p0[a]
                    + config.actor_step * adv;
            }
            normalise_log(row);
        }
        // 3. The default, distilled from π on the behaviour's state distribution.
        let occupancy = problem.occupancy(&mu);
        let mut mean = vec![0.0; problem.n_classes * m];
        let mut mass = vec![0.0; problem.n_classes];
        for s in 0..n {
            let c = problem.classes[s];
            mass[c] += occupancy[s];
            for a in 0..m {
                mean[c * m + a] += occupancy[s] * pi[s * m + a];
            }
        }
        for c in 0..problem.n_classes {
            if mass[c] <= 1e-300 {
                continue;
            }
            let row = &mut log_d[c * m..(c + 1) * m];
            for a in 0..m {
                let target = (mean[c * m + a] / mass[c]).max(1e-300).ln();
                row[a] = (1.0 - config.default_step) * row[a] + config.default_step * target;
            }
            normalise_log(row);
        }
        last_change = new_log_pi.iter().zip(&log_pi).map(|(a, b)| (a.exp() - b.exp()).abs()).fold(0.0, f64::max);
        values = vs;
        log_mu = log_pi;
        log_pi = new_log_pi;
    }
    TabularSolution {
        policy: log_pi.iter().map(|l| l.exp()).collect(),
        default_per_class: log_d.iter().map(|l| l.exp()).collect(),
        values,
        last_change,
    }
}
