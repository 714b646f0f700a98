//! Walkers: articulated bodies with torque actuators and proprioceptive sensors.
//!
//! Each walker is data — a [`body_tree::WalkerDef`] listing links, joints, actuators, end
//! effectors and its fall rule — built and run by one generic [`articulated::Walker`].

pub mod articulated;
pub mod body_tree;
pub mod humanoid;
pub mod jumping_ball;
mod kind;
pub mod quadruped;

pub use articulated::Walker;
pub use body_tree::WalkerDef;
pub use kind::WalkerKind;

/// The definition of a walker kind.
pub fn definition(kind: WalkerKind) -> WalkerDef {
    match kind {
        WalkerKind::JumpingBall => jumping_ball::definition(),
        WalkerKind::Quadruped => quadruped::definition(),
        WalkerKind::Humanoid => humanoid::definition(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fingerprints_are_canonical_json_naming_walker_and_version() {
        for kind in WalkerKind::ALL {
            let def = definition(kind);
            let text = def.fingerprint();
            let v: serde_json::Value = serde_json::from_str(&text).expect("fingerprint is JSON");
            assert_eq!(v["name"], def.name);
            assert_eq!(v["spec_version"], def.spec_version);
            assert_eq!(v["links"].as_array().map(Vec::len), Some(def.links.len()));
            // Vectors are plain arrays, not a type's Debug rendering.
            assert!(!text.contains("Vec3") && text.contains("\"anchor\":[0.0,0.0,0.0]"), "{text}");
            assert_eq!(text, definition(kind).fingerprint(), "deterministic");
        }
    }
}
