//! The learner: one SVG(0) update with Retrace targets and a default policy (Algorithm 2).
//!
//! Per step, on a batch of B sequences of K transitions:
//! 1. targets (no gradients): V(x) = E_{a∼π_T}[Q_T(x,a)] − α·KL[π_O(x) ‖ π0_T(x)] (the penalty
//!    of the chosen scheme; none for bonus-only schemes), Q_T(x_t, a_t), c_t = λ·min(1, π_T/μ),
//!    then Q^ret by the Retrace recursion (`losses/retrace.rs`);
//! 2. critic: ½(Q^ret − Q_O(x_t, a_t))², masked mean;
//! 3. actor (SVG(0)): −Q_T(x, μ_O + σ_O·ε) + α·KL[π_O ‖ π0_T], reparameterised through the
//!    target critic (as acme), gradients into the actor only;
//! 4. default policy: KL[π_O ‖ π0_O] (distillation of π into π0), gradients into π0 only;
//! 5. hard target copies every P_a (actor, critic) and P_d (default) steps.
//!
//! Deviations from acme, on purpose: the entropy is analytic (acme's sample entropy has zero
//! expected gradient); masked means divide by the number of real transitions (acme divides by
//! B·K including padding); sequences never cross episodes (acme's may, with a dummy step).

use crate::acting::Actor;
use crate::alpha::Alpha;
use crate::alpha_dual::{AlphaDual, DEFAULT_ALPHA_LR};
use crate::batch::Batch;
use crate::config::{AgentConfig, DefaultMode, Regularization};
use crate::distributions::entropy;
use crate::losses::actor::{actor_loss, head_logit_penalty};
use crate::losses::critic::critic_loss;
use crate::losses::distillation::distillation_loss;
use crate::losses::kl::regularizer;
use crate::networks::{Critic, GaussianPolicy, PlainExp, with_stable_ids};
use crate::normalization::{NetworkInput, RunningMeanStd};
use crate::targets::{Priors, TargetNetworks, TargetPasses, retrace};
use crate::tensors::{Shapes, on_device, scalar, tensor};

/// Parameter-id ranges of the three networks (see [`with_stable_ids`]).
const POLICY_IDS: u64 = 1_000_000;
const CRITIC_IDS: u64 = 2_000_000;
const DEFAULT_IDS: u64 = 3_000_000;
use crate::LearnError;
use crate::weights::{LoadedDefault, load_policy, module_bytes, widen_default};
use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::Device;
use infoasym_spec::{Affine, InfoSet, ObsGroup, ObservationSpec, PolicyArchitecture, Selector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Losses and diagnostics of one step.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct StepStats {
    /// Critic loss.
    pub critic_loss: f32,
    /// Actor loss.
    pub policy_loss: f32,
    /// Default-policy loss (0 when π0 is not trained).
    pub default_loss: f32,
    /// Mean KL[π_O ‖ π0_O] over real transitions (NaN without a default policy).
    pub mean_kl: f32,
    /// Mean entropy of π0 (NaN without a default policy).
    pub default_entropy: f32,
    /// Mean entropy of π.
    pub policy_entropy: f32,
    /// Mean Q^ret target.
    pub q_target: f32,
    /// The α this step used (the schedule's, or the dual variable's with `target_kl`); with
    /// `target_entropy`, the entropy bonus λ it used.
    pub alpha: f32,
}

impl StepStats {
    /// Adds `s` field by field (metrics rows average the sum over their updates).
    pub fn accumulate(&mut self, s: &StepStats) {
        self.critic_loss += s.critic_loss;
        self.policy_loss += s.policy_loss;
        self.default_loss += s.default_loss;
        self.mean_kl += s.mean_kl;
        self.default_entropy += s.default_entropy;
        self.policy_entropy += s.policy_entropy;
        self.q_target += s.q_target;
        self.alpha += s.alpha;
    }
}

/// Everything the learner needs to know about the environment and the default.
pub struct LearnerSetup<'a> {
    /// The environment's observation layout.
    pub obs_spec: &'a ObservationSpec,
    /// Number of actions.
    pub action_dim: usize,
    /// A pretrained default for `frozen` / `finetune`.
    pub loaded_default: Option<&'a LoadedDefault>,
    /// Seed for parameter init and the learner's noise.
    pub seed: u64,
}

