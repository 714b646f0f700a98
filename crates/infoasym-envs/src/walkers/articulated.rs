//! The generic walker runtime: builds a [`WalkerDef`] into rapier multibodies, applies torques
//! and reads proprioception.

use super::body_tree::{FallRule, JointDef, LinkMass, ShapeDef, WalkerDef};
use crate::tasks::{ObsField, StepContext};
use crate::world::{World, walker_groups};
use rapier3d::prelude::*;

/// The `proprio` group of a walker with definition `def`: each field's name, width and values
/// declared once (the layout networks are checked against comes from the same list). The values
/// are read from the context's walker; `control_dt` differentiates the frame velocity for the
/// accelerometer, which reads gravity only on the first observation after a reset. Call
/// [`Walker::remember_velocity`] after writing the group.
pub fn proprio_group(def: &WalkerDef, control_dt: f32) -> Vec<ObsField<'static>> {
    let n = def.actuators.len();
    let joints = |velocity: bool| {
        move |ctx: &StepContext<'_>, out: &mut Vec<f32>| {
            let w = ctx.walker;
            for act in &w.def.actuators {
                let (q, qd) = w.joint_state(ctx.world, act.link);
                out.push(if velocity { qd } else { q });
            }
        }
    };
    // The frame's inverse rotation, body-frame vectors of the frame link.
    let inv = |ctx: &StepContext<'_>| ctx.frame().rotation.inverse();
    let frame_body = |ctx: &StepContext<'_>| {
        let w = ctx.walker;
        let rb = &ctx.world.physics.bodies[w.bodies[w.def.frame_link]];
        (rb.linvel(), rb.angvel())
    };
    let push = |out: &mut Vec<f32>, v: Vector| out.extend_from_slice(&[v.x, v.y, v.z]);
    vec![
        ObsField::new("joints_pos", n, joints(false)),
        ObsField::new("joints_vel", n, joints(true)),
        ObsField::new("body_height", 1, |ctx, out| out.push(ctx.frame().translation.z)),
        ObsField::new("end_effectors_pos", 3 * def.end_effectors.len(), move |ctx, out| {
            let (w, frame) = (ctx.walker, ctx.frame());
            for &(link, point) in &w.def.end_effectors {
                let p = ctx.world.physics.bodies[w.bodies[link]].position().transform_point(point);
                push(out, inv(ctx) * (p - frame.translation));
            }
        }),
        ObsField::new("world_zaxis", 3, move |ctx, out| push(out, inv(ctx) * Vector::Z)),
        ObsField::new("sensors_velocimeter", 3, move |ctx, out| push(out, inv(ctx) * frame_body(ctx).0)),
        ObsField::new("sensors_gyro", 3, move |ctx, out| push(out, inv(ctx) * frame_body(ctx).1)),
        ObsField::new("sensors_accelerometer", 3, move |ctx, out| {
            let v = frame_body(ctx).0;
            let accel = match ctx.walker.prev_velocity {
                Some(prev) => (v - prev) / control_dt,
                None => Vector::ZERO,
            };
            push(out, inv(ctx) * (accel - ctx.world.physics.gravity));
        }),
    ]
}

/// A walker instantiated in a [`World`].
pub struct Walker {
    def: WalkerDef,
    bodies: Vec<RigidBodyHandle>,
    joints: Vec<Option<MultibodyJointHandle>>,
    /// World-frame linear velocity of the frame link at the previous control step.
    prev_velocity: Option<Vector>,
}

/// Speed (m/s or rad/s) above which the state is considered a physics blow-up.
const RUNAWAY_SPEED: f32 = 500.0;
/// Distance from the origin (m) beyond which the state is considered a blow-up.
const RUNAWAY_DISTANCE: f32 = 1.0e4;

