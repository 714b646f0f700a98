//! The paper's second learner: a batched actor-critic with a learned state-value function,
//! K-step unrolls and the V-trace correction (IMPALA), KL-regularised towards a default policy
//! π0 that is learned alongside it (or the uniform default that an entropy bonus stands for).
//!
//! acme's split, beside SVG(0): [`config`] (plain data), [`networks`] (ResNet torso, LSTM core,
//! categorical heads, the three defaults), [`actor`] (batched actors that carry the recurrent
//! state), [`learning`] (one update), [`builder`] (the wiring the loop and the bench share), [`trainer`] (the loop, evaluation, metrics,
//! checkpoints). The V-trace target is in `losses/vtrace.rs`, the categorical KL in
//! `losses/categorical.rs`, and [`tabular`] is the same algorithm on a finite MDP, checked
//! against the exact oracle.

pub mod actor;
pub mod builder;
pub mod config;
pub mod learning;
pub mod losses;
pub mod networks;
pub mod tabular;
pub mod trainer;
