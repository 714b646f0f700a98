//! How a collider looks to the camera, kept in the collider's `user_data` so that drawing needs
//! nothing beside the physics scene: a painted RGB colour, the ground's checkerboard, or hidden
//! (an eaten apple). Arenas, props and the world paint colliders with it; the camera
//! (`camera.rs`) and the replay viewer's scene (`scene.rs`) read it. A module of its own so that
//! the world and the camera, which both need it, do not need each other for it.

use rapier3d::prelude::{Collider, ColliderBuilder};

/// `user_data` layout: bits 0–23 RGB, bit 24 "painted", bit 25 "ground" (checkerboard),
/// bit 26 "hidden" (not drawn: an eaten apple).
const PAINTED: u128 = 1 << 24;
const GROUND_BIT: u128 = 1 << 25;
const HIDDEN: u128 = 1 << 26;

/// A collider builder painted `rgb` for the camera.
pub fn paint(builder: ColliderBuilder, rgb: [u8; 3]) -> ColliderBuilder {
    builder.user_data(PAINTED | (u128::from(rgb[0]) << 16) | (u128::from(rgb[1]) << 8) | u128::from(rgb[2]))
}

/// Marks a collider builder as the ground (drawn as a checkerboard).
pub fn ground(builder: ColliderBuilder) -> ColliderBuilder {
    builder.user_data(GROUND_BIT)
}

/// Hides (or shows again) a collider from the camera, e.g. an apple once eaten.
pub fn set_hidden(collider: &mut Collider, hidden: bool) {
    let data = collider.user_data;
    collider.user_data = if hidden { data | HIDDEN } else { data & !HIDDEN };
}

/// True for a collider the camera does not draw.
pub fn is_hidden(collider: &Collider) -> bool {
    collider.user_data & HIDDEN != 0
}

/// True for the ground (drawn as a checkerboard).
pub fn is_ground(collider: &Collider) -> bool {
    collider.user_data & GROUND_BIT != 0
}

/// The painted colour of a collider, if an arena or prop gave it one.
pub fn painted(collider: &Collider) -> Option<[u8; 3]> {
    let data = collider.user_data;
    (data & PAINTED != 0).then_some([(data >> 16) as u8, (data >> 8) as u8, data as u8])
}
