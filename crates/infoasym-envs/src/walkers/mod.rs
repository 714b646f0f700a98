//! Walkers: articulated bodies with torque actuators and proprioceptive sensors.
//!
//! Each walker is data — a [`body_tree::WalkerDef`] listing links, joints, actuators, end
//! effectors and its fall rule — built and run by one generic [`articulated::Walker`].

pub mod articulated;
pub mod body_tree;
pub mod humanoid;
pub mod jumping_ball;
pub mod quadruped;

pub use articulated::Walker;
pub use body_tree::WalkerDef;

use crate::task_spec::WalkerKind;

/// The definition of a walker kind.
pub fn definition(kind: WalkerKind) -> WalkerDef {
    match kind {
        WalkerKind::JumpingBall => jumping_ball::definition(),
        WalkerKind::Quadruped => quadruped::definition(),
        WalkerKind::Humanoid => humanoid::definition(),
    }
}
