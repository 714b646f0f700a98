//! Arenas: where the walker lives.

mod corridor;
mod floor;
mod maze;
pub mod maze_layout;
mod walled_room;

pub use corridor::{JuttingWall, WallsCorridor};
pub use floor::Floor;
pub use maze::Maze;
pub use maze_layout::{MazeLayout, MazeParams};
pub use walled_room::WalledRoom;

use crate::world::World;

/// An arena adds static geometry to the world and says where things may be placed. A task
/// returns the arena of its current episode (a maze or a corridor is redrawn every episode).
pub trait Arena: Send {
    /// Adds the arena's colliders.
    fn build(&self, world: &mut World);
    /// Half-extent of the square region (centred on the origin) where walkers, targets and props
    /// are spawned, in metres.
    fn spawn_half_extent(&self) -> f32;
}