impl Walker {
    /// Builds the walker with its root at `spawn` (rest pose, joints at 0).
    pub fn build(def: &WalkerDef, world: &mut World, spawn: Pose) -> Walker {
        let n = def.links.len();
        let mut rest = vec![Vector::ZERO; n];
        let mut bodies = Vec::with_capacity(n);
        let mut joints = vec![None; n];
        // Soft limits as rapier's constraint spring: natural frequency 1 / (2π τ), damping ratio 1.
        let limit_softness = def.limit_time_constant.map(|tau| SpringCoefficients {
            natural_frequency: 1.0 / (2.0 * std::f32::consts::PI * tau),
            damping_ratio: 1.0,
        });
        for (i, link) in def.links.iter().enumerate() {
            rest[i] = match link.parent {
                Some(p) => rest[p] + link.anchor,
                None => link.anchor,
            };
            let pose = spawn * Pose::from_translation(rest[i]);
            let builder = match link.joint {
                JointDef::FixedRoot => RigidBodyBuilder::fixed(),
                _ => RigidBodyBuilder::dynamic().can_sleep(false),
            }
            .pose(pose);
            let fixed = matches!(link.joint, JointDef::FixedRoot);
            let mut densities = vec![def.density; link.shapes.len()];
            let builder = match &link.mass {
                _ if fixed => builder,
                _ if link.shapes.is_empty() => {
                    let m = def.intermediate_mass;
                    builder.additional_mass_properties(MassProperties::new(Vector::ZERO, m, Vector::splat(m * 1e-2)))
                }
                LinkMass::FromShapes => builder,
                LinkMass::Densities(d) => {
                    densities.iter_mut().zip(d).for_each(|(out, &d)| *out = d);
                    builder
                }
                &LinkMass::Explicit { center, mass, inertia } => {
                    densities.fill(0.0);
                    builder.additional_mass_properties(MassProperties::new(center, mass, inertia))
                }
            };
            let body = world.physics.bodies.insert(builder);
            for (shape, &density) in link.shapes.iter().zip(&densities) {
                let coll = match *shape {
                    ShapeDef::Ball { center, radius } => ColliderBuilder::ball(radius).translation(center),
                    ShapeDef::Capsule { a, b, radius } => ColliderBuilder::capsule_from_endpoints(a, b, radius),
                }
                .density(density)
                .friction(def.friction)
                .collision_groups(walker_groups());
                let (b, c) = (&mut world.physics.bodies, &mut world.physics.colliders);
                c.insert_with_parent(coll, body, b);
            }
            bodies.push(body);
            if let Some(p) = link.parent {
                let joint: GenericJoint = match link.joint {
                    JointDef::Hinge { axis, range } => {
                        let mut j = RevoluteJointBuilder::new(axis.normalize())
                            .local_anchor1(link.anchor)
                            .local_anchor2(Vector::ZERO)
                            .contacts_enabled(false);
                        if let Some(r) = range {
                            j = j.limits(r);
                            if let Some(softness) = limit_softness {
                                j = j.softness(softness);
                            }
                        }
                        j.build().into()
                    }
                    JointDef::Slide { axis, range } => {
                        let mut j = PrismaticJointBuilder::new(axis.normalize())
                            .local_anchor1(link.anchor)
                            .local_anchor2(Vector::ZERO)
                            .contacts_enabled(false);
                        if let Some(r) = range {
                            j = j.limits(r);
                            if let Some(softness) = limit_softness {
                                j = j.softness(softness);
                            }
                        }
                        j.build().into()
                    }
                    JointDef::FreeRoot | JointDef::FixedRoot => continue,
                };
                joints[i] = world.physics.multibody_joints.insert(bodies[p], body, joint, true);
            }
        }
        for (i, link) in def.links.iter().enumerate() {
            if let Some(h) = joints[i]
                && let Some((mb, id)) = world.physics.multibody_joints.get_mut(h)
                && let Some(dof) = mb.link(id).map(|l| l.assembly_id())
            {
                mb.damping_mut()[dof] = link.damping;
                mb.armature_mut()[dof] = link.armature;
                if link.spring > 0.0
                    && let Some(l) = mb.link_mut(id)
                {
                    // Spatial axis index: the joint's free axis is local X (linear 0, angular 3).
                    let axis = if matches!(link.joint, JointDef::Slide { .. }) { 0 } else { 3 };
                    l.joint.set_spring(axis, link.spring, 0.0);
                }
            }
        }
        Walker { def: def.clone(), bodies, joints, prev_velocity: None }
    }

    /// The definition this walker was built from.
    pub fn def(&self) -> &WalkerDef {
        &self.def
    }

    /// Rigid body of link `i`.
    pub fn body(&self, i: usize) -> RigidBodyHandle {
        self.bodies[i]
    }

