//! The quadruped: dm_control's / gym's ant. A torso sphere and four two-segment legs; 8 actuated
//! hinges (4 hips about z with ±30°, 4 ankles with ±20° about a lower-leg bend of 50°).
//! The paper's "12 DoF, 8 actuators": 6 free-root DoF + 8 hinges, of which the actuators drive 8.

use super::body_tree::{ActuatorDef, FallRule, JointDef, LinkDef, ShapeDef, WalkerDef};
use rapier3d::prelude::Vector;

const HIP_RANGE: [f32; 2] = [-0.524, 0.524];
const ANKLE_RANGE: [f32; 2] = [-0.349, 0.349];
/// Downward bend of the lower leg at ankle angle 0 (radians), like gym's ankle `ref`.
const ANKLE_BEND: f32 = 0.87;

/// The quadruped definition.
pub fn definition() -> WalkerDef {
    let mut links = vec![LinkDef {
        name: "torso",
        parent: None,
        anchor: Vector::ZERO,
        joint: JointDef::FreeRoot,
        shapes: vec![ShapeDef::Ball { center: Vector::ZERO, radius: 0.25 }],
        damping: 0.0,
        armature: 0.0,
        spring: 0.0,
    }];
    let mut actuators = Vec::new();
    let mut end_effectors = Vec::new();
    // Leg order as dm_control's ant: front_left, front_right, back_right, back_left.
    let legs: [(&str, &str, f32, f32); 4] = [
        ("hip_front_left", "ankle_front_left", 1.0, 1.0),
        ("hip_front_right", "ankle_front_right", 1.0, -1.0),
        ("hip_back_right", "ankle_back_right", -1.0, -1.0),
        ("hip_back_left", "ankle_back_left", -1.0, 1.0),
    ];
    for (hip, ankle, sx, sy) in legs {
        let dir = Vector::new(sx, sy, 0.0).normalize();
        let hip_anchor = dir * 0.283; // (0.2, 0.2) from the torso centre
        let hip_link = links.len();
        links.push(LinkDef {
            name: hip,
            parent: Some(0),
            anchor: hip_anchor,
            joint: JointDef::Hinge { axis: Vector::Z, range: Some(HIP_RANGE) },
            shapes: vec![ShapeDef::Capsule { a: -hip_anchor * 0.9, b: dir * 0.283, radius: 0.08 }],
            damping: 0.5,
            armature: 0.01,
            spring: 0.0,
        });
        // Ankle axis: horizontal, perpendicular to the leg; positive angle lifts the foot.
        let ankle_axis = Vector::new(-dir.y, dir.x, 0.0);
        let ankle_link = links.len();
        let foot_len = 0.566;
        let foot = (dir * ANKLE_BEND.cos() - Vector::Z * ANKLE_BEND.sin()) * foot_len;
        links.push(LinkDef {
            name: ankle,
            parent: Some(hip_link),
            anchor: dir * 0.283,
            joint: JointDef::Hinge { axis: ankle_axis, range: Some(ANKLE_RANGE) },
            shapes: vec![ShapeDef::Capsule { a: Vector::ZERO, b: foot, radius: 0.08 }],
            damping: 0.5,
            armature: 0.01,
            spring: 0.0,
        });
        actuators.push(ActuatorDef { name: hip, link: hip_link, gear: 8.0 });
        actuators.push(ActuatorDef { name: ankle, link: ankle_link, gear: 8.0 });
        end_effectors.push((ankle_link, foot));
    }
    WalkerDef {
        name: "quadruped",
        spec_version: 1,
        links,
        actuators,
        frame_link: 0,
        end_effectors,
        spawn_height: 0.62,
        density: 50.0,
        intermediate_mass: 0.01,
        friction: 1.0,
        fall: FallRule::TiltOver90,
    }
}
