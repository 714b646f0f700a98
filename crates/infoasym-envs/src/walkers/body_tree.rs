//! A walker as data: a tree of links joined by single-axis multibody joints.
//!
//! Multi-axis joints (a humanoid hip) are chains of single-axis links at the same anchor, the
//! intermediate links carrying only a small mass (rapier's multibody solver handles them; its
//! impulse solver did not). All link frames are parallel to the world frame at rest, so joint
//! axes and collider geometry are written in one frame.

use rapier3d::prelude::Vector;
use serde::{Serialize, Serializer};

/// A vector as `[x, y, z]` in the canonical serialisation.
fn vec3<S: Serializer>(v: &Vector, s: S) -> Result<S::Ok, S::Error> {
    [v.x, v.y, v.z].serialize(s)
}

/// End effectors as `[[link, [x, y, z]], ...]`.
fn end_effectors<S: Serializer>(e: &[(usize, Vector)], s: S) -> Result<S::Ok, S::Error> {
    e.iter().map(|&(link, p)| (link, [p.x, p.y, p.z])).collect::<Vec<_>>().serialize(s)
}

/// A collision shape attached to a link, in the link's frame.
#[derive(Debug, Clone, Copy, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapeDef {
    /// Sphere at `center`.
    Ball {
        /// Centre in the link frame.
        #[serde(serialize_with = "vec3")]
        center: Vector,
        /// Radius in metres.
        radius: f32,
    },
    /// Capsule between two points.
    Capsule {
        /// First end.
        #[serde(serialize_with = "vec3")]
        a: Vector,
        /// Second end.
        #[serde(serialize_with = "vec3")]
        b: Vector,
        /// Radius in metres.
        radius: f32,
    },
}

/// How a link is joined to its parent.
#[derive(Debug, Clone, Copy, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum JointDef {
    /// The root link: a free-floating body.
    FreeRoot,
    /// The root link welded to the world (chains of slide joints then move the walker).
    FixedRoot,
    /// A hinge about `axis` (link frame), limited to `range` radians.
    Hinge {
        /// Rotation axis.
        #[serde(serialize_with = "vec3")]
        axis: Vector,
        /// `[lo, hi]` in radians; `None` for a continuous joint.
        range: Option<[f32; 2]>,
    },
    /// A slide along `axis`, limited to `range` metres.
    Slide {
        /// Translation axis.
        #[serde(serialize_with = "vec3")]
        axis: Vector,
        /// `[lo, hi]` in metres; `None` for unlimited.
        range: Option<[f32; 2]>,
    },
}

/// Where a link's mass comes from.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LinkMass {
    /// The colliders at the walker's [`WalkerDef::density`].
    FromShapes,
    /// One density (kg/m³) per collider, in `shapes` order: dm_control's per-geom `density`
    /// (the ant's torso sphere is 100, its leg stubs 50).
    Densities(Vec<f32>),
    /// An explicit inertial, as MJCF's `<inertial>` (or a geom's `mass`): the colliders carry no
    /// mass. `inertia` is the principal moments about axes parallel to the link frame.
    Explicit {
        /// Centre of mass in the link frame.
        #[serde(serialize_with = "vec3")]
        center: Vector,
        /// Mass in kg.
        mass: f32,
        /// Principal moments of inertia (kg·m²).
        #[serde(serialize_with = "vec3")]
        inertia: Vector,
    },
}

/// One rigid link of the walker.
#[derive(Debug, Clone, Serialize)]
pub struct LinkDef {
    /// Link name (also the joint name for non-root links).
    pub name: &'static str,
    /// Index of the parent link (`None` only for the root, index 0).
    pub parent: Option<usize>,
    /// Position of this link's origin (the joint anchor) in the parent's frame at rest.
    #[serde(serialize_with = "vec3")]
    pub anchor: Vector,
    /// The joint to the parent.
    pub joint: JointDef,
    /// Colliders; empty for intermediate links of multi-axis joints.
    pub shapes: Vec<ShapeDef>,
    /// Mass of the link (ignored for collider-less links, which get the intermediate mass).
    pub mass: LinkMass,
    /// Joint damping (N·m·s/rad or N·s/m).
    pub damping: f32,
    /// Joint armature (reflected rotor inertia), as MuJoCo's `armature`.
    pub armature: f32,
    /// Passive spring stiffness pulling the joint back to 0 (N·m/rad or N/m); 0 for none.
    pub spring: f32,
}

