//! `forage_in_maze`: the paper's foraging task (dm_control's `ManyGoalsMaze` in a
//! `RandomMazeWithTargets`): a maze drawn from a seeded generator every episode, `num_apples`
//! apples on distinct open cells, reward `apple_reward` per apple eaten, and the episode ends
//! when all are eaten (a termination: nothing is left to earn) or at the time limit (the paper:
//! 90 s). The walker spawns on a random open cell with a uniformly random heading.
//!
//! The `task` group is empty: where the apples are is visible only in the egocentric camera
//! (a task file for this task should have a `[camera]` table), so the paper's default policy,
//! which reads proprioception only, knows nothing of them.

use super::common::{Outcome, StepContext, random_yaw};
use super::{ObsField, Task, TaskParams};
use crate::EnvError;
use crate::arenas::{Arena, Maze, MazeLayout, MazeParams};
use crate::checks::Checks;
use crate::props::Apples;
use crate::world::World;
use rand::seq::index;
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::Vector;
use serde::{Deserialize, Serialize};

/// Parameters of `forage_in_maze`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ForageInMaze {
    /// Maze columns, text cells (odd; labmaze: 11).
    pub maze_width: usize,
    /// Maze rows (odd; labmaze: 11).
    pub maze_height: usize,
    /// Rooms the generator tries to place (labmaze: 4).
    pub max_rooms: usize,
    /// Smallest room side, cells (odd; labmaze: 3).
    pub room_min_size: usize,
    /// Largest room side, cells (odd; labmaze: 5).
    pub room_max_size: usize,
    /// Metres per cell (dm_control: 2).
    pub xy_scale: f32,
    /// Wall height, metres (dm_control: 2).
    pub wall_height: f32,
    /// Apples per episode (paper: 8).
    pub num_apples: usize,
    /// Reward per apple (paper: 1).
    pub apple_reward: f32,
    /// Floor-plane distance from the walker's frame at which an apple is eaten, metres.
    pub collect_radius: f32,
    /// Apples eaten in an episode for it to count as a success (1: "an apple eaten"). A walker
    /// that only walks eats one apple in a small maze by chance; a higher count asks for
    /// foraging, so that success measures what vision adds over the blind default's walking.
    pub success_apples: usize,
}

impl Default for ForageInMaze {
    fn default() -> Self {
        ForageInMaze {
            maze_width: 11,
            maze_height: 11,
            max_rooms: 4,
            room_min_size: 3,
            room_max_size: 5,
            xy_scale: 2.0,
            wall_height: 2.0,
            num_apples: 8,
            apple_reward: 1.0,
            collect_radius: 0.8,
            success_apples: 1,
        }
    }
}

impl TaskParams for ForageInMaze {
    const KIND: &'static str = "forage_in_maze";
    /// The paper's foraging: 90 s episodes.
    const DEFAULT_TIME_LIMIT: f32 = 90.0;

    fn validate(&self, check: &Checks<'_>) -> Result<(), EnvError> {
        for (field, v) in [("task.maze_width", self.maze_width), ("task.maze_height", self.maze_height)] {
            if v % 2 == 0 || !(5..=41).contains(&v) {
                return Err(check.invalid(field, format!("must be odd and in 5..=41, got {v}")));
            }
        }
        let (lo, hi) = (self.room_min_size, self.room_max_size);
        if lo % 2 == 0 || hi % 2 == 0 || lo > hi || hi + 2 > self.maze_width.min(self.maze_height) {
            return Err(check.invalid(
                "task.room_min_size",
                format!("room sizes {lo}..={hi} must be odd, ordered and fit inside the maze with a wall around"),
            ));
        }
        check.count("task.max_rooms", self.max_rooms, 1)?;
        check.count("task.num_apples", self.num_apples, 1)?;
        check.positive("task.xy_scale", self.xy_scale)?;
        check.positive("task.wall_height", self.wall_height)?;
        check.positive("task.apple_reward", self.apple_reward)?;
        check.positive("task.collect_radius", self.collect_radius)?;
        check.count("task.success_apples", self.success_apples, 1)?;
        if self.success_apples > self.num_apples {
            return Err(check.invalid(
                "task.success_apples",
                format!("{} apples cannot be eaten of {}", self.success_apples, self.num_apples),
            ));
        }
        Ok(())
    }

    fn build(&self) -> Box<dyn Task> {
        Box::new(ForageTask { config: self.clone(), maze: None, apples: Apples::default() })
    }
}

/// The task state: this episode's maze and apples.
pub struct ForageTask {
    config: ForageInMaze,
    maze: Option<Maze>,
    apples: Apples,
}

impl ForageTask {
    fn params(&self) -> MazeParams {
        let c = &self.config;
        MazeParams {
            width: c.maze_width,
            height: c.maze_height,
            max_rooms: c.max_rooms,
            room_min_size: c.room_min_size,
            room_max_size: c.room_max_size,
        }
    }
}

impl Task for ForageTask {
    fn arena(&self) -> Box<dyn Arena> {
        match &self.maze {
            Some(maze) => Box::new(maze.clone()),
            None => Box::new(Maze {
                layout: MazeLayout::generate(&self.params(), &mut <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0)),
                xy_scale: self.config.xy_scale,
                wall_height: self.config.wall_height,
            }),
        }
    }

    fn task_group(&self) -> Vec<ObsField<'_>> {
        Vec::new()
    }

    fn initialize_episode(&mut self, rng: &mut ChaCha8Rng) -> [f32; 3] {
        let layout = MazeLayout::generate(&self.params(), rng);
        let maze = Maze { layout, xy_scale: self.config.xy_scale, wall_height: self.config.wall_height };
        let cells = maze.layout.open_cells();
        // The spawn cell first, then the apples on other cells (all cells when the maze has
        // fewer open cells than apples + 1: some share).
        let picks = index::sample(rng, cells.len(), (self.config.num_apples + 1).min(cells.len())).into_vec();
        let at = |k: usize| maze.cell_center(cells[picks[k]].0, cells[picks[k]].1);
        let spawn = at(0);
        let others = (picks.len() - 1).max(1);
        let positions = (0..self.config.num_apples).map(|i| at((1 + i % others).min(picks.len() - 1))).collect();
        let radius = (0.3f32).min(self.config.xy_scale / 4.0);
        self.apples = Apples::new(positions, radius, 0.4);
        self.maze = Some(maze);
        [spawn.x, spawn.y, random_yaw(rng)]
    }

    fn build_props(&mut self, world: &mut World) {
        self.apples.build(world);
    }

    fn after_step(&mut self, ctx: &StepContext<'_>, _rng: &mut ChaCha8Rng) -> Outcome {
        let eaten = self.apples.eat_near(ctx.walker.position(ctx.world), self.config.collect_radius);
        let done = self.apples.remaining() == 0;
        // The step on which the episode's count of eaten apples reaches `success_apples`.
        let so_far = self.config.num_apples - self.apples.remaining();
        let success = eaten > 0 && so_far >= self.config.success_apples;
        Outcome { reward: eaten as f32 * self.config.apple_reward, terminal: done, success }
    }

    fn sync_props(&mut self, world: &mut World) {
        self.apples.sync(world);
    }

    fn targets(&self) -> Vec<Vector> {
        self.apples.positions.iter().zip(&self.apples.eaten).filter(|(_, e)| !**e).map(|(p, _)| *p).collect()
    }
}
