//! A maze arena (dm_control's `MazeWithTargets`): a [`MazeLayout`] turned into wall boxes on the
//! ground, `xy_scale` metres per text cell, centred on the origin.

use super::Arena;
use super::maze_layout::MazeLayout;
use crate::world::World;
use rapier3d::prelude::Vector;

/// Colours of the walls, one per text row (a visual cue for where the walker is).
const WALL_COLOURS: [[u8; 3]; 4] = [[196, 182, 150], [170, 150, 190], [150, 186, 176], [200, 160, 140]];

/// A maze of boxes on the ground.
#[derive(Debug, Clone)]
pub struct Maze {
    /// The layout.
    pub layout: MazeLayout,
    /// Metres per text cell (dm_control: 2).
    pub xy_scale: f32,
    /// Wall height, metres (dm_control: 2).
    pub wall_height: f32,
}

impl Maze {
    /// World (x, y) of the centre of cell `(row, col)`: dm_control's convention (columns along
    /// +x, rows towards −y, the grid centred on the origin).
    pub fn cell_center(&self, row: usize, col: usize) -> Vector {
        let (w, h) = (self.layout.width() as f32, self.layout.height() as f32);
        Vector::new(
            (col as f32 - (w - 1.0) / 2.0) * self.xy_scale,
            -(row as f32 - (h - 1.0) / 2.0) * self.xy_scale,
            0.0,
        )
    }

    /// The cell containing world point `p`, if it is inside the grid.
    pub fn cell_at(&self, p: Vector) -> Option<(usize, usize)> {
        let (w, h) = (self.layout.width() as f32, self.layout.height() as f32);
        let col = (p.x / self.xy_scale + (w - 1.0) / 2.0).round();
        let row = (-p.y / self.xy_scale + (h - 1.0) / 2.0).round();
        (col >= 0.0 && row >= 0.0 && col < w && row < h).then_some((row as usize, col as usize))
    }
}

impl Arena for Maze {
    fn build(&self, world: &mut World) {
        world.add_ground(1.0);
        let half_z = self.wall_height / 2.0;
        for (row, first, last) in self.layout.wall_runs() {
            let (a, b) = (self.cell_center(row, first), self.cell_center(row, last));
            let center = Vector::new((a.x + b.x) / 2.0, a.y, half_z);
            let half = Vector::new((b.x - a.x) / 2.0 + self.xy_scale / 2.0, self.xy_scale / 2.0, half_z);
            world.add_painted_box(center, half, 0.7, WALL_COLOURS[row % WALL_COLOURS.len()]);
        }
    }

    fn spawn_half_extent(&self) -> f32 {
        self.layout.width().max(self.layout.height()) as f32 * self.xy_scale / 2.0
    }
}
