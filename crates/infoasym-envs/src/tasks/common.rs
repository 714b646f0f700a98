//! Helpers shared by the tasks: egocentric positions, one-hot commands, box observations.

use super::ObsField;
use crate::props::PushBox;
use crate::walkers::Walker;
use crate::world::World;
use rand::Rng;
use rapier3d::prelude::*;

/// What a task sees after a control step.
pub struct StepContext<'a> {
    /// The world.
    pub world: &'a World,
    /// The walker.
    pub walker: &'a Walker,
    /// Seconds since the episode started.
    pub time: f32,
    /// Episode length in seconds.
    pub time_limit: f32,
}

impl StepContext<'_> {
    /// The walker's egocentric frame.
    pub fn frame(&self) -> Pose {
        self.walker.frame_pose(self.world)
    }
}

/// Reward and termination of one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Outcome {
    /// Reward.
    pub reward: f32,
    /// The task is complete: a termination (no bootstrap).
    pub terminal: bool,
    /// A goal was achieved at this step.
    pub success: bool,
}

/// `p` in the egocentric frame.
pub fn egocentric(frame: &Pose, p: Vector) -> Vector {
    frame.rotation.inverse() * (p - frame.translation)
}

/// Appends egocentric positions of `points`.
pub fn push_egocentric(frame: &Pose, points: &[Vector], out: &mut Vec<f32>) {
    for &p in points {
        let e = egocentric(frame, p);
        out.extend_from_slice(&[e.x, e.y, e.z]);
    }
}

/// Appends a one-hot of `index` out of `n`.
pub fn push_one_hot(index: usize, n: usize, out: &mut Vec<f32>) {
    out.extend((0..n).map(|i| if i == index { 1.0 } else { 0.0 }));
}

/// A field of `k` target positions in the walker's egocentric frame (`3·k` values). The width
/// comes from the task's parameters, not from `positions`, which is empty before the first episode.
pub fn targets_field<'a>(name: &'static str, k: usize, positions: &'a [Vector]) -> ObsField<'a> {
    ObsField::new(name, 3 * k, move |ctx, out| push_egocentric(&ctx.frame(), positions, out))
}

/// A one-hot field: `index` out of `n`.
pub fn one_hot_field(name: &'static str, index: usize, n: usize) -> ObsField<'static> {
    ObsField::new(name, n, move |_, out| push_one_hot(index, n, out))
}

/// The `box` group: the box's egocentric position (3) and its x and y axes in the walker's
/// frame (6).
pub fn box_group(b: Option<&PushBox>) -> Vec<ObsField<'_>> {
    vec![
        ObsField::new("box_pos", 3, move |ctx, out| {
            if let Some(b) = b {
                push_egocentric(&ctx.frame(), &[b.pose(ctx.world).translation], out);
            }
        }),
        ObsField::new("box_axes", 6, move |ctx, out| {
            if let Some(b) = b {
                let (inv, pose) = (ctx.frame().rotation.inverse(), b.pose(ctx.world));
                for axis in [Vector::X, Vector::Y] {
                    let a = inv * (pose.rotation * axis);
                    out.extend_from_slice(&[a.x, a.y, a.z]);
                }
            }
        }),
    ]
}

/// xy distance from the walker's frame origin to `p`.
pub fn walker_distance(ctx: &StepContext<'_>, p: Vector) -> f32 {
    crate::props::target::xy_distance(ctx.walker.position(ctx.world), p)
}

/// A uniformly random yaw.
pub fn random_yaw(rng: &mut impl Rng) -> f32 {
    rng.random_range(-std::f32::consts::PI..std::f32::consts::PI)
}
