//! Evaluation: the one episode loop of `eval`, `zoo verify --eval`, `zoo behaviour`, publishing
//! and the tests. A policy acts with mean actions (or uniformly random actions, the baseline a
//! default is measured against); the report says what it achieved (return, success) and what it
//! did (distance walked, box displacement), which is how "does this default do anything?" is
//! answered without reading rewards.

use anyhow::Context;
use infoasym_envs::{PhysicsEnv, TaskSpec};
use infoasym_learn::acting::Actor;
use infoasym_learn::distributions::kl_slice;
use infoasym_spec::{Env, EpisodeEnd};
use serde::Serialize;

/// Evaluation protocol and result.
#[derive(Debug, Clone, Serialize, serde::Deserialize, PartialEq)]
pub struct EvalReport {
    /// Episodes.
    pub episodes: usize,
    /// Base seed of the evaluation episodes.
    pub seed: u64,
    /// Mean return.
    pub mean_return: f32,
    /// Success rate.
    pub success_rate: f32,
    /// Per-episode returns.
    pub returns: Vec<f32>,
    /// Mean horizontal path length of the walker's root per episode, metres (does it walk?).
    #[serde(default)]
    pub mean_distance: f32,
    /// Mean horizontal displacement of the box from its spawn to the episode's end, metres, on
    /// tasks with a box (does it move the box?).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean_box_displacement: Option<f32>,
    /// Fraction of episodes in which the box was at some step at least [`BOX_TOUCHED`] metres
    /// from its spawn, on tasks with a box (does it reach the box at all?).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub box_touched_rate: Option<f32>,
    /// Mean over episodes of how much closer the box ended to the commanded target than it
    /// started (xy, metres), on tasks with a box and targets: what a box-pushing default does
    /// that a walker bumping into the box by chance does not (touching discriminates nothing in
    /// a 3 × 3 m room, where every walker touches the box).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean_box_target_reduction: Option<f32>,
    /// The per-episode values behind [`Self::mean_box_target_reduction`] (for intervals).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub box_target_reductions: Vec<f32>,
    /// Per-episode lengths in control steps.
    #[serde(default)]
    pub lengths: Vec<usize>,
    /// How the episodes ended.
    #[serde(default)]
    pub ends: EndCounts,
}

/// How far (xy, metres) the box must have moved from its spawn for an episode to count as one
/// in which the walker reached it: more than the few millimetres it settles by at rest.
pub const BOX_TOUCHED: f32 = 0.1;

/// How episodes ended: terminations (a fall or the task complete), truncations (the time limit)
/// and failures (a physics blow-up; the environment hands on its last good observation).
#[derive(Debug, Clone, Copy, Default, Serialize, serde::Deserialize, PartialEq, Eq)]
pub struct EndCounts {
    /// Episodes that ended in a termination.
    pub terminated: usize,
    /// Episodes cut by the time limit.
    pub truncated: usize,
    /// Episodes ended by a physics blow-up.
    pub failed: usize,
}

/// Evaluates `policy` (mean actions) on `spec`, recording steps when asked. `default` gives the
/// per-step KL[π‖π0].
pub fn evaluate(
    spec: &TaskSpec,
    policy: &Actor,
    default: Option<&Actor>,
    episodes: usize,
    seed: u64,
    record: Option<&mut Vec<StepRecord>>,
) -> anyhow::Result<EvalReport> {
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
    let act = |obs: &[f32]| -> anyhow::Result<(Vec<f32>, f32)> {
        let acted = policy.act(&[obs], &mut rng, true)?.remove(0);
        let kl = match default {
            Some(d) => {
                let (m0, s0) = d.distribution(&[obs])?;
                kl_slice(&acted.mean, &acted.std, &m0[0], &s0[0])
            }
            None => f32::NAN,
        };
        Ok((acted.action, kl))
    };
    run_episodes(spec, episodes, seed, act, record)
}

