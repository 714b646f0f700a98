//! The environment trait that actors, evaluators and benchmarks are generic over.

use crate::{ActionSpec, ObservationSpec, SpecError, StepResult};

/// A reinforcement-learning environment with named observation groups.
///
/// Implementations are deterministic given the seed passed to [`Env::reset`].
pub trait Env: Send {
    /// Layout of the observation vector.
    fn observation_spec(&self) -> &ObservationSpec;
    /// Actuators.
    fn action_spec(&self) -> &ActionSpec;
    /// Control timestep in seconds.
    fn control_dt(&self) -> f32;
    /// Starts a new episode from `seed` and returns the first observation.
    fn reset(&mut self, seed: u64) -> Vec<f32>;
    /// Applies `action` (validated and clipped) for one control step.
    fn step(&mut self, action: &[f32]) -> Result<StepResult, SpecError>;
    /// World position of the walker root (for trajectory plots), in metres.
    fn position(&self) -> [f32; 3];
}

/// An environment with a finite action set (the paper's DMLab experiments): actions are indices.
///
/// Implementations are deterministic given the seed passed to [`DiscreteEnv::reset`].
pub trait DiscreteEnv: Send {
    /// Layout of the observation vector.
    fn observation_spec(&self) -> &ObservationSpec;
    /// Number of actions; valid actions are `0..num_actions()`.
    fn num_actions(&self) -> usize;
    /// Starts a new episode from `seed` and returns the first observation.
    fn reset(&mut self, seed: u64) -> Vec<f32>;
    /// Takes action `action` for one agent step.
    fn step(&mut self, action: usize) -> Result<StepResult, SpecError>;
}