/// The learner state: online and target networks, optimisers, counters, RNG.
pub struct Learner {
    /// The agent config.
    pub config: AgentConfig,
    /// Actor / critic architecture.
    pub policy_arch: PolicyArchitecture,
    /// Default-policy architecture (when one exists).
    pub default_arch: Option<PolicyArchitecture>,
    policy_sel: Selector,
    default_sel: Selector,
    device: Device,
    plain: Device,
    policy: GaussianPolicy,
    policy_target: GaussianPolicy,
    critic: Critic,
    critic_target: Critic,
    default: Option<GaussianPolicy>,
    default_target: Option<GaussianPolicy>,
    opt_policy: ModuleOptimizer,
    opt_critic: ModuleOptimizer,
    opt_default: ModuleOptimizer,
    /// Where π0 comes from and whether it is trained.
    pub default_role: DefaultRole,
    /// Running statistics of every observation seen (`normalize_observations`), else `None`.
    pub obs_stats: Option<RunningMeanStd>,
    /// α: constant, scheduled, or held at `target_kl` by its dual variable log α.
    pub alpha: Alpha,
    /// The dual variable log λ of the entropy bonus (`target_entropy`), else `None`: the same
    /// step as α's dual with the penalty −H\[π\] in place of the KL and −target as its target.
    pub entropy_dual: Option<AlphaDual>,
    /// Hold a fine-tuned default frozen (`default_freeze_env_steps`: the trainer sets this
    /// while the run is younger than that); a trained default is then only measured.
    pub hold_default: bool,
    /// Learner steps taken.
    pub step: u64,
    /// The learner's RNG (batch sampling and noise).
    pub rng: ChaCha8Rng,
}

/// Where the learner's default policy π0 comes from and what happens to it, decided once in
/// [`Learner::new`] from the regularisation scheme and `default_mode` (nothing else asks the
/// scheme or the mode by name).
#[derive(Debug, Clone, PartialEq)]
pub enum DefaultRole {
    /// No default: no KL term (an entropy bonus or nothing).
    None,
    /// The old-policy scheme: π0 is a copy of the policy, refreshed every `old_policy_period`
    /// learner steps, never trained.
    OldPolicy,
    /// Learned alongside the policy from scratch, reading the run's normalised observations.
    Learned,
    /// A loaded release, never updated, with the input normalisation it came with.
    Frozen(Option<Affine>),
    /// A loaded release, trained from there, with the input normalisation it came with.
    Finetuned(Option<Affine>),
}

impl DefaultRole {
    /// Whether π0 is distilled from the policy.
    pub fn trained(&self) -> bool {
        matches!(self, DefaultRole::Learned | DefaultRole::Finetuned(_))
    }

    /// The frozen normalisation a loaded default came with; `None` for a default that reads the
    /// run's running statistics like the policy.
    fn loaded_normalization(&self) -> Option<&Option<Affine>> {
        match self {
            DefaultRole::Frozen(norm) | DefaultRole::Finetuned(norm) => Some(norm),
            _ => None,
        }
    }
}

/// The policy's information set: what the config says, or every group but `global`.
pub fn policy_info_set(config: &AgentConfig, spec: &ObservationSpec) -> Result<InfoSet, LearnError> {
    if config.policy_info.is_empty() {
        InfoSet::new(spec.groups.iter().map(|g| g.group).filter(|&g| g != ObsGroup::Global)).map_err(Into::into)
    } else {
        Ok(config.policy_info.clone())
    }
}

/// What π0 is for this config: the network (a copy of the policy, a loaded release, a fresh
/// one, or none), its architecture, the groups it reads and its [`DefaultRole`]. Built inside
/// [`Learner::new`]'s seeded initialisation, after the policy and critic are drawn.
struct DefaultSetup {
    net: Option<GaussianPolicy>,
    arch: Option<PolicyArchitecture>,
    sel: Selector,
    role: DefaultRole,
}

fn build_default(
    config: &AgentConfig,
    setup: &LearnerSetup<'_>,
    policy: &GaussianPolicy,
    policy_arch: &PolicyArchitecture,
    policy_sel: &Selector,
    policy_info: &InfoSet,
    device: &Device,
) -> Result<DefaultSetup, LearnError> {
    if config.regularization == Regularization::KlOldPolicy {
        let (net, arch, sel) = (Some(policy.clone()), Some(policy_arch.clone()), policy_sel.clone());
        return Ok(DefaultSetup { net, arch, sel, role: DefaultRole::OldPolicy });
    }
    if !config.regularization.uses_default() {
        let sel = InfoSet::empty().resolve(setup.obs_spec)?;
        return Ok(DefaultSetup { net: None, arch: None, sel, role: DefaultRole::None });
    }
    if let DefaultMode::Frozen | DefaultMode::Finetune = config.default_mode {
        let loaded = setup.loaded_default.ok_or_else(|| {
            LearnError::Config(format!(
                "default_mode {:?} needs a pretrained default (--default <ref>)",
                config.default_mode
            ))
        })?;
        let widened;
        let loaded = if config.widen_default {
            widened = widen_default(loaded, &config.default_info.resolve(setup.obs_spec)?.layout())?;
            &widened
        } else {
            loaded
        };
        let sel = loaded.arch.layout.check_against(setup.obs_spec)?;
        if loaded.arch.action_dim != setup.action_dim {
            return Err(LearnError::Weights(format!(
                "{} acts in {} dimensions; this walker has {}",
                loaded.source, loaded.arch.action_dim, setup.action_dim
            )));
        }
        if let Some(norm) = &loaded.normalization {
            norm.validate(loaded.arch.layout.dim())
                .map_err(|e| LearnError::Weights(format!("{}: normalization: {e}", loaded.source)))?;
        }
        let net = with_stable_ids(load_policy(&loaded.arch, &loaded.weights, device)?, DEFAULT_IDS);
        let norm = loaded.normalization.clone();
        let role = if config.default_mode == DefaultMode::Finetune {
            DefaultRole::Finetuned(norm)
        } else {
            DefaultRole::Frozen(norm)
        };
        return Ok(DefaultSetup { net: Some(net), arch: Some(loaded.arch.clone()), sel, role });
    }
    let info =
        if config.default_mode == DefaultMode::Expert { policy_info.clone() } else { config.default_info.clone() };
    let sel = info.resolve(setup.obs_spec)?;
    let arch = gaussian_arch(config, &sel, setup.action_dim, &config.default_sizes);
    let net = with_stable_ids(GaussianPolicy::new(&arch, device), DEFAULT_IDS);
    Ok(DefaultSetup { net: Some(net), arch: Some(arch), sel, role: DefaultRole::Learned })
}

