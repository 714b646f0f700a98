//! `go_to_k_targets`: K targets on an 8 × 8 area; the command (one-hot) says which one to reach.
//! r = 60 on reaching it (xy distance < reach radius) and the episode ends (a termination).

use super::common::{Outcome, StepContext, push_egocentric, push_one_hot, random_yaw, walker_distance};
use super::{ObsField, Task};
use crate::arenas::{Arena, Floor};
use crate::props::Targets;
use crate::task_spec::GoToKTargets;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::Vector;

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
        vec![
            ObsField::new("target_positions", 3 * k, |ctx, out| {
                push_egocentric(&ctx.frame(), &self.targets.positions, out)
            }),
            ObsField::new("command", k, move |_, out| push_one_hot(self.command, k, out)),
        ]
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
