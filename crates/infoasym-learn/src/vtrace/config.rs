//! The V-trace actor-critic's settings, plain serde data (an experiment file's `[agent]`
//! table). Defaults follow IMPALA (scalable_agent and acme's `vtrace/config.py`) scaled to a
//! laptop: unroll 20, discount 0.99, baseline cost 0.5, Adam (β1 0, β2 0.99), per-tensor
//! gradient-norm clip 40, rewards clipped to [−1, 1]; see `docs/vtrace.md` for what is changed
//! from the paper's DMLab runs and why.

use crate::config::AlphaSchedule;
use infoasym_spec::{ImageEncoderArch, ObsGroup};
use serde::{Deserialize, Serialize};

/// What the default policy π0 is (the paper's DMLab section).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DefaultKind {
    /// The uniform distribution over actions: KL[π ‖ U] = ln|A| − H(π), IMPALA's entropy bonus
    /// (the baseline). Nothing is learned.
    Uniform,
    /// A learned vector of logits that depends on nothing: the average behaviour.
    Vector,
    /// A learned feed-forward network on its information set (the paper: the current frame and
    /// the previous action, while the agent is recurrent).
    FeedForward,
    /// A learned LSTM on its information set (the paper: previous actions only).
    Lstm,
}

impl DefaultKind {
    /// True when π0 has parameters.
    pub fn is_learned(self) -> bool {
        self != DefaultKind::Uniform
    }

    /// True when π0 carries a recurrent state.
    pub fn is_recurrent(self) -> bool {
        self == DefaultKind::Lstm
    }
}

/// The default policy's choice: its kind and what it reads.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DefaultConfig {
    /// Which default.
    pub kind: DefaultKind,
    /// Its information set x^D (group names); must be empty for `uniform` and `vector`.
    #[serde(default)]
    pub info: Vec<ObsGroup>,
    /// Hidden width of a feed-forward or LSTM default.
    #[serde(default = "default_default_hidden")]
    pub hidden: usize,
}

fn default_default_hidden() -> usize {
    64
}

/// How rewards are squashed before they enter the targets (scalable_agent's `reward_clipping`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RewardClip {
    /// Clip to [−1, 1] (`abs_one`, IMPALA's default).
    #[default]
    AbsOne,
    /// No clipping.
    None,
}

impl RewardClip {
    /// The clipped reward.
    pub fn apply(self, r: f32) -> f32 {
        match self {
            RewardClip::AbsOne => r.clamp(-1.0, 1.0),
            RewardClip::None => r,
        }
    }
}

/// The learner's and the actors' settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VtraceConfig {
    /// Unroll length T (IMPALA: 100; acme: 20).
    pub unroll: usize,
    /// Environments stepped in lockstep by the actor, and sequences per update (IMPALA: 32).
    pub batch: usize,
    /// Discount γ.
    pub discount: f32,
    /// α: the weight of KL[π ‖ π0] in the rewards and the policy loss (with `target_kl`, its
    /// starting point; with `alpha_schedule`, the schedule's start).
    pub alpha: f32,
    /// α over learner steps (constant unless set), as the SVG(0) learner takes it.
    #[serde(skip_serializing_if = "AlphaSchedule::is_constant")]
    pub alpha_schedule: AlphaSchedule,
    /// Hold KL[π ‖ π0] at this many nats per step by a dual step on log α
    /// ([`crate::alpha::Alpha`], shared with the SVG(0) learner), instead of a fixed α.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target_kl: Option<f32>,
    /// The dual step's Adam step size (default 3e-4).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alpha_lr: Option<f64>,
    /// The baseline's loss weight.
    pub baseline_cost: f32,
    /// Adam's learning rate (agent).
    pub lr: f64,
    /// Adam's learning rate (default policy).
    pub lr_default: f64,
    /// Per-tensor gradient-norm clip (acme: 40; 0 = none).
    pub grad_clip: f32,
    /// Reward squashing.
    pub reward_clip: RewardClip,
    /// V-trace's ρ̄.
    pub clip_rho: f32,
    /// V-trace's ρ̄ for the policy gradient.
    pub clip_pg_rho: f32,
    /// V-trace's c̄.
    pub clip_c: f32,
    /// Updates per collected batch of unrolls; above 1 the extra updates reuse the last
    /// `replay` batches, so V-trace corrects for policies that moved on.
    pub updates_per_batch: usize,
    /// Batches of unrolls kept for replay (1 = on-policy, as IMPALA's queue).
    pub replay: usize,
    /// The agent's information set (group names).
    pub policy_info: Vec<ObsGroup>,
    /// The image encoder of the camera group (the paper's ResNet; smaller at laptop scale).
    pub encoder: ImageEncoderArch,
    /// Width of the agent's LSTM core (IMPALA: 256).
    pub lstm_hidden: usize,
    /// The default policy.
    pub default: DefaultConfig,
    /// σ_min of a Gaussian head (continuous actions; unused for discrete ones).
    pub sigma_min: f32,
    /// σ_max of a Gaussian head.
    pub sigma_max: f32,
}