/// A torque (or force) actuator on one joint.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ActuatorDef {
    /// Actuator name.
    pub name: &'static str,
    /// Index of the link whose joint it drives.
    pub link: usize,
    /// Torque (N·m) or force (N) at action 1.
    pub gear: f32,
}

/// When a walker has fallen (a termination).
#[derive(Debug, Clone, Copy, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FallRule {
    /// Never falls.
    Never,
    /// Falls when the root's z-axis tilts more than 90° (world z · body z < 0).
    TiltOver90,
    /// Falls when `link`'s origin plus `offset` is lower than `min_height` metres.
    HeadBelow {
        /// Head link.
        link: usize,
        /// Head centre in that link's frame.
        #[serde(serialize_with = "vec3")]
        offset: Vector,
        /// Minimum height.
        min_height: f32,
    },
}

/// Everything needed to build and sense one walker kind.
#[derive(Debug, Clone, Serialize)]
pub struct WalkerDef {
    /// Walker name.
    pub name: &'static str,
    /// Version of the definition; bump it whenever physics or observation layout change.
    pub spec_version: u32,
    /// Links, root first; parents come before children.
    pub links: Vec<LinkDef>,
    /// Actuators in action order.
    pub actuators: Vec<ActuatorDef>,
    /// Link whose frame is the egocentric frame (the root for most walkers).
    pub frame_link: usize,
    /// End effectors: `(link, point in link frame)`.
    #[serde(serialize_with = "end_effectors")]
    pub end_effectors: Vec<(usize, Vector)>,
    /// Height of the root above the floor at spawn, in metres.
    pub spawn_height: f32,
    /// Density of every collider (kg/m³).
    pub density: f32,
    /// Mass given to collider-less intermediate links (kg).
    pub intermediate_mass: f32,
    /// Softness of the joint limits as a time constant τ (s): rapier's limit-constraint spring at
    /// natural frequency 1 / (2π τ), damping ratio 1; `None` for rapier's stiff limits.
    ///
    /// MuJoCo limits are soft (stiffness 1 / (dmax² τ²) for `solreflimit = "τ 1"` and
    /// `solimplimit`'s `dmax`): a joint driven at full torque overshoots its range, and with
    /// stiff limits the ant's open-loop gaits were 0.74× as fast as dm_control's. rapier's
    /// limit only acts once the range is crossed (MuJoCo's ramps in), so τ is calibrated per
    /// walker against two dm_control measurements: the overshoot under uniform random actions
    /// and the open-loop gait speeds (`tests/parity.rs`, `tests/behaviour.rs`).
    pub limit_time_constant: Option<f32>,
    /// Ground friction coefficient of the walker's colliders.
    pub friction: f32,
    /// The fall rule.
    pub fall: FallRule,
}

impl WalkerDef {
    /// The canonical serialisation of the definition, hashed (sha256) into zoo manifests as
    /// `walker.definition_sha256`, so that environments whose physics or layout change are
    /// caught on load.
    ///
    /// It is compact JSON (serde_json): struct fields in declaration order, enums as
    /// `{"variant": {...}}` in snake_case, vectors as `[x, y, z]`, floats as the shortest decimal
    /// that round-trips to the same `f32`. Unlike `{:?}` output, this form does not change with
    /// the compiler or a dependency's `Debug`; it changes when a field is added, renamed or
    /// reordered, which is a definition change and bumps `spec_version`.
    pub fn fingerprint(&self) -> String {
        // Serialising plain data to a string cannot fail; an empty string would never match a
        // manifest, so a failure could only make loads refuse, never accept.
        serde_json::to_string(self).unwrap_or_default()
    }

    /// The walker definition's identity, as manifests (`walker.definition_sha256`) and remote
    /// runs record it: the sha256 (lower-case hex) of [`WalkerDef::fingerprint`]. The one place
    /// this rule is written; loading a default and joining a remote run both compare it.
    pub fn definition_sha256(&self) -> String {
        use sha2::Digest;
        sha2::Sha256::digest(self.fingerprint().as_bytes()).iter().map(|b| format!("{b:02x}")).collect()
    }

    /// Indices of the links whose joints are actuated, in action order.
    pub fn actuated_links(&self) -> Vec<usize> {
        self.actuators.iter().map(|a| a.link).collect()
    }
}
