//! The first-person maze environment: a seeded labmaze-style grid (the generator of
//! [`crate::arenas::maze_layout`]), redrawn every episode, seen through the column ray-caster of
//! [`super::render`], acted on with a discrete Lab action set ([`super::actions`]).
//!
//! Tasks, after DMLab's `explore_*` levels (`../shared/notes/vision-discrete-stats.md` §2.3):
//! - `explore_goal_locations`: one goal cell per episode, in a room; reaching it pays
//!   `goal_reward` (Lab: 10) and respawns the agent at a random spawn cell with a random yaw;
//!   the goal stays for the episode, so an agent that remembers where it was scores again faster;
//! - `collect_apples`: `apples_per_room` apples per room and, with `apple_fraction`, apples
//!   scattered over rooms and corridors, `apple_reward` each; the episode ends (terminates) when
//!   the last is eaten.
//!
//! Episodes end at `episode_steps` (a time limit: the learner bootstraps). Motion: one agent
//! step is Lab's 4 frames at 60 fps — forward/back and strafe move `move_speed` cells (Lab's
//! 320 units/s, 100 units per cell: 0.21), a look of p pixels per frame turns 4·p·0.105°
//! (≈ 57 pixels per frame turn 360° in a second; IMPALA's ±20 is ±8.4° per step); pitch is kept
//! within ±`max_pitch_degrees`; crouch lowers the eye while held; jump and fire do nothing here
//! (no heights, nothing to shoot), as in Lab's explore levels where they only cost time.
//!
//! The observation has three groups: `egocentric_camera` (`height × width × 3` bytes as f32),
//! `previous_action` (one-hot over the action set, zero at an episode's start) and
//! `previous_reward` (clipped to [−1, 1]).

use super::actions::ActionSet;
use super::render::{Lens, Rgb, Sprite, View, render};
use crate::arenas::maze_layout::{MazeLayout, MazeParams};
use crate::error::EnvError;
use infoasym_spec::{DiscreteEnv, EpisodeEnd, ImageShape, ObsGroup, ObservationSpec, SpecError, StepResult};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What is rewarded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MazeTaskKind {
    /// Find the episode's goal, again and again (respawn on reaching it).
    ExploreGoalLocations,
    /// Eat every apple.
    CollectApples,
}

/// The maze generator's settings (labmaze's names).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MazeSize {
    /// Columns (odd, ≥ 5).
    pub width: usize,
    /// Rows (odd, ≥ 5).
    pub height: usize,
    /// Rooms to try to place.
    pub max_rooms: usize,
    /// Smallest room side (odd).
    pub room_min_size: usize,
    /// Largest room side (odd).
    pub room_max_size: usize,
}

/// The camera's image.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MazeCamera {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Horizontal field of view in degrees (Quake's `cg_fov`: 90).
    #[serde(default = "default_fov")]
    pub fov_degrees: f64,
}

fn default_fov() -> f64 {
    90.0
}

/// A first-person maze task file (`tasks/first_person/*.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MazeTaskSpec {
    /// What is rewarded.
    pub task: MazeTaskKind,
    /// The maze.
    pub maze: MazeSize,
    /// The image.
    pub camera: MazeCamera,
    /// The action set.
    #[serde(default)]
    pub action_set: ActionSet,
    /// Look magnitude in pixels per frame (IMPALA: 20).
    #[serde(default = "default_look")]
    pub look_pixels: i32,
    /// Cells moved per step at full forward or strafe (Lab: 0.21).
    #[serde(default = "default_speed")]
    pub move_speed: f64,
    /// Pitch limit, degrees.
    #[serde(default = "default_pitch")]
    pub max_pitch_degrees: f64,
    /// Agent steps per episode (Lab's 90 s with 4 action repeats: 1350).
    pub episode_steps: usize,
    /// Reward for reaching the goal (Lab: 10).
    #[serde(default = "default_goal_reward")]
    pub goal_reward: f32,
    /// Apples per room.
    #[serde(default)]
    pub apples_per_room: usize,
    /// Reward per apple (Lab: 1).
    #[serde(default = "default_apple_reward")]
    pub apple_reward: f32,
    /// Besides `apples_per_room`: the probability that any other open cell (rooms and
    /// corridors, not the spawn cell) holds an apple — a trail that pays for moving on.
    #[serde(default)]
    pub apple_fraction: f64,
}

