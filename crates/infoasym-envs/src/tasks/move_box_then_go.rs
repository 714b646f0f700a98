//! `move_box_and_go_to_another`: as `move_box_to_k_targets`, plus the walker must stand on a
//! second, different target. Each sub-task pays `reward_task` (10) the first time it holds; when
//! both hold at once the episode ends with `reward_end` (50) on top — the paper's transfer task.

use super::common::{Outcome, StepContext, box_group, one_hot_field, random_yaw, targets_field, walker_distance};
use super::move_box::{RoomLayout, sample_room_layout};
use super::{ObsField, Task, TaskParams};
use crate::EnvError;
use crate::arenas::{Arena, WalledRoom};
use crate::checks::Checks;
use crate::props::PushBox;
use crate::props::target::xy_distance;
use crate::world::World;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::Vector;
use serde::{Deserialize, Serialize};

/// Parameters of `move_box_and_go_to_another`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MoveBoxAndGoToAnother {
    /// K ≥ 2 (paper: 2).
    pub num_targets: usize,
    /// Interior side of the walled room, metres: the paper's 3 × 3 m floor padded with walls
    /// (the same room as `move_box_to_k_targets`).
    pub room_size: f32,
    /// Half side of the box, metres.
    pub box_half: f32,
    /// Box mass, kg.
    pub box_mass: f32,
    /// Box-on-target radius, metres.
    pub on_target_radius: f32,
    /// Walker-on-target radius, metres.
    pub reach_radius: f32,
    /// Reward the first time each sub-task holds (paper: 10).
    pub reward_task: f32,
    /// Bonus when both hold at once; the episode then ends (paper: 50).
    pub reward_end: f32,
}

impl Default for MoveBoxAndGoToAnother {
    fn default() -> Self {
        MoveBoxAndGoToAnother {
            num_targets: 2,
            room_size: 3.0,
            box_half: 0.25,
            box_mass: 1.5,
            on_target_radius: 0.5,
            reach_radius: 0.5,
            reward_task: 10.0,
            reward_end: 50.0,
        }
    }
}

impl TaskParams for MoveBoxAndGoToAnother {
    const KIND: &'static str = "move_box_and_go_to_another";
    const DEFAULT_TIME_LIMIT: f32 = 30.0;

    fn validate(&self, check: &Checks<'_>) -> Result<(), EnvError> {
        check.count("task.num_targets", self.num_targets, 2)?;
        check.positive("task.room_size", self.room_size)?;
        check.positive("task.box_half", self.box_half)?;
        check.positive("task.box_mass", self.box_mass)?;
        check.positive("task.on_target_radius", self.on_target_radius)?;
        check.positive("task.reach_radius", self.reach_radius)
    }

    fn build(&self) -> Box<dyn Task> {
        Box::new(MoveBoxThenGoTask::new(self.clone()))
    }
}

/// The task state.
pub struct MoveBoxThenGoTask {
    config: MoveBoxAndGoToAnother,
    layout: RoomLayout,
    box_target: usize,
    walker_target: usize,
    box_done: bool,
    walker_done: bool,
    push_box: Option<PushBox>,
}

impl MoveBoxThenGoTask {
    /// A task with `config`.
    pub fn new(config: MoveBoxAndGoToAnother) -> Self {
        MoveBoxThenGoTask {
            config,
            layout: RoomLayout::default(),
            box_target: 0,
            walker_target: 1,
            box_done: false,
            walker_done: false,
            push_box: None,
        }
    }
}

impl Task for MoveBoxThenGoTask {
    fn arena(&self) -> Box<dyn Arena> {
        Box::new(WalledRoom { size: self.config.room_size, margin: 0.5 })
    }

    fn task_group(&self) -> Vec<ObsField<'_>> {
        let k = self.config.num_targets;
        vec![
            targets_field("target_positions", k, &self.layout.targets.positions),
            one_hot_field("box_command", self.box_target, k),
            one_hot_field("walker_command", self.walker_target, k),
        ]
    }

    fn box_group(&self) -> Option<Vec<ObsField<'_>>> {
        Some(box_group(self.push_box.as_ref()))
    }

    fn initialize_episode(&mut self, rng: &mut ChaCha8Rng) -> [f32; 3] {
        let k = self.config.num_targets;
        self.layout = sample_room_layout(k, self.config.room_size, self.config.box_half, rng);
        self.box_target = rng.random_range(0..k);
        self.walker_target = (self.box_target + rng.random_range(1..k)) % k;
        self.box_done = false;
        self.walker_done = false;
        [self.layout.spawn.x, self.layout.spawn.y, random_yaw(rng)]
    }

    fn build_props(&mut self, world: &mut World) {
        let l = &self.layout;
        self.push_box =
            Some(PushBox::build(world, l.box_xy.x, l.box_xy.y, l.box_yaw, self.config.box_half, self.config.box_mass));
    }

    fn after_step(&mut self, ctx: &StepContext<'_>, _rng: &mut ChaCha8Rng) -> Outcome {
        let Some(b) = &self.push_box else { return Outcome::default() };
        let t = &self.layout.targets.positions;
        let box_on = xy_distance(b.pose(ctx.world).translation, t[self.box_target]) < self.config.on_target_radius;
        let walker_on = walker_distance(ctx, t[self.walker_target]) < self.config.reach_radius;
        let mut out = Outcome::default();
        if box_on && !self.box_done {
            self.box_done = true;
            out.reward += self.config.reward_task;
        }
        if walker_on && !self.walker_done {
            self.walker_done = true;
            out.reward += self.config.reward_task;
        }
        if box_on && walker_on {
            out.reward += self.config.reward_end;
            out.terminal = true;
            out.success = true;
        }
        out
    }

    fn targets(&self) -> Vec<Vector> {
        self.layout.targets.positions.clone()
    }

    fn set_box_spawn(&mut self, x: f32, y: f32) {
        self.layout.box_xy = Vector::new(x, y, 0.0);
    }

    fn box_position(&self, world: &World) -> Option<Vector> {
        self.push_box.as_ref().map(|b| b.pose(world).translation)
    }
}
