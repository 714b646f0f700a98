//! `run_through_corridor`: the paper's walls task (dm_control's `RunThroughCorridor` in a
//! `WallsCorridor`): run along +x through a corridor whose walls jut out from alternating sides,
//! seen only through the egocentric camera. Dense reward for the velocity along the corridor:
//! the paper's r = exp(−|v − v_t|²) (`reward = "paper"`, the default) or dm_control's
//! r = max(0, 1 − |v − v_t| / v_t) (`reward = "dm_control"`), v_t = 3 m/s. Falling ends the
//! episode (the walker's fall rule); nothing else does; a step counts as a success once the walker
//! is past the corridor's end (dm_control defines none). The walls are redrawn every episode:
//! each its own width (uniform in `wall_width`), colour and side (alternating).
//!
//! The `task` group is empty: velocity is proprioception, the walls are in the image (a task
//! file for this task should have a `[camera]` table).

use super::common::{Outcome, StepContext};
use super::{ObsField, Task, TaskParams};
use crate::EnvError;
use crate::arenas::{Arena, JuttingWall, WallsCorridor};
use crate::checks::Checks;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::Vector;
use serde::{Deserialize, Serialize};

/// Which formula rewards the velocity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CorridorReward {
    /// The paper: exp(−|v − v_t|²).
    #[default]
    Paper,
    /// dm_control: `tolerance(v, (v_t, v_t), margin = v_t, linear)` = max(0, 1 − |v − v_t|/v_t).
    DmControl,
}

/// Parameters of `run_through_corridor`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunThroughCorridor {
    /// Corridor width, metres (dm_control: 4).
    pub corridor_width: f32,
    /// Corridor length, metres (dm_control: 40).
    pub corridor_length: f32,
    /// Distance between jutting walls, metres (dm_control: 2.5; its CMU example: 4).
    pub wall_gap: f32,
    /// Range `[min, max]` of a jutting wall's width across the corridor, metres
    /// (dm_control: 2.5 fixed; CMU: 1–7 in a 10 m corridor).
    pub wall_width: [f32; 2],
    /// Jutting walls' height, metres (dm_control: 2).
    pub wall_height: f32,
    /// First jutting wall's x, metres (dm_control with padding: 4.5).
    pub first_wall: f32,
    /// Target velocity v_t along +x, m/s (paper and dm_control: 3).
    pub target_velocity: f32,
    /// The reward formula.
    pub reward: CorridorReward,
}

impl Default for RunThroughCorridor {
    fn default() -> Self {
        RunThroughCorridor {
            corridor_width: 4.0,
            corridor_length: 40.0,
            wall_gap: 4.0,
            wall_width: [1.5, 2.5],
            wall_height: 2.0,
            first_wall: 4.5,
            target_velocity: 3.0,
            reward: CorridorReward::Paper,
        }
    }
}

impl TaskParams for RunThroughCorridor {
    const KIND: &'static str = "run_through_corridor";
    /// The paper's walls task: 45 s episodes.
    const DEFAULT_TIME_LIMIT: f32 = 45.0;

    fn validate(&self, check: &Checks<'_>) -> Result<(), EnvError> {
        check.positive("task.corridor_width", self.corridor_width)?;
        check.positive("task.corridor_length", self.corridor_length)?;
        check.positive("task.wall_gap", self.wall_gap)?;
        check.positive("task.wall_height", self.wall_height)?;
        check.non_negative("task.first_wall", self.first_wall)?;
        check.positive("task.target_velocity", self.target_velocity)?;
        let [lo, hi] = self.wall_width;
        if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo <= hi && hi < self.corridor_width) {
            return Err(check.invalid(
                "task.wall_width",
                format!("[{lo}, {hi}] must satisfy 0 ≤ min ≤ max < corridor_width {}", self.corridor_width),
            ));
        }
        Ok(())
    }

    fn build(&self) -> Box<dyn Task> {
        Box::new(CorridorTask { config: self.clone(), corridor: None })
    }
}

/// A palette the jutting walls draw from.
const PALETTE: [[u8; 3]; 5] = [[230, 230, 230], [220, 80, 70], [70, 120, 220], [240, 200, 60], [90, 190, 120]];

/// The task state: this episode's corridor.
pub struct CorridorTask {
    config: RunThroughCorridor,
    corridor: Option<WallsCorridor>,
}

impl CorridorTask {
    fn draw_corridor(&self, rng: &mut ChaCha8Rng) -> WallsCorridor {
        let c = &self.config;
        let mut walls = Vec::new();
        let (mut x, mut side) = (c.first_wall, 1.0);
        while x < c.corridor_length {
            let width = if c.wall_width[1] > c.wall_width[0] {
                rng.random_range(c.wall_width[0]..=c.wall_width[1])
            } else {
                c.wall_width[0]
            };
            let rgb = PALETTE[rng.random_range(0..PALETTE.len())];
            if width > 0.0 {
                walls.push(JuttingWall { x, side, width, rgb });
            }
            side = -side;
            x += c.wall_gap;
        }
        WallsCorridor { width: c.corridor_width, length: c.corridor_length, wall_height: c.wall_height, walls }
    }
}

impl Task for CorridorTask {
    fn arena(&self) -> Box<dyn Arena> {
        Box::new(self.corridor.clone().unwrap_or(WallsCorridor {
            width: self.config.corridor_width,
            length: self.config.corridor_length,
            wall_height: self.config.wall_height,
            walls: Vec::new(),
        }))
    }

    fn task_group(&self) -> Vec<ObsField<'_>> {
        Vec::new()
    }

    fn initialize_episode(&mut self, rng: &mut ChaCha8Rng) -> [f32; 3] {
        self.corridor = Some(self.draw_corridor(rng));
        // dm_control spawns at the corridor's start facing +x.
        [0.0, 0.0, 0.0]
    }

    fn after_step(&mut self, ctx: &StepContext<'_>, _rng: &mut ChaCha8Rng) -> Outcome {
        let v = ctx.walker.velocity(ctx.world).x;
        let vt = self.config.target_velocity;
        let reward = match self.config.reward {
            CorridorReward::Paper => (-(v - vt).powi(2)).exp(),
            CorridorReward::DmControl => (1.0 - (v - vt).abs() / vt).max(0.0),
        };
        // dm_control defines no success; here it is having run through: past the last wall, at
        // the corridor's end (the episode goes on).
        let through = ctx.walker.position(ctx.world).x >= self.config.corridor_length;
        Outcome { reward, terminal: false, success: through }
    }

    fn targets(&self) -> Vec<Vector> {
        Vec::new()
    }
}
