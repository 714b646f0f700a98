//! Wiring one V-trace agent from its config: the policy head for the environment's actions,
//! the agent and default networks (seeded, stable parameter ids), a zoo default loaded into
//! the default's place after its architecture is checked, the learner, and the batched actors.
//! The run loop (`trainer.rs`) and the update benchmark (`benches/vtrace_update.rs`) both build
//! through [`build`], so the bench times the learner training runs use.

use super::actor::{ActionSpace, Actors, VtraceEnv};
use super::config::{DefaultKind, VtraceConfig};
use super::learning::{AGENT_IDS, DEFAULT_IDS, VtraceLearner};
use super::losses::policy_head::PolicyHead;
use super::networks::{AgentNet, DefaultNet, default_architecture};
use super::trainer::LoadedCategoricalDefault;
use crate::LearnError;
use crate::networks::{seeded_init, with_stable_ids};
use crate::packing::ObsPacking;
use burn::tensor::Device;
use infoasym_spec::{InfoSet, ObservationSpec, Selector};

/// A built agent: the learner, its actors and what both read.
pub struct Built<E: VtraceEnv> {
    /// The learner (agent, default, optimisers, α).
    pub learner: VtraceLearner,
    /// The batched actors over the environments given to [`build`].
    pub actors: Actors<E>,
    /// The policy head.
    pub head: PolicyHead,
    /// What the agent reads.
    pub policy_selector: Selector,
    /// What the default reads.
    pub default_selector: Selector,
}

/// Builds the learner and actors of `config` over `envs` (at least one; their observation spec
/// and action space are the first one's) from `seed`, with `loaded` (a zoo default, checked)
/// in the default's place.
pub fn build<E: VtraceEnv>(
    config: &VtraceConfig,
    envs: Vec<E>,
    seed: u64,
    loaded: Option<&LoadedCategoricalDefault>,
) -> Result<Built<E>, LearnError> {
    let first =
        envs.first().ok_or_else(|| LearnError::Config("a V-trace agent needs at least one environment".into()))?;
    let obs = first.observation_spec().clone();
    let head = head_for(first.action_space(), config);
    let policy_selector = InfoSet::new(config.policy_info.iter().copied())?.resolve(&obs)?;
    let default_selector = InfoSet::new(config.default.info.iter().copied())?.resolve(&obs)?;
    let device = Device::flex().autodiff();
    let (agent, mut default) = build_networks(config, &obs, head.outputs(), seed, &device)?;
    if let Some(loaded) = loaded {
        default = Some(load_default(loaded, config, &obs, head, default)?);
    }
    let frozen = loaded.is_some_and(|l| l.frozen);
    let recurrent = default.as_ref().and_then(DefaultNet::recurrent_hidden);
    let learner = VtraceLearner::new(
        config.clone(),
        agent,
        default,
        head,
        ObsPacking::of(&obs),
        policy_selector.clone(),
        default_selector.clone(),
        device,
    )
    .with_frozen_default(frozen);
    let actors =
        Actors::new(envs, head, seed, config.lstm_hidden, recurrent, policy_selector.clone(), default_selector.clone());
    Ok(Built { learner, actors, head, policy_selector, default_selector })
}

/// The policy head for an environment's actions.
pub fn head_for(space: ActionSpace, config: &VtraceConfig) -> PolicyHead {
    match space {
        ActionSpace::Discrete(actions) => PolicyHead::Categorical { actions },
        ActionSpace::Continuous(dim) => {
            PolicyHead::Gaussian { dim, sigma_min: config.sigma_min, sigma_max: config.sigma_max }
        }
    }
}

/// Puts a zoo default's weights into the freshly built `fresh` default after checking that it
/// is the kind the config asks for, reads groups the environment has with the same fields, and
/// has the head's outputs.
fn load_default(
    loaded: &LoadedCategoricalDefault,
    cfg: &VtraceConfig,
    obs: &ObservationSpec,
    head: PolicyHead,
    fresh: Option<DefaultNet>,
) -> Result<DefaultNet, LearnError> {
    let who = &loaded.source;
    let refuse = |why: String| LearnError::Config(format!("default {who}: {why}"));
    if !head.is_categorical() || loaded.arch.actions != head.outputs() {
        return Err(refuse(format!(
            "it has {} actions; this environment's head has {} outputs",
            loaded.arch.actions,
            head.outputs()
        )));
    }
    let want =
        default_architecture(cfg.default.kind, &loaded.arch.layout, &cfg.encoder, cfg.default.hidden, head.outputs());
    if want.as_ref() != Some(&loaded.arch) {
        return Err(refuse(format!(
            "the arm's default ({:?}, info {:?}, hidden {}) is not the release's architecture ({:?}, {} hidden) — set the arm's default to match",
            cfg.default.kind, cfg.default.info, cfg.default.hidden, loaded.arch.kind, loaded.arch.hidden
        )));
    }
    loaded.arch.layout.check_against(obs).map_err(|e| refuse(e.to_string()))?;
    let mut net = fresh.ok_or_else(|| refuse("the arm has no learned default to load it into".into()))?;
    crate::weights::load_into(&mut net, &loaded.weights, "default")?;
    Ok(net)
}

/// Builds the agent and default for `obs` (on `device`) from `seed`, as every run does; both
/// networks have `outputs` raw outputs per row ([`PolicyHead::outputs`]).
pub fn build_networks(
    config: &VtraceConfig,
    obs: &ObservationSpec,
    outputs: usize,
    seed: u64,
    device: &Device,
) -> Result<(AgentNet, Option<DefaultNet>), LearnError> {
    let policy_layout = InfoSet::new(config.policy_info.iter().copied())?.resolve(obs)?.layout();
    let default_layout = InfoSet::new(config.default.info.iter().copied())?.resolve(obs)?.layout();
    let c = config.clone();
    seeded_init(device, seed, move || {
        let agent =
            with_stable_ids(AgentNet::new(&policy_layout, &c.encoder, c.lstm_hidden, outputs, device), AGENT_IDS);
        let default = match c.default.kind {
            DefaultKind::Uniform => None,
            DefaultKind::Vector => Some(DefaultNet::vector(outputs, device)),
            DefaultKind::FeedForward => {
                Some(DefaultNet::feed_forward(&default_layout, &c.encoder, c.default.hidden, outputs, device))
            }
            DefaultKind::Lstm => Some(DefaultNet::lstm(&default_layout, &c.encoder, c.default.hidden, outputs, device)),
        }
        .map(|d| with_stable_ids(d, DEFAULT_IDS));
        Ok((agent, default))
    })
}
