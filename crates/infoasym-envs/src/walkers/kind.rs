//! Which walker a task file names; the walkers module owns the list, so the walkers never
//! import the task files that use them.

use serde::{Deserialize, Serialize};

/// The walker kinds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WalkerKind {
    /// dm_control's jumping ball (3 actuators).
    JumpingBall,
    /// The ant-like quadruped (8 actuators).
    Quadruped,
    /// The suite-like humanoid (21 actuators).
    Humanoid,
}

impl WalkerKind {
    /// All kinds.
    pub const ALL: [WalkerKind; 3] = [WalkerKind::JumpingBall, WalkerKind::Quadruped, WalkerKind::Humanoid];

    /// Name as written in task files.
    pub fn name(self) -> &'static str {
        match self {
            WalkerKind::JumpingBall => "jumping_ball",
            WalkerKind::Quadruped => "quadruped",
            WalkerKind::Humanoid => "humanoid",
        }
    }
}
