//! One V-trace update (the paper's Algorithm 1 with IMPALA's off-policy correction), on a
//! batch of B unrolls of T steps:
//! 1. the agent's core is replayed from the unroll's stored state over all T + 1 observations
//!    (its state zeroed at episode starts): logits, values V(x_t), bootstrap V(x_T);
//! 2. the default's logits on its own information set (a vector default: one row; the uniform
//!    default: the constant −ln|A|); KL_t = KL[π(·|x_t) ‖ π0(·|x^D_t)], analytic;
//! 3. regularised rewards r̃_t = clip(r_t) − α·KL_t (stop-gradient), discounts γ·(1 − end_t),
//!    log ρ_t = log π(a_t|x_t) − log μ(a_t|x_t); V-trace targets v_t and advantages A_t
//!    (`losses/vtrace.rs`);
//! 4. agent loss (time-mean, acme's): −log π(a_t)·A_t + baseline_cost·½(v_t − V(x_t))² +
//!    α·KL[π ‖ sg(π0)]; default loss: KL[sg(π) ‖ π0] (distillation); one backward pass, each
//!    network's gradients taken from it and applied by its own Adam.

use super::actor::{Unroll, rows};
use super::config::{DefaultKind, VtraceConfig};
use super::losses::categorical::log_probs;
use super::losses::policy_head::PolicyHead;
use super::losses::vtrace::{VtraceParams, vtrace_batch};
use super::networks::{AgentNet, DefaultNet, zero_state};
use crate::LearnError;
use crate::alpha::Alpha;
use crate::networks::with_stable_ids;
use crate::packing::ObsPacking;
use burn::module::Module;
use burn::nn::LstmState;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer, grad_clipping::GradientClippingConfig};
use burn::tensor::{Device, Tensor};
use infoasym_spec::Selector;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Losses and diagnostics of one update.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct VtraceStats {
    /// Policy-gradient loss.
    pub pg_loss: f32,
    /// Baseline (value) loss, before its weight.
    pub value_loss: f32,
    /// Mean KL[π ‖ π0] per step (nats).
    pub mean_kl: f32,
    /// Mean H(π).
    pub policy_entropy: f32,
    /// Mean H(π0) (ln|A| for the uniform default).
    pub default_entropy: f32,
    /// Fraction of steps whose importance weight ρ was clipped at ρ̄ (by more than float noise:
    /// ρ > 1.001·ρ̄).
    pub clipped_rho: f32,
    /// Mean regularised V-trace target.
    pub mean_target: f32,
    /// Fraction of steps whose importance weight ρ = π/μ is below 1 by more than float noise
    /// (ρ < 0.999): the other side of the correction, which a replayed batch (acted by an older
    /// policy) shows and an on-policy one does not.
    pub rho_below_one: f32,
    /// The α this update used (constant, scheduled, or the dual's with `target_kl`).
    pub alpha: f32,
}

/// Parameter ids of the agent's and the default's networks (stable, so optimiser states saved
/// by one process apply to the networks another builds).
pub const AGENT_IDS: u64 = 5_000_000;
/// See [`AGENT_IDS`].
pub const DEFAULT_IDS: u64 = 6_000_000;

/// The learner's own counters in a checkpoint.
#[derive(Debug, Serialize, Deserialize)]
struct LearnerState {
    steps: u64,
    alpha_dual: Option<crate::alpha_dual::AlphaDual>,
}

/// The learner: agent and default networks with their optimisers.
pub struct VtraceLearner {
    config: VtraceConfig,
    agent: AgentNet,
    default: Option<DefaultNet>,
    opt_agent: ModuleOptimizer,
    opt_default: ModuleOptimizer,
    head: PolicyHead,
    packing: ObsPacking,
    policy_selector: Selector,
    default_selector: Selector,
    device: Device,
    steps: u64,
    frozen_default: bool,
    alpha: Alpha,
}

fn adam(clip: f32) -> ModuleOptimizer {
    let clipping = (clip > 0.0).then_some(GradientClippingConfig::Norm(clip));
    AdamConfig::new().with_beta_1(0.0).with_beta_2(0.99).with_epsilon(1e-8).with_grad_clipping(clipping).init()
}

fn state_from(v: &(Vec<f32>, Vec<f32>), batch: usize, device: &Device) -> LstmState<2> {
    let h = v.0.len() / batch.max(1);
    LstmState::new(rows(v.0.clone(), batch, h, device), rows(v.1.clone(), batch, h, device))
}

