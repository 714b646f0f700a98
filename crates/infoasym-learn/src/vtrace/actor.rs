//! Batched actors: B environments stepped in lockstep by one copy of the agent (plain device),
//! sampling from the categorical policy, carrying the LSTM state across steps and unrolls and
//! zeroing it at episode starts. Each call to [`Actors::unroll`] returns T steps of every
//! environment plus the observation after them — T + 1 observations, the first being the last
//! of the previous unroll (scalable_agent's alignment), and the recurrent states the unroll
//! started from, so the learner can replay the core exactly.

use super::losses::policy_head::PolicyHead;
use super::networks::{AgentNet, DefaultNet, zero_state};
use crate::LearnError;
use crate::packing::ObsPacking;
use crate::session::RngState;
use burn::nn::LstmState;
use burn::tensor::{Device, Tensor, TensorData};
use infoasym_spec::{DiscreteEnv, Env, EpisodeEnd, ObservationSpec, Selector, SpecError, StepResult};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// An environment's actions: a finite set or a box [−1, 1]^A.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActionSpace {
    /// Indices `0..n`.
    Discrete(usize),
    /// A real vector of this many dimensions.
    Continuous(usize),
}

/// What the V-trace actors step: a discrete environment ([`Discrete`]) or a continuous one
/// ([`Continuous`]), behind one interface so the actor, learner and loop serve both heads.
pub trait VtraceEnv: Send {
    /// Layout of the observation vector.
    fn observation_spec(&self) -> &ObservationSpec;
    /// The actions.
    fn action_space(&self) -> ActionSpace;
    /// Starts an episode from `seed`.
    fn reset(&mut self, seed: u64) -> Vec<f32>;
    /// One step with a stored action (an index as one f32, or the action's values).
    fn act(&mut self, action: &[f32]) -> Result<StepResult, SpecError>;
}

/// A [`DiscreteEnv`] for the V-trace actors.
pub struct Discrete<E>(pub E);

impl<E: DiscreteEnv> VtraceEnv for Discrete<E> {
    fn observation_spec(&self) -> &ObservationSpec {
        self.0.observation_spec()
    }
    fn action_space(&self) -> ActionSpace {
        ActionSpace::Discrete(self.0.num_actions())
    }
    fn reset(&mut self, seed: u64) -> Vec<f32> {
        self.0.reset(seed)
    }
    fn act(&mut self, action: &[f32]) -> Result<StepResult, SpecError> {
        self.0.step(action.first().map_or(0, |&a| a as usize))
    }
}

/// A continuous [`Env`] (a walker's task) for the V-trace actors; samples are clipped to
/// [−1, 1] by the environment, as for SVG(0).
pub struct Continuous<E>(pub E);

impl<E: Env> VtraceEnv for Continuous<E> {
    fn observation_spec(&self) -> &ObservationSpec {
        self.0.observation_spec()
    }
    fn action_space(&self) -> ActionSpace {
        ActionSpace::Continuous(self.0.action_spec().dim())
    }
    fn reset(&mut self, seed: u64) -> Vec<f32> {
        self.0.reset(seed)
    }
    fn act(&mut self, action: &[f32]) -> Result<StepResult, SpecError> {
        self.0.step(action)
    }
}