/// Periodic evaluation of a training run on its task (`run.eval_every_env_steps`): mean actions
/// on the run's fixed episode list (`run.eval_seed`, the same for every run and arm), through
/// the one episode loop, so `eval.csv` and `infoasym eval` measure the same way.
pub struct TaskEvaluator {
    /// The run's task.
    pub spec: TaskSpec,
    /// Episodes per evaluation.
    pub episodes: usize,
    /// Base seed of the episodes.
    pub seed: u64,
}

impl infoasym_learn::run::evaluation::Evaluate for TaskEvaluator {
    fn evaluate(
        &mut self,
        policy: &Actor,
        default: Option<&Actor>,
    ) -> Result<infoasym_learn::run::evaluation::EvalOutcome, String> {
        use rayon::prelude::*;
        // One episode a task on rayon's pool (each from its own fixed reset), summed in episode
        // order: the same numbers on any number of threads.
        let per_episode: Vec<(EvalReport, f64, usize)> = (0..self.episodes)
            .into_par_iter()
            .map(|ep| {
                let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(self.seed);
                let (mut kl_sum, mut kl_steps) = (0.0f64, 0usize);
                let act = |obs: &[f32]| -> anyhow::Result<(Vec<f32>, f32)> {
                    let acted = policy.act(&[obs], &mut rng, true)?.remove(0);
                    if let Some(d) = default {
                        let (m0, s0) = d.distribution(&[obs])?;
                        kl_sum += f64::from(kl_slice(&acted.mean, &acted.std, &m0[0], &s0[0]));
                        kl_steps += 1;
                    }
                    Ok((acted.action, f32::NAN))
                };
                let rep = run_episode_range(&self.spec, ep..ep + 1, self.seed, act, None)?;
                Ok((rep, kl_sum, kl_steps))
            })
            .collect::<anyhow::Result<_>>()
            .map_err(|e| format!("{e:#}"))?;
        let n = self.episodes.max(1) as f32;
        let sum = |f: fn(&EvalReport) -> f32| per_episode.iter().map(|(r, _, _)| f(r)).sum::<f32>() / n;
        let (kl_sum, kl_steps) = per_episode.iter().fold((0.0, 0), |(s, c), (_, k, m)| (s + k, c + m));
        let has_box = per_episode.iter().any(|(r, _, _)| r.mean_box_displacement.is_some());
        Ok(infoasym_learn::run::evaluation::EvalOutcome {
            episodes: self.episodes,
            mean_return: sum(|r| r.mean_return),
            success_rate: sum(|r| r.success_rate),
            mean_distance: sum(|r| r.mean_distance),
            mean_box_displacement: if has_box { sum(|r| r.mean_box_displacement.unwrap_or(0.0)) } else { f32::NAN },
            mean_kl: if kl_steps > 0 { (kl_sum / kl_steps as f64) as f32 } else { f32::NAN },
        })
    }
}

/// The same protocol with actions sampled from `policy` (a default's full distribution: what
/// the KL pulls a regularised policy towards), from a generator seeded by `seed`.
pub fn evaluate_sampled(
    spec: &TaskSpec,
    policy: &Actor,
    episodes: usize,
    seed: u64,
    record: Option<&mut Vec<StepRecord>>,
) -> anyhow::Result<EvalReport> {
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed ^ 0x5A3B1ED);
    let act = |obs: &[f32]| -> anyhow::Result<(Vec<f32>, f32)> {
        Ok((policy.act(&[obs], &mut rng, false)?.remove(0).action, f32::NAN))
    };
    run_episodes(spec, episodes, seed, act, record)
}

/// The same protocol with uniformly random actions in [-1, 1] (the baseline that "does the
/// default do something?" is measured against).
pub fn evaluate_random(spec: &TaskSpec, action_dim: usize, episodes: usize, seed: u64) -> anyhow::Result<EvalReport> {
    use rand::Rng;
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed ^ 0xA11CE);
    let act = |_: &[f32]| Ok(((0..action_dim).map(|_| rng.random_range(-1.0f32..=1.0)).collect(), f32::NAN));
    run_episodes(spec, episodes, seed, act, None)
}

