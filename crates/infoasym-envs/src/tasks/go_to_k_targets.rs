//! `go_to_k_targets`: K targets on an 8 × 8 area; the command (one-hot) says which one to reach.
//! r = 60 on reaching it (xy distance < reach radius) and the episode ends (a termination).

use super::common::{Outcome, StepContext, one_hot_field, random_yaw, targets_field, walker_distance};
use super::{ObsField, Task, TaskParams};
use crate::EnvError;
use crate::arenas::{Arena, Floor};
use crate::checks::Checks;
use crate::props::Targets;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::Vector;
use serde::{Deserialize, Serialize};

/// Parameters of `go_to_k_targets`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GoToKTargets {
    /// K (paper: 1–3).
    pub num_targets: usize,
    /// Side of the square area holding walker and targets, metres (paper: 8).
    pub area_size: f32,
    /// xy distance counted as "on the target", metres (dm_control GoToTarget: 1.0).
    pub reach_radius: f32,
    /// Reward on reaching the commanded target (paper: 60).
    pub reward: f32,
}

impl Default for GoToKTargets {
    fn default() -> Self {
        GoToKTargets { num_targets: 3, area_size: 8.0, reach_radius: 1.0, reward: 60.0 }
    }
}

impl TaskParams for GoToKTargets {
    const KIND: &'static str = "go_to_k_targets";
    const DEFAULT_TIME_LIMIT: f32 = 20.0;

    fn validate(&self, check: &Checks<'_>) -> Result<(), EnvError> {
        check.count("task.num_targets", self.num_targets, 1)?;
        check.positive("task.area_size", self.area_size)?;
        check.positive("task.reach_radius", self.reach_radius)
    }

    fn build(&self) -> Box<dyn Task> {
        Box::new(GoToKTargetsTask::new(self.clone()))
    }
}

/// The task state.
pub struct GoToKTargetsTask {
    config: GoToKTargets,
    targets: Targets,
    command: usize,
}

impl GoToKTargetsTask {
    /// A task with `config`.
    pub fn new(config: GoToKTargets) -> Self {
        GoToKTargetsTask { config, targets: Targets::default(), command: 0 }
    }
}

impl Task for GoToKTargetsTask {
    fn arena(&self) -> Box<dyn Arena> {
        Box::new(Floor { area_size: self.config.area_size })
    }

    fn task_group(&self) -> Vec<ObsField<'_>> {
        let k = self.config.num_targets;
        vec![targets_field("target_positions", k, &self.targets.positions), one_hot_field("command", self.command, k)]
    }

    fn initialize_episode(&mut self, rng: &mut ChaCha8Rng) -> [f32; 3] {
        let half = self.config.area_size / 2.0;
        let r = self.config.reach_radius;
        let spawn = Vector::new(rng.random_range(-half..=half), rng.random_range(-half..=half), 0.0);
        self.targets = Targets::sample(self.config.num_targets, half, 2.0 * r, &[spawn], rng);
        self.command = rng.random_range(0..self.config.num_targets);
        [spawn.x, spawn.y, random_yaw(rng)]
    }

    fn after_step(&mut self, ctx: &StepContext<'_>, _rng: &mut ChaCha8Rng) -> Outcome {
        if walker_distance(ctx, self.targets.positions[self.command]) < self.config.reach_radius {
            Outcome { reward: self.config.reward, terminal: true, success: true }
        } else {
            Outcome::default()
        }
    }

    fn targets(&self) -> Vec<Vector> {
        self.targets.positions.clone()
    }
}
