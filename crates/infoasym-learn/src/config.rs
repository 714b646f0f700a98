//! Agent and run configuration: plain serde data with defaults from the paper's appendix D
//! ("Default hyperparameters"). Optimisers and networks are built from it, never stored in it.

use infoasym_spec::InfoSet;
use serde::{Deserialize, Serialize};

/// How the policy is regularised (the paper's Figure 6 ablations). One field, one choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Regularization {
    /// Baseline: entropy bonus λ·H\[π\] in the actor loss only; no default policy.
    EntropyBonus,
    /// Objective 2: α·H\[π\] in the values (bootstrap) and in the actor loss.
    EntropyRegularized,
    /// KL[π‖π0] as an auxiliary actor loss only.
    KlBonus,
    /// Objective 3: α·KL[π‖π0] in the values and the actor loss — the method.
    KlRegularized,
    /// As `kl_regularized`, towards a copy of π refreshed every `old_policy_period` steps.
    KlOldPolicy,
    /// KL[π0‖π] as an auxiliary actor loss.
    KlFlippedBonus,
    /// KL[π0‖π] in the values and the actor loss.
    KlFlippedRegularized,
}

impl Regularization {
    /// True when a default-policy network is trained and regularises π.
    pub fn uses_default(self) -> bool {
        matches!(
            self,
            Regularization::KlBonus
                | Regularization::KlRegularized
                | Regularization::KlFlippedBonus
                | Regularization::KlFlippedRegularized
        )
    }

    /// True when the regulariser enters the values (not only the actor loss).
    pub fn in_values(self) -> bool {
        matches!(
            self,
            Regularization::EntropyRegularized
                | Regularization::KlRegularized
                | Regularization::KlOldPolicy
                | Regularization::KlFlippedRegularized
        )
    }

    /// True for the KL[π0‖π] direction.
    pub fn flipped(self) -> bool {
        matches!(self, Regularization::KlFlippedBonus | Regularization::KlFlippedRegularized)
    }
}

/// Where the default policy comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DefaultMode {
    /// Trained alongside the policy from scratch.
    Learned,
    /// Loaded and never updated.
    Frozen,
    /// Loaded, then trained.
    Finetune,
    /// Learned with the policy's full information set (the paper's optimistic baseline).
    Expert,
}

/// α over learner steps.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum AlphaSchedule {
    /// α fixed.
    #[default]
    Constant,
    /// α decays linearly to `final_alpha` over `steps` learner steps, then stays.
    Linear {
        /// α at the end of the decay.
        final_alpha: f32,
        /// Learner steps of the decay.
        steps: u64,
    },
}

