//! `walking`: move in the commanded one of 4 world directions (+x, −x, +y, −y) at v_t = 3 m/s;
//! the direction is resampled half-way. r = exp(−|v − v_t·d|²) with v the walker's xy velocity.
//! The `task` group holds the one-hot command and the direction in the egocentric frame (without
//! the latter a policy that sees no global heading could not know where "+x" is).

use super::common::{Outcome, StepContext, one_hot_field, random_yaw};
use super::{ObsField, Task, TaskParams};
use crate::EnvError;
use crate::arenas::{Arena, Floor};
use crate::checks::Checks;
use crate::walkers::WalkerKind;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::Vector;
use serde::{Deserialize, Serialize};

/// Parameters of `walking`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Walking {
    /// Target speed v_t, m/s (paper: 3).
    pub target_speed: f32,
    /// Fraction of the episode after which the direction is resampled (paper: half-way).
    pub resample_fraction: f32,
}

impl Default for Walking {
    fn default() -> Self {
        Walking { target_speed: 3.0, resample_fraction: 0.5 }
    }
}

impl TaskParams for Walking {
    const KIND: &'static str = "walking";
    const DEFAULT_TIME_LIMIT: f32 = 10.0;

    /// The walking task runs at 0.025 s on every walker (appendix B).
    fn default_control_dt(_walker: WalkerKind) -> f32 {
        0.025
    }

    fn validate(&self, check: &Checks<'_>) -> Result<(), EnvError> {
        check.positive("task.target_speed", self.target_speed)?;
        if !(0.0..=1.0).contains(&self.resample_fraction) {
            return Err(
                check.invalid("task.resample_fraction", format!("must be in [0, 1], got {}", self.resample_fraction))
            );
        }
        Ok(())
    }

    fn build(&self) -> Box<dyn Task> {
        Box::new(WalkingTask::new(self.clone()))
    }
}

const DIRECTIONS: [Vector; 4] = [Vector::X, Vector::NEG_X, Vector::Y, Vector::NEG_Y];

/// The task state.
pub struct WalkingTask {
    config: Walking,
    command: usize,
    resampled: bool,
}

impl WalkingTask {
    /// A task with `config`.
    pub fn new(config: Walking) -> Self {
        WalkingTask { config, command: 0, resampled: false }
    }
}

impl Task for WalkingTask {
    fn arena(&self) -> Box<dyn Arena> {
        Box::new(Floor { area_size: 0.0 })
    }

    fn task_group(&self) -> Vec<ObsField<'_>> {
        vec![
            one_hot_field("command", self.command, 4),
            ObsField::new("direction", 3, |ctx, out| {
                let d = ctx.frame().rotation.inverse() * DIRECTIONS[self.command];
                out.extend_from_slice(&[d.x, d.y, d.z]);
            }),
        ]
    }

    fn initialize_episode(&mut self, rng: &mut ChaCha8Rng) -> [f32; 3] {
        self.command = rng.random_range(0..4);
        self.resampled = false;
        [0.0, 0.0, random_yaw(rng)]
    }

    fn after_step(&mut self, ctx: &StepContext<'_>, rng: &mut ChaCha8Rng) -> Outcome {
        let v = ctx.walker.velocity(ctx.world);
        let want = DIRECTIONS[self.command] * self.config.target_speed;
        let err = Vector::new(v.x - want.x, v.y - want.y, 0.0);
        let reward = (-err.length_squared()).exp();
        if !self.resampled && ctx.time >= self.config.resample_fraction * ctx.time_limit {
            self.command = rng.random_range(0..4);
            self.resampled = true;
        }
        Outcome { reward, terminal: false, success: false }
    }

    fn targets(&self) -> Vec<Vector> {
        Vec::new()
    }
}
