//! V-trace targets and policy-gradient advantages (Espeholt et al., 2018; IMPALA's
//! `vtrace.py`, rlax's `vtrace_td_error_and_advantage`), for one trajectory of T steps.
//!
//! With ρ_t = π(a_t|x_t)/μ(a_t|x_t), clipped ρ̂_t = min(ρ̄, ρ_t), traces c_t = λ·min(c̄, ρ_t) and
//! δ_t = ρ̂_t·(r_t + γ_t·V(x_{t+1}) − V(x_t)), the targets satisfy the backward recursion
//!
//!   v_t − V(x_t) = δ_t + γ_t·c_t·(v_{t+1} − V(x_{t+1})),   v_T = V(x_T) (the bootstrap),
//!
//! and the actor's advantage is A_t = min(ρ̄_pg, ρ_t)·(r_t + γ_t·v_{t+1} − V(x_t)). γ_t is the
//! discount times "the episode did not terminate at t", so a termination cuts the trace and the
//! bootstrap; a time limit or the end of the unroll does not (the bootstrap V(x_T) is the
//! critic's value of the state the unroll stopped in).
//!
//! The unit tests check the reductions by hand: on-policy (ρ ≡ 1, ρ̄ = c̄ = λ = 1) v_t is the
//! K-step return bootstrapped from V(x_T); with the traces cut (c̄ = 0) it is one-step TD,
//! v_t = V(x_t) + ρ̂_t·δ_t (= r_t + γ_t·V(x_{t+1}) on-policy); with ρ̄ = c̄ = 0 as well every
//! correction vanishes and v_t = V(x_t). The arithmetic is f64 (the tabular learner needs the
//! precision; the learner's batches are small).

/// The clipping thresholds and the trace's λ (IMPALA's defaults: all 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VtraceParams {
    /// ρ̄: clips the importance weight in the value target (sets the fixed point's policy).
    pub clip_rho: f64,
    /// ρ̄_pg: clips the importance weight of the policy-gradient advantage.
    pub clip_pg_rho: f64,
    /// c̄: clips the trace (sets how far off-policy corrections reach back).
    pub clip_c: f64,
    /// λ: scales every trace coefficient (rlax's `lambda_`).
    pub lambda: f64,
}

impl Default for VtraceParams {
    fn default() -> Self {
        VtraceParams { clip_rho: 1.0, clip_pg_rho: 1.0, clip_c: 1.0, lambda: 1.0 }
    }
}

/// One trajectory: T steps, all arrays of length T.
#[derive(Debug, Clone, Copy)]
pub struct Trajectory<'a> {
    /// V(x_t) for t < T.
    pub values: &'a [f64],
    /// V(x_T): the value of the state the unroll stopped in.
    pub bootstrap: f64,
    /// r_t (the regularised reward where the KL enters as a penalty).
    pub rewards: &'a [f64],
    /// γ_t = γ·(1 − terminated_t).
    pub discounts: &'a [f64],
    /// log π(a_t|x_t) − log μ(a_t|x_t).
    pub log_rhos: &'a [f64],
}

/// The targets v_t and the advantages A_t, length T each.
#[derive(Debug, Clone, PartialEq)]
pub struct VtraceOutput {
    /// v_t: the critic's regression targets.
    pub vs: Vec<f64>,
    /// A_t: what multiplies ∇ log π(a_t|x_t) in the actor's loss.
    pub pg_advantages: Vec<f64>,
}

/// Computes V-trace for one trajectory.
pub fn vtrace(tr: &Trajectory<'_>, p: &VtraceParams) -> VtraceOutput {
    let t_len = tr.values.len();
    debug_assert!(
        tr.rewards.len() == t_len && tr.discounts.len() == t_len && tr.log_rhos.len() == t_len,
        "trajectory arrays differ in length"
    );
    let mut vs = vec![0.0; t_len];
    let mut pg_advantages = vec![0.0; t_len];
    // acc = v_{t+1} − V(x_{t+1}); zero past the end (v_T = V(x_T)).
    let mut acc = 0.0;
    for t in (0..t_len).rev() {
        let rho = tr.log_rhos[t].exp();
        let next_value = if t + 1 < t_len { tr.values[t + 1] } else { tr.bootstrap };
        let delta = rho.min(p.clip_rho) * (tr.rewards[t] + tr.discounts[t] * next_value - tr.values[t]);
        let c = p.lambda * rho.min(p.clip_c);
        acc = delta + tr.discounts[t] * c * acc;
        vs[t] = tr.values[t] + acc;
    }
    for t in 0..t_len {
        let next_vs = if t + 1 < t_len { vs[t + 1] } else { tr.bootstrap };
        let rho = tr.log_rhos[t].exp();
        pg_advantages[t] = rho.min(p.clip_pg_rho) * (tr.rewards[t] + tr.discounts[t] * next_vs - tr.values[t]);
    }
    VtraceOutput { vs, pg_advantages }
}