/// The architecture of a Gaussian network (the policy, or a fresh default) reading `sel`.
fn gaussian_arch(config: &AgentConfig, sel: &Selector, action_dim: usize, hidden: &[usize]) -> PolicyArchitecture {
    let layout = sel.layout();
    PolicyArchitecture {
        image_encoder: config.image_encoder(&layout),
        layout,
        action_dim,
        hidden: hidden.to_vec(),
        task_encoder: config.task_encoder,
        sigma_min: config.sigma_min,
        sigma_max: config.sigma_max,
    }
}

fn adam() -> ModuleOptimizer {
    AdamConfig::new().with_epsilon(1e-8).init()
}

/// What step 4 returns.
struct Distilled {
    new_default: Option<GaussianPolicy>,
    loss: f32,
    mean_kl: f32,
    default_entropy: f32,
}

/// What the three loss steps share.
struct StepInputs<'a> {
    batch: &'a Batch,
    sh: &'a Shapes,
    config: &'a AgentConfig,
    device: &'a Device,
    plain: &'a Device,
    /// The learner step (for error messages).
    step: u64,
}

/// Step 2, the critic: ½(Q^ret − Q_O(x_t, a_t))², masked mean. Returns the stepped critic and
/// the loss.
fn critic_step(
    inp: &StepInputs<'_>,
    targets: &[f32],
    critic: &Critic,
    opt: &mut ModuleOptimizer,
) -> Result<(Critic, f32), LearnError> {
    let (batch, sh, dev) = (inp.batch, inp.sh, inp.device);
    let xa = tensor(batch.policy_obs.clone(), sh.n, batch.policy_dim, dev);
    let acts = tensor(batch.actions.clone(), sh.n, sh.a, dev);
    let mask = tensor(batch.mask.clone(), sh.n, 1, dev);
    let q = critic.forward(xa, acts);
    let loss = critic_loss(q, tensor(targets.to_vec(), sh.n, 1, dev), mask, sh.count);
    let value = scalar(loss.clone().inner());
    if !value.is_finite() {
        return Err(LearnError::NonFinite { loss: "critic", value, step: inp.step });
    }
    // Each loss is differentiated and applied before anything else uses its graph: burn frees
    // autodiff graph nodes on `backward`, and a second loss whose graph was built before the
    // first backward silently lost its gradients (a learned default then froze the actor).
    let gp = GradientsParams::from_grads(loss.backward(), critic);
    Ok((opt.step(inp.config.lr_critic, critic.clone(), gp), value))
}