/// The agent (networks, losses, optimisers).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AgentConfig {
    /// Groups the policy and critic read (empty: every group but `global`).
    pub policy_info: InfoSet,
    /// Groups the default policy reads (x^D); empty means state-independent.
    pub default_info: InfoSet,
    /// Default-policy source.
    pub default_mode: DefaultMode,
    /// Regularisation scheme.
    pub regularization: Regularization,
    /// Regularisation constant α (paper default 0.01).
    pub alpha: f32,
    /// α schedule.
    pub alpha_schedule: AlphaSchedule,
    /// Entropy bonus λ of the baseline (paper 1e-4).
    pub entropy_bonus: f32,
    /// Actor MLP sizes (paper (300, 200)).
    pub actor_sizes: Vec<usize>,
    /// Critic MLP sizes (paper (400, 300)).
    pub critic_sizes: Vec<usize>,
    /// Default-policy MLP sizes (paper (300, 200)).
    pub default_sizes: Vec<usize>,
    /// Width of the one-layer ELU task encoder (paper 50); 0 disables it.
    pub task_encoder: usize,
    /// σ_min of the Gaussian head (paper 0.1).
    pub sigma_min: f32,
    /// σ_max of the Gaussian head (paper 1.0).
    pub sigma_max: f32,
    /// Actor learning rate β_π (paper 5e-4).
    pub lr_actor: f64,
    /// Critic learning rate β_Q (paper 5e-4).
    pub lr_critic: f64,
    /// Default-policy learning rate β_π0 (paper 5e-4).
    pub lr_default: f64,
    /// Sequences per batch (paper 512).
    pub batch_size: usize,
    /// Unroll length K (paper 10).
    pub unroll: usize,
    /// Discount γ.
    pub discount: f32,
    /// Retrace λ (paper and acme: 1).
    pub retrace_lambda: f32,
    /// Target period of actor and critic P_a (paper 100).
    pub target_period: u64,
    /// Target period of the default policy P_d (paper 100).
    pub default_target_period: u64,
    /// Refresh period of the old-policy copy for `kl_old_policy` (paper 100).
    pub old_policy_period: u64,
    /// Action samples for E_π\[Q_T\] in the values (acme 10).
    pub value_samples: usize,
    /// A LayerNorm after every hidden layer of the critic (SimBa / BRO / DroQ; off in the paper).
    /// Omitted from serialisations when off, so older run configs keep their fingerprint.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub critic_layer_norm: bool,
    /// Running observation normalisation of every network's input (SimBa / BRO / MR.Q; off in
    /// the paper): see [`crate::normalization`]. Omitted from serialisations when off.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub normalize_observations: bool,
    /// KL strength by a target divergence (nats per step): α becomes exp(log α), with log α
    /// learned by a dual step that raises α while the batch's mean KL[π‖π0] is above this
    /// target and lowers it below (as SPiRL holds its policy near its skill prior); `alpha` is
    /// then log α's starting point. `None` (the default) keeps α as `alpha` and
    /// `alpha_schedule` say. See [`crate::alpha_dual`]. Omitted from serialisations when off.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_kl: Option<f32>,
    /// Adam step size of the dual update of log α (`target_kl`) or log λ (`target_entropy`;
    /// SPiRL's 3e-4 when omitted).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha_lr: Option<f64>,
    /// The entropy bonus by a target entropy (nats per state, summed over action dimensions;
    /// `regularization = "entropy_bonus"` only): λ becomes exp(log λ), with log λ learned by the
    /// same dual step as `target_kl` (SAC's automatic temperature), raising λ while the batch's
    /// mean policy entropy is below this target and lowering it above; `entropy_bonus` is then
    /// log λ's starting point. Why: a fixed λ that is large enough to keep exploring pins σ at
    /// `sigma_max` for a whole run (the mean-action evaluations of such baselines repeat bit for
    /// bit), one that is small lets σ collapse; a target holds σ where it is set, as long as
    /// the head has not saturated before λ moves (see `head_penalty`). `None` (the default)
    /// keeps λ constant. Omitted from serialisations when off.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_entropy: Option<f32>,
    /// Weight c of a penalty c·Σⱼ oⱼ² on the policy head's 2A pre-activations (the mean's
    /// tanh and σ's sigmoid inputs), averaged over real transitions, added to the actor loss.
    /// Why: Adam takes full-size steps whatever a gradient's scale, so where the critic's action
    /// gradient is near zero (a reward of exp(−9) per step while standing, the walls corridor)
    /// the entropy bonus alone, at any weight from 1e-4 up, drives every σ logit past float32's
    /// sigmoid within about 100 updates (and a weight of 1e-6 drives them to `sigma_min`);
    /// there the head's gradient is exactly 0 and no later α or reward brings it back. The
    /// penalty's gradient grows with the logit while the squashing's vanishes, so the head
    /// stays where it still responds. `None` (the default) leaves the actor's graph as it was.
    /// Omitted from serialisations when off.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub head_penalty: Option<f32>,
    /// A fine-tuned default (`default_mode = "finetune"`) is held frozen for the first this many
    /// env steps, so the policy learns to follow the pretrained behaviour before the default
    /// starts to follow the policy. 0 (the default) trains it from the first update. Omitted
    /// from serialisations when 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub default_freeze_env_steps: u64,
    /// A fine-tuned default reads `default_info` instead of its release's narrower information
    /// set: the groups it did not read join its input with zero weights, so at the start it acts
    /// exactly as released, and fine-tuning teaches it what the new groups say (a walking default
    /// grown into one that also sees the box). Omitted from serialisations when false.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub widen_default: bool,
    /// The encoder of each image group a network reads, by group name
    /// (`[agent.encoders.egocentric_camera]`, e.g. `channels = [8, 16, 16]`); an image group
    /// without an entry gets the paper's ResNet (16, 32, 32; two blocks per stage; 256 features).
    /// Every network reading the group (policy, critic, a learned default that reads it) has its
    /// own. Omitted from serialisations when empty.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub encoders: std::collections::BTreeMap<infoasym_spec::ObsGroup, infoasym_spec::ImageEncoderArch>,
}

impl AlphaSchedule {
    /// True for a fixed α (what configurations leave out when they serialise).
    pub fn is_constant(&self) -> bool {
        *self == AlphaSchedule::Constant
    }
}

