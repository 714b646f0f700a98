//! A tiny, fast fake environment for learner tests (acme's `fakes`): a point mass on a line
//! that must reach one of two goals; which goal is the hidden, task-group information.
//!
//! Observation groups: `proprio` = [position, velocity], `task` = [goal − position, goal sign].
//! Action: 1-D force in [-1, 1]. Reward: 1 − |goal − position| per step (dense). 20 steps, then
//! a truncation. `nan_reward_after` injects a NaN reward for NaN-handling tests.
//!
//! [`PointGoal::seen`] is the vision variant: no `task` group; the goal's side is drawn only in
//! an `egocentric_camera` image (6 × 6 RGB: the goal's half red, the other grey), so a network
//! that does not read the image cannot know where to go.

use infoasym_spec::{ActionSpec, Env, EpisodeEnd, ImageShape, ObsGroup, ObservationSpec, SpecError, StepResult};
use rand::{Rng, SeedableRng};

/// The fake environment.
#[derive(Debug, Clone)]
pub struct PointGoal {
    spec: ObservationSpec,
    actions: ActionSpec,
    x: f32,
    v: f32,
    goal: f32,
    t: usize,
    /// Steps per episode.
    pub horizon: usize,
    /// After this many total steps, rewards are NaN.
    pub nan_reward_after: Option<u64>,
    total: u64,
    /// The vision variant ([`PointGoal::seen`]).
    vision: bool,
}

/// The image of the vision variant.
pub const SEEN_IMAGE: ImageShape = ImageShape { height: 6, width: 6, channels: 3 };

impl Default for PointGoal {
    fn default() -> Self {
        PointGoal {
            spec: ObservationSpec::from_groups(vec![
                (ObsGroup::Proprio, vec![("position".into(), 1), ("velocity".into(), 1)]),
                (ObsGroup::Task, vec![("goal_offset".into(), 1), ("goal_sign".into(), 1)]),
            ]),
            actions: ActionSpec { names: vec!["force".into()] },
            x: 0.0,
            v: 0.0,
            goal: 1.0,
            t: 0,
            horizon: 20,
            nan_reward_after: None,
            total: 0,
            vision: false,
        }
    }
}

impl PointGoal {
    /// A point-goal env whose rewards turn NaN after `steps` total steps.
    pub fn with_nan_after(steps: u64) -> Self {
        PointGoal { nan_reward_after: Some(steps), ..PointGoal::default() }
    }

    /// The vision variant: where the goal is, is only in the image.
    pub fn seen() -> Self {
        let spec = ObservationSpec::from_groups(vec![
            (ObsGroup::Proprio, vec![("position".into(), 1), ("velocity".into(), 1)]),
            (ObsGroup::EgocentricCamera, vec![("pixels".into(), SEEN_IMAGE.len())]),
        ])
        .with_image(ObsGroup::EgocentricCamera, SEEN_IMAGE);
        PointGoal { spec, vision: true, ..PointGoal::default() }
    }

    fn obs(&self) -> Vec<f32> {
        if !self.vision {
            return vec![self.x, self.v, self.goal - self.x, self.goal.signum()];
        }
        let mut out = vec![self.x, self.v];
        for _row in 0..SEEN_IMAGE.height {
            for col in 0..SEEN_IMAGE.width {
                let right = col >= SEEN_IMAGE.width / 2;
                let lit = right == (self.goal > 0.0);
                out.extend_from_slice(if lit { &[230.0, 40.0, 40.0] } else { &[90.0, 90.0, 90.0] });
            }
        }
        out
    }
}

