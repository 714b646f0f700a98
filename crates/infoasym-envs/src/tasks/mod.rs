//! Tasks: what is rewarded and when an episode ends. One file per task, named after it, holding
//! everything about it: its parameters with their defaults and range checks ([`TaskParams`]), its
//! episode sampling, reward and termination ([`Task`]), and its `task` / `box` observation groups
//! (names, widths and values declared once, [`observation`]). A new task is that file plus one line
//! in the registry below.

mod common;
pub(crate) mod forage_in_maze;
pub(crate) mod go_to_k_targets;
pub(crate) mod go_to_target_shaped;
pub(crate) mod move_box;
pub(crate) mod move_box_then_go;
pub(crate) mod moving_target;
pub mod observation;
pub(crate) mod run_through_corridor;
pub(crate) mod walking;

pub use common::{Outcome, StepContext};
pub use observation::ObsField;

use crate::EnvError;
use crate::arenas::Arena;
use crate::checks::Checks;
use crate::walkers::WalkerKind;
use crate::world::World;
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::Vector;
use serde::Serialize;
use serde::de::DeserializeOwned;

/// A task's hooks (dm_control composer's `initialize_episode` / `after_step` / observables).
pub trait Task: Send {
    /// The arena of the current episode (a maze or a corridor is redrawn every episode; the
    /// environment builds it at every reset).
    fn arena(&self) -> Box<dyn Arena>;
    /// The `task` group: each field's name, width and values, declared once.
    fn task_group(&self) -> Vec<ObsField<'_>>;
    /// The `box` group, for tasks with a box.
    fn box_group(&self) -> Option<Vec<ObsField<'_>>> {
        None
    }
    /// Samples a new episode and returns the walker spawn `[x, y, yaw]`.
    fn initialize_episode(&mut self, rng: &mut ChaCha8Rng) -> [f32; 3];
    /// Adds the task's props to a freshly built world.
    fn build_props(&mut self, _world: &mut World) {}
    /// Reward and termination after a control step.
    fn after_step(&mut self, ctx: &StepContext<'_>, rng: &mut ChaCha8Rng) -> Outcome;
    /// Applies to the world what [`Task::after_step`] decided (hides eaten apples from the camera).
    fn sync_props(&mut self, _world: &mut World) {}
    /// Target positions (world frame), for plots and tests.
    fn targets(&self) -> Vec<Vector>;
    /// Moves the box's spawn point (test and scripting helper; takes effect on the next rebuild).
    fn set_box_spawn(&mut self, _x: f32, _y: f32) {}
    /// World position of the box, for tasks with a box.
    fn box_position(&self, _world: &World) -> Option<Vector> {
        None
    }
}

