//! Props: things in the arena the walker interacts with.

mod push_box;
pub mod target;

pub use push_box::PushBox;
pub use target::Targets;