/// T steps of B sequences, time-major (row t·B + b).
#[derive(Debug, Clone, PartialEq)]
pub struct Unroll {
    /// B.
    pub batch: usize,
    /// T.
    pub len: usize,
    /// Vector parts of the T + 1 observations, `[(T+1)·B, vector_dim]`.
    pub floats: Vec<f32>,
    /// Image parts as bytes, `[(T+1)·B, pixel_dim]`.
    pub bytes: Vec<u8>,
    /// 1 where observation t is the first of an episode, `[(T+1)·B]`.
    pub starts: Vec<f32>,
    /// Actions taken at t < T, `[T·B, W]` (W = 1: the index; W = A: a Gaussian sample).
    pub actions: Vec<f32>,
    /// log μ(a_t | x_t) of the behaviour, `[T·B]`.
    pub behaviour_log_probs: Vec<f32>,
    /// Environment rewards r_t (unclipped), `[T·B]`.
    pub rewards: Vec<f32>,
    /// 1 where the episode ended at step t (any end: the recursion does not run across an
    /// episode boundary, whose next observation is the new episode's first), `[T·B]`.
    pub ends: Vec<f32>,
    /// 1 where the episode was cut by its time limit at step t (a truncation, not a terminal
    /// state), `[T·B]`.
    pub truncations: Vec<f32>,
    /// At a truncation, V(x_final): the agent's value of the episode's last observation (which
    /// the recorded observations do not hold: the next one is the new episode's first), taken
    /// with the acting parameters and the core's state carried on; the learner adds γ·V(x_final)
    /// to r_t, so a time limit bootstraps and a termination does not. 0 elsewhere, `[T·B]`.
    pub truncation_values: Vec<f32>,
    /// The agent's LSTM state before step 0, `(cell, hidden)`, each `[B·H]`.
    pub agent_state: (Vec<f32>, Vec<f32>),
    /// A recurrent default's LSTM state before step 0.
    pub default_state: Option<(Vec<f32>, Vec<f32>)>,
}

/// An episode an actor finished.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FinishedEpisode {
    /// Which environment.
    pub env: usize,
    /// Undiscounted return.
    pub episode_return: f32,
    /// Agent steps.
    pub length: usize,
    /// Steps at which the task reported success (goals reached).
    pub successes: usize,
}

/// What [`Actors::play_first_episodes`] acts with: the head's outputs for a batch of
/// observations (one row each, in environment order), given which rows start an episode (a
/// recurrent policy resets its state there).
pub trait ActingPolicy {
    /// B rows of outputs for the B observations.
    fn outputs(&mut self, obs: &[Vec<f32>], starts: &[f32]) -> Result<Vec<f32>, LearnError>;
}

/// The agent network as an [`ActingPolicy`], its LSTM state carried across steps as
/// [`Actors::unroll`] carries it.
pub struct AgentPolicy<'a> {
    agent: &'a AgentNet,
    selector: Selector,
    state: LstmState<2>,
    device: Device,
}

impl<'a> AgentPolicy<'a> {
    /// `agent` reading `selector`'s groups, for `b` environments, from a zero state.
    pub fn new(agent: &'a AgentNet, selector: Selector, b: usize) -> Self {
        let device = Device::flex();
        AgentPolicy { agent, selector, state: zero_state(b, agent.hidden(), &device), device }
    }
}

impl ActingPolicy for AgentPolicy<'_> {
    fn outputs(&mut self, obs: &[Vec<f32>], starts: &[f32]) -> Result<Vec<f32>, LearnError> {
        let x = select_rows(obs, &self.selector, &self.device)?;
        let out = self.agent.forward(x, starts, obs.len(), self.state.clone());
        self.state = out.state;
        Ok(out.logits.into_data().try_to_vec::<f32>().unwrap_or_default())
    }
}

/// The selected groups of each observation, as `[B, D]` rows.
fn select_rows(obs: &[Vec<f32>], selector: &Selector, device: &Device) -> Result<Tensor<2>, LearnError> {
    let mut x = Vec::with_capacity(obs.len() * selector.dim().max(1));
    for o in obs {
        selector.select_into(o, &mut x)?;
    }
    Ok(rows(x, obs.len(), selector.dim(), device))
}

/// The state-carrying actors.
pub struct Actors<E: VtraceEnv> {
    envs: Vec<E>,
    head: PolicyHead,
    obs: Vec<Vec<f32>>,
    starts: Vec<f32>,
    agent_state: LstmState<2>,
    default_state: Option<LstmState<2>>,
    rng: ChaCha8Rng,
    seed: u64,
    episodes_started: Vec<u64>,
    returns: Vec<(f32, usize, usize)>,
    /// Every action taken since each environment's current episode began: what a checkpoint
    /// replays to bring an environment back to where it was (the environments are
    /// deterministic given their episode seed and actions, so none needs its own serialisation).
    episode_actions: Vec<Vec<Vec<f32>>>,
    packing: ObsPacking,
    policy_selector: Selector,
    default_selector: Selector,
    device: Device,
}

