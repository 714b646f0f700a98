//! The V-trace actor-critic's losses: [`vtrace`] (the critic's targets and the actor's
//! advantages) and [`categorical`] (log-probabilities, entropy and KL[π ‖ π0] of categorical
//! policies, on tensors) and [`policy_head`] (the categorical and the diagonal Gaussian head:
//! log-probabilities of taken actions, KL, entropy, sampling).

pub mod categorical;
pub mod policy_head;
pub mod vtrace;
