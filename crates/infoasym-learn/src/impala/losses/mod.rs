//! The V-trace actor-critic's losses: [`vtrace`] (the critic's targets and the actor's
//! advantages) and [`categorical`] (log-probabilities, entropy and KL[π ‖ π0] of categorical
//! policies, on tensors).

pub mod categorical;
pub mod vtrace;
