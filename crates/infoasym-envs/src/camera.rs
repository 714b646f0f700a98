//! The egocentric camera: an RGB (optionally depth) image the walker carries, made by casting one
//! ray per pixel through rapier's query pipeline against the scene's colliders — no GPU, no
//! OpenGL, deterministic (dm_control mounts an `egocentric_camera` on the ant's torso and the
//! jumping ball's head; its images are 64 × 64).
//!
//! The camera looks along the mount frame's +x with +z up (the walker's egocentric frame,
//! tilted down by `tilt`). Pixel (row r, column c) looks through the centre of its cell on the
//! image plane; `fov` is the vertical field of view (equal to the horizontal one for a square
//! image, as dm_control's `fovy`). Every pixel value is an integer 0–255 (stored as bytes in
//! replay): colour × a Lambert term for a fixed light, the sky's colour where nothing is hit
//! within `far` metres, and, with `depth = true`, a fourth channel `255 · min(d, far) / far`.
//!
//! What it sees: every collider except the walker's own bodies (dm_control hides the walker's
//! invisible geoms; here the whole walker, which keeps the legs out of the view), each drawn in
//! the colour its arena or prop painted it ([`crate::appearance::paint`]) or its role's colour; the ground is a
//! checkerboard of 1 m squares so that motion is visible.

use crate::EnvError;
pub use crate::appearance::{ground, paint, painted, set_hidden};
use crate::appearance::{is_ground, is_hidden};
use crate::checks::Checks;
use crate::walkers::WalkerKind;
use crate::world::{GROUP_PROP, GROUP_STATIC, GROUP_VISUAL, GROUP_WALKER, World};
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

/// The `[camera]` table of a task file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraConfig {
    /// Image width in pixels (dm_control: 64).
    pub width: usize,
    /// Image height in pixels (dm_control: 64).
    pub height: usize,
    /// Vertical field of view in degrees (default: the walker's, 80 ball / 90 quadruped).
    pub fov: Option<f32>,
    /// Mount position in the walker's egocentric frame, metres (default: the walker's).
    pub position: Option<[f32; 3]>,
    /// Downward tilt in degrees (default: the walker's).
    pub tilt: Option<f32>,
    /// Adds a depth channel.
    pub depth: bool,
    /// Farthest visible distance, metres (also the depth channel's full scale).
    pub far: f32,
}

impl Default for CameraConfig {
    fn default() -> Self {
        CameraConfig { width: 64, height: 64, fov: None, position: None, tilt: None, depth: false, far: 20.0 }
    }
}

/// Where a walker carries its camera by default: `(position in the frame, tilt°, fov°)`.
/// Jumping ball: dm_control's head camera, 0.3 m above our head frame, 5.7° down, fovy 80.
/// Quadruped: the ant's torso camera at (0.25, 0, 0.11), looking ahead, fovy 90.
/// Humanoid: at the head (the frame is the torso), 10° down, fovy 80.
fn default_mount(walker: WalkerKind) -> ([f32; 3], f32, f32) {
    match walker {
        WalkerKind::JumpingBall => ([0.0, 0.0, 0.3], 5.7, 80.0),
        WalkerKind::Quadruped => ([0.25, 0.0, 0.11], 0.0, 90.0),
        WalkerKind::Humanoid => ([0.1, 0.0, 0.45], 10.0, 80.0),
    }
}

impl CameraConfig {
    /// Range checks; errors name the field (`camera.width`).
    pub fn validate(&self, check: &Checks<'_>) -> Result<(), EnvError> {
        for (field, v) in [("camera.width", self.width), ("camera.height", self.height)] {
            if !(1..=512).contains(&v) {
                return Err(check.invalid(field, format!("must be in 1..=512 pixels, got {v}")));
            }
        }
        if let Some(fov) = self.fov
            && !(fov > 1.0 && fov < 179.0)
        {
            return Err(check.invalid("camera.fov", format!("{fov}° must be in (1, 179)")));
        }
        if let Some(tilt) = self.tilt
            && !(-90.0..=90.0).contains(&tilt)
        {
            return Err(check.invalid("camera.tilt", format!("{tilt}° must be in [-90, 90]")));
        }
        if let Some(p) = self.position
            && p.iter().any(|v| !v.is_finite())
        {
            return Err(check.invalid("camera.position", format!("{p:?} must be finite")));
        }
        check.positive("camera.far", self.far)
    }

    /// Channels per pixel: RGB, and depth when enabled.
    pub fn channels(&self) -> usize {
        if self.depth { 4 } else { 3 }
    }

