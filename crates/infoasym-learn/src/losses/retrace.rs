//! Retrace targets (Munos et al., 2016) for sequences of length K, as trfl's
//! `retrace_from_importance_weights` with λ-weighted, truncated traces c = λ·min(1, π/μ).
//!
//! For each sequence (all arrays `[B, K]` row-major unless noted):
//!
//!   Q^ret_t = r_t + γ_t · ( V(x_{t+1}) + c_{t+1} · (Q^ret_{t+1} − Q_T(x_{t+1}, a_{t+1})) )
//!
//! where γ_t is the discount times the bootstrap flag of transition t (0 after a termination, 1
//! after a truncation: time limits are not part of the MDP), V includes the regulariser
//! (V = E_π\[Q_T\] − α·KL for the KL-regularised objective), and the trace is cut (c = 0) at the
//! end of the sequence and wherever the next transition is padding (the episode ended inside the
//! sequence). With c ≡ 0 this is one-step TD; with π = μ (c ≡ λ = 1) it is the K-step TD target
//! Q_T(x_t, a_t) + Σ_k γ^k δ_{t+k}.

/// Inputs for one batch of sequences.
pub struct RetraceInputs<'a> {
    /// Sequences in the batch.
    pub batch: usize,
    /// Transitions per sequence (K).
    pub len: usize,
    /// r_t, `[B, K]`.
    pub rewards: &'a [f32],
    /// γ·(bootstrap flag), `[B, K]`.
    pub discounts: &'a [f32],
    /// 1 for real transitions, 0 for padding, `[B, K]`.
    pub mask: &'a [f32],
    /// Trace coefficients c_t, `[B, K]`.
    pub traces: &'a [f32],
    /// Q_T(x_t, a_t), `[B, K]`.
    pub q_taken: &'a [f32],
    /// V(x_{t+1}) for t = 0..K, `[B, K]` (V(x_0) is never read, so never computed).
    pub next_values: &'a [f32],
}

/// Trace coefficients c = λ·min(1, exp(log π − log μ)), zero on padding.
pub fn trace_coefficients(log_pi: &[f32], log_mu: &[f32], mask: &[f32], lambda: f32) -> Vec<f32> {
    log_pi
        .iter()
        .zip(log_mu)
        .zip(mask)
        .map(|((p, m), k)| if *k > 0.0 { lambda * (p - m).min(0.0).exp() } else { 0.0 })
        .collect()
}