fn values(t: Tensor<2>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().unwrap_or_default()
}

impl VtraceLearner {
    /// A learner around freshly built networks (see [`super::trainer`] for how they are built
    /// from a seed). `agent` and `default` must live on the autodiff device.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        config: VtraceConfig,
        agent: AgentNet,
        default: Option<DefaultNet>,
        head: PolicyHead,
        packing: ObsPacking,
        policy_selector: Selector,
        default_selector: Selector,
        device: Device,
    ) -> Self {
        VtraceLearner {
            alpha: Alpha::from_settings(config.alpha, config.alpha_schedule, config.target_kl, config.alpha_lr),
            opt_agent: adam(config.grad_clip),
            opt_default: adam(config.grad_clip),
            config,
            agent,
            default,
            head,
            packing,
            policy_selector,
            default_selector,
            device,
            steps: 0,
            frozen_default: false,
        }
    }

    /// Holds the default fixed (a loaded default used frozen): no distillation step.
    pub fn with_frozen_default(mut self, frozen: bool) -> Self {
        self.frozen_default = frozen;
        self
    }

    /// Updates done.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Networks, optimiser states, the update count and α's dual variable as named blobs
    /// (one checkpoint's learner half; [`VtraceLearner::restore`] reads them back).
    pub fn checkpoint_parts(&self) -> Result<BTreeMap<String, Vec<u8>>, LearnError> {
        let opt =
            |o: &ModuleOptimizer| o.into_bytes().map(|b| b.to_vec()).map_err(|e| LearnError::Weights(format!("{e:?}")));
        let mut parts = BTreeMap::new();
        parts.insert("agent".into(), crate::weights::module_bytes(&self.agent.valid())?);
        if let Some(d) = &self.default {
            parts.insert("default".into(), crate::weights::module_bytes(&d.valid())?);
        }
        parts.insert("opt_agent".into(), opt(&self.opt_agent)?);
        parts.insert("opt_default".into(), opt(&self.opt_default)?);
        let own = LearnerState { steps: self.steps, alpha_dual: self.alpha.dual().cloned() };
        parts.insert("learner".into(), serde_json::to_vec(&own).map_err(|e| LearnError::Weights(e.to_string()))?);
        Ok(parts)
    }

    /// Restores what [`VtraceLearner::checkpoint_parts`] wrote into a learner built from the
    /// same configuration and seed.
    pub fn restore(&mut self, parts: &BTreeMap<String, Vec<u8>>) -> Result<(), LearnError> {
        let get = |k: &str| parts.get(k).ok_or_else(|| LearnError::Weights(format!("checkpoint lacks `{k}`")));
        let mut agent = self.agent.clone();
        crate::weights::load_into(&mut agent, get("agent")?, "agent")?;
        self.agent = with_stable_ids(agent, AGENT_IDS);
        if let Some(d) = self.default.take() {
            let mut d = d;
            crate::weights::load_into(&mut d, get("default")?, "default")?;
            self.default = Some(with_stable_ids(d, DEFAULT_IDS));
        }
        let dec = |k: &str| -> Result<ModuleOptimizer, LearnError> {
            adam(self.config.grad_clip)
                .from_bytes(burn::tensor::Bytes::from_bytes_vec(get(k)?.clone()))
                .map_err(|e| LearnError::Weights(format!("{k}: {e:?}")))
        };
        self.opt_agent = dec("opt_agent")?;
        self.opt_default = dec("opt_default")?;
        let own: LearnerState =
            serde_json::from_slice(get("learner")?).map_err(|e| LearnError::Weights(format!("learner: {e}")))?;
        self.steps = own.steps;
        match own.alpha_dual {
            Some(dual) => self.alpha.restore_dual(dual).map_err(LearnError::Weights)?,
            None if self.alpha.dual().is_some() => {
                return Err(LearnError::Weights("the checkpoint has no dual variable for this run's target_kl".into()));
            }
            None => {}
        }
        Ok(())
    }

    /// The agent, without autodiff (for actors and evaluation).
    pub fn agent(&self) -> AgentNet {
        self.agent.valid()
    }

    /// The learned default, without autodiff.
    pub fn default_net(&self) -> Option<DefaultNet> {
        self.default.as_ref().map(|d| d.valid())
    }

    /// The head.
    pub fn head(&self) -> PolicyHead {
        self.head
    }

    /// The default's probabilities for a categorical vector default (it reads nothing), else
    /// `None`.
    pub fn vector_default_probs(&self) -> Option<Vec<f32>> {
        if !self.head.is_categorical() {
            return None;
        }
        match self.default.as_ref()?.valid() {
            DefaultNet::Vector(v) => {
                let lp = log_probs(v.logits.val());
                Some(values(lp).iter().map(|l| l.exp()).collect())
            }
            _ => None,
        }
    }

    /// The agent's logits on every observation of `u`, without gradients, flattened.
    pub fn plain_logits(&self, u: &Unroll) -> Result<Vec<f32>, LearnError> {
        let agent = self.agent.valid();
        let plain = Device::flex();
        let x = Tensor::from_data(self.inputs(u, &self.policy_selector)?.into_data(), &plain);
        let out = agent.forward(x, &u.starts, u.batch, state_from(&u.agent_state, u.batch, &plain));
        Ok(values(out.logits))
    }

    /// The inputs a selector picks from every observation of `u`, `[(T+1)·B, D]`.
    fn inputs(&self, u: &Unroll, selector: &Selector) -> Result<Tensor<2>, LearnError> {
        let n = (u.len + 1) * u.batch;
        let (fd, pd) = (self.packing.vector_dim(), self.packing.pixel_dim());
        let mut full = Vec::with_capacity(self.packing.obs_dim());
        let mut x = Vec::with_capacity(n * selector.dim().max(1));
        for i in 0..n {
            self.packing.join(&u.floats[i * fd..(i + 1) * fd], &u.bytes[i * pd..(i + 1) * pd], &mut full);
            selector.select_into(&full, &mut x)?;
        }
        Ok(rows(x, n, selector.dim(), &self.device))
    }

    /// One update on `u`.
    pub fn update(&mut self, u: &Unroll) -> Result<VtraceStats, LearnError> {
        let (b, t_len, head) = (u.batch, u.len, self.head);
        let (n, n_all) = (t_len * b, (t_len + 1) * b);
        let dev = self.device.clone();
        // This update's α (from the shared controller) is the one the rewards and the policy
        // loss read.
        let mut cfg = self.config.clone();
        cfg.alpha = self.alpha.at(self.steps);
        // 1. The agent over all T + 1 observations.
        let x = self.inputs(u, &self.policy_selector)?;
        let out = self.agent.forward(x, &u.starts, b, state_from(&u.agent_state, b, &dev));
        let o = out.logits.narrow(0, 0, n);
        let v_all = out.values;
        let v_now = v_all.clone().narrow(0, 0, n);
        let bootstrap = values(v_all.narrow(0, n, b));
        // 2. The default's raw outputs at t < T (one row for a vector default); none for the
        // uniform default.
        let o0: Option<Tensor<2>> = match (&self.default, cfg.default.kind) {
            (_, DefaultKind::Uniform) | (None, _) => None,
            (Some(d), _) => {
                let vector = matches!(d, DefaultNet::Vector(_));
                let x = if vector { Tensor::zeros([n_all, 0], &dev) } else { self.inputs(u, &self.default_selector)? };
                let state = u.default_state.as_ref().map(|s| state_from(s, b, &dev));
                let state = match (d.recurrent_hidden(), state) {
                    (Some(h), None) => Some(zero_state(b, h, &dev)),
                    (_, s) => s,
                };
                let (raw, _) = d.forward(x, &u.starts, b, state);
                Some(if vector { raw.narrow(0, 0, 1) } else { raw.narrow(0, 0, n) })
            }
        };
        // KL[π ‖ sg(π0)] for the agent, KL[sg(π) ‖ π0] for the default. The uniform default:
        // zero logits (KL = ln|A| − H) for the categorical head; for the Gaussian head, whose
        // "uniform" is improper, −H(π) (the same up to a constant: an entropy bonus).
        let (kl_agent, kl_default, default_entropy) = match (&o0, head) {
            (Some(o0), _) => (
                head.kl(o.clone(), o0.clone().detach()),
                Some(head.kl(o.clone().detach(), o0.clone())),
                head.entropy(o0.clone()).mean(),
            ),
            (None, PolicyHead::Categorical { actions }) => {
                let zeros: Tensor<2> = Tensor::zeros([1, actions], &dev);
                (head.kl(o.clone(), zeros), None, Tensor::full([1], (actions as f32).ln(), &dev))
            }
            (None, PolicyHead::Gaussian { .. }) => {
                (head.entropy(o.clone()).neg(), None, Tensor::full([1], f32::NAN, &dev))
            }
        };
        let lp_taken = head.log_prob(o.clone(), &u.actions);
        // 3. V-trace on plain numbers.
        let kl_vals = values(kl_agent.clone().detach());
        let lp_taken_vals = values(lp_taken.clone().detach());
        let v_vals = values(v_now.clone().detach());
        // Time-major [T, B] → batch-major [B, T] for the per-trajectory recursion.
        let to_bt = |v: &dyn Fn(usize) -> f64| -> Vec<f64> {
            let mut out = Vec::with_capacity(n);
            for s in 0..b {
                for t in 0..t_len {
                    out.push(v(t * b + s));
                }
            }
            out
        };
        let (step_rewards, step_discounts) = rewards_and_discounts(u, &kl_vals, &cfg);
        let rewards = to_bt(&|i| step_rewards[i]);
        let discounts = to_bt(&|i| step_discounts[i]);
        let log_rhos = to_bt(&|i| f64::from(lp_taken_vals[i] - u.behaviour_log_probs[i]));
        let vals = to_bt(&|i| f64::from(v_vals[i]));
        let params = VtraceParams {
            clip_rho: f64::from(cfg.clip_rho),
            clip_pg_rho: f64::from(cfg.clip_pg_rho),
            clip_c: f64::from(cfg.clip_c),
            lambda: 1.0,
        };
        let boot: Vec<f64> = bootstrap.iter().map(|&v| f64::from(v)).collect();
        let vt = vtrace_batch(b, &vals, &boot, &rewards, &discounts, &log_rhos, &params);
        // Back to time-major.
        let to_tb = |v: &[f64]| -> Vec<f32> {
            let mut out = vec![0.0; n];
            for s in 0..b {
                for t in 0..t_len {
                    out[t * b + s] = v[s * t_len + t] as f32;
                }
            }
            out
        };
        let vs = rows(to_tb(&vt.vs), n, 1, &dev);
        let adv = rows(to_tb(&vt.pg_advantages), n, 1, &dev);
        // 4. Losses.
        let pg_loss = (lp_taken * adv).mean().neg();
        let value_loss = (vs - v_now).powi_scalar(2).mean() * 0.5;
        let kl_loss = kl_agent.clone().mean() * cfg.alpha;
        let agent_loss = pg_loss.clone() + value_loss.clone() * cfg.baseline_cost + kl_loss;
        let learned = self.default.is_some() && cfg.default.kind.is_learned() && !self.frozen_default;
        let total = match kl_default {
            Some(kl_default) if learned => agent_loss.clone() + kl_default.mean(),
            _ => agent_loss.clone(),
        };
        let scalar = |t: Tensor<1>| t.into_scalar::<f32>();
        let total_value = scalar(total.clone().detach());
        if !total_value.is_finite() {
            return Err(LearnError::NonFinite { loss: "v-trace agent", value: total_value, step: self.steps });
        }
        let stats = VtraceStats {
            pg_loss: scalar(pg_loss.detach()),
            value_loss: scalar(value_loss.detach()),
            mean_kl: kl_vals.iter().sum::<f32>() / n as f32,
            policy_entropy: scalar(head.entropy(o).mean().detach()),
            default_entropy: scalar(default_entropy.detach()),
            clipped_rho: log_rhos.iter().filter(|&&l| l.exp() > 1.001 * params.clip_rho).count() as f32 / n as f32,
            mean_target: vt.vs.iter().sum::<f64>() as f32 / n as f32,
            rho_below_one: log_rhos.iter().filter(|&&l| l.exp() < 0.999).count() as f32 / n as f32,
            alpha: cfg.alpha,
        };
        let mut grads = total.backward();
        let g_agent = GradientsParams::from_module(&mut grads, &self.agent);
        self.agent = self.opt_agent.step(cfg.lr, self.agent.clone(), g_agent);
        if learned && let Some(d) = self.default.take() {
            let g_default = GradientsParams::from_module(&mut grads, &d);
            self.default = Some(self.opt_default.step(cfg.lr_default, d, g_default));
        }
        self.steps += 1;
        self.alpha.observe_kl(stats.mean_kl);
        Ok(stats)
    }
}