    /// The image's shape.
    pub fn shape(&self) -> infoasym_spec::ImageShape {
        infoasym_spec::ImageShape { height: self.height, width: self.width, channels: self.channels() }
    }
}

/// Colour of what no ray hits.
pub const SKY: [u8; 3] = [150, 190, 230];
/// The two ground squares.
const GROUND: [[u8; 3]; 2] = [[92, 104, 116], [128, 140, 152]];
/// Walls and other static geometry nobody painted.
const STATIC: [u8; 3] = [200, 200, 200];
/// Props nobody painted (the box).
const PROP: [u8; 3] = [140, 86, 75];
/// Markers nobody painted.
const MARKER: [u8; 3] = [40, 170, 60];
/// Unit direction towards the light.
const LIGHT: [f32; 3] = [0.267, 0.178, 0.947];

/// The colour a collider is drawn in at world point `p`.
pub fn colour_of(collider: &Collider, p: Vector) -> [u8; 3] {
    if is_ground(collider) {
        return GROUND[((p.x.floor() as i64 + p.y.floor() as i64).rem_euclid(2)) as usize];
    }
    if let Some(rgb) = painted(collider) {
        return rgb;
    }
    let groups = collider.collision_groups().memberships;
    if groups.contains(GROUP_PROP) {
        PROP
    } else if groups.contains(GROUP_VISUAL) {
        MARKER
    } else {
        debug_assert!(groups.contains(GROUP_STATIC) || groups.is_empty() || groups.contains(GROUP_WALKER));
        STATIC
    }
}

/// A camera mounted on a walker, with its per-pixel ray directions in the mount frame.
#[derive(Debug, Clone)]
pub struct EgocentricCamera {
    config: CameraConfig,
    mount: Pose,
    /// Unit directions, row-major, in the mount frame (before the walker's rotation).
    rays: Vec<Vector>,
}

impl EgocentricCamera {
    /// The camera `config` describes, on `walker` (its defaults fill unset fields).
    pub fn new(config: &CameraConfig, walker: WalkerKind) -> Self {
        let (position, tilt, fov) = default_mount(walker);
        let position = config.position.unwrap_or(position);
        let tilt = config.tilt.unwrap_or(tilt).to_radians();
        let fov = config.fov.unwrap_or(fov).to_radians();
        // Tilting down is a rotation about +y by +tilt (x turns towards −z).
        let mount = Pose::new(Vector::new(position[0], position[1], position[2]), Vector::new(0.0, tilt, 0.0));
        let (w, h) = (config.width as f32, config.height as f32);
        let half = (fov / 2.0).tan();
        let mut rays = Vec::with_capacity(config.width * config.height);
        for r in 0..config.height {
            for c in 0..config.width {
                // Image plane at x = 1: columns run right (−y), rows run down (−z).
                let u = ((c as f32 + 0.5) / w * 2.0 - 1.0) * half * (w / h);
                let v = (1.0 - (r as f32 + 0.5) / h * 2.0) * half;
                rays.push(Vector::new(1.0, -u, v).normalize());
            }
        }
        EgocentricCamera { config: *config, mount, rays }
    }

    /// The configuration, with the walker's defaults not yet filled in.
    pub fn config(&self) -> &CameraConfig {
        &self.config
    }

    /// The camera's world pose, given the walker's egocentric frame.
    pub fn pose(&self, frame: &Pose) -> Pose {
        *frame * self.mount
    }

