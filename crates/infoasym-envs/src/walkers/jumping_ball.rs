//! The jumping ball: dm_control's `JumpingBallWithHead`. A heavy head translates on three slide
//! joints (x, y, z) from a world anchor and turns on `steer` (a hinge about z); below it hangs the
//! shell, on a `kick` slide (0–0.4 m along −z) and a `roll` hinge about the heading's lateral
//! axis. 3 actuators: roll, steer, kick.
//!
//! Spec version 3 follows `jumping_ball_with_head.xml`: head mass 20 kg (centre 0.08 m below the
//! head frame, inertia 0.110 / 0.110 / 0.147), shell radius 0.2 m and mass 1 kg hanging 0.4 m
//! below the head; roll gear 50 and damping 2 (a free-rolling top speed of 25 rad/s, 5 m/s),
//! steer gear 30 and damping 4, kick gear 1000 and damping 100. Sign conventions are ours
//! (positive roll drives the ball forward along the heading, positive steer turns left).
//!
//! The kick pushes the shell away from the head: on the ground it throws the head up, and once
//! the slide reaches its limit the whole ball leaves the floor. A held kick leaves the head
//! raised and the shell *on the floor*, so rolling still works. Spec version 2 had the kick push
//! a foot out of the shell instead; there a held kick lifted the shell off the ground, learners
//! found "kick and stand still", and the kick had to be weakened below body weight. Taking
//! dm_control's geometry removes that attractor at dm_control's kick strength.

use super::body_tree::{ActuatorDef, FallRule, JointDef, LinkDef, LinkMass, ShapeDef, WalkerDef};
use rapier3d::prelude::Vector;

/// Shell radius in metres.
pub const SHELL_RADIUS: f32 = 0.2;
/// Shell mass in kg (the MJCF geom's `mass`).
pub const SHELL_MASS: f32 = 1.0;
/// Distance from the head frame down to the shell centre with the kick retracted.
pub const SHELL_DROP: f32 = 0.4;

/// The jumping-ball definition.
pub fn definition() -> WalkerDef {
    let slide = |name, parent, axis| LinkDef {
        name,
        parent: Some(parent),
        anchor: Vector::ZERO,
        joint: JointDef::Slide { axis, range: None },
        shapes: vec![],
        mass: LinkMass::FromShapes,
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
            mass: LinkMass::FromShapes,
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
            // The head (MJCF cylinder r 0.1 at −0.07, here a sphere): it can touch a box.
            shapes: vec![ShapeDef::Ball { center: Vector::new(0.0, 0.0, -0.07), radius: 0.1 }],
            mass: LinkMass::Explicit {
                center: Vector::new(0.0, 0.0, -0.08),
                mass: 20.0,
                inertia: Vector::new(0.110, 0.110, 0.147),
            },
            damping: 4.0,
            armature: 0.0,
            spring: 0.0,
        },
        LinkDef {
            name: "kick",
            parent: Some(4),
            anchor: Vector::new(0.0, 0.0, -SHELL_DROP),
            joint: JointDef::Slide { axis: -Vector::Z, range: Some([0.0, 0.4]) },
            shapes: vec![],
            mass: LinkMass::FromShapes,
            damping: 100.0,
            armature: 0.0,
            spring: 0.0,
        },
        LinkDef {
            name: "roll",
            parent: Some(5),
            anchor: Vector::ZERO,
            joint: JointDef::Hinge { axis: Vector::Y, range: None },
            shapes: vec![ShapeDef::Ball { center: Vector::ZERO, radius: SHELL_RADIUS }],
            mass: LinkMass::Explicit {
                center: Vector::ZERO,
                mass: SHELL_MASS,
                inertia: Vector::splat(0.4 * SHELL_MASS * SHELL_RADIUS * SHELL_RADIUS),
            },
            damping: 2.0,
            armature: 0.0,
            spring: 0.0,
        },
    ];
    WalkerDef {
        name: "jumping_ball",
        spec_version: 3,
        links,
        actuators: vec![
            ActuatorDef { name: "roll", link: 6, gear: 50.0 },
            ActuatorDef { name: "steer", link: 4, gear: 30.0 },
            ActuatorDef { name: "kick", link: 5, gear: 1000.0 },
        ],
        frame_link: 4,
        // The shell centre in the head frame: how far the kick is out.
        end_effectors: vec![(6, Vector::ZERO)],
        spawn_height: SHELL_DROP + SHELL_RADIUS,
        density: 1000.0,
        intermediate_mass: 0.05,
        // The kick's MJCF limit is near-rigid (`solimplimit=".95 .99 .001"`): stiff limits.
        limit_time_constant: None,
        friction: 1.0,
        fall: FallRule::Never,
    }
}
