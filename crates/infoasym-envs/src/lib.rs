//! Physics environments for the paper's continuous-control experiments, on rapier3d.
//!
//! The layout follows dm_control's composer: a [`walkers`] module (bodies and actuators), an
//! [`arenas`] module (floors and walled rooms), [`props`] (targets, the box) and [`tasks`] (what is
//! rewarded, when an episode ends). [`environment::PhysicsEnv`] composes one of each and implements
//! [`infoasym_spec::Env`]. Task files (`tasks/<walker>/<task>.toml`) are parsed by [`task_spec`].
//!
//! Every walker is a tree of rapier *multibody* (reduced-coordinate) joints: impulse joints let a
//! humanoid's zero-mass intermediate bodies freeze (see `../shared/notes/rust-stack.md`).

pub mod appearance;
pub mod arenas;
pub mod camera;
pub mod checks;
pub mod environment;
pub mod error;
pub mod first_person;
pub mod props;
pub mod registry;
pub mod scene;
pub mod task_spec;
pub mod tasks;
pub mod vec_env;
pub mod walkers;
pub mod world;

pub use environment::PhysicsEnv;
pub use error::EnvError;
pub use task_spec::{TaskConfig, TaskSpec, WalkerKind};
pub use vec_env::{VecEnv, VecStep};
