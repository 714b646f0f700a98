//! Step 1 of the update: the no-gradient target passes, and the Retrace targets built from them.
//!
//! Every network that reads the states is evaluated once, on all K + 1 time indices of the batch;
//! the rows at t < K and at t ≥ 1 are views of that one pass (`at_now`, `at_next`). Values are
//! only computed where Retrace reads them, at the next states t = 1..=K:
//! V(x) = E_{a∼π_T}[Q_T(x, a)] − α·penalty(π_O(x), π0_T(x)).
//!
//! The passes are two independent pieces of work of about equal size at every bench size, so
//! that the update can run them on two threads: [`TargetPasses::values`] (the target policy and
//! the target critic's value samples) and [`TargetPasses::priors`] (the target critic at the
//! taken actions, the target default and the online policy). The actor and default steps need
//! only the second; the critic step needs both ([`retrace`]).

use crate::batch::Batch;
use crate::config::AgentConfig;
use crate::distributions::{entropy, log_prob};
use crate::losses::kl::regularizer;
use crate::losses::retrace::{RetraceInputs, retrace_targets, trace_coefficients};
use crate::networks::{Critic, GaussianPolicy, PlainExp};
use crate::tensors::{Shapes, at_next, at_now, scalar, tensor, to_vec};
use burn::tensor::{Device, Tensor};

/// The exponential of the target passes' ELUs: they only feed the losses, so they take the
/// training graph's vectorised polynomial rather than libm's scalar `expf` (acting's).
const FAST: PlainExp = PlainExp::Polynomial;

/// The value samples' pass: E_{a∼π_T}[Q_T(x_{t+1}, a)] (penalty not yet subtracted) and
/// log π_T of the taken actions.
pub(crate) struct Values {
    /// `[BK, 1]`.
    v_next: Tensor<2>,
    /// `[BK]`.
    log_pi: Vec<f32>,
}

/// The priors' pass: what the actor and default steps read, and the rest of what Retrace reads.
pub(crate) struct Priors {
    /// Q_T(x_t, a_t), `[BK]`.
    q_taken: Vec<f32>,
    /// The values' penalty at t ≥ 1 (before α), when the scheme puts it in the values.
    penalty: Option<Tensor<2>>,
    /// π0_T at t < K (the actor's constant prior), when there is a default.
    pub prior_now: Option<(Tensor<2>, Tensor<2>)>,
    /// π_O at t < K (constants for the distillation), `[BK, A]` each.
    pub policy_mean: Vec<f32>,
    pub policy_std: Vec<f32>,
    /// Mean entropy of π_O over real transitions.
    pub policy_entropy: f32,
    /// The mask on the plain device, `[BK, 1]`.
    pub mask_plain: Tensor<2>,
    /// Q_T's encoded input at t < K, for a critic that reads an image (`None` otherwise): the
    /// actor step scores its actions on it instead of encoding the same states again.
    pub critic_encoded_now: Option<Tensor<2>>,
}

/// Snapshots of the networks the passes read (plain device, no graph) and the batch's inputs.
pub(crate) struct TargetPasses<'a> {
    batch: &'a Batch,
    sh: &'a Shapes,
    config: &'a AgentConfig,
    plain: &'a Device,
    nets: TargetNetworks,
    /// Policy input at every t, `[B(K+1), Dp]`, and its t < K rows.
    x_all: Tensor<2>,
    x: Tensor<2>,
    actions: Tensor<2>,
    /// Q_T's encoded input at every t, for a critic that reads an image: one pass of its torso
    /// serves the value samples (t ≥ 1), the taken actions and the actor step (t < K), where a
    /// pass per use encoded the same frames three times (≈ 15 % of a vision update, issue 40).
    /// Vector-only critics encode per use, as before, so their runs stay bit for bit.
    critic_encoded: Option<Tensor<2>>,
}

/// The networks [`TargetPasses`] reads, as plain-device snapshots.
pub(crate) struct TargetNetworks {
    /// π_T.
    pub policy_target: GaussianPolicy,
    /// Q_T.
    pub critic_target: Critic,
    /// π_O (its outputs are constants here).
    pub policy: GaussianPolicy,
    /// π0_T.
    pub default_target: Option<GaussianPolicy>,
}

impl<'a> TargetPasses<'a> {
    pub(crate) fn new(
        batch: &'a Batch,
        sh: &'a Shapes,
        config: &'a AgentConfig,
        plain: &'a Device,
        nets: TargetNetworks,
    ) -> Self {
        let x_all = tensor(batch.policy_obs_all.clone(), sh.n_all, batch.policy_dim, plain);
        let x = at_now(x_all.clone(), sh.b, sh.k);
        let actions = tensor(batch.actions.clone(), sh.n, sh.a, plain);
        let critic_encoded = nets.critic_target.reads_image().then(|| nets.critic_target.encode(x_all.clone(), FAST));
        TargetPasses { batch, sh, config, plain, nets, x_all, x, actions, critic_encoded }
    }