/// The one episode loop of `eval`, `env rollout`, `zoo verify --eval`, `zoo behaviour`,
/// publishing and the tests: `act(observation) -> (action, KL[π‖π0])`; the KL only goes into
/// `record` (NaN where there is no default).
pub fn run_episodes(
    spec: &TaskSpec,
    episodes: usize,
    seed: u64,
    act: impl FnMut(&[f32]) -> anyhow::Result<(Vec<f32>, f32)>,
    record: Option<&mut Vec<StepRecord>>,
) -> anyhow::Result<EvalReport> {
    run_episode_range(spec, 0..episodes, seed, act, record)
}

/// [`run_episodes`] for episodes `range` of the seed's list only (episode `ep` always starts
/// from the same reset), so a list can be played in pieces on several threads.
pub fn run_episode_range(
    spec: &TaskSpec,
    range: std::ops::Range<usize>,
    seed: u64,
    mut act: impl FnMut(&[f32]) -> anyhow::Result<(Vec<f32>, f32)>,
    mut record: Option<&mut Vec<StepRecord>>,
) -> anyhow::Result<EvalReport> {
    let (episodes, first_episode) = (range.len(), range.start);
    let mut env = PhysicsEnv::new(spec)?;
    let (mut returns, mut lengths, mut successes, mut ends) = (Vec::new(), Vec::new(), 0usize, EndCounts::default());
    let (mut distance, mut box_moved, mut touched) = (0.0f32, None::<f32>, 0usize);
    let mut reductions = Vec::new();
    let xy = |a: [f32; 3], b: [f32; 3]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    for ep in range {
        let mut obs = env.reset(infoasym_envs::vec_env::episode_seed(seed, 0, ep as u64));
        let (box_start, mut at) = (env.box_position(), env.position());
        let goal = commanded_target(&env, &obs);
        let (mut ret, mut success, mut t, mut reached) = (0.0f32, false, 0usize, false);
        loop {
            let (action, kl) = act(&obs)?;
            let r = env.step(&action)?;
            ret += r.reward;
            success |= r.success;
            if let (Some(start), Some(now)) = (box_start, env.box_position()) {
                reached |= xy(now, start) >= BOX_TOUCHED;
            }
            distance += xy(env.position(), at);
            at = env.position();
            if let Some(rec) = record.as_deref_mut() {
                let targets = env.targets().iter().map(|p| [p.x, p.y, p.z]).collect();
                let command = env
                    .observation_spec()
                    .field(&obs, infoasym_spec::ObsGroup::Task, "command")
                    .and_then(|hot| hot.iter().position(|&v| v == 1.0));
                let frame = (ep == first_episode)
                    .then(|| env.observation_spec().slice(&obs, infoasym_spec::ObsGroup::EgocentricCamera))
                    .flatten()
                    .map(|px| px.iter().map(|&v| v as u8).collect());
                rec.push(StepRecord {
                    frame,
                    episode: ep,
                    step: t,
                    position: env.position(),
                    reward: r.reward,
                    kl,
                    action: action.clone(),
                    targets,
                    box_position: env.box_position(),
                    poses: infoasym_envs::scene::poses(env.world()),
                    shapes: (t == 0).then(|| infoasym_envs::scene::shapes(env.world())),
                    command,
                });
            }
            t += 1;
            obs = r.obs;
            match r.end {
                EpisodeEnd::Running => continue,
                EpisodeEnd::Terminated => ends.terminated += 1,
                EpisodeEnd::Truncated => ends.truncated += 1,
                EpisodeEnd::Failed => ends.failed += 1,
            }
            break;
        }
        if let (Some(start), Some(end)) = (box_start, env.box_position()) {
            *box_moved.get_or_insert(0.0) += xy(end, start);
            if let Some(goal) = goal {
                reductions.push(xy(start, goal) - xy(end, goal));
            }
        }
        returns.push(ret);
        lengths.push(t);
        successes += usize::from(success);
        touched += usize::from(reached);
    }
    let n = episodes.max(1) as f32;
    Ok(EvalReport {
        episodes,
        seed,
        mean_return: returns.iter().sum::<f32>() / n,
        success_rate: successes as f32 / n,
        returns,
        mean_distance: distance / n,
        box_touched_rate: box_moved.map(|_| touched as f32 / n),
        mean_box_displacement: box_moved.map(|d| d / n),
        mean_box_target_reduction: (!reductions.is_empty()).then(|| reductions.iter().sum::<f32>() / n),
        box_target_reductions: reductions,
        lengths,
        ends,
    })
}

