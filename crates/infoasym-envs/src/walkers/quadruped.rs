//! The quadruped: dm_control's / gym's ant. A torso sphere and four two-segment legs; 8 actuated
//! hinges (4 hips about z with ±30°, 4 ankles with ±20° about a lower-leg bend of 50°).
//! The paper's "12 DoF, 8 actuators": 6 free-root DoF + 8 hinges, of which the actuators drive 8.
//!
//! Actuation and masses follow dm_control's `third_party/ant/ant.xml` (spec version 2): motor
//! gear 75; every hinge has armature 1, damping 1 and stiffness 1 (MuJoCo's `stiffness` is a
//! spring to the reference angle 0); geoms at density 50 except the torso sphere at 100; the
//! four leg stubs (`*_aux_geom`) belong to the torso, as in the MJCF. Sliding friction 1
//! (MuJoCo's torsional/rolling 0.5 do not act at its default `condim` 3).
//!
//! Where rapier differs: MuJoCo's armature is added to the joint-space mass matrix, which is what
//! rapier's per-DoF multibody `armature` does; MuJoCo's soft joint limits become rapier's
//! limit-constraint spring at 1 / (2π · 0.028 s) ≈ 5.7 Hz, damping ratio 1 (calibrated, see
//! `LIMIT_TIME_CONSTANT`). Spec version 1 (gear 8,
//! armature 0.01, damping 0.5, stiff limits) moved 0.14× as fast as dm_control's ant under the
//! same open-loop gaits.

use super::body_tree::{ActuatorDef, FallRule, JointDef, LinkDef, LinkMass, ShapeDef, WalkerDef};
use rapier3d::prelude::Vector;

const HIP_RANGE: [f32; 2] = [-0.524, 0.524];
const ANKLE_RANGE: [f32; 2] = [-0.349, 0.349];
/// Downward bend of the lower leg at ankle angle 0 (radians): the foot body's (normalised)
/// MJCF quaternion is a 0.895 rad turn about the horizontal axis across the leg.
const ANKLE_BEND: f32 = 0.87;
/// dm_control ant: `<motor gear="75">`.
const GEAR: f32 = 75.0;
/// dm_control ant: `<joint armature="1" damping="1" stiffness="1">`.
const ARMATURE: f32 = 1.0;
const DAMPING: f32 = 1.0;
const STIFFNESS: f32 = 1.0;
/// dm_control ant: `<joint solreflimit=".04 1" solimplimit="0 .8 .03">`, nominally
/// dmax · τ = 0.032 s. Calibrated (see `WalkerDef::limit_time_constant`): at 0.032 s our ankles
/// overshoot by 0.16 rad under random actions (dm_control: 0.104) and the 48-gait mean speed is
/// 0.145 m/s (dm_control 0.121); at 0.028 s they overshoot < 0.15 rad and the mean is 0.112;
/// at 0.02 s the mean drops to 0.092; stiff limits give 0.090.
const LIMIT_TIME_CONSTANT: f32 = 0.028;
/// Geom densities (kg/m³): the torso sphere, everything else.
const TORSO_DENSITY: f32 = 100.0;
const LEG_DENSITY: f32 = 50.0;

/// The quadruped definition.
pub fn definition() -> WalkerDef {
    let mut links = vec![LinkDef {
        name: "torso",
        parent: None,
        anchor: Vector::ZERO,
        joint: JointDef::FreeRoot,
        shapes: vec![ShapeDef::Ball { center: Vector::ZERO, radius: 0.25 }],
        mass: LinkMass::Densities(vec![TORSO_DENSITY]),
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
        // The leg stub from the torso centre to the hip belongs to the torso (`*_aux_geom`).
        links[0].shapes.push(ShapeDef::Capsule { a: Vector::ZERO, b: hip_anchor, radius: 0.08 });
        if let LinkMass::Densities(d) = &mut links[0].mass {
            d.push(LEG_DENSITY);
        }
        let hip_link = links.len();
        links.push(LinkDef {
            name: hip,
            parent: Some(0),
            anchor: hip_anchor,
            joint: JointDef::Hinge { axis: Vector::Z, range: Some(HIP_RANGE) },
            shapes: vec![ShapeDef::Capsule { a: Vector::ZERO, b: dir * 0.283, radius: 0.08 }],
            mass: LinkMass::FromShapes,
            damping: DAMPING,
            armature: ARMATURE,
            spring: STIFFNESS,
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
            mass: LinkMass::FromShapes,
            damping: DAMPING,
            armature: ARMATURE,
            spring: STIFFNESS,
        });
        actuators.push(ActuatorDef { name: hip, link: hip_link, gear: GEAR });
        actuators.push(ActuatorDef { name: ankle, link: ankle_link, gear: GEAR });
        end_effectors.push((ankle_link, foot));
    }
    WalkerDef {
        name: "quadruped",
        spec_version: 2,
        links,
        actuators,
        frame_link: 0,
        end_effectors,
        spawn_height: 0.62,
        density: LEG_DENSITY,
        intermediate_mass: 0.01,
        limit_time_constant: Some(LIMIT_TIME_CONSTANT),
        friction: 1.0,
        fall: FallRule::TiltOver90,
    }
}
