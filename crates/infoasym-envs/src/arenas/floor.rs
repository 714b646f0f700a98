//! An (effectively) infinite flat floor, as dm_control's `floors.Floor`.

use super::Arena;
use crate::world::World;

/// A 200 m × 200 m ground slab with its top at z = 0, and a square spawn area.
#[derive(Debug, Clone, Copy)]
pub struct Floor {
    /// Side of the spawn area in metres (the paper's 8 × 8 area).
    pub area_size: f32,
}

impl Arena for Floor {
    fn build(&self, world: &mut World) {
        world.add_ground(1.0);
    }

    fn spawn_half_extent(&self) -> f32 {
        self.area_size / 2.0
    }
}