/// Per step (time-major `[T·B]`) the reward V-trace sees and its discount: r_t − α·KL_t, with
/// γ·V(x_final) added where the episode was cut by its time limit (a truncation bootstraps from
/// the value of the state it stopped in), and γ·(1 − end_t), which stops the recursion at every
/// episode end (the next recorded observation is the new episode's first). So the target at a
/// truncation is r + γ·V(x_final) and at a termination r alone.
pub(crate) fn rewards_and_discounts(u: &Unroll, kl: &[f32], cfg: &VtraceConfig) -> (Vec<f64>, Vec<f64>) {
    let (alpha, gamma) = (f64::from(cfg.alpha), f64::from(cfg.discount));
    let rewards = (0..u.rewards.len())
        .map(|i| {
            let r = f64::from(cfg.reward_clip.apply(u.rewards[i])) - alpha * f64::from(kl[i]);
            r + gamma * f64::from(u.truncations[i]) * f64::from(u.truncation_values[i])
        })
        .collect();
    let discounts = u.ends.iter().map(|&e| gamma * (1.0 - f64::from(e))).collect();
    (rewards, discounts)
}

#[cfg(test)]
mod tests {
    use super::super::actor::Unroll;
    use super::super::config::VtraceConfig;
    use super::super::losses::vtrace::{VtraceParams, vtrace_batch};
    use super::rewards_and_discounts;