/// Step 3, the actor (SVG(0)): −Q_T(x, μ_O + σ_O·ε) + weight·penalty(π_O, π0_T) (weight: α, or
/// the entropy bonus λ), through the target critic, which takes no gradient itself; with
/// `head_penalty` c, plus c·Σ o² over the head's pre-activations.
fn actor_step(
    inp: &StepInputs<'_>,
    priors: &Priors,
    policy: &GaussianPolicy,
    opt: &mut ModuleOptimizer,
    critic_target: &Critic,
    noise: Vec<f32>,
    weight: f32,
) -> Result<(GaussianPolicy, f32), LearnError> {
    let (batch, sh, dev, cfg) = (inp.batch, inp.sh, inp.device, inp.config);
    let scheme = cfg.regularization;
    let xa = tensor(batch.policy_obs.clone(), sh.n, batch.policy_dim, dev);
    let mask = tensor(batch.mask.clone(), sh.n, 1, dev);
    let (m, s, head_penalty) = match cfg.head_penalty {
        Some(c) => {
            let (m, s, o) = policy.forward_with_logits(xa.clone());
            (m, s, Some((o, c)))
        }
        None => {
            let (m, s) = policy.forward(xa.clone());
            (m, s, None)
        }
    };
    let sample = m.clone() + s.clone() * tensor(noise, sh.n, sh.a, dev);
    // A critic that reads an image scores the actions on the target passes' encoding of the
    // same states (constants: the target critic takes no gradient, only the actions do).
    let q_pi = match priors.critic_encoded_now.as_ref() {
        Some(e) => critic_target.clone().no_grad().forward_encoded(on_device(e.clone(), dev), sample, PlainExp::Libm),
        None => critic_target.clone().no_grad().forward(xa, sample),
    };
    let prior = priors.prior_now.as_ref().map(|(m0, s0)| (on_device(m0.clone(), dev), on_device(s0.clone(), dev)));
    let loss = actor_loss(q_pi, regularizer(scheme, m, s, prior), weight, mask.clone(), sh.count);
    let loss = match head_penalty {
        Some((o, c)) => loss + head_logit_penalty(o, mask, sh.count) * c,
        None => loss,
    };
    let value = scalar(loss.clone().inner());
    if !value.is_finite() {
        return Err(LearnError::NonFinite { loss: "policy", value, step: inp.step });
    }
    let gp = GradientsParams::from_grads(loss.backward(), policy);
    Ok((opt.step(cfg.lr_actor, policy.clone(), gp), value))
}

/// Step 4, the default policy: distil π_O into π0_O (trained defaults), or only measure the KL
/// (frozen defaults, the old-policy copy).
fn default_step(
    inp: &StepInputs<'_>,
    t: &Priors,
    default: Option<&GaussianPolicy>,
    train: bool,
    opt: &mut ModuleOptimizer,
) -> Result<Distilled, LearnError> {
    let mut out = Distilled { new_default: None, loss: 0.0, mean_kl: f32::NAN, default_entropy: f32::NAN };
    let Some(d) = default else { return Ok(out) };
    let (batch, sh) = (inp.batch, inp.sh);
    let (scheme, count, mask_plain) = (inp.config.regularization, sh.count, &t.mask_plain);
    if train {
        let dev = inp.device;
        let (m0, s0) = d.forward(tensor(batch.default_obs.clone(), sh.n, batch.default_dim, dev));
        let policy = (tensor(t.policy_mean.clone(), sh.n, sh.a, dev), tensor(t.policy_std.clone(), sh.n, sh.a, dev));
        let mask = tensor(batch.mask.clone(), sh.n, 1, dev);
        let loss = distillation_loss(policy, (m0, s0.clone()), scheme.flipped(), mask, count);
        out.loss = scalar(loss.clone().inner());
        out.default_entropy = scalar((entropy(s0.inner()) * mask_plain.clone()).sum()) / count;
        if !out.loss.is_finite() {
            return Err(LearnError::NonFinite { loss: "default policy", value: out.loss, step: inp.step });
        }
        let gp = GradientsParams::from_grads(loss.backward(), d);
        out.new_default = Some(opt.step(inp.config.lr_default, d.clone(), gp));
    } else {
        // Not trained (frozen, old-policy copy): diagnostics only, on the plain device.
        // An untrained default equals its target (both are copied together and never
        // stepped), so the target pass already holds π0 at t < K.
        let Some((m0, s0)) = t.prior_now.clone() else {
            return Err(LearnError::Internal("a default policy without a target".into()));
        };
        let plain = inp.plain;
        let policy =
            (tensor(t.policy_mean.clone(), sh.n, sh.a, plain), tensor(t.policy_std.clone(), sh.n, sh.a, plain));
        out.loss = scalar(distillation_loss(policy, (m0, s0.clone()), scheme.flipped(), mask_plain.clone(), count));
        out.default_entropy = scalar((entropy(s0) * mask_plain.clone()).sum()) / count;
    }
    out.mean_kl = out.loss;
    Ok(out)
}

/// `rayon::join` when rayon has more than one thread, else `a` then `b` on the calling thread.
/// Called from outside rayon's pool (the learner bench, the alternating loop), a join hands both
/// closures to the pool's worker and blocks; with one thread pinned to one core that is two
/// context switches per join for nothing. Same results either way: the two sides share no
/// mutable state.
fn join<A, B, RA, RB>(a: A, b: B) -> (RA, RB)
where
    A: FnOnce() -> RA + Send,
    B: FnOnce() -> RB + Send,
    RA: Send,
    RB: Send,
{
    if rayon::current_num_threads() > 1 { rayon::join(a, b) } else { (a(), b()) }
}

