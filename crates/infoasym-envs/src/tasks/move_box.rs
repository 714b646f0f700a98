//! `move_box_to_k_targets`: a walled room, one box, K targets; r = 60 when the box centre is
//! within `on_target_radius` of the commanded target, and the episode ends (30 s). With
//! `shaped_length_scale` set, a dense laptop-scale pretraining variant instead; with
//! `progress_reward` set, a progress-shaped one (see the config).

use super::common::{Outcome, StepContext, box_group, one_hot_field, random_yaw, targets_field};
use super::{ObsField, Task, TaskParams};
use crate::EnvError;
use crate::arenas::{Arena, WalledRoom};
use crate::checks::Checks;
use crate::props::target::xy_distance;
use crate::props::{PushBox, Targets};
use crate::world::World;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::Vector;
use serde::{Deserialize, Serialize};

/// Parameters of `move_box_to_k_targets`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MoveBoxToKTargets {
    /// K (paper: 1–3).
    pub num_targets: usize,
    /// Interior side of the walled room, metres: the paper's appendix ("a finite floor of size
    /// 3x3 padded with walls"), 3 m. Other sizes are labelled variants in their task files.
    pub room_size: f32,
    /// Half side of the box, metres.
    pub box_half: f32,
    /// Box mass, kg (box_arrangement: 1.5).
    pub box_mass: f32,
    /// xy distance of the box centre from the target counted as "on the target", metres
    /// (box_arrangement's detector: a 1 m cube, i.e. 0.5).
    pub on_target_radius: f32,
    /// Reward when the box is on the commanded target (paper: 60).
    pub reward: f32,
    /// A dense, laptop-scale *pretraining* variant (not the paper's task): when set, every step
    /// pays exp(−d(box, target) / ℓ) + 0.5·exp(−d(walker, box) / ℓ) with ℓ this length in
    /// metres, and reaching the target counts as a success without ending the episode (the
    /// sparse `reward` is not paid). Unset: the paper's sparse reward.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shaped_length_scale: Option<f32>,
    /// A progress-shaped *pretraining* variant (not the paper's task): every step pays for the
    /// distance gained since the last step (see [`ProgressReward`]), and the box on the target
    /// pays `reward` and ends the episode as in the sparse task. The exp shaping above pays a
    /// walker that stands still near the box almost as much as one that pushes it; a difference
    /// of distances pays only for moving it (potential-based, so it leaves the sparse task's
    /// optimal policies optimal). Unset: no shaping.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub progress_reward: Option<ProgressReward>,
}

/// Weights of the progress-shaped reward: r_t = `box_weight`·(d_bt(t−1) − d_bt(t)) +
/// `walker_weight`·(max(d_wb(t−1), c) − max(d_wb(t), c)), with d_bt the box's xy distance from the
/// commanded target, d_wb the walker's from the box, and c = `contact_distance` (closer than c
/// the walker is at the box and earns nothing more for closing in).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProgressReward {
    /// Reward per metre the box moves towards the target.
    pub box_weight: f32,
    /// Reward per metre the walker closes on the box.
    pub walker_weight: f32,
    /// Walker–box distance (centre to centre, metres) below which closing in pays nothing.
    pub contact_distance: f32,
}

impl ProgressReward {
    /// This step's reward for distances `(box to target, walker to box)` now and one step ago.
    fn reward(&self, before: (f32, f32), now: (f32, f32)) -> f32 {
        let c = self.contact_distance;
        self.box_weight * (before.0 - now.0) + self.walker_weight * (before.1.max(c) - now.1.max(c))
    }
}

impl Default for MoveBoxToKTargets {
    fn default() -> Self {
        MoveBoxToKTargets {
            num_targets: 3,
            room_size: 3.0,
            box_half: 0.25,
            box_mass: 1.5,
            on_target_radius: 0.5,
            reward: 60.0,
            shaped_length_scale: None,
            progress_reward: None,
        }
    }
}

impl TaskParams for MoveBoxToKTargets {
    const KIND: &'static str = "move_box_to_k_targets";
    const DEFAULT_TIME_LIMIT: f32 = 30.0;

    fn validate(&self, check: &Checks<'_>) -> Result<(), EnvError> {
        check.count("task.num_targets", self.num_targets, 1)?;
        check.positive("task.room_size", self.room_size)?;
        check.positive("task.box_half", self.box_half)?;
        check.positive("task.box_mass", self.box_mass)?;
        check.positive("task.on_target_radius", self.on_target_radius)?;
        if let Some(l) = self.shaped_length_scale {
            check.positive("task.shaped_length_scale", l)?;
        }
        if let Some(p) = &self.progress_reward {
            if self.shaped_length_scale.is_some() {
                return Err(check.invalid(
                    "task.progress_reward",
                    "set either shaped_length_scale or progress_reward, not both".into(),
                ));
            }
            check.non_negative("task.progress_reward.box_weight", p.box_weight)?;
            check.non_negative("task.progress_reward.walker_weight", p.walker_weight)?;
            check.non_negative("task.progress_reward.contact_distance", p.contact_distance)?;
        }
        Ok(())
    }

    fn build(&self) -> Box<dyn Task> {
        Box::new(MoveBoxTask::new(self.clone()))
    }
}

/// Where an episode of a box task starts.
#[derive(Debug, Clone, Default)]
pub(super) struct RoomLayout {
    pub spawn: Vector,
    pub box_xy: Vector,
    pub box_yaw: f32,
    pub targets: Targets,
}