/// A task's parameters: the `[task]` table of a task file for one `kind`.
pub trait TaskParams: Sized + Default + Clone + Serialize + DeserializeOwned {
    /// `kind` as written in task files (the serde tag of its [`TaskConfig`] variant).
    const KIND: &'static str;
    /// Default episode length, s (appendix B).
    const DEFAULT_TIME_LIMIT: f32;
    /// Default control timestep on `walker`, s (appendix B: 0.05 for the quadruped's target and
    /// box tasks, 0.025 otherwise).
    fn default_control_dt(walker: WalkerKind) -> f32 {
        if walker == WalkerKind::Quadruped { 0.05 } else { 0.025 }
    }
    /// Range checks; errors name the field (`task.num_targets`).
    fn validate(&self, check: &Checks<'_>) -> Result<(), EnvError>;
    /// The task with these parameters.
    fn build(&self) -> Box<dyn Task>;
}

/// The registry: one line per task, `Variant(parameters)`, in the order `env list` shows them.
/// Generates [`TaskConfig`] and its dispatch (parse, kind, defaults, checks, build).
macro_rules! task_registry {
    ($($(#[doc = $doc:literal])* $variant:ident($params:ty),)*) => {
        /// The task, tagged by `kind` (parsed by [`TaskConfig::from_table`]).
        #[derive(Debug, Clone, PartialEq, Serialize)]
        #[serde(tag = "kind", rename_all = "snake_case")]
        pub enum TaskConfig {
            $($(#[doc = $doc])* $variant($params),)*
        }

        impl TaskConfig {
            /// Every task kind, in registry order.
            pub const KINDS: &'static [&'static str] = &[$(<$params as TaskParams>::KIND),*];

            /// Every task with its default parameters.
            pub fn all_defaults() -> Vec<TaskConfig> {
                vec![$(TaskConfig::$variant(<$params>::default())),*]
            }

            /// Parses a `[task]` table: `kind` selects the task, the other keys are its parameters.
            pub fn from_table(mut table: toml::Table) -> Result<Self, String> {
                let kind = match table.remove("kind") {
                    Some(toml::Value::String(k)) => k,
                    Some(other) => return Err(format!("task.kind: expected a string, got {other}")),
                    None => return Err("task.kind: missing (e.g. kind = \"go_to_k_targets\")".into()),
                };
                $(if kind == <$params as TaskParams>::KIND {
                    return Ok(TaskConfig::$variant(task_params(table)?));
                })*
                Err(format!("task.kind: unknown task `{kind}` (known: {})", Self::KINDS.join(", ")))
            }

            /// The task's name as written in files.
            pub fn kind(&self) -> &'static str {
                match self { $(TaskConfig::$variant(_) => <$params as TaskParams>::KIND,)* }
            }

            /// Default episode length, s.
            pub fn default_time_limit(&self) -> f32 {
                match self { $(TaskConfig::$variant(_) => <$params as TaskParams>::DEFAULT_TIME_LIMIT,)* }
            }

            /// Default control timestep on `walker`, s.
            pub fn default_control_dt(&self, walker: WalkerKind) -> f32 {
                match self { $(TaskConfig::$variant(_) => <$params as TaskParams>::default_control_dt(walker),)* }
            }

            /// The task's own range checks.
            pub fn validate(&self, check: &Checks<'_>) -> Result<(), EnvError> {
                match self { $(TaskConfig::$variant(c) => c.validate(check),)* }
            }

            /// Builds the task.
            pub fn build(&self) -> Box<dyn Task> {
                match self { $(TaskConfig::$variant(c) => c.build(),)* }
            }
        }
    };
}

task_registry! {
    /// Go to the commanded one of K targets: r = 60 on reaching it, episode ends (20 s).
    GoToKTargets(go_to_k_targets::GoToKTargets),
    /// One target; r = 1 per step on it; respawns after 10 rewarded steps (25 s).
    GoToMovingTarget(moving_target::GoToMovingTarget),
    /// Walled room, one box, K targets; r = 60 when the box is on the commanded target, ends (30 s).
    MoveBoxToKTargets(move_box::MoveBoxToKTargets),
    /// As above, then go to another target: 10 per sub-task, +50 when both hold (30 s).
    MoveBoxAndGoToAnother(move_box_then_go::MoveBoxAndGoToAnother),
    /// Dense: move in the commanded one of 4 directions at 3 m/s, resampled half-way (10 s).
    Walking(walking::Walking),
    /// Dense go-to-target: r = exp(−d / length_scale) every step (20 s).
    GoToTargetShaped(go_to_target_shaped::GoToTargetShaped),
    /// Vision, dense: run along a corridor of jutting walls at 3 m/s, r = exp(−|v − 3|²) (45 s).
    RunThroughCorridor(run_through_corridor::RunThroughCorridor),
    /// Vision, sparse: a maze redrawn every episode, 8 apples, r = 1 per apple; ends when all are eaten (90 s).
    ForageInMaze(forage_in_maze::ForageInMaze),
}

/// A task's own parameters from its `[task]` table, errors naming the field's path
/// (`task.num_targets: invalid type ...`), which serde cannot do behind an internal tag.
fn task_params<T: serde::de::DeserializeOwned>(table: toml::Table) -> Result<T, String> {
    serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
        let path = e.path().to_string();
        if path == "." { format!("task: {}", e.inner()) } else { format!("task.{path}: {}", e.inner()) }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_registered_kind_is_its_serde_tag_and_parses_back() {
        for config in TaskConfig::all_defaults() {
            let json = serde_json::to_value(&config).unwrap_or_default();
            assert_eq!(json["kind"], config.kind(), "the variant name and KIND disagree");
            let table: toml::Table = toml::from_str(&toml::to_string(&config).unwrap_or_default()).unwrap_or_default();
            assert_eq!(TaskConfig::from_table(table), Ok(config));
        }
    }
}
