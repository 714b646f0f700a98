//! A first-person maze with discrete actions, DeepMind-Lab-like and cheap: the paper's DMLab
//! experiments (a flat set of 648 actions, IMPALA's 9 as the contrast) need an environment whose
//! frames cost microseconds, not a Quake engine. It is not rapier physics — Lab's agent is a
//! kinematic capsule too — and so lives beside the walkers rather than among them:
//! [`actions`] (the action sets), [`render`] (the ray-caster), [`mod@env`] (mazes, tasks, the
//! [`infoasym_spec::DiscreteEnv`] implementation). Task files: `tasks/first_person/*.toml`.

pub mod actions;
pub mod env;
pub mod render;

pub use actions::{ActionSet, LabAction};
pub use env::{FirstPersonMaze, MazeTaskKind, MazeTaskSpec};