fn state_vecs(s: &LstmState<2>) -> (Vec<f32>, Vec<f32>) {
    let v = |t: Tensor<2>| t.into_data().try_to_vec::<f32>().unwrap_or_default();
    (v(s.cell.clone()), v(s.hidden.clone()))
}

/// What the actors carry between unrolls (see [`Actors::state`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActorsState {
    starts: Vec<f32>,
    agent_state: (Vec<f32>, Vec<f32>),
    default_state: Option<(Vec<f32>, Vec<f32>)>,
    rng: RngState,
    episodes_started: Vec<u64>,
    returns: Vec<(f32, usize, usize)>,
    episode_actions: Vec<Vec<Vec<f32>>>,
    /// sha256 of the current observations' f32 bytes: what the replay must reach.
    obs_sha256: String,
}

/// An LSTM state of `b` rows from its `(cell, hidden)` vectors.
fn lstm_state((cell, hidden): &(Vec<f32>, Vec<f32>), b: usize, device: &Device) -> LstmState<2> {
    let h = cell.len() / b.max(1);
    LstmState::new(rows(cell.clone(), b, h, device), rows(hidden.clone(), b, h, device))
}

fn observations_sha256(obs: &[Vec<f32>]) -> String {
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    for o in obs {
        for v in o {
            h.update(v.to_le_bytes());
        }
    }
    format!("{:x}", h.finalize())
}

/// Episode seed of environment `env`'s `k`-th episode in a run seeded `seed` (distinct per run,
/// environment and episode; evaluation adds its own offset).
pub fn episode_seed(seed: u64, env: usize, k: u64) -> u64 {
    seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add((env as u64) << 32).wrapping_add(k)
}

/// Rows of a time-major `[N, D]` buffer as a tensor.
pub(crate) fn rows(data: Vec<f32>, n: usize, d: usize, device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(data, [n, d]), device)
}

