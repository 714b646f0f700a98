//! The humanoid: the dm_control suite humanoid's kinematic tree (the paper's "28 DoF, 21
//! actuators": 6 free-root DoF + 21 hinges), z up, standing 1.4 m at the torso. Multi-axis joints
//! (abdomen, hips, ankles, shoulders) are chains of hinges at one anchor. Gears follow the suite
//! (abdomen 40, hip 40/40/120, knee 80, ankle 20, shoulder 20, elbow 40). Falls when the head is
//! below 0.9 m.
//!
//! Joint dynamics follow the suite's `humanoid.xml` (spec version 2): armature 0.01 everywhere;
//! damping 0.2 and stiffness 1 by default, damping 5 and stiffness 10 for the `big_joint` class
//! (abdomen y/x, hip x/z), stiffness 20 for `big_stiff_joint` (abdomen z, hip y); ankle y/x
//! stiffness 6/3, elbows 0. Spec version 1 had damping 0.2, armature 0.02 and no springs on every
//! hinge.

use super::body_tree::{ActuatorDef, FallRule, JointDef, LinkDef, LinkMass, ShapeDef, WalkerDef};
use rapier3d::prelude::Vector;

fn v(x: f32, y: f32, z: f32) -> Vector {
    Vector::new(x, y, z)
}

fn deg(r: [f32; 2]) -> Option<[f32; 2]> {
    Some([r[0].to_radians(), r[1].to_radians()])
}

/// A suite joint class: `(damping, stiffness)`; armature is 0.01 for all.
#[derive(Clone, Copy)]
struct Class(f32, f32);
const BODY: Class = Class(0.2, 1.0);
const BIG: Class = Class(5.0, 10.0);
const BIG_STIFF: Class = Class(5.0, 20.0);
const ARMATURE: f32 = 0.01;

struct Builder {
    links: Vec<LinkDef>,
    actuators: Vec<ActuatorDef>,
}