impl Default for VtraceConfig {
    fn default() -> Self {
        VtraceConfig {
            unroll: 20,
            batch: 16,
            discount: 0.99,
            alpha: 0.01,
            alpha_schedule: AlphaSchedule::Constant,
            target_kl: None,
            alpha_lr: None,
            baseline_cost: 0.5,
            lr: 3e-4,
            lr_default: 3e-4,
            grad_clip: 40.0,
            reward_clip: RewardClip::AbsOne,
            clip_rho: 1.0,
            clip_pg_rho: 1.0,
            clip_c: 1.0,
            updates_per_batch: 1,
            replay: 1,
            policy_info: vec![ObsGroup::EgocentricCamera, ObsGroup::PreviousAction, ObsGroup::PreviousReward],
            encoder: ImageEncoderArch { channels: vec![8, 16, 16], blocks: 1, features: 128 },
            lstm_hidden: 128,
            default: DefaultConfig { kind: DefaultKind::Uniform, info: vec![], hidden: 64 },
            sigma_min: 0.1,
            sigma_max: 1.0,
        }
    }
}

impl VtraceConfig {
    /// Checks ranges and the default's information set; errors name the field.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("agent.unroll", self.unroll),
            ("agent.batch", self.batch),
            ("agent.updates_per_batch", self.updates_per_batch),
            ("agent.replay", self.replay),
            ("agent.lstm_hidden", self.lstm_hidden),
            ("agent.default.hidden", self.default.hidden),
        ];
        for (name, v) in positive {
            if v == 0 {
                return Err(format!("{name} must be at least 1"));
            }
        }
        if !(0.0..=1.0).contains(&self.discount) {
            return Err(format!("agent.discount must be in [0, 1], got {}", self.discount));
        }
        for (name, v) in [
            ("agent.alpha", self.alpha),
            ("agent.baseline_cost", self.baseline_cost),
            ("agent.grad_clip", self.grad_clip),
            ("agent.clip_rho", self.clip_rho),
            ("agent.clip_pg_rho", self.clip_pg_rho),
            ("agent.clip_c", self.clip_c),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} must be finite and ≥ 0, got {v}"));
            }
        }
        if let Some(t) = self.target_kl {
            if !(t.is_finite() && t > 0.0) {
                return Err(format!("agent.target_kl must be a positive number of nats per step, got {t}"));
            }
            if self.alpha <= 0.0 {
                return Err("agent.alpha must be above 0 with target_kl (it is log α's starting point)".into());
            }
            if !self.alpha_schedule.is_constant() {
                return Err("agent.alpha_schedule: target_kl sets α itself; leave alpha_schedule out".into());
            }
        }
        if let Some(lr) = self.alpha_lr
            && !(lr.is_finite() && lr > 0.0)
        {
            return Err(format!("agent.alpha_lr must be positive, got {lr}"));
        }
        if let AlphaSchedule::Linear { final_alpha, steps } = self.alpha_schedule
            && (!(final_alpha.is_finite() && final_alpha >= 0.0) || steps == 0)
        {
            return Err(format!(
                "agent.alpha_schedule: final_alpha must be finite and ≥ 0 and steps at least 1, got {final_alpha} and {steps}"
            ));
        }
        for (name, v) in [("agent.lr", self.lr), ("agent.lr_default", self.lr_default)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} must be positive, got {v}"));
            }
        }
        if matches!(self.default.kind, DefaultKind::Uniform | DefaultKind::Vector) && !self.default.info.is_empty() {
            return Err(format!(
                "agent.default.info must be empty for a {:?} default (it reads nothing), got {:?}",
                self.default.kind, self.default.info
            ));
        }
        if matches!(self.default.kind, DefaultKind::FeedForward | DefaultKind::Lstm) && self.default.info.is_empty() {
            return Err("agent.default.info: a feed_forward or lstm default needs at least one group".into());
        }
        if !(self.sigma_min > 0.0 && self.sigma_max > self.sigma_min && self.sigma_max.is_finite()) {
            return Err(format!(
                "agent.sigma_min / agent.sigma_max must satisfy 0 < sigma_min < sigma_max, got {} and {}",
                self.sigma_min, self.sigma_max
            ));
        }
        if self.policy_info.is_empty() {
            return Err("agent.policy_info: the agent needs at least one group".into());
        }
        Ok(())
    }
}
