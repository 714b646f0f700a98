//! Arenas: where the walker lives.

mod floor;
mod walled_room;

pub use floor::Floor;
pub use walled_room::WalledRoom;

use crate::world::World;

/// An arena adds static geometry to the world and says where things may be placed.
pub trait Arena: Send {
    /// Adds the arena's colliders.
    fn build(&self, world: &mut World);
    /// Half-extent of the square region (centred on the origin) where walkers, targets and props
    /// are spawned, in metres.
    fn spawn_half_extent(&self) -> f32;
}