/// The commanded target's position `[x, y, z]` at an episode's start: the one the `command`
/// one-hot picks, or the only target of a task without one; `None` on tasks without targets.
fn commanded_target(env: &PhysicsEnv, obs: &[f32]) -> Option<[f32; 3]> {
    let targets = env.targets();
    let index = match env.observation_spec().field(obs, infoasym_spec::ObsGroup::Task, "command") {
        Some(hot) => hot.iter().position(|&v| v == 1.0)?,
        None if targets.len() == 1 => 0,
        None => return None,
    };
    targets.get(index).map(|p| [p.x, p.y, p.z])
}

/// The task spec embedded in a run's provenance.
pub fn run_task_spec(info: &infoasym_learn::run::folder::RunInfo) -> anyhow::Result<TaskSpec> {
    let v = info.provenance.get("task_spec").context("run.json has no embedded task_spec")?;
    let spec: TaskSpec = serde_json::from_value(v.clone()).context("decoding the embedded task spec")?;
    spec.validate(None)?;
    Ok(spec)
}

/// Writes the camera frames recorded in `records` (the first episode's) as a PNG strip, every
/// `every`-th step; returns how many frames it holds.
pub fn write_camera_strip(
    path: &std::path::Path,
    spec: &TaskSpec,
    records: &[StepRecord],
    every: usize,
) -> anyhow::Result<usize> {
    let camera = spec.camera.as_ref().context("the task file has no [camera] table: there are no frames")?;
    let frames: Vec<Vec<u8>> = records.iter().filter_map(|r| r.frame.clone()).collect();
    crate::frames::write_strip(path, &frames, camera.shape(), every, 48)
}

/// One recorded step.
pub struct StepRecord {
    /// Episode index.
    pub episode: usize,
    /// Control step within the episode.
    pub step: usize,
    /// Walker root position.
    pub position: [f32; 3],
    /// Reward of the step.
    pub reward: f32,
    /// KL[π‖π0] at the step's observation (NaN without a default).
    pub kl: f32,
    /// The action sent to the environment. In a mean-action evaluation it is tanh(μ): a
    /// component at ±1 says the mean is saturated there, where small changes of the policy's
    /// weights no longer change what it does.
    pub action: Vec<f32>,
    /// Target positions.
    pub targets: Vec<[f32; 3]>,
    /// Box position, on tasks with a box.
    pub box_position: Option<[f32; 3]>,
    /// Every collider's pose `[x, y, z, qx, qy, qz, qw]` after the step (the replay viewer's
    /// frames; `infoasym_envs::scene` lists the shapes in the same order).
    pub poses: Vec<[f32; 7]>,
    /// Every collider's shape, at an episode's first step (arenas may differ per episode).
    pub shapes: Option<Vec<infoasym_envs::scene::SceneShape>>,
    /// The camera image the policy acted on (values 0–255, HWC), in the first episode of a
    /// recording, on tasks with a camera.
    pub frame: Option<Vec<u8>>,
    /// Which target is commanded, on tasks whose observation says (a one-hot `command` field).
    pub command: Option<usize>,
}