impl Learner {
    /// Builds networks and optimisers for an environment. Loaded defaults are checked against
    /// the environment's layout first: a mismatch is an error listing the differences.
    pub fn new(config: AgentConfig, setup: LearnerSetup<'_>) -> Result<Self, LearnError> {
        config.validate().map_err(LearnError::Config)?;
        if config.normalize_observations && !setup.obs_spec.images().is_empty() {
            return Err(LearnError::Config(
                "normalize_observations: the observation has an image group (its encoder scales pixels by 1/255); \
                 running statistics over every pixel are not supported — turn it off"
                    .into(),
            ));
        }
        let device = Device::flex().autodiff();
        let plain = Device::flex();
        // Every fresh network is drawn here, from one seeding of burn's process-wide RNG that no
        // other thread can draw from meanwhile (`with_stable_ids` finishes each one's lazy
        // initialisation inside the lock).
        let seed = setup.seed;
        crate::networks::seeded_init(&device.clone(), seed, move || {
            let policy_info = policy_info_set(&config, setup.obs_spec)?;
            let policy_sel = policy_info.resolve(setup.obs_spec)?;
            let policy_arch = gaussian_arch(&config, &policy_sel, setup.action_dim, &config.actor_sizes);
            let policy = with_stable_ids(GaussianPolicy::new(&policy_arch, &device), POLICY_IDS);
            let critic = with_stable_ids(
                Critic::new(&policy_arch, &config.critic_sizes, config.critic_layer_norm, &device),
                CRITIC_IDS,
            );
            let DefaultSetup { net: default, arch: default_arch, sel: default_sel, role: default_role } =
                build_default(&config, &setup, &policy, &policy_arch, &policy_sel, &policy_info, &device)?;
            Ok(Learner {
                policy_target: policy.clone(),
                critic_target: critic.clone(),
                default_target: default.clone(),
                policy,
                critic,
                default,
                opt_policy: adam(),
                opt_critic: adam(),
                opt_default: adam(),
                default_role,
                obs_stats: config.normalize_observations.then(|| RunningMeanStd::new(setup.obs_spec.dim())),
                policy_arch,
                default_arch,
                policy_sel,
                default_sel,
                device,
                plain,
                step: 0,
                rng: ChaCha8Rng::seed_from_u64(setup.seed ^ 0x5EED),
                alpha: config.alpha_controller(),
                entropy_dual: config
                    .target_entropy
                    .map(|h| AlphaDual::new(config.entropy_bonus, -h, config.alpha_lr.unwrap_or(DEFAULT_ALPHA_LR))),
                hold_default: false,
                config,
            })
        })
    }

    /// Records an observation an actor received (updates the running statistics when
    /// `normalize_observations` is on; nothing otherwise).
    pub fn observe(&mut self, obs: &[f32]) {
        if let Some(stats) = self.obs_stats.as_mut() {
            stats.observe(obs);
        }
    }

    /// The run's current normalisation cut down to `sel`'s groups (`None` when off).
    fn run_normalization(&self, sel: &Selector) -> Result<Option<Affine>, LearnError> {
        match &self.obs_stats {
            Some(stats) if sel.dim() > 0 => Ok(Some(stats.affine().select(sel)?)),
            _ => Ok(None),
        }
    }

    /// What the policy and critic read now: their groups, normalised with the current statistics.
    pub fn policy_input(&self) -> Result<NetworkInput, LearnError> {
        Ok(NetworkInput { selector: self.policy_sel.clone(), normalization: self.run_normalization(&self.policy_sel)? })
    }

    /// What the default policy reads now (a loaded default keeps the statistics it came with).
    pub fn default_input(&self) -> Result<NetworkInput, LearnError> {
        let normalization = match self.default_role.loaded_normalization() {
            Some(norm) => norm.clone(),
            None => self.run_normalization(&self.default_sel)?,
        };
        Ok(NetworkInput { selector: self.default_sel.clone(), normalization })
    }

    /// A snapshot of the online policy for actors.
    pub fn actor(&self) -> Result<Actor, LearnError> {
        let input = self.policy_input()?;
        Ok(Actor::new(&self.policy.valid(), input.selector).with_normalization(input.normalization))
    }

    /// A snapshot of the online default policy, when there is one.
    pub fn default_actor(&self) -> Result<Option<Actor>, LearnError> {
        let input = self.default_input()?;
        Ok(self
            .default
            .as_ref()
            .map(|d| Actor::new(&d.valid(), input.selector.clone()).with_normalization(input.normalization)))
    }

    fn noise(&mut self, n: usize) -> Vec<f32> {
        (0..n).map(|_| StandardNormal.sample(&mut self.rng)).collect()
    }