impl AgentConfig {
    /// The image encoder for a network whose input layout is `layout` (`None` without an image
    /// group).
    pub fn image_encoder(&self, layout: &infoasym_spec::InfoLayout) -> Option<infoasym_spec::ImageEncoderArch> {
        let group = layout.groups.iter().find(|g| g.image.is_some())?.group;
        Some(self.encoders.get(&group).cloned().unwrap_or_default())
    }
}

impl Default for AgentConfig {
    fn default() -> Self {
        AgentConfig {
            policy_info: InfoSet::empty(),
            default_info: InfoSet::parse("proprio").unwrap_or_default(),
            default_mode: DefaultMode::Learned,
            regularization: Regularization::KlRegularized,
            alpha: 0.01,
            alpha_schedule: AlphaSchedule::Constant,
            entropy_bonus: 1e-4,
            actor_sizes: vec![300, 200],
            critic_sizes: vec![400, 300],
            default_sizes: vec![300, 200],
            task_encoder: 50,
            sigma_min: 0.1,
            sigma_max: 1.0,
            lr_actor: 5e-4,
            lr_critic: 5e-4,
            lr_default: 5e-4,
            batch_size: 512,
            unroll: 10,
            discount: 0.99,
            retrace_lambda: 1.0,
            target_period: 100,
            default_target_period: 100,
            old_policy_period: 100,
            value_samples: 4,
            critic_layer_norm: false,
            normalize_observations: false,
            target_kl: None,
            target_entropy: None,
            head_penalty: None,
            alpha_lr: None,
            default_freeze_env_steps: 0,
            widen_default: false,
            encoders: std::collections::BTreeMap::new(),
        }
    }
}

impl AgentConfig {
    /// α at learner step `step` from the constant or the schedule (the dual's α, with
    /// `target_kl`, lives in the learner's [`crate::alpha::Alpha`]).
    pub fn alpha_at(&self, step: u64) -> f32 {
        crate::alpha::Alpha::from_settings(self.alpha, self.alpha_schedule, None, None).at(step)
    }

    /// The α controller these settings describe.
    pub fn alpha_controller(&self) -> crate::alpha::Alpha {
        crate::alpha::Alpha::from_settings(self.alpha, self.alpha_schedule, self.target_kl, self.alpha_lr)
    }