fn default_look() -> i32 {
    20
}
fn default_speed() -> f64 {
    0.21
}
fn default_pitch() -> f64 {
    45.0
}
fn default_goal_reward() -> f32 {
    10.0
}
fn default_apple_reward() -> f32 {
    1.0
}

/// Degrees turned per pixel-per-frame of look over one agent step (4 frames at 60 fps; about 57
/// pixels per frame turn 360° in a second).
const DEGREES_PER_PIXEL_STEP: f64 = 4.0 * 360.0 / (57.0 * 60.0);
/// The agent's collision radius in cells (Lab's 16 units of a 100-unit cell).
const RADIUS: f64 = 0.16;
const GOAL_COLOUR: Rgb = [220, 40, 200];
const APPLE_COLOUR: Rgb = [40, 200, 40];

impl MazeTaskSpec {
    /// Reads and checks a task file.
    pub fn load(path: &Path) -> Result<Self, EnvError> {
        let text =
            std::fs::read_to_string(path).map_err(|source| EnvError::Read { path: path.into(), cause: source })?;
        let spec = Self::parse(&text).map_err(|message| EnvError::Parse { path: path.into(), message })?;
        spec.check().map_err(|e| match e {
            EnvError::Invalid { field, message, .. } => EnvError::Invalid { path: Some(path.into()), field, message },
            other => other,
        })?;
        Ok(spec)
    }

    /// Parses task-file text (no range checks); errors name the field.
    pub fn parse(text: &str) -> Result<Self, String> {
        let value: toml::Value = toml::from_str(text).map_err(|e| e.to_string())?;
        serde_path_to_error::deserialize(value).map_err(|e| {
            let path = e.path().to_string();
            if path == "." { e.inner().to_string() } else { format!("{path}: {}", e.inner()) }
        })
    }

    /// Checks every field's range.
    pub fn check(&self) -> Result<(), EnvError> {
        let bad = |field: &str, message: String| Err(EnvError::Invalid { path: None, field: field.into(), message });
        let m = &self.maze;
        for (name, v) in [("maze.width", m.width), ("maze.height", m.height)] {
            if v < 5 || v.is_multiple_of(2) || v > 63 {
                return bad(name, format!("must be odd and in 5..=63, got {v}"));
            }
        }
        if m.room_min_size < 3 || m.room_min_size.is_multiple_of(2) || m.room_max_size < m.room_min_size {
            return bad(
                "maze.room_min_size",
                format!("must be odd, ≥ 3 and ≤ room_max_size, got {} and {}", m.room_min_size, m.room_max_size),
            );
        }
        if m.room_max_size + 2 > m.width.min(m.height) {
            return bad(
                "maze.room_max_size",
                format!("{} does not fit a {}×{} maze", m.room_max_size, m.width, m.height),
            );
        }
        let c = &self.camera;
        if !(4..=256).contains(&c.width) || !(4..=256).contains(&c.height) {
            return bad("camera.width", format!("width and height must be in 4..=256, got {}×{}", c.width, c.height));
        }
        if !(c.fov_degrees > 10.0 && c.fov_degrees < 170.0) {
            return bad("camera.fov_degrees", format!("must be in (10, 170), got {}", c.fov_degrees));
        }
        if !(1..=512).contains(&self.look_pixels) {
            return bad("look_pixels", format!("must be in 1..=512 (Lab's range), got {}", self.look_pixels));
        }
        if !(self.move_speed > 0.0 && self.move_speed <= 0.5) {
            return bad("move_speed", format!("must be in (0, 0.5] cells per step, got {}", self.move_speed));
        }
        if !(self.max_pitch_degrees >= 0.0 && self.max_pitch_degrees < 80.0) {
            return bad("max_pitch_degrees", format!("must be in [0, 80), got {}", self.max_pitch_degrees));
        }
        if self.episode_steps == 0 {
            return bad("episode_steps", "must be at least 1".into());
        }
        for (name, v) in [("goal_reward", self.goal_reward), ("apple_reward", self.apple_reward)] {
            if !v.is_finite() {
                return bad(name, format!("must be finite, got {v}"));
            }
        }
        if !(0.0..=1.0).contains(&self.apple_fraction) {
            return bad("apple_fraction", format!("must be in [0, 1], got {}", self.apple_fraction));
        }
        if self.task == MazeTaskKind::CollectApples && self.apples_per_room == 0 && self.apple_fraction == 0.0 {
            return bad(
                "apples_per_room",
                "collect_apples needs apples: apples_per_room ≥ 1 or apple_fraction > 0".into(),
            );
        }
        Ok(())
    }