    /// One step in each of three environments, reward 1 everywhere: environment 0's episode is
    /// cut by its time limit (the agent valued its last observation at 5), environment 1's
    /// terminates, environment 2's goes on.
    fn hand_built() -> Unroll {
        Unroll {
            batch: 3,
            len: 1,
            floats: Vec::new(),
            bytes: Vec::new(),
            starts: vec![1.0, 1.0, 1.0, 1.0, 1.0, 0.0],
            actions: vec![0.0; 3],
            behaviour_log_probs: vec![0.0; 3],
            rewards: vec![1.0; 3],
            ends: vec![1.0, 1.0, 0.0],
            truncations: vec![1.0, 0.0, 0.0],
            truncation_values: vec![5.0, 0.0, 0.0],
            agent_state: (Vec::new(), Vec::new()),
            default_state: None,
        }
    }

    #[test]
    fn a_time_limit_bootstraps_from_the_last_states_value_and_a_termination_does_not() {
        let cfg = VtraceConfig { discount: 0.9, alpha: 0.0, ..VtraceConfig::default() };
        let (rewards, discounts) = rewards_and_discounts(&hand_built(), &[0.0; 3], &cfg);
        let gamma = f64::from(cfg.discount);
        let p = VtraceParams { clip_rho: 1.0, clip_pg_rho: 1.0, clip_c: 1.0, lambda: 1.0 };
        // On-policy (log ρ = 0), V(x_0) = 2 everywhere, and the value after the step — the new
        // episode's first observation for 0 and 1 — is 7: it must reach only environment 2.
        let target = |s: usize| vtrace_batch(1, &[2.0], &[7.0], &[rewards[s]], &[discounts[s]], &[0.0], &p).vs[0];
        assert!((target(0) - (1.0 + gamma * 5.0)).abs() < 1e-12, "truncation: r + γ V(x_final), got {}", target(0));
        assert!((target(1) - 1.0).abs() < 1e-12, "termination: r alone, got {}", target(1));
        assert!((target(2) - (1.0 + gamma * 7.0)).abs() < 1e-12, "running: r + γ V(x_1), got {}", target(2));
        // The policy-gradient advantage sees the same bootstrap.
        let adv = vtrace_batch(1, &[2.0], &[7.0], &[rewards[0]], &[discounts[0]], &[0.0], &p).pg_advantages[0];
        assert!((adv - (1.0 + gamma * 5.0 - 2.0)).abs() < 1e-12, "{adv}");
        // The KL term still enters every reward.
        let cfg = VtraceConfig { alpha: 0.5, ..cfg };
        let (with_kl, _) = rewards_and_discounts(&hand_built(), &[2.0, 2.0, 2.0], &cfg);
        assert!(
            (with_kl[0] - gamma * 5.0).abs() < 1e-9 && with_kl[1].abs() < 1e-9,
            "r − α·KL = 0, plus γ V: {with_kl:?}"
        );
    }
}
