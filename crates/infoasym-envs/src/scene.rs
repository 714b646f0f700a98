//! What a viewer draws: every collider of the world as its shape (sphere, capsule, box) with its
//! role (static geometry, walker, prop), and every collider's world pose. Read from rapier's
//! collider set, so a new walker, arena or prop needs nothing here to be seen.

use crate::world::{GROUP_PROP, GROUP_STATIC, GROUP_VISUAL, GROUP_WALKER, World};
use serde::{Deserialize, Serialize};

/// What a collider is part of (the viewer colours by it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Ground and walls.
    Static,
    /// A walker body.
    Walker,
    /// A movable prop (the box).
    Prop,
    /// A visual-only marker (an apple): seen, never collided with.
    Marker,
}

/// A collider's shape in its own frame, metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Shape {
    /// A sphere.
    Sphere {
        /// Radius.
        radius: f32,
    },
    /// A capsule: the points within `radius` of the segment `a`–`b`.
    Capsule {
        /// One end of the segment.
        a: [f32; 3],
        /// The other end.
        b: [f32; 3],
        /// Radius.
        radius: f32,
    },
    /// A box.
    Cuboid {
        /// Half extents along x, y, z.
        half: [f32; 3],
    },
    /// A shape the viewer has no primitive for, drawn as a small marker.
    Other,
}

/// One collider: shape and role, in the order [`poses`] lists their poses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneShape {
    /// The shape.
    pub shape: Shape,
    /// Its role.
    pub role: Role,
    /// The colour the arena or prop painted it (the camera's), if any; viewers colour the rest
    /// by role.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub colour: Option<[u8; 3]>,
}

/// Every collider's shape, in collider-set order.
pub fn shapes(world: &World) -> Vec<SceneShape> {
    world
        .physics
        .colliders
        .iter()
        .map(|(_, c)| {
            let s = c.shape();
            let shape = if let Some(ball) = s.as_ball() {
                Shape::Sphere { radius: ball.radius }
            } else if let Some(cap) = s.as_capsule() {
                let (a, b) = (cap.segment.a, cap.segment.b);
                Shape::Capsule { a: [a.x, a.y, a.z], b: [b.x, b.y, b.z], radius: cap.radius }
            } else if let Some(cub) = s.as_cuboid() {
                let h = cub.half_extents;
                Shape::Cuboid { half: [h.x, h.y, h.z] }
            } else {
                Shape::Other
            };
            let groups = c.collision_groups().memberships;
            let role = if groups.contains(GROUP_WALKER) {
                Role::Walker
            } else if groups.contains(GROUP_PROP) {
                Role::Prop
            } else if groups.contains(GROUP_VISUAL) {
                Role::Marker
            } else {
                debug_assert!(groups.contains(GROUP_STATIC) || groups.is_empty());
                Role::Static
            };
            SceneShape { shape, role, colour: crate::appearance::painted(c) }
        })
        .collect()
}

/// Every collider's world pose `[x, y, z, qx, qy, qz, qw]`, in collider-set order.
pub fn poses(world: &World) -> Vec<[f32; 7]> {
    world
        .physics
        .colliders
        .iter()
        .map(|(_, c)| {
            let p = c.position();
            let (t, q) = (p.translation, p.rotation);
            [t.x, t.y, t.z, q.x, q.y, q.z, q.w]
        })
        .collect()
}
