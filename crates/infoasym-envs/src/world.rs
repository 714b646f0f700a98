//! The physics world: rapier's `PhysicsWorld` with z up, and the collision groups we use.
//!
//! Walker bodies never collide with each other (self-contacts off, as dm_control's walkers); they
//! collide with the ground, walls and props. Target regions are not colliders at all: tasks test
//! distances, which is cheaper than sensor colliders and exact.

use rapier3d::prelude::*;

/// Collision group of the ground and walls.
pub const GROUP_STATIC: Group = Group::GROUP_1;
/// Collision group of walker bodies.
pub const GROUP_WALKER: Group = Group::GROUP_2;
/// Collision group of movable props (the box).
pub const GROUP_PROP: Group = Group::GROUP_3;
/// Membership of visual-only colliders (apples, markers): they collide with nothing, so the
/// camera sees them and the physics does not; tasks test distances to them.
pub const GROUP_VISUAL: Group = Group::GROUP_4;

/// Interaction groups for a visual-only collider: a member of [`GROUP_VISUAL`], colliding with
/// nothing.
pub fn visual_groups() -> InteractionGroups {
    InteractionGroups::new(GROUP_VISUAL, Group::NONE, InteractionTestMode::And)
}

/// Interaction groups for a walker collider: hits static geometry and props, not other walker parts.
pub fn walker_groups() -> InteractionGroups {
    InteractionGroups::new(GROUP_WALKER, GROUP_STATIC | GROUP_PROP, InteractionTestMode::And)
}

/// Interaction groups for static geometry.
pub fn static_groups() -> InteractionGroups {
    InteractionGroups::new(GROUP_STATIC, GROUP_WALKER | GROUP_PROP, InteractionTestMode::And)
}

/// Interaction groups for props.
pub fn prop_groups() -> InteractionGroups {
    InteractionGroups::new(GROUP_PROP, GROUP_STATIC | GROUP_WALKER | GROUP_PROP, InteractionTestMode::And)
}

/// Numerical settings of the simulation, from the task file's `[physics]` table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhysicsSettings {
    /// Physics timestep in seconds.
    pub dt: f32,
    /// rapier TGS sub-steps per physics step.
    pub solver_iterations: usize,
    /// PGS iterations per sub-step.
    pub pgs_iterations: usize,
}

/// A rapier world with gravity along −z.
pub struct World {
    /// The rapier state; fields are public so walkers and tasks can borrow parts of it.
    pub physics: PhysicsWorld,
}

impl World {
    /// An empty world with the given settings. CCD is off: nothing here moves fast enough to tunnel.
    pub fn new(settings: PhysicsSettings) -> Self {
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -9.81);
        physics.integration_parameters.dt = settings.dt;
        physics.integration_parameters.num_solver_iterations = settings.solver_iterations.max(1);
        physics.integration_parameters.num_internal_pgs_iterations = settings.pgs_iterations.max(1);
        physics.integration_parameters.max_ccd_substeps = 0;
        World { physics }
    }

    /// Advances one physics step.
    pub fn step(&mut self) {
        self.physics.step();
    }

    /// Physics timestep.
    pub fn dt(&self) -> f32 {
        self.physics.integration_parameters.dt
    }

    /// Adds a fixed cuboid (half extents `half`) centred at `center`.
    pub fn add_static_box(&mut self, center: Vector, half: Vector, friction: f32) -> ColliderHandle {
        self.physics.colliders.insert(static_box(center, half, friction))
    }

    /// Adds a fixed cuboid painted `rgb` for the camera (a wall of a given colour).
    pub fn add_painted_box(&mut self, center: Vector, half: Vector, friction: f32, rgb: [u8; 3]) -> ColliderHandle {
        self.physics.colliders.insert(crate::appearance::paint(static_box(center, half, friction), rgb))
    }

    /// Adds the ground: a 200 m × 200 m slab with its top at z = 0, drawn as a checkerboard.
    pub fn add_ground(&mut self, friction: f32) -> ColliderHandle {
        let slab = static_box(Vector::new(0.0, 0.0, -0.5), Vector::new(100.0, 100.0, 0.5), friction);
        self.physics.colliders.insert(crate::appearance::ground(slab))
    }

    /// Adds a visual-only sphere painted `rgb` (see [`GROUP_VISUAL`]).
    pub fn add_marker(&mut self, center: Vector, radius: f32, rgb: [u8; 3]) -> ColliderHandle {
        let ball = ColliderBuilder::ball(radius).translation(center).sensor(true).collision_groups(visual_groups());
        self.physics.colliders.insert(crate::appearance::paint(ball, rgb))
    }

    /// Refreshes the broad phase without stepping, so that scene queries (the camera) see a
    /// freshly built world.
    pub fn refresh_queries(&mut self) {
        self.physics.detect_collisions(&(), &());
    }
}

fn static_box(center: Vector, half: Vector, friction: f32) -> ColliderBuilder {
    ColliderBuilder::cuboid(half.x, half.y, half.z)
        .translation(center)
        .friction(friction)
        .collision_groups(static_groups())
}