impl Env for PointGoal {
    fn observation_spec(&self) -> &ObservationSpec {
        &self.spec
    }
    fn action_spec(&self) -> &ActionSpec {
        &self.actions
    }
    fn control_dt(&self) -> f32 {
        0.1
    }
    fn reset(&mut self, seed: u64) -> Vec<f32> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        self.goal = if rng.random::<bool>() { 1.0 } else { -1.0 };
        self.x = rng.random_range(-0.2..0.2);
        self.v = 0.0;
        self.t = 0;
        self.obs()
    }
    fn step(&mut self, action: &[f32]) -> Result<StepResult, SpecError> {
        let a = self.actions.validate(action)?;
        self.v = 0.8 * self.v + 0.1 * a[0];
        self.x += self.v;
        self.t += 1;
        self.total += 1;
        let mut reward = 1.0 - (self.goal - self.x).abs();
        if self.nan_reward_after.is_some_and(|n| self.total > n) {
            reward = f32::NAN;
        }
        let end = if self.t >= self.horizon { EpisodeEnd::Truncated } else { EpisodeEnd::Running };
        Ok(StepResult { obs: self.obs(), reward, end, success: (self.goal - self.x).abs() < 0.1 })
    }
    fn position(&self) -> [f32; 3] {
        [self.x, 0.0, 0.0]
    }
}

/// A discrete test environment for the V-trace learner: a cue (the left or right half of a 6 × 6
/// image lit) is shown on the first step of an episode and the frame is dark afterwards; the
/// last of `len` steps pays +1 for the action matching the cue (0 left, 1 right) and −1 for the
/// other; actions 2.. are "wait". Solving it needs the frame *and* memory (the agent's LSTM),
/// and a learned default that reads nothing can only learn how often 0 and 1 are the answer.
pub struct CueMemory {
    len: usize,
    t: usize,
    cue: usize,
    actions: usize,
    spec: ObservationSpec,
    rng: rand_chacha::ChaCha8Rng,
    previous: Option<usize>,
}

impl CueMemory {
    /// Episodes of `len` steps with `actions` actions (≥ 2).
    pub fn new(len: usize, actions: usize) -> Self {
        let spec = ObservationSpec::from_groups(vec![
            (ObsGroup::EgocentricCamera, vec![("pixels".into(), SEEN_IMAGE.len())]),
            (ObsGroup::PreviousAction, vec![("one_hot".into(), actions)]),
        ])
        .with_image(ObsGroup::EgocentricCamera, SEEN_IMAGE);
        CueMemory { len, t: 0, cue: 0, actions, spec, rng: rand_chacha::ChaCha8Rng::seed_from_u64(0), previous: None }
    }

    fn obs(&self) -> Vec<f32> {
        let mut o = vec![0.0; SEEN_IMAGE.len()];
        if self.t == 0 {
            for r in 0..SEEN_IMAGE.height {
                for c in 0..SEEN_IMAGE.width {
                    if (c < SEEN_IMAGE.width / 2) == (self.cue == 0) {
                        for k in 0..3 {
                            o[(r * SEEN_IMAGE.width + c) * 3 + k] = 255.0;
                        }
                    }
                }
            }
        }
        let mut prev = vec![0.0; self.actions];
        if let Some(a) = self.previous {
            prev[a] = 1.0;
        }
        o.extend(prev);
        o
    }
}

impl infoasym_spec::DiscreteEnv for CueMemory {
    fn observation_spec(&self) -> &ObservationSpec {
        &self.spec
    }

    fn num_actions(&self) -> usize {
        self.actions
    }

    fn reset(&mut self, seed: u64) -> Vec<f32> {
        self.rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        self.cue = self.rng.random_range(0..2);
        self.t = 0;
        self.previous = None;
        self.obs()
    }

    fn step(&mut self, action: usize) -> Result<infoasym_spec::StepResult, infoasym_spec::SpecError> {
        if action >= self.actions {
            return Err(infoasym_spec::SpecError::DiscreteActionOutOfRange { index: action, actions: self.actions });
        }
        self.t += 1;
        self.previous = Some(action);
        let last = self.t == self.len;
        let reward = match (last, action) {
            (true, a) if a == self.cue => 1.0,
            (true, a) if a < 2 => -1.0,
            _ => 0.0,
        };
        Ok(infoasym_spec::StepResult {
            obs: self.obs(),
            reward,
            end: if last { infoasym_spec::EpisodeEnd::Terminated } else { infoasym_spec::EpisodeEnd::Running },
            success: reward > 0.0,
        })
    }
}
