//! Props: things in the arena the walker interacts with.

pub mod apples;
mod push_box;
pub mod target;

pub use apples::Apples;
pub use push_box::PushBox;
pub use target::Targets;
