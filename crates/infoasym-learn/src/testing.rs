//! A tiny, fast fake environment for learner tests (acme's `fakes`): a point mass on a line
//! that must reach one of two goals; which goal is the hidden, task-group information.
//!
//! Observation groups: `proprio` = [position, velocity], `task` = [goal − position, goal sign].
//! Action: 1-D force in [-1, 1]. Reward: 1 − |goal − position| per step (dense). 20 steps, then
//! a truncation. `nan_reward_after` injects a NaN reward for NaN-handling tests.

use infoasym_spec::{ActionSpec, Env, EpisodeEnd, ObsGroup, ObservationSpec, SpecError, StepResult};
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
}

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
        }
    }
}

impl PointGoal {
    /// A point-goal env whose rewards turn NaN after `steps` total steps.
    pub fn with_nan_after(steps: u64) -> Self {
        PointGoal { nan_reward_after: Some(steps), ..PointGoal::default() }
    }

    fn obs(&self) -> Vec<f32> {
        vec![self.x, self.v, self.goal - self.x, self.goal.signum()]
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