    /// Replaces the actuator inputs: `action` ∈ [-1, 1]^n (already validated), scaled by gear.
    /// Torques are applied equal and opposite to child and parent, i.e. as pure joint torques.
    pub fn apply_action(&self, world: &mut World, action: &[f32]) {
        let bodies = &mut world.physics.bodies;
        for &h in &self.bodies {
            if let Some(rb) = bodies.get_mut(h) {
                rb.reset_forces(false);
                rb.reset_torques(false);
            }
        }
        for (act, &u) in self.def.actuators.iter().zip(action) {
            let link = &self.def.links[act.link];
            let Some(parent) = link.parent else { continue };
            let (child_h, parent_h) = (self.bodies[act.link], self.bodies[parent]);
            let rot = *bodies[parent_h].rotation();
            match link.joint {
                JointDef::Hinge { axis, .. } => {
                    let t = rot * axis.normalize() * (u * act.gear);
                    bodies[child_h].add_torque(t, true);
                    bodies[parent_h].add_torque(-t, true);
                }
                JointDef::Slide { axis, .. } => {
                    let f = rot * axis.normalize() * (u * act.gear);
                    bodies[child_h].add_force(f, true);
                    bodies[parent_h].add_force(-f, true);
                }
                JointDef::FreeRoot | JointDef::FixedRoot => {}
            }
        }
    }

    /// Position and velocity of the joint of link `i` (radians or metres).
    pub fn joint_state(&self, world: &World, i: usize) -> (f32, f32) {
        let Some(h) = self.joints[i] else { return (0.0, 0.0) };
        let Some((mb, id)) = world.physics.multibody_joints.get(h) else { return (0.0, 0.0) };
        let Some(link) = mb.link(id) else { return (0.0, 0.0) };
        let coords = link.joint().coords();
        let q = match self.def.links[i].joint {
            JointDef::Slide { .. } => coords[0],
            _ => coords[3],
        };
        let qd = mb.joint_velocity(link).get(0).copied().unwrap_or(0.0);
        (q, qd)
    }

    /// World pose of the egocentric frame link.
    pub fn frame_pose(&self, world: &World) -> Pose {
        *world.physics.bodies[self.bodies[self.def.frame_link]].position()
    }

    /// World position of the frame link.
    pub fn position(&self, world: &World) -> Vector {
        self.frame_pose(world).translation
    }

    /// World linear velocity of the frame link.
    pub fn velocity(&self, world: &World) -> Vector {
        world.physics.bodies[self.bodies[self.def.frame_link]].linvel()
    }

    /// World positions of every collider-carrying link origin (for contact-free distance tests).
    pub fn link_positions(&self, world: &World) -> Vec<Vector> {
        self.bodies.iter().map(|&h| world.physics.bodies[h].translation()).collect()
    }

    /// Remembers the frame link's velocity for the next observation's accelerometer.
    pub fn remember_velocity(&mut self, world: &World) {
        self.prev_velocity = Some(self.velocity(world));
    }

    /// True when the fall rule fires (a termination).
    pub fn fallen(&self, world: &World) -> bool {
        match self.def.fall {
            FallRule::Never => false,
            FallRule::TiltOver90 => (self.frame_pose(world).rotation * Vector::Z).z < 0.0,
            FallRule::HeadBelow { link, offset, min_height } => {
                world.physics.bodies[self.bodies[link]].position().transform_point(offset).z < min_height
            }
        }
    }

    /// True when a link other than a foot (an end-effector link) touches static geometry:
    /// dm_control's `GoToTarget` ends the episode on such a "disallowed contact" (for the ant,
    /// the torso, a leg stub or an upper leg on the floor).
    pub fn non_foot_ground_contact(&self, world: &World) -> bool {
        let feet: Vec<usize> = self.def.end_effectors.iter().map(|&(link, _)| link).collect();
        let (bodies, colliders) = (&world.physics.bodies, &world.physics.colliders);
        self.bodies.iter().enumerate().filter(|(i, _)| !feet.contains(i)).any(|(_, &h)| {
            bodies[h].colliders().iter().any(|&c| {
                world.physics.narrow_phase.contact_pairs_with(c).any(|pair| {
                    let other = if pair.collider1 == c { pair.collider2 } else { pair.collider1 };
                    colliders.get(other).is_some_and(|o| o.parent().is_none()) && pair.has_any_active_contact()
                })
            })
        })
    }

    /// True when any body's state is non-finite or runaway (a physics blow-up).
    pub fn blown_up(&self, world: &World) -> bool {
        self.bodies.iter().any(|&h| {
            let rb = &world.physics.bodies[h];
            let (t, v, w) = (rb.translation(), rb.linvel(), rb.angvel());
            !(t.is_finite() && v.is_finite() && w.is_finite())
                || t.length() > RUNAWAY_DISTANCE
                || v.length() > RUNAWAY_SPEED
                || w.length() > RUNAWAY_SPEED
        })
    }

    /// Total mass of the walker (kg), for sizing props and tests.
    pub fn mass(&self, world: &World) -> f32 {
        self.bodies.iter().map(|&h| world.physics.bodies[h].mass()).sum()
    }
}
