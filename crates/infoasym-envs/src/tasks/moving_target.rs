//! `go_to_moving_target`: one target; r = 1 per step on it; after 10 rewarded steps it respawns
//! elsewhere. No termination other than falling; 25 s.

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

/// Parameters of `go_to_moving_target`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GoToMovingTarget {
    /// Side of the square area, metres (paper: 8).
    pub area_size: f32,
    /// xy distance counted as "on the target", metres.
    pub reach_radius: f32,
    /// Reward per step on the target (paper: 1).
    pub reward: f32,
    /// Rewarded steps before the target respawns (paper: 10).
    pub steps_to_respawn: usize,
}

impl Default for GoToMovingTarget {
    fn default() -> Self {
        GoToMovingTarget { area_size: 8.0, reach_radius: 1.0, reward: 1.0, steps_to_respawn: 10 }
    }
}

impl TaskParams for GoToMovingTarget {
    const KIND: &'static str = "go_to_moving_target";
    const DEFAULT_TIME_LIMIT: f32 = 25.0;

    fn validate(&self, check: &Checks<'_>) -> Result<(), EnvError> {
        check.positive("task.area_size", self.area_size)?;
        check.positive("task.reach_radius", self.reach_radius)?;
        if self.steps_to_respawn == 0 {
            return Err(check.invalid("task.steps_to_respawn", "must be at least 1".into()));
        }
        Ok(())
    }

    fn build(&self) -> Box<dyn Task> {
        Box::new(MovingTargetTask::new(self.clone()))
    }
}

/// The task state.
pub struct MovingTargetTask {
    config: GoToMovingTarget,
    target: Targets,
    rewarded_steps: usize,
}

impl MovingTargetTask {
    /// A task with `config`.
    pub fn new(config: GoToMovingTarget) -> Self {
        MovingTargetTask { config, target: Targets::default(), rewarded_steps: 0 }
    }
}

impl Task for MovingTargetTask {
    fn arena(&self) -> Box<dyn Arena> {
        Box::new(Floor { area_size: self.config.area_size })
    }

    fn task_group(&self) -> Vec<ObsField<'_>> {
        vec![targets_field("target_position", 1, &self.target.positions)]
    }

    fn initialize_episode(&mut self, rng: &mut ChaCha8Rng) -> [f32; 3] {
        let half = self.config.area_size / 2.0;
        let spawn = Vector::new(rng.random_range(-half..=half), rng.random_range(-half..=half), 0.0);
        self.target = Targets::sample(1, half, 2.0 * self.config.reach_radius, &[spawn], rng);
        self.rewarded_steps = 0;
        [spawn.x, spawn.y, random_yaw(rng)]
    }

    fn after_step(&mut self, ctx: &StepContext<'_>, rng: &mut ChaCha8Rng) -> Outcome {
        if walker_distance(ctx, self.target.positions[0]) >= self.config.reach_radius {
            return Outcome::default();
        }
        self.rewarded_steps += 1;
        let respawn = self.rewarded_steps >= self.config.steps_to_respawn;
        if respawn {
            let half = self.config.area_size / 2.0;
            let here = ctx.walker.position(ctx.world);
            self.target = Targets::sample(1, half, 2.0 * self.config.reach_radius, &[here], rng);
            self.rewarded_steps = 0;
        }
        Outcome { reward: self.config.reward, terminal: false, success: respawn }
    }

    fn targets(&self) -> Vec<Vector> {
        self.target.positions.clone()
    }
}
