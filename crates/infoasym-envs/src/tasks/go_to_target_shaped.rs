//! `go_to_target_shaped`: the dense variant of go-to-target, r = exp(−d / length_scale) every
//! step, where d is the walker's xy distance to the target. No termination other than falling.

use super::common::{Outcome, StepContext, random_yaw, targets_field, walker_distance};
use super::{ObsField, Task, TaskParams};
use crate::EnvError;
use crate::arenas::{Arena, Floor};
use crate::checks::Checks;
use crate::props::Targets;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::Vector;
use serde::{Deserialize, Serialize};

/// Parameters of `go_to_target_shaped`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GoToTargetShaped {
    /// Side of the square area, metres.
    pub area_size: f32,
    /// Distance scale of the dense reward exp(−d / length_scale), metres.
    pub length_scale: f32,
}

impl Default for GoToTargetShaped {
    fn default() -> Self {
        GoToTargetShaped { area_size: 8.0, length_scale: 2.0 }
    }
}

impl TaskParams for GoToTargetShaped {
    const KIND: &'static str = "go_to_target_shaped";
    const DEFAULT_TIME_LIMIT: f32 = 20.0;

    fn validate(&self, check: &Checks<'_>) -> Result<(), EnvError> {
        check.positive("task.area_size", self.area_size)?;
        check.positive("task.length_scale", self.length_scale)
    }

    fn build(&self) -> Box<dyn Task> {
        Box::new(ShapedTask::new(self.clone()))
    }
}

/// The task state.
pub struct ShapedTask {
    config: GoToTargetShaped,
    target: Targets,
}

impl ShapedTask {
    /// A task with `config`.
    pub fn new(config: GoToTargetShaped) -> Self {
        ShapedTask { config, target: Targets::default() }
    }
}

impl Task for ShapedTask {
    fn arena(&self) -> Box<dyn Arena> {
        Box::new(Floor { area_size: self.config.area_size })
    }

    fn task_group(&self) -> Vec<ObsField<'_>> {
        vec![targets_field("target_position", 1, &self.target.positions)]
    }

    fn initialize_episode(&mut self, rng: &mut ChaCha8Rng) -> [f32; 3] {
        let half = self.config.area_size / 2.0;
        let spawn = Vector::new(rng.random_range(-half..=half), rng.random_range(-half..=half), 0.0);
        self.target = Targets::sample(1, half, 2.0, &[spawn], rng);
        [spawn.x, spawn.y, random_yaw(rng)]
    }

    fn after_step(&mut self, ctx: &StepContext<'_>, _rng: &mut ChaCha8Rng) -> Outcome {
        let d = walker_distance(ctx, self.target.positions[0]);
        Outcome { reward: (-d / self.config.length_scale).exp(), terminal: false, success: d < 0.5 }
    }

    fn targets(&self) -> Vec<Vector> {
        self.target.positions.clone()
    }
}