/// Computes Q^ret, `[B, K]` (0 on padding).
pub fn retrace_targets(x: &RetraceInputs<'_>) -> Vec<f32> {
    let (b, k) = (x.batch, x.len);
    let mut out = vec![0.0; b * k];
    for s in 0..b {
        let row = s * k;
        for t in (0..k).rev() {
            let i = row + t;
            if x.mask[i] <= 0.0 {
                continue;
            }
            let mut tail = x.next_values[i];
            if t + 1 < k && x.mask[i + 1] > 0.0 {
                tail += x.traces[i + 1] * (out[i + 1] - x.q_taken[i + 1]);
            }
            out[i] = x.rewards[i] + x.discounts[i] * tail;
        }
    }
    out
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // the tests index like the equations
mod tests {
    use super::*;

    struct Case {
        r: Vec<f32>,
        d: Vec<f32>,
        m: Vec<f32>,
        q: Vec<f32>,
        /// V(x_t) for t = 0..=K (the targets read t ≥ 1).
        v: Vec<f32>,
    }

    fn case() -> Case {
        Case {
            r: vec![1.0, 0.0, 2.0, 0.5],
            d: vec![0.9; 4],
            m: vec![1.0; 4],
            q: vec![0.3, -0.2, 1.1, 0.7],
            v: vec![0.5, 0.1, 0.9, 0.4, 2.0],
        }
    }

    fn run(c: &Case, traces: &[f32]) -> Vec<f32> {
        retrace_targets(&RetraceInputs {
            batch: 1,
            len: 4,
            rewards: &c.r,
            discounts: &c.d,
            mask: &c.m,
            traces,
            q_taken: &c.q,
            next_values: &c.v[1..],
        })
    }

    #[test]
    fn zero_traces_give_one_step_td() {
        let c = case();
        let out = run(&c, &[0.0; 4]);
        for t in 0..4 {
            assert!((out[t] - (c.r[t] + 0.9 * c.v[t + 1])).abs() < 1e-6);
        }
    }

    #[test]
    fn unit_traces_give_k_step_td() {
        let c = case();
        let out = run(&c, &[1.0; 4]);
        for t in 0..4 {
            // Q(x_t,a_t) + Σ_k γ^k δ_{t+k}, δ_s = r_s + γ V(x_{s+1}) − Q(x_s, a_s).
            let mut want = c.q[t];
            for s in t..4 {
                let delta = c.r[s] + 0.9 * c.v[s + 1] - c.q[s];
                want += 0.9f32.powi((s - t) as i32) * delta;
            }
            assert!((out[t] - want).abs() < 1e-5, "t={t}: {} vs {want}", out[t]);
        }
        // When V(x) = Q(x, a) along the path, that is the plain K-step return.
        let mut c2 = case();
        c2.v[1..4].copy_from_slice(&c2.q[1..4]);
        let out = run(&c2, &[1.0; 4]);
        let want: f32 = (0..4).map(|s| 0.9f32.powi(s as i32) * c2.r[s]).sum::<f32>() + 0.9f32.powi(4) * c2.v[4];
        assert!((out[0] - want).abs() < 1e-5);
    }

    #[test]
    fn hand_computed_example() {
        // K = 2, γ = 0.5: Q^ret_1 = r_1 + γ V_2 = 1 + 0.5·4 = 3;
        // Q^ret_0 = r_0 + γ (V_1 + c_1 (Q^ret_1 − Q_1)) = 2 + 0.5 (1 + 0.5 (3 − 2)) = 2.75.
        let out = retrace_targets(&RetraceInputs {
            batch: 1,
            len: 2,
            rewards: &[2.0, 1.0],
            discounts: &[0.5, 0.5],
            mask: &[1.0, 1.0],
            traces: &[0.7, 0.5],
            q_taken: &[9.0, 2.0],
            next_values: &[1.0, 4.0],
        });
        assert_eq!(out, vec![2.75, 3.0]);
    }

    #[test]
    fn termination_does_not_bootstrap_and_truncation_does() {
        let mut c = case();
        c.d[3] = 0.0; // terminated after the last transition
        let term = run(&c, &[0.0; 4]);
        assert_eq!(term[3], c.r[3]);
        c.d[3] = 0.9; // truncated: bootstrap from V(x_K)
        let trunc = run(&c, &[0.0; 4]);
        assert!((trunc[3] - (c.r[3] + 0.9 * c.v[4])).abs() < 1e-6);
    }

    #[test]
    fn padding_cuts_the_trace() {
        let mut c = case();
        c.m = vec![1.0, 1.0, 0.0, 0.0]; // the episode ended after transition 1
        let out = run(&c, &trace_coefficients(&[0.0; 4], &[0.0; 4], &c.m, 1.0));
        assert_eq!(&out[2..], &[0.0, 0.0]);
        assert!((out[1] - (c.r[1] + 0.9 * c.v[2])).abs() < 1e-6, "bootstraps from the stored final observation");
    }

    #[test]
    fn traces_are_truncated_at_one() {
        let c = trace_coefficients(&[0.0, -1.0, 2.0], &[0.0, 0.0, 0.0], &[1.0, 1.0, 0.0], 1.0);
        assert_eq!(c[0], 1.0);
        assert!((c[1] - (-1.0f32).exp()).abs() < 1e-6);
        assert_eq!(c[2], 0.0);
    }
}
