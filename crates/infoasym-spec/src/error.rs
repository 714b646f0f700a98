//! Errors of the shared vocabulary. Every message names the offending value.

use thiserror::Error;

/// Bad input at the spec level: actions, information sets, layouts.
#[derive(Debug, Clone, Error, PartialEq)]
pub enum SpecError {
    /// An action had the wrong number of components.
    #[error("action has {got} components; the walker expects {expected} ({names})")]
    ActionLength {
        /// Components received.
        got: usize,
        /// Components expected.
        expected: usize,
        /// The actuator names, comma-separated.
        names: String,
    },
    /// An action component was NaN or infinite.
    #[error("action component {index} ({name}) is {value}: actions must be finite")]
    ActionNotFinite {
        /// Index into the action vector.
        index: usize,
        /// Actuator name.
        name: String,
        /// The offending value.
        value: f32,
    },
    /// An observation vector had the wrong length for its spec.
    #[error("observation has {got} values; the spec describes {expected}")]
    ObservationLength {
        /// Values received.
        got: usize,
        /// Values expected.
        expected: usize,
    },
    /// A discrete action index past the end of the action set.
    #[error("action {index} is out of range: the action set has {actions} actions (0..{actions})")]
    DiscreteActionOutOfRange {
        /// The action index given.
        index: usize,
        /// The size of the action set.
        actions: usize,
    },
    /// `step` was called after the episode ended without a `reset`.
    #[error("the episode has ended; call reset before stepping again")]
    EpisodeOver,
    /// An information set names a group that is not a known observation group.
    #[error(
        "unknown observation group `{0}` (known: proprio, task, box, global, egocentric_camera, previous_action, previous_reward)"
    )]
    UnknownGroup(String),
    /// An information set lists the same group twice.
    #[error("observation group `{0}` appears twice in the information set")]
    DuplicateGroup(String),
    /// An information set needs a group the environment does not provide.
    #[error("information set needs group `{group}`, but the environment provides only {provided}")]
    MissingGroup {
        /// The missing group.
        group: String,
        /// What the environment provides, e.g. `proprio[0..41], task[41..53]`.
        provided: String,
    },
    /// A saved layout does not match what the environment provides.
    #[error("incompatible observation layout: {}", .0.join("; "))]
    Incompatible(Vec<String>),
}
