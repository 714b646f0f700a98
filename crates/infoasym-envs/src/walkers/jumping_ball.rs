//! The jumping ball: dm_control's `JumpingBallWithHead`. The body translates on three slide
//! joints (x, y, z) from a world anchor, turns on `steer` (hinge about z), rolls its shell on
//! `roll` (hinge about the heading's lateral axis) and kicks the floor with `kick` (a slide that
//! pushes a foot out of the shell, 0–0.4 m). 3 actuators: roll, steer, kick.
//!
//! The kick's force (20 N) is below the ball's weight (≈ 24 N): a held kick unloads the shell
//! but cannot keep the ball standing on its foot. With a stronger kick, learners found "kick and
//! stand still" in most seeds and never learned to roll (the shell, off the ground, cannot move).

use super::body_tree::{ActuatorDef, FallRule, JointDef, LinkDef, ShapeDef, WalkerDef};
use rapier3d::prelude::Vector;

/// Shell radius in metres.
pub const SHELL_RADIUS: f32 = 0.3;

/// The jumping-ball definition.
pub fn definition() -> WalkerDef {
    let slide = |name, parent, axis| LinkDef {
        name,
        parent: Some(parent),
        anchor: Vector::ZERO,
        joint: JointDef::Slide { axis, range: None },
        shapes: vec![],
        damping: 0.0,
        armature: 0.0,
        spring: 0.0,
    };
    let links = vec![
        LinkDef {
            name: "anchor",
            parent: None,
            anchor: Vector::ZERO,
            joint: JointDef::FixedRoot,
            shapes: vec![],
            damping: 0.0,
            armature: 0.0,
            spring: 0.0,
        },
        slide("root_x", 0, Vector::X),
        slide("root_y", 1, Vector::Y),
        slide("root_z", 2, Vector::Z),
        LinkDef {
            name: "steer",
            parent: Some(3),
            anchor: Vector::ZERO,
            joint: JointDef::Hinge { axis: Vector::Z, range: None },
            // The head sits on top of the shell and turns with the heading.
            shapes: vec![ShapeDef::Ball { center: Vector::new(0.0, 0.0, SHELL_RADIUS + 0.05), radius: 0.06 }],
            damping: 0.5,
            armature: 0.01,
            spring: 0.0,
        },
        LinkDef {
            name: "roll",
            parent: Some(4),
            anchor: Vector::ZERO,
            joint: JointDef::Hinge { axis: Vector::Y, range: None },
            shapes: vec![ShapeDef::Ball { center: Vector::ZERO, radius: SHELL_RADIUS }],
            // Rolling friction of the shell's axle: caps the speed at gear/damping = 3 rad/s
            // (≈ 0.9 m/s), so an 8 m arena is crossed in seconds but not overshot in one.
            damping: 0.5,
            armature: 0.01,
            spring: 0.0,
        },
        LinkDef {
            name: "kick",
            parent: Some(4),
            anchor: Vector::ZERO,
            joint: JointDef::Slide { axis: -Vector::Z, range: Some([0.0, 0.4]) },
            shapes: vec![ShapeDef::Ball { center: Vector::new(0.0, 0.0, -0.2), radius: 0.05 }],
            damping: 2.0,
            armature: 0.0,
            // Retracts the foot when the kick actuator is idle (the foot's weight would extend it).
            spring: 40.0,
        },
    ];
    WalkerDef {
        name: "jumping_ball",
        spec_version: 2,
        links,
        actuators: vec![
            ActuatorDef { name: "roll", link: 5, gear: 1.5 },
            ActuatorDef { name: "steer", link: 4, gear: 1.0 },
            ActuatorDef { name: "kick", link: 6, gear: 20.0 },
        ],
        frame_link: 4,
        end_effectors: vec![(6, Vector::new(0.0, 0.0, -0.2))],
        spawn_height: SHELL_RADIUS,
        density: 20.0,
        intermediate_mass: 0.05,
        friction: 1.0,
        fall: FallRule::Never,
    }
}
