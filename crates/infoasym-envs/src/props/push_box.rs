//! The box of the box-moving tasks (box_arrangement's `BoxWithSites`, scaled to our arena).

use crate::world::{World, prop_groups};
use rapier3d::prelude::*;

/// A dynamic cube resting on the floor.
#[derive(Debug, Clone, Copy)]
pub struct PushBox {
    /// The rapier body.
    pub body: RigidBodyHandle,
    /// Half side length in metres.
    pub half: f32,
}

impl PushBox {
    /// Adds a cube of half side `half` and mass `mass` at `(x, y)` with yaw `yaw`.
    pub fn build(world: &mut World, x: f32, y: f32, yaw: f32, half: f32, mass: f32) -> Self {
        let rb = RigidBodyBuilder::dynamic()
            .translation(Vector::new(x, y, half))
            .rotation(Vector::new(0.0, 0.0, yaw))
            .can_sleep(false);
        let body = world.physics.bodies.insert(rb);
        let coll = ColliderBuilder::cuboid(half, half, half).mass(mass).friction(0.5).collision_groups(prop_groups());
        let (bodies, colliders) = (&mut world.physics.bodies, &mut world.physics.colliders);
        colliders.insert_with_parent(coll, body, bodies);
        PushBox { body, half }
    }

    /// World pose of the box.
    pub fn pose(&self, world: &World) -> Pose {
        world.physics.bodies[self.body].position().to_owned()
    }
}