impl Builder {
    /// Adds a chain of hinges at `anchor` (in `parent`'s frame); the last link carries `shapes`.
    fn hinges(
        &mut self,
        parent: usize,
        anchor: Vector,
        joints: &[(&'static str, Vector, [f32; 2], f32, Class)],
        shapes: Vec<ShapeDef>,
    ) -> usize {
        let mut p = parent;
        for (k, &(name, axis, range, gear, Class(damping, stiffness))) in joints.iter().enumerate() {
            let last = k + 1 == joints.len();
            self.links.push(LinkDef {
                name,
                parent: Some(p),
                anchor: if k == 0 { anchor } else { Vector::ZERO },
                joint: JointDef::Hinge { axis, range: deg(range) },
                shapes: if last { shapes.clone() } else { vec![] },
                mass: LinkMass::FromShapes,
                damping,
                armature: ARMATURE,
                spring: stiffness,
            });
            p = self.links.len() - 1;
            self.actuators.push(ActuatorDef { name, link: p, gear });
        }
        p
    }
}

/// The humanoid definition.
pub fn definition() -> WalkerDef {
    let cap = |a: Vector, b: Vector, radius: f32| ShapeDef::Capsule { a, b, radius };
    let mut b = Builder {
        links: vec![LinkDef {
            name: "torso",
            parent: None,
            anchor: Vector::ZERO,
            joint: JointDef::FreeRoot,
            shapes: vec![
                cap(v(0.0, -0.07, 0.0), v(0.0, 0.07, 0.0), 0.07),
                ShapeDef::Ball { center: v(0.0, 0.0, 0.19), radius: 0.09 },
                cap(v(-0.01, -0.06, -0.12), v(-0.01, 0.06, -0.12), 0.06),
            ],
            mass: LinkMass::FromShapes,
            damping: 0.0,
            armature: 0.0,
            spring: 0.0,
        }],
        actuators: vec![],
    };
    b.hinges(
        0,
        v(-0.01, 0.0, -0.26),
        &[("abdomen_z", Vector::Z, [-45.0, 45.0], 40.0, BIG_STIFF), ("abdomen_y", Vector::Y, [-75.0, 30.0], 40.0, BIG)],
        vec![cap(v(0.0, -0.06, 0.0), v(0.0, 0.06, 0.0), 0.06)],
    );
    let lwaist = b.links.len() - 1;
    let pelvis = b.hinges(
        lwaist,
        v(0.0, 0.0, -0.165),
        &[("abdomen_x", Vector::X, [-35.0, 35.0], 40.0, BIG)],
        vec![cap(v(-0.02, -0.07, 0.0), v(-0.02, 0.07, 0.0), 0.09)],
    );
    let mut end_effectors = Vec::new();
    for (side, s) in [("right", -1.0f32), ("left", 1.0f32)] {
        let name = |j: &str| -> &'static str { Box::leak(format!("{side}_{j}").into_boxed_str()) };
        // Mirror the x/z hip ranges for the left leg (suite uses mirrored axes; same motion).
        let mirror = |r: [f32; 2]| if s > 0.0 { [-r[1], -r[0]] } else { r };
        let thigh = b.hinges(
            pelvis,
            v(0.0, 0.1 * s, -0.04),
            &[
                (name("hip_x"), Vector::X, mirror([-25.0, 5.0]), 40.0, BIG),
                (name("hip_z"), Vector::Z, mirror([-60.0, 35.0]), 40.0, BIG),
                (name("hip_y"), Vector::Y, [-110.0, 20.0], 120.0, BIG_STIFF),
            ],
            vec![cap(v(0.0, 0.0, 0.0), v(0.0, -0.01 * s, -0.34), 0.06)],
        );
        let shin = b.hinges(
            thigh,
            v(0.0, -0.01 * s, -0.403),
            &[(name("knee"), Vector::Y, [-160.0, -2.0], 80.0, BODY)],
            vec![cap(v(0.0, 0.0, 0.0), v(0.0, 0.0, -0.3), 0.049)],
        );
        let foot = b.hinges(
            shin,
            v(0.0, 0.0, -0.39),
            &[
                (name("ankle_y"), Vector::Y, [-50.0, 50.0], 20.0, Class(0.2, 6.0)),
                (name("ankle_x"), Vector::X, [-50.0, 50.0], 20.0, Class(0.2, 3.0)),
            ],
            vec![
                cap(v(-0.07, -0.02 * s, -0.03), v(0.14, -0.02 * s, -0.03), 0.027),
                cap(v(-0.07, 0.02 * s, -0.03), v(0.14, 0.02 * s, -0.03), 0.027),
            ],
        );
        end_effectors.push((foot, v(0.0, 0.0, -0.03)));
        let upper = b.hinges(
            0,
            v(0.0, 0.17 * s, 0.06),
            &[
                (name("shoulder1"), v(2.0, 1.0 * s, 1.0), [-85.0, 60.0], 20.0, BODY),
                (name("shoulder2"), v(0.0, -s, 1.0), [-85.0, 60.0], 20.0, BODY),
            ],
            vec![cap(v(0.0, 0.0, 0.0), v(0.16, 0.16 * s, -0.16), 0.04)],
        );
        let hand = b.hinges(
            upper,
            v(0.18, 0.18 * s, -0.18),
            &[(name("elbow"), v(0.0, -s, 1.0), [-90.0, 50.0], 40.0, Class(0.2, 0.0))],
            vec![
                cap(v(0.01, 0.01 * s, 0.01), v(0.17, 0.17 * s, 0.17), 0.031),
                ShapeDef::Ball { center: v(0.18, 0.18 * s, 0.18), radius: 0.04 },
            ],
        );
        end_effectors.push((hand, v(0.18, 0.18 * s, 0.18)));
    }
    WalkerDef {
        name: "humanoid",
        spec_version: 2,
        links: b.links,
        actuators: b.actuators,
        frame_link: 0,
        end_effectors,
        spawn_height: 1.4,
        density: 1000.0,
        intermediate_mass: 0.05,
        // The suite's limits: MuJoCo's default `solref` 0.02 s at `solimplimit` dmax 0.99. At
        // 0.0198 s a knee overshot by 0.65 rad under random actions, more than the suite's 0.54
        // (elbow); calibrated to 0.012 s, which stays within it.
        limit_time_constant: Some(0.012),
        friction: 1.0,
        fall: FallRule::HeadBelow { link: 0, offset: v(0.0, 0.0, 0.19), min_height: 0.9 },
    }
}