    /// The value samples (one per `noise` entry, drawn in the order the samples use them).
    pub(crate) fn values(&self, noise: &[Vec<f32>]) -> Values {
        let (b, k, a, n) = (self.sh.b, self.sh.k, self.sh.a, self.sh.n);
        let x_next = at_next(self.x_all.clone(), b, k);
        let (mt_all, st_all) = self.nets.policy_target.forward_with(self.x_all.clone(), FAST);
        let (mt_next, st_next) = (at_next(mt_all.clone(), b, k), at_next(st_all.clone(), b, k));
        let mut v_next = Tensor::<2>::zeros([n, 1], self.plain);
        for eps in noise {
            let eps = tensor(eps.clone(), n, a, self.plain);
            let sample = mt_next.clone() + st_next.clone() * eps;
            let q = match &self.critic_encoded {
                Some(e) => self.nets.critic_target.forward_encoded(at_next(e.clone(), b, k), sample, FAST),
                None => self.nets.critic_target.forward_with(x_next.clone(), sample, FAST),
            };
            v_next = v_next + q;
        }
        let v_next = v_next / self.config.value_samples as f32;
        let log_pi = log_prob(at_now(mt_all, b, k), at_now(st_all, b, k), self.actions.clone());
        Values { v_next, log_pi: to_vec(log_pi) }
    }

    /// Q_T at the taken actions, the target default's priors, the online policy's constants and
    /// the values' penalty.
    pub(crate) fn priors(&self) -> Priors {
        let (batch, sh, plain, scheme) = (self.batch, self.sh, self.plain, self.config.regularization);
        let (b, k, a, n) = (sh.b, sh.k, sh.a, sh.n);
        // Q_T at the taken actions reads no policy: it balances the two passes here.
        let critic_encoded_now = self.critic_encoded.as_ref().map(|e| at_now(e.clone(), b, k));
        let q_taken = match &critic_encoded_now {
            Some(e) => self.nets.critic_target.forward_encoded(e.clone(), self.actions.clone(), FAST),
            None => self.nets.critic_target.forward_with(self.x.clone(), self.actions.clone(), FAST),
        };
        // π0_T on every state: its t ≥ 1 rows regularise the values, its t < K rows are the
        // actor's (constant) prior.
        let prior_all =
            self.nets.default_target.as_ref().map(|d| {
                d.forward_with(tensor(batch.default_obs_all.clone(), sh.n_all, batch.default_dim, plain), FAST)
            });
        let prior_now = prior_all.as_ref().map(|(m0, s0)| (at_now(m0.clone(), b, k), at_now(s0.clone(), b, k)));
        // Online policy at t < K as constants (the default policy is fit to these).
        let (mo, so, penalty) = if scheme.in_values() {
            let (mo_all, so_all) = self.nets.policy.forward_with(self.x_all.clone(), FAST);
            let prior_next = prior_all.as_ref().map(|(m0, s0)| (at_next(m0.clone(), b, k), at_next(s0.clone(), b, k)));
            let pen = regularizer(scheme, at_next(mo_all.clone(), b, k), at_next(so_all.clone(), b, k), prior_next);
            (at_now(mo_all, b, k), at_now(so_all, b, k), pen)
        } else {
            let (mo, so) = self.nets.policy.forward_with(self.x.clone(), FAST);
            (mo, so, None)
        };
        let (policy_mean, policy_std) = (to_vec(mo), to_vec(so));
        let mask_plain = tensor(batch.mask.clone(), n, 1, plain);
        let policy_entropy =
            scalar((entropy(tensor(policy_std.clone(), n, a, plain)) * mask_plain.clone()).sum()) / sh.count;
        Priors {
            q_taken: to_vec(q_taken),
            penalty,
            prior_now,
            policy_mean,
            policy_std,
            policy_entropy,
            mask_plain,
            critic_encoded_now,
        }
    }
}

/// Q^ret by the Retrace recursion (`losses/retrace.rs`) from both passes, with the penalty's
/// weight `alpha`; returns the targets `[BK]` and their mean over real transitions.
pub(crate) fn retrace(
    batch: &Batch,
    sh: &Shapes,
    config: &AgentConfig,
    alpha: f32,
    values: &Values,
    priors: &Priors,
) -> (Vec<f32>, f32) {
    let mut v_next = values.v_next.clone();
    if let Some(pen) = &priors.penalty {
        v_next = v_next - pen.clone() * alpha;
    }
    let traces = trace_coefficients(&values.log_pi, &batch.log_mu, &batch.mask, config.retrace_lambda);
    let targets = retrace_targets(&RetraceInputs {
        batch: sh.b,
        len: sh.k,
        rewards: &batch.rewards,
        discounts: &batch.discounts,
        mask: &batch.mask,
        traces: &traces,
        q_taken: &priors.q_taken,
        next_values: &to_vec(v_next),
    });
    let q_target = targets.iter().zip(&batch.mask).map(|(t, m)| t * m).sum::<f32>() / sh.count;
    (targets, q_target)
}
