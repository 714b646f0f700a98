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
