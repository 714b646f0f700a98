//! A square floor padded with walls, as box_arrangement's `PaddedRoom`.

use super::Arena;
use crate::world::World;
use rapier3d::prelude::Vector;

/// A floor with four walls around a `size × size` interior centred on the origin.
#[derive(Debug, Clone, Copy)]
pub struct WalledRoom {
    /// Interior side length in metres.
    pub size: f32,
    /// Margin kept free of spawns next to the walls, in metres.
    pub margin: f32,
}

impl Arena for WalledRoom {
    fn build(&self, world: &mut World) {
        world.add_ground(1.0);
        let h = self.size / 2.0;
        let (t, height) = (0.1, 0.5);
        for (c, half) in [
            (Vector::new(h + t, 0.0, height), Vector::new(t, h + 2.0 * t, height)),
            (Vector::new(-h - t, 0.0, height), Vector::new(t, h + 2.0 * t, height)),
            (Vector::new(0.0, h + t, height), Vector::new(h + 2.0 * t, t, height)),
            (Vector::new(0.0, -h - t, height), Vector::new(h + 2.0 * t, t, height)),
        ] {
            world.add_static_box(c, half, 0.7);
        }
    }

    fn spawn_half_extent(&self) -> f32 {
        (self.size / 2.0 - self.margin).max(0.1)
    }
}