    /// Appends the image (HWC, values 0–255) seen from the walker frame `frame` to `out`.
    ///
    /// The world's broad phase must be current (rapier refreshes it at every step; after
    /// building a world, call `detect_collisions` once), or newly added colliders are missed.
    pub fn render(&self, world: &World, frame: &Pose, out: &mut Vec<f32>) {
        let pose = self.pose(frame);
        let not_walker =
            |_: ColliderHandle, c: &Collider| !c.collision_groups().memberships.contains(GROUP_WALKER) && !is_hidden(c);
        let filter = QueryFilter { predicate: Some(&not_walker), ..QueryFilter::default() };
        let query = world.physics.query_pipeline_with_filter(filter);
        let far = self.config.far;
        let light = Vector::new(LIGHT[0], LIGHT[1], LIGHT[2]);
        for d in &self.rays {
            let dir = pose.rotation * *d;
            let ray = Ray::new(pose.translation, dir);
            match query.cast_ray_and_get_normal(&ray, far, true) {
                Some((handle, hit)) => {
                    let p = pose.translation + dir * hit.time_of_impact;
                    let colour = world.physics.colliders.get(handle).map_or(STATIC, |c| colour_of(c, p));
                    // A two-sided Lambert term: a ray starting inside a shape sees it lit.
                    let shade = 0.55 + 0.45 * hit.normal.dot(light).abs();
                    out.extend(colour.iter().map(|&v| (f32::from(v) * shade).round().min(255.0)));
                    if self.config.depth {
                        out.push((255.0 * hit.time_of_impact / far).round().min(255.0));
                    }
                }
                None => {
                    out.extend(SKY.iter().map(|&v| f32::from(v)));
                    if self.config.depth {
                        out.push(255.0);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::PhysicsSettings;

    const RED: [u8; 3] = [220, 40, 40];

    /// A world with the ground and one red wall whose near face is at x = 3, 1 m tall, spanning
    /// y ∈ [−0.5, 0.5]; its broad phase refreshed.
    fn world_with_wall() -> World {
        let mut world = World::new(PhysicsSettings { dt: 0.005, solver_iterations: 1, pgs_iterations: 4 });
        world.add_ground(1.0);
        world.add_painted_box(Vector::new(3.1, 0.0, 0.5), Vector::new(0.1, 0.5, 0.5), 0.7, RED);
        world.refresh_queries();
        world
    }

    fn camera(width: usize, depth: bool) -> EgocentricCamera {
        let config = CameraConfig {
            width,
            height: width,
            fov: Some(60.0),
            position: Some([0.0, 0.0, 0.0]),
            tilt: Some(0.0),
            depth,
            far: 20.0,
        };
        EgocentricCamera::new(&config, WalkerKind::Quadruped)
    }

    fn pixel(image: &[f32], width: usize, channels: usize, row: usize, col: usize) -> &[f32] {
        let at = (row * width + col) * channels;
        &image[at..at + channels]
    }

    #[test]
    fn a_wall_of_known_colour_and_distance_gives_its_pixels_and_depth() {
        let world = world_with_wall();
        let cam = camera(9, true);
        let frame = Pose::from_translation(Vector::new(0.0, 0.0, 0.5));
        let mut image = Vec::new();
        cam.render(&world, &frame, &mut image);
        assert_eq!(image.len(), 9 * 9 * 4);
        // The centre pixel looks straight down +x at the wall's face (normal −x).
        let shade = 0.55 + 0.45 * LIGHT[0];
        let expected: Vec<f32> = RED.iter().map(|&v| (f32::from(v) * shade).round()).collect();
        let centre = pixel(&image, 9, 4, 4, 4);
        assert_eq!(&centre[..3], &expected[..], "wall colour × its Lambert term");
        assert_eq!(centre[3], (255.0f32 * 3.0 / 20.0).round(), "depth: 3 m of a 20 m scale");
        // The top row (30° up) passes over the 1 m wall: sky, at full depth.
        assert_eq!(pixel(&image, 9, 4, 0, 4), &[150.0, 190.0, 230.0, 255.0]);
        // The bottom row's centre (27° down from 0.5 m high) meets the ground 1.1 m away.
        let ground = pixel(&image, 9, 4, 8, 4);
        assert!(
            GROUND.iter().any(|g| g
                .iter()
                .zip(&ground[..3])
                .all(|(&a, &b)| (f32::from(a) * (0.55 + 0.45 * LIGHT[2])).round() == b)),
            "{ground:?}"
        );
        let down = (8.5f32 / 9.0 * 2.0 - 1.0) * 30f32.to_radians().tan();
        let distance = 0.5 * (1.0 + down * down).sqrt() / down;
        assert_eq!(ground[3], (255.0 * distance / 20.0).round(), "ground depth at {distance} m");
        // Every value is an integer in 0..=255 (stored as bytes in replay).
        assert!(image.iter().all(|v| v.fract() == 0.0 && (0.0..=255.0).contains(v)));
    }

    #[test]
    fn the_image_moves_as_the_walker_turns() {
        let world = world_with_wall();
        let cam = camera(33, false);
        let red_columns = |yaw: f32| -> Vec<usize> {
            let frame = Pose::new(Vector::new(0.0, 0.0, 0.5), Vector::new(0.0, 0.0, yaw));
            let mut image = Vec::new();
            cam.render(&world, &frame, &mut image);
            (0..33)
                .filter(|&c| pixel(&image, 33, 3, 16, c)[1] < 40.0 && pixel(&image, 33, 3, 16, c)[0] > 100.0)
                .collect()
        };
        let ahead = red_columns(0.0);
        let turned_left = red_columns(0.2);
        let turned_right = red_columns(-0.2);
        assert!(!ahead.is_empty() && ahead.contains(&16), "the wall is in the middle: {ahead:?}");
        let mean = |v: &[usize]| v.iter().sum::<usize>() as f32 / v.len().max(1) as f32;
        assert!(mean(&turned_left) > mean(&ahead) + 3.0, "turning left moves the wall right: {turned_left:?}");
        assert!(mean(&turned_right) < mean(&ahead) - 3.0, "turning right moves it left: {turned_right:?}");
        // Deterministic: the same pose renders the same image.
        assert_eq!(red_columns(0.2), turned_left);
    }

    #[test]
    fn a_walker_between_the_camera_and_the_wall_is_not_drawn_and_a_box_in_its_place_is() {
        // A quadruped stands across the line of sight 1.5 m ahead, its body filling the centre
        // of the view; the filter skips every collider of the walker group, so the centre pixel
        // still shows the red wall behind it.
        let mut world = world_with_wall();
        let def = crate::walkers::definition(WalkerKind::Quadruped);
        let spawn = Pose::new(Vector::new(1.5, 0.0, 0.0), Vector::new(0.0, 0.0, std::f32::consts::FRAC_PI_2));
        let _walker = crate::walkers::Walker::build(&def, &mut world, spawn);
        world.refresh_queries();
        // The camera just below the top of the walker's body (found by a ray straight down onto
        // it that sees only walker colliders), looking at it.
        let only_walker = |_: ColliderHandle, c: &Collider| c.collision_groups().memberships.contains(GROUP_WALKER);
        let down = rapier3d::prelude::Ray::new(Vector::new(1.5, 0.0, 3.0), Vector::new(0.0, 0.0, -1.0));
        let walker_only = world
            .physics
            .query_pipeline_with_filter(QueryFilter { predicate: Some(&only_walker), ..QueryFilter::default() });
        let (_, from_above) = walker_only.cast_ray(&down, 3.0, true).expect("the walker stands at x = 1.5");
        let z = 3.0 - from_above - 0.04;
        assert!(z > 0.05, "the walker's top is {} m high", z + 0.04);
        let (cam, frame) = (camera(9, true), Pose::from_translation(Vector::new(0.0, 0.0, z)));
        // The walker really is in the way: a ray along the view's centre hits one of its
        // colliders first when nothing is filtered.
        let ray = rapier3d::prelude::Ray::new(Vector::new(0.0, 0.0, z), Vector::new(1.0, 0.0, 0.0));
        let unfiltered = world.physics.query_pipeline_with_filter(QueryFilter::default());
        let (hit, toi) = unfiltered.cast_ray(&ray, 10.0, true).expect("the ray hits something");
        let groups = world.physics.colliders.get(hit).expect("collider").collision_groups();
        assert!(groups.memberships.contains(GROUP_WALKER) && toi < 2.5, "the walker is not in the way ({toi} m)");
        let mut image = Vec::new();
        cam.render(&world, &frame, &mut image);
        let centre = pixel(&image, 9, 4, 4, 4);
        assert!(centre[0] > 100.0 && centre[1] < 60.0, "the wall behind the walker: {centre:?}");
        assert!(centre[3] >= (255.0f32 * 2.9 / 20.0).floor(), "at the wall's depth, not the walker's: {centre:?}");
        // The same place taken by a (non-walker) box: now the centre is the box, nearer.
        world.add_painted_box(Vector::new(1.5, 0.0, z), Vector::new(0.2, 0.4, z.min(0.5)), 0.7, [10, 10, 200]);
        world.refresh_queries();
        image.clear();
        cam.render(&world, &frame, &mut image);
        let centre = pixel(&image, 9, 4, 4, 4);
        assert!(centre[2] > 100.0 && centre[0] < 60.0, "a box in the walker's place is drawn: {centre:?}");
    }

    #[test]
    fn the_walker_does_not_see_itself_and_hidden_colliders_vanish() {
        let mut world = world_with_wall();
        let handle = world.add_marker(Vector::new(1.5, 0.0, 0.5), 0.3, [10, 200, 10]);
        world.refresh_queries();
        let cam = camera(9, false);
        let frame = Pose::from_translation(Vector::new(0.0, 0.0, 0.5));
        let mut image = Vec::new();
        cam.render(&world, &frame, &mut image);
        assert!(pixel(&image, 9, 3, 4, 4)[1] > 100.0, "the green marker hides the wall");
        if let Some(c) = world.physics.colliders.get_mut(handle) {
            set_hidden(c, true);
        }
        image.clear();
        cam.render(&world, &frame, &mut image);
        assert!(pixel(&image, 9, 3, 4, 4)[0] > 100.0, "hidden, the wall shows again");
    }
}
