//! Apples: the foraging task's rewards (the paper's "8 apples"; dm_control's `TargetSphere`s on
//! the maze's target cells). Each is a visual-only sphere — the camera sees it, nothing collides
//! with it (dm_control gives its spheres no contact force either) — eaten when the walker's frame
//! comes within `collect_radius` in the floor plane, then hidden for the rest of the episode.

use super::target::xy_distance;
use crate::appearance;
use crate::world::World;
use rapier3d::prelude::{ColliderHandle, Vector};

/// An apple's colour.
pub const APPLE_RGB: [u8; 3] = [220, 40, 40];

/// The apples of one episode.
#[derive(Debug, Clone, Default)]
pub struct Apples {
    /// Floor positions (z = 0).
    pub positions: Vec<Vector>,
    /// Whether each has been eaten.
    pub eaten: Vec<bool>,
    handles: Vec<Option<ColliderHandle>>,
    /// Drawn radius, metres.
    pub radius: f32,
    /// Height of the drawn sphere's centre, metres.
    pub height: f32,
}

impl Apples {
    /// Uneaten apples at `positions`.
    pub fn new(positions: Vec<Vector>, radius: f32, height: f32) -> Self {
        let n = positions.len();
        Apples { positions, eaten: vec![false; n], handles: vec![None; n], radius, height }
    }

    /// Adds the uneaten apples to a freshly built world.
    pub fn build(&mut self, world: &mut World) {
        for (i, p) in self.positions.iter().enumerate() {
            self.handles[i] =
                (!self.eaten[i]).then(|| world.add_marker(Vector::new(p.x, p.y, self.height), self.radius, APPLE_RGB));
        }
    }

    /// Eats every uneaten apple within `radius` of `walker` (floor plane); returns how many.
    pub fn eat_near(&mut self, walker: Vector, radius: f32) -> usize {
        let mut eaten = 0;
        for (p, done) in self.positions.iter().zip(self.eaten.iter_mut()) {
            if !*done && xy_distance(*p, walker) < radius {
                *done = true;
                eaten += 1;
            }
        }
        eaten
    }

    /// Hides the eaten apples from the camera.
    pub fn sync(&self, world: &mut World) {
        for (handle, &eaten) in self.handles.iter().zip(&self.eaten) {
            if let Some(c) = handle.and_then(|h| world.physics.colliders.get_mut(h)) {
                appearance::set_hidden(c, eaten);
            }
        }
    }

    /// Apples left.
    pub fn remaining(&self) -> usize {
        self.eaten.iter().filter(|&&e| !e).count()
    }
}