    /// Checks every size, count and rate; the error starts with the field's path
    /// (`actor_sizes[1]: ...`), relative to the `[agent]` table.
    pub fn validate(&self) -> Result<(), String> {
        let positive = |name: &str, v: f64| {
            if v > 0.0 && v.is_finite() { Ok(()) } else { Err(format!("{name}: must be a positive number, got {v}")) }
        };
        let non_negative = |name: &str, v: f32| {
            if v >= 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(format!("{name}: must be a finite number ≥ 0, got {v}"))
            }
        };
        positive("lr_actor", self.lr_actor)?;
        positive("lr_critic", self.lr_critic)?;
        positive("lr_default", self.lr_default)?;
        for (name, v) in
            [("batch_size", self.batch_size), ("unroll", self.unroll), ("value_samples", self.value_samples)]
        {
            if v == 0 {
                return Err(format!("{name}: must be at least 1"));
            }
        }
        if !(0.0..1.0).contains(&self.discount) {
            return Err(format!("discount: must be in [0, 1), got {}", self.discount));
        }
        if !(0.0..=1.0).contains(&self.retrace_lambda) {
            return Err(format!("retrace_lambda: must be in [0, 1], got {}", self.retrace_lambda));
        }
        if !(self.sigma_min > 0.0 && self.sigma_min.is_finite()) {
            return Err(format!("sigma_min: must be a positive number, got {}", self.sigma_min));
        }
        if !(self.sigma_max > self.sigma_min && self.sigma_max.is_finite()) {
            return Err(format!(
                "sigma_max: must be finite and above sigma_min {}, got {}",
                self.sigma_min, self.sigma_max
            ));
        }
        non_negative("alpha", self.alpha)?;
        if let Some(t) = self.target_kl {
            if !(t > 0.0 && t.is_finite()) {
                return Err(format!("target_kl: must be a positive number of nats per step, got {t}"));
            }
            if !self.regularization.uses_default() {
                return Err(format!(
                    "target_kl: needs a default policy to measure KL[π‖π0] against; regularization {:?} has none",
                    self.regularization
                ));
            }
            if self.alpha <= 0.0 {
                return Err("alpha: must be above 0 with target_kl (it is log α's starting point)".into());
            }
            if self.alpha_schedule != AlphaSchedule::Constant {
                return Err("alpha_schedule: target_kl sets α itself; leave alpha_schedule out".into());
            }
        }
        if let Some(t) = self.target_entropy {
            if !t.is_finite() {
                return Err(format!("target_entropy: must be a finite number of nats per state, got {t}"));
            }
            if self.regularization != Regularization::EntropyBonus {
                return Err(format!(
                    "target_entropy: sets the entropy bonus; it needs regularization = \"entropy_bonus\", not {:?}",
                    self.regularization
                ));
            }
            if self.entropy_bonus <= 0.0 {
                return Err("entropy_bonus: must be above 0 with target_entropy (it is log λ's starting point)".into());
            }
        }
        if let Some(c) = self.head_penalty {
            non_negative("head_penalty", c)?;
        }
        if let Some(lr) = self.alpha_lr {
            positive("alpha_lr", lr)?;
            if self.target_kl.is_none() && self.target_entropy.is_none() {
                return Err("alpha_lr: only applies with target_kl or target_entropy".into());
            }
        }
        if self.default_freeze_env_steps > 0 && self.default_mode != DefaultMode::Finetune {
            return Err(format!(
                "default_freeze_env_steps: only applies to default_mode = \"finetune\", not {:?}",
                self.default_mode
            ));
        }
        if self.widen_default && self.default_mode != DefaultMode::Finetune {
            return Err(format!(
                "widen_default: only applies to default_mode = \"finetune\", not {:?}",
                self.default_mode
            ));
        }
        non_negative("entropy_bonus", self.entropy_bonus)?;
        if let AlphaSchedule::Linear { final_alpha, steps } = self.alpha_schedule {
            non_negative("alpha_schedule.final_alpha", final_alpha)?;
            if steps == 0 {
                return Err("alpha_schedule.steps: must be at least 1".into());
            }
        }
        for (name, sizes) in [
            ("actor_sizes", &self.actor_sizes),
            ("critic_sizes", &self.critic_sizes),
            ("default_sizes", &self.default_sizes),
        ] {
            if sizes.is_empty() {
                return Err(format!("{name}: must list at least one layer width"));
            }
            if let Some(i) = sizes.iter().position(|&w| w == 0) {
                return Err(format!("{name}[{i}]: a layer width must be at least 1"));
            }
        }
        for (name, v) in [
            ("target_period", self.target_period),
            ("default_target_period", self.default_target_period),
            ("old_policy_period", self.old_policy_period),
        ] {
            if v == 0 {
                return Err(format!("{name}: must be at least 1"));
            }
        }
        Ok(())
    }
}

impl RunConfig {
    /// Checks every count against the agent it feeds; the error starts with the field's path
    /// relative to the `[run]` table.
    pub fn validate(&self, agent: &AgentConfig) -> Result<(), String> {
        for (name, v) in [
            ("total_env_steps", self.total_env_steps),
            ("actors", self.actors as u64),
            ("env_steps_per_update", self.env_steps_per_update as u64),
            ("checkpoint_every", self.checkpoint_every),
        ] {
            if v == 0 {
                return Err(format!("{name}: must be at least 1"));
            }
        }
        if self.eval_episodes == Some(0) {
            return Err("eval_episodes: must be at least 1".into());
        }
        if self.eval_every_env_steps == 0 && (self.eval_episodes.is_some() || self.eval_seed.is_some()) {
            return Err("eval_episodes / eval_seed: only apply with eval_every_env_steps > 0".into());
        }
        let sequence = agent.unroll + 1;
        if self.replay_capacity < agent.batch_size * sequence {
            return Err(format!(
                "replay_capacity: {} cannot hold one batch of {} sequences of {sequence} steps (agent.batch_size × (agent.unroll + 1) = {})",
                self.replay_capacity,
                agent.batch_size,
                agent.batch_size * sequence
            ));
        }
        if self.min_replay > self.replay_capacity {
            return Err(format!(
                "min_replay: {} is more than replay_capacity {}: learning would never start",
                self.min_replay, self.replay_capacity
            ));
        }
        Ok(())
    }
}