    /// The image's shape.
    pub fn image(&self) -> ImageShape {
        ImageShape { height: self.camera.height, width: self.camera.width, channels: 3 }
    }

    /// The observation layout this task emits.
    pub fn observation_spec(&self) -> ObservationSpec {
        let image = self.image();
        ObservationSpec::from_groups(vec![
            (ObsGroup::EgocentricCamera, vec![("pixels".into(), image.len())]),
            (ObsGroup::PreviousAction, vec![("one_hot".into(), self.action_set.len())]),
            (ObsGroup::PreviousReward, vec![("reward".into(), 1)]),
        ])
        .with_image(ObsGroup::EgocentricCamera, image)
    }
}

/// The first-person maze (implements [`DiscreteEnv`]).
pub struct FirstPersonMaze {
    spec: MazeTaskSpec,
    obs_spec: ObservationSpec,
    rng: ChaCha8Rng,
    maze: MazeLayout,
    view: View,
    goal: Option<(usize, usize)>,
    apples: Vec<(usize, usize)>,
    spawns: Vec<(usize, usize)>,
    steps: usize,
    over: bool,
    frame: Vec<u8>,
    previous_action: Option<usize>,
    previous_reward: f32,
    goals_reached: usize,
}

impl FirstPersonMaze {
    /// An environment for `spec` (checked); call [`DiscreteEnv::reset`] before stepping.
    pub fn new(spec: MazeTaskSpec) -> Result<Self, EnvError> {
        spec.check()?;
        let obs_spec = spec.observation_spec();
        let frame = vec![0; spec.image().len()];
        let mut env = FirstPersonMaze {
            obs_spec,
            rng: ChaCha8Rng::seed_from_u64(0),
            maze: MazeLayout { open: vec![], room: vec![] },
            view: View { x: 0.0, y: 0.0, yaw: 0.0, pitch: 0.0, eye: 0.5 },
            goal: None,
            apples: vec![],
            spawns: vec![],
            steps: 0,
            over: true,
            frame,
            previous_action: None,
            previous_reward: 0.0,
            goals_reached: 0,
            spec,
        };
        env.reset(0);
        Ok(env)
    }

    /// The task.
    pub fn spec(&self) -> &MazeTaskSpec {
        &self.spec
    }

    /// This episode's maze.
    pub fn maze(&self) -> &MazeLayout {
        &self.maze
    }

    /// The agent's position (x, y) in cells and its yaw.
    pub fn pose(&self) -> (f64, f64, f64) {
        (self.view.x, self.view.y, self.view.yaw)
    }

    /// The goal cell `(row, col)` of this episode, for goal tasks.
    pub fn goal(&self) -> Option<(usize, usize)> {
        self.goal
    }

    /// Apples not yet eaten, `(row, col)`.
    pub fn apples(&self) -> &[(usize, usize)] {
        &self.apples
    }

    /// Goals reached this episode.
    pub fn goals_reached(&self) -> usize {
        self.goals_reached
    }

    /// The last rendered frame, `height × width × 3` bytes.
    pub fn frame(&self) -> &[u8] {
        &self.frame
    }

    /// Places the agent at `(x, y)` with `yaw` (tests and scripted checks).
    pub fn place(&mut self, x: f64, y: f64, yaw: f64) {
        self.view = View { x, y, yaw, pitch: 0.0, eye: 0.5 };
        self.render();
    }

