//! A training batch: B sampled sequences flattened into the arrays the losses read.

use crate::adder::Sequence;
use crate::normalization::NetworkInput;
use crate::packing::ObsPacking;
use infoasym_spec::SpecError;

/// Row-major CPU arrays for one learner step.
#[derive(Debug, Clone)]
pub struct Batch {
    /// Sequences B.
    pub batch: usize,
    /// Transitions per sequence K.
    pub len: usize,
    /// Policy/critic input at every time index t = 0..=K, `[B(K+1), Dp]`.
    pub policy_obs_all: Vec<f32>,
    /// Policy/critic input at t < K, `[BK, Dp]`.
    pub policy_obs: Vec<f32>,
    /// Default input at every t, `[B(K+1), Dd]` (Dd ≥ 1).
    pub default_obs_all: Vec<f32>,
    /// Default input at t < K, `[BK, Dd]`.
    pub default_obs: Vec<f32>,
    /// Actions at t < K, `[BK, A]`.
    pub actions: Vec<f32>,
    /// Rewards, `[BK]`.
    pub rewards: Vec<f32>,
    /// γ × bootstrap flag, `[BK]`.
    pub discounts: Vec<f32>,
    /// log μ, `[BK]`.
    pub log_mu: Vec<f32>,
    /// Mask, `[BK]`.
    pub mask: Vec<f32>,
    /// Policy input width.
    pub policy_dim: usize,
    /// Default input width.
    pub default_dim: usize,
    /// Action width.
    pub action_dim: usize,
}

impl Batch {
    /// Flattens `seqs` (raw full observations of width `obs_dim`) into what the policy/critic
    /// and the default policy read (their groups, normalised as each network is).
    pub fn build(
        seqs: &[&Sequence],
        obs_dim: usize,
        action_dim: usize,
        discount: f32,
        policy: &NetworkInput,
        default: &NetworkInput,
    ) -> Result<Self, SpecError> {
        Self::build_packed(seqs, &ObsPacking::plain(obs_dim), action_dim, discount, policy, default)
    }

    /// [`Batch::build`] for sequences stored as `packing` says (images as bytes, turned back
    /// into their 0–255 values here).
    pub fn build_packed(
        seqs: &[&Sequence],
        packing: &ObsPacking,
        action_dim: usize,
        discount: f32,
        policy: &NetworkInput,
        default: &NetworkInput,
    ) -> Result<Self, SpecError> {
        let obs_dim = packing.obs_dim();
        let mut full = Vec::with_capacity(obs_dim);
        let b = seqs.len();
        let k = seqs.first().map_or(0, |s| s.mask.len());
        let (dp, dd) = (policy.dim(), default.dim());
        let mut out = Batch {
            batch: b,
            len: k,
            policy_obs_all: Vec::with_capacity(b * (k + 1) * dp),
            policy_obs: Vec::with_capacity(b * k * dp),
            default_obs_all: Vec::with_capacity(b * (k + 1) * dd),
            default_obs: Vec::with_capacity(b * k * dd),
            actions: Vec::with_capacity(b * k * action_dim),
            rewards: Vec::with_capacity(b * k),
            discounts: Vec::with_capacity(b * k),
            log_mu: Vec::with_capacity(b * k),
            mask: Vec::with_capacity(b * k),
            policy_dim: dp,
            default_dim: dd,
            action_dim,
        };
        for s in seqs {
            for t in 0..=k {
                let o = if packing.is_plain() {
                    &s.obs[t * obs_dim..(t + 1) * obs_dim]
                } else {
                    s.observation(packing, t, &mut full);
                    full.as_slice()
                };
                policy.write(o, &mut out.policy_obs_all)?;
                default.write(o, &mut out.default_obs_all)?;
                if t < k {
                    policy.write(o, &mut out.policy_obs)?;
                    default.write(o, &mut out.default_obs)?;
                }
            }
            out.actions.extend_from_slice(&s.actions);
            out.rewards.extend_from_slice(&s.rewards);
            out.discounts.extend(s.bootstrap.iter().map(|f| f * discount));
            out.log_mu.extend_from_slice(&s.log_mu);
            out.mask.extend_from_slice(&s.mask);
        }
        Ok(out)
    }

    /// Real transitions in the batch.
    pub fn count(&self) -> f32 {
        self.mask.iter().sum::<f32>().max(1.0)
    }
}