/// How long and how to run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunConfig {
    /// Stop after this many environment steps.
    pub total_env_steps: u64,
    /// Parallel actors (environments stepped on threads).
    pub actors: usize,
    /// Environment transitions collected per learner update (the replay ratio).
    pub env_steps_per_update: usize,
    /// Transitions in replay before learning starts.
    pub min_replay: usize,
    /// Replay capacity in transitions (paper 1e6).
    pub replay_capacity: usize,
    /// Write a checkpoint every this many rounds (one episode per actor).
    pub checkpoint_every: u64,
    /// Seed.
    pub seed: u64,
    /// Uniform random actions for the first this many env steps (SAC-style warm-up), recorded
    /// with their behaviour log-probability −A·ln 2; 0 (the paper) acts with the policy from the
    /// start. Omitted from serialisations when 0, so older run configs keep their fingerprint.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub warmup_env_steps: u64,
    /// Act concurrently with learning: actors step on one thread while the learner updates on
    /// another, and the acting snapshot is refreshed every this many env steps (counted over all
    /// actors) instead of once per round. Each such *segment* the learner performs the updates
    /// that the data up to the previous segment's end made due, on the replay as it was then, and
    /// the actors act with the parameters as they were then; both sides meet at the segment's end.
    /// So the policy acts one segment of updates behind, and a run is still the same whatever the
    /// machine's load. 0 (the default) alternates acting and learning as described in the trainer.
    /// Omitted from serialisations when 0, so older run configs keep their fingerprint.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub snapshot_every_env_steps: u64,
    /// Evaluate the policy (mean actions, `eval_episodes` fixed episodes) before training, then
    /// at the first round end at or past every multiple of this many env steps, and at the end;
    /// one row per evaluation in `eval.csv`. 0 (the default) never evaluates. Evaluation reads
    /// the networks and draws from no training RNG, so it does not change the run. Omitted from
    /// serialisations when 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub eval_every_env_steps: u64,
    /// Episodes per periodic evaluation (10 when omitted).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eval_episodes: Option<usize>,
    /// Base seed of the evaluation episodes: the same list for every run and every arm of a
    /// comparison, whatever the run's own seed ([`DEFAULT_EVAL_SEED`] when omitted).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eval_seed: Option<u64>,
}

/// Base seed of periodic evaluations when `run.eval_seed` is omitted.
pub const DEFAULT_EVAL_SEED: u64 = 0xE7A1_5EED;

impl RunConfig {
    /// Episodes per periodic evaluation.
    pub fn eval_episodes(&self) -> usize {
        self.eval_episodes.unwrap_or(10)
    }

    /// Base seed of the evaluation episodes.
    pub fn eval_seed(&self) -> u64 {
        self.eval_seed.unwrap_or(DEFAULT_EVAL_SEED)
    }

    /// The run's budget and schedule as both learners' loops describe it (checkpoints in
    /// rounds).
    pub fn budget(&self) -> crate::run::budget::RunBudget {
        crate::run::budget::RunBudget {
            env_steps: self.total_env_steps,
            eval_every: self.eval_every_env_steps,
            eval_episodes: self.eval_episodes(),
            checkpoint_every: self.checkpoint_every,
        }
    }
}

fn is_zero(v: &u64) -> bool {
    *v == 0
}

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig {
            total_env_steps: 200_000,
            actors: 2,
            env_steps_per_update: 16,
            min_replay: 2_000,
            replay_capacity: 1_000_000,
            checkpoint_every: 5,
            seed: 0,
            warmup_env_steps: 0,
            snapshot_every_env_steps: 0,
            eval_every_env_steps: 0,
            eval_episodes: None,
            eval_seed: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::AgentConfig;

    #[test]
    fn the_head_penalty_is_checked_by_name_and_left_out_of_serialisations_when_off() {
        for bad in [-1e-3, f32::NAN, f32::INFINITY] {
            let cfg = AgentConfig { head_penalty: Some(bad), ..AgentConfig::default() };
            let err = cfg.validate().expect_err("refused");
            assert!(err.starts_with("head_penalty: "), "{err}");
        }
        for good in [0.0, 1e-3] {
            assert_eq!(AgentConfig { head_penalty: Some(good), ..AgentConfig::default() }.validate(), Ok(()));
        }
        let off = serde_json::to_string(&AgentConfig::default()).expect("serialises");
        assert!(!off.contains("head_penalty"), "{off}");
        let on = serde_json::to_string(&AgentConfig { head_penalty: Some(1e-3), ..AgentConfig::default() })
            .expect("serialises");
        let back: AgentConfig = serde_json::from_str(&on).expect("reads back");
        assert_eq!(back.head_penalty, Some(1e-3));
    }
}
