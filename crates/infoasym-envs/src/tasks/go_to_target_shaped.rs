//! `go_to_target_shaped`: the dense variant of go-to-target, r = exp(−d / length_scale) every
//! step, where d is the walker's xy distance to the target. No termination other than falling.

use super::common::{Outcome, StepContext, push_egocentric, random_yaw, walker_distance};
use super::{ObsField, Task};
use crate::arenas::{Arena, Floor};
use crate::props::Targets;
use crate::task_spec::GoToTargetShaped;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::Vector;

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
        vec![ObsField::new("target_position", 3, |ctx, out| push_egocentric(&ctx.frame(), &self.target.positions, out))]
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