/// [`vtrace`] over a batch of B trajectories laid out `[B, T]` row-major (`bootstrap` has B
/// entries), the form the learner's batches have.
pub fn vtrace_batch(
    batch: usize,
    values: &[f64],
    bootstrap: &[f64],
    rewards: &[f64],
    discounts: &[f64],
    log_rhos: &[f64],
    p: &VtraceParams,
) -> VtraceOutput {
    let t_len = values.len() / batch.max(1);
    let mut out =
        VtraceOutput { vs: Vec::with_capacity(values.len()), pg_advantages: Vec::with_capacity(values.len()) };
    for (b, &boot) in bootstrap.iter().enumerate().take(batch) {
        let r = b * t_len..(b + 1) * t_len;
        let one = vtrace(
            &Trajectory {
                values: &values[r.clone()],
                bootstrap: boot,
                rewards: &rewards[r.clone()],
                discounts: &discounts[r.clone()],
                log_rhos: &log_rhos[r],
            },
            p,
        );
        out.vs.extend(one.vs);
        out.pg_advantages.extend(one.pg_advantages);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &[f64], b: &[f64]) {
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() < 1e-12, "{a:?} vs {b:?}");
        }
    }

    const VALUES: [f64; 4] = [0.5, -1.0, 2.0, 0.25];
    const REWARDS: [f64; 4] = [1.0, 0.0, -2.0, 3.0];
    const DISCOUNTS: [f64; 4] = [0.9, 0.9, 0.0, 0.9];

    fn traj<'a>(log_rhos: &'a [f64]) -> Trajectory<'a> {
        Trajectory { values: &VALUES, bootstrap: 4.0, rewards: &REWARDS, discounts: &DISCOUNTS, log_rhos }
    }

    #[test]
    fn on_policy_is_the_k_step_return() {
        let out = vtrace(&traj(&[0.0; 4]), &VtraceParams::default());
        // Step 2 terminates (γ_2 = 0): v_2 = r_2; v_3 = r_3 + 0.9·4.
        let v3 = 3.0 + 0.9 * 4.0;
        let v2 = -2.0;
        let v1 = 0.0 + 0.9 * v2;
        let v0 = 1.0 + 0.9 * v1;
        close(&out.vs, &[v0, v1, v2, v3]);
        // Advantages are r_t + γ_t·v_{t+1} − V(x_t).
        close(&out.pg_advantages, &[v0 - 0.5, v1 + 1.0, v2 - 2.0, v3 - 0.25]);
    }

    #[test]
    fn no_traces_is_one_step_td() {
        let p = VtraceParams { clip_c: 0.0, ..VtraceParams::default() };
        let out = vtrace(&traj(&[0.0; 4]), &p);
        close(&out.vs, &[1.0 - 0.9, 0.0 + 0.9 * 2.0, -2.0, 3.0 + 0.9 * 4.0]);
    }

    #[test]
    fn zero_clipping_keeps_the_critic_where_it_is() {
        // ρ̄ = c̄ = 0: every δ is scaled to zero, so v_t = V(x_t) (the target ignores the data).
        let p = VtraceParams { clip_rho: 0.0, clip_c: 0.0, ..VtraceParams::default() };
        let out = vtrace(&traj(&[0.3, -0.2, 0.0, 1.0]), &p);
        close(&out.vs, &VALUES);
    }

    #[test]
    fn off_policy_weights_by_hand() {
        // Two steps, ρ = (2, 0.5), ρ̄ = c̄ = 1: ρ̂ = (1, 0.5), c = (1, 0.5).
        let log_rhos = [2.0f64.ln(), 0.5f64.ln()];
        let tr = Trajectory {
            values: &[1.0, 2.0],
            bootstrap: 3.0,
            rewards: &[0.5, 1.0],
            discounts: &[0.5, 0.5],
            log_rhos: &log_rhos,
        };
        let out = vtrace(&tr, &VtraceParams::default());
        let d1 = 0.5 * (1.0 + 0.5 * 3.0 - 2.0); // 0.25
        let v1 = 2.0 + d1;
        let d0 = 1.0 * (0.5 + 0.5 * 2.0 - 1.0); // 0.5
        let v0 = 1.0 + d0 + 0.5 * 1.0 * d1;
        close(&out.vs, &[v0, v1]);
        close(&out.pg_advantages, &[0.5 + 0.5 * v1 - 1.0, 0.5 * (1.0 + 0.5 * 3.0 - 2.0)]);
    }

    #[test]
    fn batch_is_per_trajectory() {
        let p = VtraceParams::default();
        let a = vtrace(&traj(&[0.1, -0.3, 0.2, 0.0]), &p);
        let b = vtrace(&traj(&[0.0; 4]), &p);
        let rhos = [0.1, -0.3, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0];
        let both = vtrace_batch(
            2,
            &[VALUES, VALUES].concat(),
            &[4.0, 4.0],
            &[REWARDS, REWARDS].concat(),
            &[DISCOUNTS, DISCOUNTS].concat(),
            &rhos,
            &p,
        );
        close(&both.vs, &[a.vs, b.vs].concat());
        close(&both.pg_advantages, &[a.pg_advantages, b.pg_advantages].concat());
    }
}
