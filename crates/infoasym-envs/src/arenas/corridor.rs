//! The walls corridor (dm_control's `WallsCorridor`): a corridor along +x, `width` wide and
//! `length` long, closed by side and end walls, with walls jutting out from alternating sides
//! every `wall_gap` metres, each leaving an opening `width − wall_width` wide on the other side.

use super::Arena;
use crate::world::World;
use rapier3d::prelude::Vector;

/// Thickness of every wall, metres (dm_control: 0.16).
pub const WALL_THICKNESS: f32 = 0.16;
/// Space before x = 0 and after the far end (dm_control's `_CORRIDOR_X_PADDING`).
pub const X_PADDING: f32 = 2.0;
/// Height of the side walls (dm_control: 4 m).
const SIDE_WALL_HEIGHT: f32 = 4.0;
/// The side walls' colour.
const SIDE_COLOUR: [u8; 3] = [120, 120, 132];

/// One jutting wall: its centre x, the side it juts from (+1: +y, −1: −y), its width and colour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JuttingWall {
    /// Centre along the corridor, metres.
    pub x: f32,
    /// +1.0 when attached to the +y side wall, −1.0 for the −y one.
    pub side: f32,
    /// Extent across the corridor, metres.
    pub width: f32,
    /// Colour (each wall draws its own).
    pub rgb: [u8; 3],
}

/// A corridor with jutting walls.
#[derive(Debug, Clone)]
pub struct WallsCorridor {
    /// Corridor width, metres (y ∈ [−width/2, width/2]).
    pub width: f32,
    /// Corridor length, metres (x ∈ [0, length]).
    pub length: f32,
    /// Jutting walls' height, metres.
    pub wall_height: f32,
    /// The jutting walls.
    pub walls: Vec<JuttingWall>,
}

impl Arena for WallsCorridor {
    fn build(&self, world: &mut World) {
        world.add_ground(1.0);
        let (t, hw) = (WALL_THICKNESS / 2.0, self.width / 2.0);
        let span = (self.length + 2.0 * X_PADDING) / 2.0;
        let mid = self.length / 2.0;
        let z = SIDE_WALL_HEIGHT / 2.0;
        for side in [1.0f32, -1.0] {
            let center = Vector::new(mid, side * (hw + t), z);
            world.add_painted_box(center, Vector::new(span, t, z), 0.7, SIDE_COLOUR);
        }
        for x in [-X_PADDING - t, self.length + X_PADDING + t] {
            world.add_painted_box(Vector::new(x, 0.0, z), Vector::new(t, hw + 2.0 * t, z), 0.7, SIDE_COLOUR);
        }
        for wall in &self.walls {
            let center = Vector::new(wall.x, wall.side * (self.width - wall.width) / 2.0, self.wall_height / 2.0);
            world.add_painted_box(center, Vector::new(t, wall.width / 2.0, self.wall_height / 2.0), 0.7, wall.rgb);
        }
    }

    fn spawn_half_extent(&self) -> f32 {
        self.width / 2.0
    }
}
