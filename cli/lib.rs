//! infoasym: learned default policies with information asymmetry (Galashov et al., ICLR 2019).
//!
//! This facade re-exports the workspace crates; the `infoasym` binary (`cli/main.rs`) wires them.
//! [`defaults`] loads a published default for a task with every compatibility check.

pub mod defaults;

pub use infoasym_envs as envs;
pub use infoasym_learn as learn;
pub use infoasym_oracle as oracle;
pub use infoasym_spec as spec;
pub use infoasym_zoo as zoo;