    /// One update on `batch` (Algorithm 2's learner step), in the order of the maths. A
    /// non-finite loss is an error and leaves the networks unchanged.
    ///
    /// Every piece reads only the pre-update networks: step 1's two passes are independent of
    /// each other, and so are the three losses, which each build and differentiate their own
    /// autodiff graph; both groups run on rayon's threads. Each result is fixed by its inputs,
    /// so a run is bit for bit the same on any number of threads and under any load. The noise
    /// is drawn first: the value samples', then the actor's.
    ///
    /// (Starting each loss as soon as the pass it reads was done, instead of after both passes,
    /// was measured: +2 % on the small update with two threads, nothing measurable in the
    /// training loop; not worth the scheduling code.)
    pub fn update(&mut self, batch: &Batch) -> Result<StepStats, LearnError> {
        let alpha = self.alpha.at(self.step);
        let entropy_bonus = self.entropy_dual.as_ref().map_or(self.config.entropy_bonus, AlphaDual::alpha);
        // The actor's penalty weight: λ for the entropy bonus, α for every other scheme.
        let penalty_weight =
            if self.config.regularization == Regularization::EntropyBonus { entropy_bonus } else { alpha };
        let shapes = Shapes::of(batch);
        let value_noise: Vec<Vec<f32>> =
            (0..self.config.value_samples).map(|_| self.noise(shapes.n * shapes.a)).collect();
        let actor_noise = self.noise(shapes.n * shapes.a);
        // 1. Target passes, no gradients.
        let nets = TargetNetworks {
            policy_target: self.policy_target.valid(),
            critic_target: self.critic_target.valid(),
            policy: self.policy.valid(),
            default_target: self.default_target.as_ref().map(|d| d.valid()),
        };
        let passes = TargetPasses::new(batch, &shapes, &self.config, &self.plain, nets);
        // 2–4. The three losses.
        let inputs = StepInputs {
            batch,
            sh: &shapes,
            config: &self.config,
            device: &self.device,
            plain: &self.plain,
            step: self.step,
        };
        let (critic, opt_critic) = (&self.critic, &mut self.opt_critic);
        let (policy, opt_policy, critic_target) = (&self.policy, &mut self.opt_policy, &self.critic_target);
        let train_default = self.default_role.trained() && !self.hold_default;
        let (default, opt_default) = (self.default.as_ref(), &mut self.opt_default);
        // On rayon's persistent threads (one after the other with one thread): a thread spawned
        // per update made the two passes slower than running them in turn (fresh stacks and
        // allocator arenas every time; 2.0 against 1.5 ms on the small update).
        let (values, priors) = join(|| passes.values(&value_noise), || passes.priors());
        let (targets, q_target) = retrace(batch, &shapes, &self.config, alpha, &values, &priors);
        let (critic, (actor, distilled)) = join(
            || critic_step(&inputs, &targets, critic, opt_critic),
            || {
                join(
                    || actor_step(&inputs, &priors, policy, opt_policy, critic_target, actor_noise, penalty_weight),
                    || default_step(&inputs, &priors, default, train_default, opt_default),
                )
            },
        );
        let (new_critic, critic_loss) = critic?;
        let (new_policy, policy_loss) = actor?;
        let distilled = distilled?;
        self.critic = new_critic;
        self.policy = new_policy;
        if let Some(d) = distilled.new_default {
            self.default = Some(d);
        }
        // 5. Target networks.
        self.step += 1;
        self.copy_targets();
        // The dual step on log α, from this batch's KL (the α above was this step's).
        self.alpha.observe_kl(distilled.mean_kl);
        // The dual step on log λ, from this batch's mean entropy (penalty −H against −target).
        if let Some(dual) = self.entropy_dual.as_mut() {
            dual.update(-priors.policy_entropy);
        }
        Ok(StepStats {
            alpha: if self.entropy_dual.is_some() { entropy_bonus } else { alpha },
            critic_loss,
            policy_loss,
            default_loss: if train_default { distilled.loss } else { 0.0 },
            mean_kl: distilled.mean_kl,
            default_entropy: distilled.default_entropy,
            policy_entropy: priors.policy_entropy,
            q_target,
        })
    }

    /// Step 5: hard target copies every P_a (actor, critic) and P_d (default) learner steps; the
    /// old-policy scheme's "default" is a copy of the policy every `old_policy_period`.
    fn copy_targets(&mut self) {
        let cfg = &self.config;
        if self.step.is_multiple_of(cfg.target_period) {
            self.policy_target = self.policy.clone();
            self.critic_target = self.critic.clone();
        }
        if self.default_role == DefaultRole::OldPolicy {
            if self.step.is_multiple_of(cfg.old_policy_period) {
                self.default = Some(self.policy.clone());
                self.default_target = Some(self.policy.clone());
            }
        } else if self.step.is_multiple_of(cfg.default_target_period) {
            self.default_target.clone_from(&self.default);
        }
    }

    /// Serialises every network (online and target) to safetensors bytes, in a fixed order.
    /// Non-finite parameters are an error: a checkpoint never stores a diverged network.
    pub fn network_bytes(&self) -> Result<Vec<(String, Vec<u8>)>, LearnError> {
        let out = self.network_bytes_unchecked()?;
        for (name, bytes) in &out {
            crate::weights::check_finite(bytes).map_err(|value| {
                LearnError::Weights(format!(
                    "network `{name}` has a non-finite parameter ({value}) at learner step {}; not checkpointed",
                    self.step
                ))
            })?;
        }
        Ok(out)
    }