impl<E: VtraceEnv> Actors<E> {
    /// Actors over `envs` (all of one task) acting through `head`, seeded by `seed`; each
    /// environment is reset.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        mut envs: Vec<E>,
        head: PolicyHead,
        seed: u64,
        agent_hidden: usize,
        default_hidden: Option<usize>,
        policy_selector: Selector,
        default_selector: Selector,
    ) -> Self {
        let device = Device::flex();
        let b = envs.len();
        let packing = ObsPacking::of(envs[0].observation_spec());
        let obs = envs.iter_mut().enumerate().map(|(i, e)| e.reset(episode_seed(seed, i, 0))).collect();
        Actors {
            head,
            obs,
            starts: vec![1.0; b],
            agent_state: zero_state(b, agent_hidden, &device),
            default_state: default_hidden.map(|h| zero_state(b, h, &device)),
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0xAC70_0000),
            seed,
            episodes_started: vec![1; b],
            returns: vec![(0.0, 0, 0); b],
            episode_actions: vec![Vec::new(); b],
            packing,
            policy_selector,
            default_selector,
            device,
            envs,
        }
    }

    /// The environments.
    pub fn envs(&self) -> &[E] {
        &self.envs
    }

    /// Everything the actors carry between unrolls, for a checkpoint.
    pub fn state(&self) -> ActorsState {
        ActorsState {
            starts: self.starts.clone(),
            agent_state: state_vecs(&self.agent_state),
            default_state: self.default_state.as_ref().map(state_vecs),
            rng: RngState::of(&self.rng),
            episodes_started: self.episodes_started.clone(),
            returns: self.returns.clone(),
            episode_actions: self.episode_actions.clone(),
            obs_sha256: observations_sha256(&self.obs),
        }
    }

    /// Puts the actors back where [`Actors::state`] found them: each environment is reset with
    /// its current episode's seed and steps through that episode's recorded actions, and the
    /// observations it reaches must be the ones the checkpoint saw (else the environment is not
    /// deterministic and the run cannot resume exactly: an error, not a silently different run).
    pub fn restore(&mut self, state: ActorsState) -> Result<(), LearnError> {
        let b = self.envs.len();
        if state.starts.len() != b || state.episodes_started.len() != b || state.episode_actions.len() != b {
            return Err(LearnError::Config(format!(
                "the checkpoint's actors step {} environments, this run {b}",
                state.episodes_started.len()
            )));
        }
        for (i, env) in self.envs.iter_mut().enumerate() {
            let episode = state.episodes_started[i].saturating_sub(1);
            let mut obs = env.reset(episode_seed(self.seed, i, episode));
            for (k, a) in state.episode_actions[i].iter().enumerate() {
                let step = env.act(a)?;
                if step.end.is_end() {
                    return Err(LearnError::Config(format!(
                        "environment {i} ended its episode at step {k} while replaying the checkpoint's actions: it is not deterministic given its seed and actions"
                    )));
                }
                obs = step.obs;
            }
            self.obs[i] = obs;
        }
        if observations_sha256(&self.obs) != state.obs_sha256 {
            return Err(LearnError::Config(
                "replaying the checkpoint's actions did not reach the observations it saw: the environment is not deterministic given its seed and actions".into(),
            ));
        }
        self.agent_state = lstm_state(&state.agent_state, b, &self.device);
        self.default_state = state.default_state.as_ref().map(|s| lstm_state(s, b, &self.device));
        self.starts = state.starts;
        self.rng = state.rng.restore();
        self.episodes_started = state.episodes_started;
        self.returns = state.returns;
        self.episode_actions = state.episode_actions;
        Ok(())
    }

    fn select(&self, selector: &Selector) -> Result<Tensor<2>, LearnError> {
        self.select_from(&self.obs, selector)
    }

    fn select_from(&self, obs: &[Vec<f32>], selector: &Selector) -> Result<Tensor<2>, LearnError> {
        select_rows(obs, selector, &self.device)
    }

    fn record_obs(&self, u: &mut Unroll) {
        let (fd, pd) = (self.packing.vector_dim(), self.packing.pixel_dim());
        for o in &self.obs {
            let (f0, b0) = (u.floats.len(), u.bytes.len());
            u.floats.resize(f0 + fd, 0.0);
            u.bytes.resize(b0 + pd, 0);
            self.packing.split(o, &mut u.floats[f0..], &mut u.bytes[b0..]);
        }
        u.starts.extend_from_slice(&self.starts);
    }

    /// Acts T steps in every environment with `agent` (and steps a recurrent `default`'s state
    /// alongside); returns the unroll and the episodes that finished in it.
    pub fn unroll(
        &mut self,
        agent: &AgentNet,
        default: Option<&DefaultNet>,
        len: usize,
    ) -> Result<(Unroll, Vec<FinishedEpisode>), LearnError> {
        let b = self.envs.len();
        let mut u = Unroll {
            batch: b,
            len,
            floats: Vec::new(),
            bytes: Vec::new(),
            starts: Vec::with_capacity((len + 1) * b),
            actions: Vec::with_capacity(len * b),
            behaviour_log_probs: Vec::with_capacity(len * b),
            rewards: Vec::with_capacity(len * b),
            ends: Vec::with_capacity(len * b),
            truncations: Vec::with_capacity(len * b),
            truncation_values: Vec::with_capacity(len * b),
            agent_state: state_vecs(&self.agent_state),
            default_state: self.default_state.as_ref().map(state_vecs),
        };
        let mut finished = Vec::new();
        for _ in 0..len {
            self.record_obs(&mut u);
            let x = self.select(&self.policy_selector)?;
            let out = agent.forward(x, &self.starts, b, self.agent_state.clone());
            self.agent_state = out.state;
            if let (Some(d), Some(state)) = (default, self.default_state.clone()) {
                let x = self.select(&self.default_selector)?;
                self.default_state = d.forward(x, &self.starts, b, Some(state)).1;
            }
            let outputs = out.logits.into_data().try_to_vec::<f32>().unwrap_or_default();
            let finals = self.step_envs(&outputs, Some(&mut u), &mut finished)?;
            if finals.iter().any(Option::is_some) {
                self.value_truncated(agent, &finals, &mut u)?;
            }
        }
        self.record_obs(&mut u);
        Ok((u, finished))
    }

    /// One step of every environment with actions sampled from `outputs` (B rows of the head's
    /// outputs), in environment order from the actors' one RNG: the step both [`Actors::unroll`]
    /// and [`Actors::play_first_episodes`] take. With `u` it records the step; episodes that end
    /// go to `finished` and their environment is reset to its next episode. Returns the last
    /// observation of each episode cut by its time limit at this step.
    fn step_envs(
        &mut self,
        outputs: &[f32],
        mut u: Option<&mut Unroll>,
        finished: &mut Vec<FinishedEpisode>,
    ) -> Result<Vec<Option<Vec<f32>>>, LearnError> {
        let b = self.envs.len();
        let width = outputs.len() / b.max(1);
        let mut finals: Vec<Option<Vec<f32>>> = vec![None; b];
        for (i, env) in self.envs.iter_mut().enumerate() {
            let (a, lp) = self.head.sample(&outputs[i * width..(i + 1) * width], &mut self.rng);
            let step = env.act(&a)?;
            let truncated = step.end == EpisodeEnd::Truncated;
            if let Some(u) = u.as_deref_mut() {
                u.actions.extend_from_slice(&a);
                u.behaviour_log_probs.push(lp);
                u.rewards.push(step.reward);
                u.ends.push(if step.end.is_end() { 1.0 } else { 0.0 });
                u.truncations.push(if truncated { 1.0 } else { 0.0 });
                u.truncation_values.push(0.0);
            }
            self.episode_actions[i].push(a);
            if truncated {
                finals[i] = Some(step.obs.clone());
            }
            let r = &mut self.returns[i];
            r.0 += step.reward;
            r.1 += 1;
            r.2 += usize::from(step.success);
            if step.end.is_end() {
                finished.push(FinishedEpisode { env: i, episode_return: r.0, length: r.1, successes: r.2 });
                *r = (0.0, 0, 0);
                self.obs[i] = env.reset(episode_seed(self.seed, i, self.episodes_started[i]));
                self.episodes_started[i] += 1;
                self.episode_actions[i].clear();
                self.starts[i] = 1.0;
            } else {
                self.obs[i] = step.obs;
                self.starts[i] = 0.0;
            }
        }
        Ok(finals)
    }

    /// The one evaluation loop of a categorical (or Gaussian) policy in these environments: every
    /// environment steps in lockstep, actions sampled from `policy`'s outputs as
    /// [`Actors::unroll`] samples them, until each has finished its first episode (at most
    /// `max_steps` steps); returns those first episodes, one per environment, in environment
    /// order. The V-trace trainer's held-out evaluation plays the agent here
    /// ([`AgentPolicy`]); publishing and `zoo verify --eval` play a released default from its
    /// manifest alone (the facade's `release::categorical`).
    pub fn play_first_episodes(
        &mut self,
        policy: &mut dyn ActingPolicy,
        max_steps: usize,
    ) -> Result<Vec<FinishedEpisode>, LearnError> {
        let mut first: Vec<Option<FinishedEpisode>> = vec![None; self.envs.len()];
        let mut done = Vec::new();
        for _ in 0..max_steps {
            let outputs = policy.outputs(&self.obs, &self.starts)?;
            self.step_envs(&outputs, None, &mut done)?;
            for e in done.drain(..) {
                first[e.env].get_or_insert(e);
            }
            if first.iter().all(Option::is_some) {
                break;
            }
        }
        Ok(first.into_iter().flatten().collect())
    }

    /// Fills this step's `truncation_values` with the agent's value of each truncated episode's
    /// last observation: one more pass of the core from the state it reached on this step (the
    /// episode's own memory; the carried state is left as it is), the other rows' values unused.
    fn value_truncated(&self, agent: &AgentNet, finals: &[Option<Vec<f32>>], u: &mut Unroll) -> Result<(), LearnError> {
        let b = finals.len();
        let obs: Vec<Vec<f32>> =
            finals.iter().zip(&self.obs).map(|(last, now)| last.clone().unwrap_or_else(|| now.clone())).collect();
        let x = self.select_from(&obs, &self.policy_selector)?;
        let values = agent.forward(x, &vec![0.0; b], b, self.agent_state.clone()).values;
        let values = values.into_data().try_to_vec::<f32>().unwrap_or_default();
        let base = u.truncation_values.len() - b;
        for (i, last) in finals.iter().enumerate() {
            if last.is_some() {
                u.truncation_values[base + i] = values.get(i).copied().unwrap_or(0.0);
            }
        }
        Ok(())
    }
}