/// Samples walker, box and `k` targets at distinct places in a room of interior `room_size`.
pub(super) fn sample_room_layout(k: usize, room_size: f32, box_half: f32, rng: &mut ChaCha8Rng) -> RoomLayout {
    let half = room_size / 2.0 - box_half - 0.4;
    let spawn = Vector::new(rng.random_range(-half..=half), rng.random_range(-half..=half), 0.0);
    let mut placed = Targets::sample(1, half, 1.5, &[spawn], rng);
    let box_xy = placed.positions[0];
    placed = Targets::sample(k, half, 1.2, &[spawn, box_xy], rng);
    RoomLayout { spawn, box_xy, box_yaw: random_yaw(rng), targets: placed }
}

/// The task state.
pub struct MoveBoxTask {
    config: MoveBoxToKTargets,
    layout: RoomLayout,
    command: usize,
    push_box: Option<PushBox>,
    /// (box to target, walker to box) after the last step, for the progress reward; `None`
    /// before an episode's (or a rebuilt world's) first step, which pays no progress.
    last_distances: Option<(f32, f32)>,
}

impl MoveBoxTask {
    /// A task with `config`.
    pub fn new(config: MoveBoxToKTargets) -> Self {
        MoveBoxTask { config, layout: RoomLayout::default(), command: 0, push_box: None, last_distances: None }
    }
}

impl Task for MoveBoxTask {
    fn arena(&self) -> Box<dyn Arena> {
        Box::new(WalledRoom { size: self.config.room_size, margin: 0.5 })
    }

    fn task_group(&self) -> Vec<ObsField<'_>> {
        let k = self.config.num_targets;
        vec![
            targets_field("target_positions", k, &self.layout.targets.positions),
            one_hot_field("command", self.command, k),
        ]
    }

    fn box_group(&self) -> Option<Vec<ObsField<'_>>> {
        Some(box_group(self.push_box.as_ref()))
    }

    fn initialize_episode(&mut self, rng: &mut ChaCha8Rng) -> [f32; 3] {
        self.layout = sample_room_layout(self.config.num_targets, self.config.room_size, self.config.box_half, rng);
        self.command = rng.random_range(0..self.config.num_targets);
        [self.layout.spawn.x, self.layout.spawn.y, random_yaw(rng)]
    }

    fn build_props(&mut self, world: &mut World) {
        let l = &self.layout;
        self.push_box =
            Some(PushBox::build(world, l.box_xy.x, l.box_xy.y, l.box_yaw, self.config.box_half, self.config.box_mass));
        self.last_distances = None;
    }

    fn after_step(&mut self, ctx: &StepContext<'_>, _rng: &mut ChaCha8Rng) -> Outcome {
        let Some(b) = &self.push_box else { return Outcome::default() };
        let box_pos = b.pose(ctx.world).translation;
        let to_target = xy_distance(box_pos, self.layout.targets.positions[self.command]);
        let on_target = to_target < self.config.on_target_radius;
        if let Some(l) = self.config.shaped_length_scale {
            let to_box = xy_distance(ctx.walker.position(ctx.world), box_pos);
            let reward = (-to_target / l).exp() + 0.5 * (-to_box / l).exp();
            return Outcome { reward, terminal: false, success: on_target };
        }
        let shaping = match &self.config.progress_reward {
            Some(p) => {
                let now = (to_target, xy_distance(ctx.walker.position(ctx.world), box_pos));
                let r = p.reward(self.last_distances.unwrap_or(now), now);
                self.last_distances = Some(now);
                r
            }
            None => 0.0,
        };
        if on_target {
            Outcome { reward: self.config.reward + shaping, terminal: true, success: true }
        } else {
            Outcome { reward: shaping, ..Outcome::default() }
        }
    }

    fn box_position(&self, world: &World) -> Option<Vector> {
        self.push_box.as_ref().map(|b| b.pose(world).translation)
    }

    fn targets(&self) -> Vec<Vector> {
        self.layout.targets.positions.clone()
    }

    fn set_box_spawn(&mut self, x: f32, y: f32) {
        self.layout.box_xy = Vector::new(x, y, 0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::ProgressReward;

    const P: ProgressReward = ProgressReward { box_weight: 10.0, walker_weight: 5.0, contact_distance: 0.6 };

    #[test]
    fn progress_pays_the_distance_gained_and_charges_the_distance_lost() {
        // Box 0.1 m closer to the target, walker 0.2 m closer to the box (still beyond contact).
        assert!((P.reward((2.0, 1.5), (1.9, 1.3)) - (1.0 + 1.0)).abs() < 1e-6);
        // The same steps backwards cost what they paid.
        assert!((P.reward((1.9, 1.3), (2.0, 1.5)) + 2.0).abs() < 1e-6);
        // Standing still pays nothing.
        assert_eq!(P.reward((1.9, 1.3), (1.9, 1.3)), 0.0);
    }

    #[test]
    fn closing_in_below_the_contact_distance_pays_nothing() {
        assert_eq!(P.reward((2.0, 0.5), (2.0, 0.3)), 0.0);
        // Crossing the contact distance pays only the part above it.
        assert!((P.reward((2.0, 0.8), (2.0, 0.3)) - 5.0 * 0.2).abs() < 1e-6);
    }
}