    fn network_bytes_unchecked(&self) -> Result<Vec<(String, Vec<u8>)>, LearnError> {
        let mut out = vec![
            ("policy".to_string(), module_bytes(&self.policy.valid())?),
            ("policy_target".to_string(), module_bytes(&self.policy_target.valid())?),
            ("critic".to_string(), module_bytes(&self.critic.valid())?),
            ("critic_target".to_string(), module_bytes(&self.critic_target.valid())?),
        ];
        if let (Some(d), Some(dt)) = (&self.default, &self.default_target) {
            out.push(("default".to_string(), module_bytes(&d.valid())?));
            out.push(("default_target".to_string(), module_bytes(&dt.valid())?));
        }
        Ok(out)
    }

    /// Optimiser states as bytes, in a fixed order.
    pub fn optimizer_bytes(&self) -> Result<Vec<(String, Vec<u8>)>, LearnError> {
        let enc =
            |o: &ModuleOptimizer| o.into_bytes().map(|b| b.to_vec()).map_err(|e| LearnError::Weights(format!("{e:?}")));
        let mut out = vec![
            ("opt_policy".into(), enc(&self.opt_policy)?),
            ("opt_critic".into(), enc(&self.opt_critic)?),
            ("opt_default".into(), enc(&self.opt_default)?),
        ];
        for (key, dual) in [("alpha_dual", self.alpha.dual()), ("entropy_dual", self.entropy_dual.as_ref())] {
            if let Some(dual) = dual {
                out.push((key.into(), serde_json::to_vec(dual).map_err(|e| LearnError::Weights(e.to_string()))?));
            }
        }
        Ok(out)
    }

    /// Restores networks and optimisers saved by [`Learner::network_bytes`] and
    /// [`Learner::optimizer_bytes`] into a learner built with the same config.
    pub fn restore(&mut self, parts: &std::collections::BTreeMap<String, Vec<u8>>) -> Result<(), LearnError> {
        let get = |k: &str| parts.get(k).ok_or_else(|| LearnError::Weights(format!("checkpoint lacks `{k}`")));
        let dev = self.device.clone();
        let arch = self.policy_arch.clone();
        self.policy = with_stable_ids(load_policy(&arch, get("policy")?, &dev)?, POLICY_IDS);
        self.policy_target = with_stable_ids(load_policy(&arch, get("policy_target")?, &dev)?, POLICY_IDS);
        let (sizes, ln) = (self.config.critic_sizes.clone(), self.config.critic_layer_norm);
        let critic = |k: &str| crate::weights::load_critic(&arch, &sizes, ln, get(k)?, &dev);
        self.critic = with_stable_ids(critic("critic")?, CRITIC_IDS);
        self.critic_target = with_stable_ids(critic("critic_target")?, CRITIC_IDS);
        if let Some(darch) = self.default_arch.clone() {
            // The old-policy scheme's "default" is a copy of the policy and keeps its ids.
            let ids = if self.default_role == DefaultRole::OldPolicy { POLICY_IDS } else { DEFAULT_IDS };
            self.default = Some(with_stable_ids(load_policy(&darch, get("default")?, &dev)?, ids));
            self.default_target = Some(with_stable_ids(load_policy(&darch, get("default_target")?, &dev)?, ids));
        }
        let dec = |o: ModuleOptimizer, k: &str| -> Result<ModuleOptimizer, LearnError> {
            let bytes = parts.get(k).ok_or_else(|| LearnError::Weights(format!("checkpoint lacks `{k}`")))?;
            o.from_bytes(burn::tensor::Bytes::from_bytes_vec(bytes.clone()))
                .map_err(|e| LearnError::Weights(format!("{k}: {e:?}")))
        };
        self.opt_policy = dec(adam(), "opt_policy")?;
        self.opt_critic = dec(adam(), "opt_critic")?;
        self.opt_default = dec(adam(), "opt_default")?;
        let dual = |k: &str| -> Result<AlphaDual, LearnError> {
            serde_json::from_slice(get(k)?).map_err(|e| LearnError::Weights(format!("{k}: {e}")))
        };
        if self.alpha.dual().is_some() {
            self.alpha.restore_dual(dual("alpha_dual")?).map_err(LearnError::Weights)?;
        }
        if self.entropy_dual.is_some() {
            self.entropy_dual = Some(dual("entropy_dual")?);
        }
        Ok(())
    }

    /// The online default policy's weights (for publishing).
    pub fn default_bytes(&self) -> Result<Option<Vec<u8>>, LearnError> {
        self.default.as_ref().map(|d| module_bytes(&d.valid())).transpose()
    }