/// An unroll as bytes for a checkpoint (little-endian lengths and values, field by field), and
/// back: the replay's batches hold images, which JSON would bloat tenfold.
pub mod unroll_bytes {
    use super::Unroll;
    use crate::LearnError;

    fn put_f32s(out: &mut Vec<u8>, v: &[f32]) {
        out.extend_from_slice(&(v.len() as u64).to_le_bytes());
        for x in v {
            out.extend_from_slice(&x.to_le_bytes());
        }
    }

    /// `u` as bytes.
    pub fn encode(u: &Unroll) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(&(u.batch as u64).to_le_bytes());
        out.extend_from_slice(&(u.len as u64).to_le_bytes());
        for v in [
            &u.floats,
            &u.starts,
            &u.actions,
            &u.behaviour_log_probs,
            &u.rewards,
            &u.ends,
            &u.truncations,
            &u.truncation_values,
            &u.agent_state.0,
            &u.agent_state.1,
        ] {
            put_f32s(&mut out, v);
        }
        out.extend_from_slice(&(u.bytes.len() as u64).to_le_bytes());
        out.extend_from_slice(&u.bytes);
        match &u.default_state {
            Some((c, h)) => {
                out.push(1);
                put_f32s(&mut out, c);
                put_f32s(&mut out, h);
            }
            None => out.push(0),
        }
        out
    }

    struct Reader<'a> {
        bytes: &'a [u8],
        pos: usize,
    }

    impl Reader<'_> {
        fn take(&mut self, n: usize) -> Result<&[u8], LearnError> {
            let end = self.pos.checked_add(n).filter(|&e| e <= self.bytes.len());
            let end =
                end.ok_or_else(|| LearnError::Weights("a replayed unroll in the checkpoint is cut short".into()))?;
            let s = &self.bytes[self.pos..end];
            self.pos = end;
            Ok(s)
        }
        fn u64(&mut self) -> Result<usize, LearnError> {
            let s = self.take(8)?;
            Ok(u64::from_le_bytes(s.try_into().unwrap_or([0; 8])) as usize)
        }
        fn f32s(&mut self) -> Result<Vec<f32>, LearnError> {
            let n = self.u64()?;
            let s = self.take(n.saturating_mul(4))?;
            Ok(s.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap_or([0; 4]))).collect())
        }
    }

    /// The unroll [`encode`] wrote.
    pub fn decode(bytes: &[u8]) -> Result<Unroll, LearnError> {
        let mut r = Reader { bytes, pos: 0 };
        let (batch, len) = (r.u64()?, r.u64()?);
        let floats = r.f32s()?;
        let starts = r.f32s()?;
        let actions = r.f32s()?;
        let behaviour_log_probs = r.f32s()?;
        let rewards = r.f32s()?;
        let ends = r.f32s()?;
        let truncations = r.f32s()?;
        let truncation_values = r.f32s()?;
        let agent_state = (r.f32s()?, r.f32s()?);
        let n = r.u64()?;
        let pixels = r.take(n)?.to_vec();
        let default_state = match r.take(1)?[0] {
            1 => Some((r.f32s()?, r.f32s()?)),
            _ => None,
        };
        Ok(Unroll {
            batch,
            len,
            floats,
            bytes: pixels,
            starts,
            actions,
            behaviour_log_probs,
            rewards,
            ends,
            truncations,
            truncation_values,
            agent_state,
            default_state,
        })
    }
}