    fn is_wall(&self, col: i64, row: i64) -> bool {
        if row < 0 || col < 0 {
            return true;
        }
        !self.maze.open.get(row as usize).and_then(|r| r.get(col as usize)).copied().unwrap_or(false)
    }

    fn blocked(&self, x: f64, y: f64) -> bool {
        [(-RADIUS, -RADIUS), (RADIUS, -RADIUS), (-RADIUS, RADIUS), (RADIUS, RADIUS)]
            .iter()
            .any(|(dx, dy)| self.is_wall((x + dx).floor() as i64, (y + dy).floor() as i64))
    }

    fn spawn(&mut self) {
        let choices: Vec<(usize, usize)> = self.spawns.iter().copied().filter(|c| Some(*c) != self.goal).collect();
        let (r, c) = choices[self.rng.random_range(0..choices.len())];
        let yaw = self.rng.random_range(0.0..std::f64::consts::TAU);
        self.view = View { x: c as f64 + 0.5, y: r as f64 + 0.5, yaw, pitch: 0.0, eye: 0.5 };
    }

    fn render(&mut self) {
        let lens = Lens {
            width: self.spec.camera.width,
            height: self.spec.camera.height,
            fov_degrees: self.spec.camera.fov_degrees,
        };
        let sprite = |(r, c): (usize, usize), height, radius, colour| Sprite {
            x: c as f64 + 0.5,
            y: r as f64 + 0.5,
            height,
            radius,
            colour,
        };
        let mut sprites: Vec<Sprite> = self.apples.iter().map(|&a| sprite(a, 0.2, 0.15, APPLE_COLOUR)).collect();
        if let Some(g) = self.goal {
            sprites.push(sprite(g, 0.35, 0.3, GOAL_COLOUR));
        }
        let mut frame = std::mem::take(&mut self.frame);
        render(&lens, &self.view, &|c, r| self.is_wall(c, r), &sprites, &mut frame);
        self.frame = frame;
    }

    fn observation(&self) -> Vec<f32> {
        let mut obs = Vec::with_capacity(self.obs_spec.dim());
        obs.extend(self.frame.iter().map(|&b| f32::from(b)));
        let mut one_hot = vec![0.0; self.spec.action_set.len()];
        if let Some(a) = self.previous_action {
            one_hot[a] = 1.0;
        }
        obs.extend(one_hot);
        obs.push(self.previous_reward.clamp(-1.0, 1.0));
        obs
    }

    fn cell(&self) -> (usize, usize) {
        (self.view.y.floor() as usize, self.view.x.floor() as usize)
    }
}

impl DiscreteEnv for FirstPersonMaze {
    fn observation_spec(&self) -> &ObservationSpec {
        &self.obs_spec
    }

    fn num_actions(&self) -> usize {
        self.spec.action_set.len()
    }

