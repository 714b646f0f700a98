//! Helpers shared by the tasks: egocentric positions, one-hot commands, box observations.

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

/// Appends the `box` group: egocentric position (3) and the box's x and y axes (6).
pub fn push_box_obs(frame: &Pose, world: &World, b: &PushBox, out: &mut Vec<f32>) {
    let pose = b.pose(world);
    push_egocentric(frame, &[pose.translation], out);
    let inv = frame.rotation.inverse();
    for axis in [Vector::X, Vector::Y] {
        let a = inv * (pose.rotation * axis);
        out.extend_from_slice(&[a.x, a.y, a.z]);
    }
}

/// Fields of the `box` group.
pub fn box_fields() -> Vec<(String, usize)> {
    vec![("box_pos".into(), 3), ("box_axes".into(), 6)]
}

/// xy distance from the walker's frame origin to `p`.
pub fn walker_distance(ctx: &StepContext<'_>, p: Vector) -> f32 {
    crate::props::target::xy_distance(ctx.walker.position(ctx.world), p)
}

/// A uniformly random yaw.
pub fn random_yaw(rng: &mut impl Rng) -> f32 {
    rng.random_range(-std::f32::consts::PI..std::f32::consts::PI)
}
