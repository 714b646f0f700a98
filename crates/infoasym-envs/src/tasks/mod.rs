//! Tasks: what is rewarded and when an episode ends. One file per task, named after it.
//!
//! A task samples its episode (targets, command, box, walker spawn), adds its props to each new
//! world, computes reward and termination after every control step, and writes the `task` and
//! `box` observation groups in the walker's egocentric frame.

mod common;
mod go_to_k_targets;
mod go_to_target_shaped;
mod move_box;
mod move_box_then_go;
mod moving_target;
pub mod observation;
mod walking;

pub use common::{Outcome, StepContext};
pub use observation::ObsField;

use crate::arenas::Arena;
use crate::task_spec::TaskConfig;
use crate::world::World;
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::Vector;

/// A task's hooks (dm_control composer's `initialize_episode` / `after_step` / observables).
pub trait Task: Send {
    /// The arena this task runs in.
    fn arena(&self) -> Box<dyn Arena>;
    /// The `task` group: each field's name, width and values, declared once.
    fn task_group(&self) -> Vec<ObsField<'_>>;
    /// The `box` group, for tasks with a box.
    fn box_group(&self) -> Option<Vec<ObsField<'_>>> {
        None
    }
    /// Samples a new episode and returns the walker spawn `[x, y, yaw]`.
    fn initialize_episode(&mut self, rng: &mut ChaCha8Rng) -> [f32; 3];
    /// Adds the task's props to a freshly built world.
    fn build_props(&mut self, _world: &mut World) {}
    /// Reward and termination after a control step.
    fn after_step(&mut self, ctx: &StepContext<'_>, rng: &mut ChaCha8Rng) -> Outcome;
    /// Target positions (world frame), for plots and tests.
    fn targets(&self) -> Vec<Vector>;
    /// Moves the box's spawn point (test and scripting helper; takes effect on the next rebuild).
    fn set_box_spawn(&mut self, _x: f32, _y: f32) {}
    /// World position of the box, for tasks with a box.
    fn box_position(&self, _world: &World) -> Option<Vector> {
        None
    }
}

/// Builds the task for a config.
pub fn build(config: &TaskConfig) -> Box<dyn Task> {
    match config {
        TaskConfig::GoToKTargets(c) => Box::new(go_to_k_targets::GoToKTargetsTask::new(c.clone())),
        TaskConfig::GoToMovingTarget(c) => Box::new(moving_target::MovingTargetTask::new(c.clone())),
        TaskConfig::MoveBoxToKTargets(c) => Box::new(move_box::MoveBoxTask::new(c.clone())),
        TaskConfig::MoveBoxAndGoToAnother(c) => Box::new(move_box_then_go::MoveBoxThenGoTask::new(c.clone())),
        TaskConfig::Walking(c) => Box::new(walking::WalkingTask::new(c.clone())),
        TaskConfig::GoToTargetShaped(c) => Box::new(go_to_target_shaped::ShapedTask::new(c.clone())),
    }
}