    fn reset(&mut self, seed: u64) -> Vec<f32> {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        let m = self.spec.maze;
        let params = MazeParams {
            width: m.width,
            height: m.height,
            max_rooms: m.max_rooms,
            room_min_size: m.room_min_size,
            room_max_size: m.room_max_size,
        };
        self.maze = MazeLayout::generate(&params, &mut self.rng);
        let open = self.maze.open_cells();
        let in_room: Vec<(usize, usize)> =
            open.iter().copied().filter(|&(r, c)| self.maze.room[r][c].is_some()).collect();
        // Lab puts spawns and goals in rooms; a maze without rooms uses every open cell.
        self.spawns = if in_room.len() >= 2 { in_room.clone() } else { open.clone() };
        self.goal = None;
        self.apples.clear();
        match self.spec.task {
            MazeTaskKind::ExploreGoalLocations => {
                self.goal = Some(self.spawns[self.rng.random_range(0..self.spawns.len())]);
            }
            MazeTaskKind::CollectApples => {}
        }
        if self.spec.apples_per_room > 0 {
            let rooms = self.maze.rooms().max(1);
            for room in 0..rooms {
                let mut cells: Vec<(usize, usize)> = if self.maze.rooms() == 0 {
                    open.clone()
                } else {
                    in_room.iter().copied().filter(|&(r, c)| self.maze.room[r][c] == Some(room)).collect()
                };
                cells.retain(|c| Some(*c) != self.goal);
                for _ in 0..self.spec.apples_per_room.min(cells.len()) {
                    let i = self.rng.random_range(0..cells.len());
                    self.apples.push(cells.swap_remove(i));
                }
            }
        }
        self.spawn();
        if self.spec.apple_fraction > 0.0 {
            let here = self.cell();
            for c in open {
                if c != here
                    && Some(c) != self.goal
                    && !self.apples.contains(&c)
                    && self.rng.random_bool(self.spec.apple_fraction)
                {
                    self.apples.push(c);
                }
            }
        }
        if self.spec.task == MazeTaskKind::CollectApples && self.apples.is_empty() {
            // A draw with no apple at all would end nothing; put one in the farthest open cell.
            let here = self.cell();
            if let Some(&far) = self
                .maze
                .open_cells()
                .iter()
                .filter(|&&c| c != here)
                .max_by_key(|&&(r, c)| r.abs_diff(here.0) + c.abs_diff(here.1))
            {
                self.apples.push(far);
            }
        }
        self.steps = 0;
        self.over = false;
        self.previous_action = None;
        self.previous_reward = 0.0;
        self.goals_reached = 0;
        self.render();
        self.observation()
    }

    fn step(&mut self, action: usize) -> Result<StepResult, SpecError> {
        if self.over {
            return Err(SpecError::EpisodeOver);
        }
        let n = self.spec.action_set.len();
        if action >= n {
            return Err(SpecError::DiscreteActionOutOfRange { index: action, actions: n });
        }
        let a = self.spec.action_set.decode(action, self.spec.look_pixels);
        let v = &mut self.view;
        v.yaw = (v.yaw + f64::from(a.look_left_right) * DEGREES_PER_PIXEL_STEP.to_radians())
            .rem_euclid(std::f64::consts::TAU);
        let limit = self.spec.max_pitch_degrees.to_radians();
        v.pitch = (v.pitch + f64::from(a.look_down_up) * DEGREES_PER_PIXEL_STEP.to_radians()).clamp(-limit, limit);
        v.eye = if a.crouch == 1 { 0.3 } else { 0.5 };
        let (dx, dy) = (v.yaw.cos(), v.yaw.sin());
        let speed = self.spec.move_speed;
        let fwd = f64::from(a.move_back_forward);
        let side = f64::from(a.strafe_left_right);
        // Strafing right moves along the camera plane's direction (−sin, cos).
        let (mx, my) = ((fwd * dx - side * dy) * speed, (fwd * dy + side * dx) * speed);
        let (x, y) = (self.view.x, self.view.y);
        // Axis by axis, so the agent slides along a wall instead of sticking to it.
        if !self.blocked(x + mx, y) {
            self.view.x = x + mx;
        }
        if !self.blocked(self.view.x, y + my) {
            self.view.y = y + my;
        }
        let mut reward = 0.0;
        let mut success = false;
        let here = self.cell();
        let before = self.apples.len();
        self.apples.retain(|&(r, c)| {
            let (ax, ay) = (c as f64 + 0.5, r as f64 + 0.5);
            (ax - self.view.x).hypot(ay - self.view.y) > 0.4
        });
        reward += self.spec.apple_reward * (before - self.apples.len()) as f32;
        if self.goal == Some(here) {
            reward += self.spec.goal_reward;
            self.goals_reached += 1;
            success = true;
            self.spawn();
        }
        self.steps += 1;
        let end = if self.spec.task == MazeTaskKind::CollectApples && self.apples.is_empty() {
            success = true;
            EpisodeEnd::Terminated
        } else if self.steps >= self.spec.episode_steps {
            EpisodeEnd::Truncated
        } else {
            EpisodeEnd::Running
        };
        self.over = end.is_end();
        self.previous_action = Some(action);
        self.previous_reward = reward;
        self.render();
        Ok(StepResult { obs: self.observation(), reward, end, success })
    }
}