    /// The online policy's weights.
    pub fn policy_bytes(&self) -> Result<Vec<u8>, LearnError> {
        module_bytes(&self.policy.valid())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tensors::{at_next, at_now};
    use crate::testing::PointGoal;
    use infoasym_spec::Env;

    /// The mechanism `head_penalty` is for: with a critic whose action gradient is zero (a
    /// reward of ≈ 0 while standing), Adam steps the policy at full size on the entropy bonus
    /// alone however small its weight, and every σ runs into `sigma_max` with its sigmoid
    /// saturated, where no later gradient moves it; with the penalty the same steps keep every
    /// σ inside its range, its logit small.
    #[test]
    fn an_entropy_bonus_alone_saturates_sigma_and_the_head_penalty_keeps_it_responsive() {
        let env = PointGoal::seen();
        let config = AgentConfig {
            policy_info: InfoSet::parse("proprio").unwrap(),
            actor_sizes: vec![64, 64],
            task_encoder: 0,
            sigma_min: 0.3,
            sigma_max: 1.0,
            ..AgentConfig::default()
        };
        let sel = config.policy_info.resolve(env.observation_spec()).unwrap();
        let arch = gaussian_arch(&config, &sel, 2, &config.actor_sizes);
        let device = Device::flex().autodiff();
        let (n, d) = (32, sel.dim());
        let x: Vec<f32> = (0..n * d).map(|i| (i * 37 % 101) as f32 / 50.0 - 1.0).collect();
        let bonus = 1e-4;
        let train = |penalty: Option<f32>| {
            let mut policy = crate::networks::seeded_init(&device, 5, || GaussianPolicy::new(&arch, &device));
            let mut opt = adam();
            for _ in 0..3000 {
                let (_, s, o) = policy.forward_with_logits(tensor(x.clone(), n, d, &device));
                let mask = tensor(vec![1.0; n], n, 1, &device);
                let loss =
                    actor_loss(tensor(vec![0.0; n], n, 1, &device), Some(-entropy(s)), bonus, mask.clone(), n as f32);
                let loss = match penalty {
                    Some(c) => loss + head_logit_penalty(o, mask, n as f32) * c,
                    None => loss,
                };
                let grads = GradientsParams::from_grads(loss.backward(), &policy);
                policy = opt.step(3e-4, policy, grads);
            }
            let (_, s) = policy.valid().forward(tensor(x.clone(), n, d, &Device::flex()));
            crate::tensors::to_vec(s)
        };
        let free = train(None);
        assert!(free.iter().all(|&s| s > 1.0 - 1e-4), "σ without the penalty: {free:?}");
        let held = train(Some(1e-3));
        assert!(held.iter().all(|&s| s > 0.3 + 0.05 && s < 1.0 - 0.05), "σ with the penalty: {held:?}");
    }

    /// A critic that reads an image encodes every state once (`TargetPasses`); scoring actions
    /// on the t ≥ 1 and t < K rows of that one encoding gives the Q of encoding those rows
    /// apart (the torso treats each frame on its own; within rounding of the matmul blocking).
    #[test]
    fn an_image_critic_scores_the_same_q_on_one_shared_encoding() {
        let env = PointGoal::seen();
        let config = AgentConfig {
            policy_info: InfoSet::parse("proprio+egocentric_camera").unwrap(),
            encoders: [(
                ObsGroup::EgocentricCamera,
                infoasym_spec::ImageEncoderArch { channels: vec![4, 8], blocks: 1, features: 16 },
            )]
            .into(),
            ..AgentConfig::default()
        };
        let setup = LearnerSetup { obs_spec: env.observation_spec(), action_dim: 1, loaded_default: None, seed: 3 };
        let learner = Learner::new(config, setup).unwrap();
        let critic = learner.critic_target.valid();
        assert!(critic.reads_image());
        let (b, k, d) = (3, 4, critic.encoder.input_dim());
        let x: Vec<f32> = (0..b * (k + 1) * d).map(|i| ((i * 37 % 251) as f32).min(250.0)).collect();
        let plain = Device::flex();
        let x_all = tensor(x, b * (k + 1), d, &plain);
        let a = tensor((0..b * k).map(|i| ((i as f32) * 0.3).sin()).collect(), b * k, 1, &plain);
        let e_all = critic.encode(x_all.clone(), PlainExp::Polynomial);
        for window in [at_now, at_next] {
            let apart = critic.forward_with(window(x_all.clone(), b, k), a.clone(), PlainExp::Polynomial);
            let shared = critic.forward_encoded(window(e_all.clone(), b, k), a.clone(), PlainExp::Polynomial);
            let (apart, shared) = (crate::tensors::to_vec(apart), crate::tensors::to_vec(shared));
            for (x, y) in apart.iter().zip(&shared) {
                assert!((x - y).abs() <= 1e-5 * (1.0 + x.abs()), "apart {x} vs shared {y}");
            }
        }
    }
}
