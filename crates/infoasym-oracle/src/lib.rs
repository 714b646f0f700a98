//! An exact tabular oracle for KL-regularised RL with learned default policies.
//!
//! On small MDPs this crate computes, exactly, what the paper's learner approximates:
//! - with π0 fixed, the optimum of objective (1) two independent ways — soft value iteration
//!   ([`soft_vi`], π ∝ π0·exp(Q/α)) and a convex program over discounted occupancy measures
//!   solved by clarabel with exponential cones ([`occupancy`]);
//! - with π0 learned on an information set x^D, the alternation "solve π given π0" / "set π0 to
//!   the closed-form optimum of eq. 4" ([`default_policy`]), whose objective never decreases;
//! - the information-bottleneck quantities of §4.1 ([`information`]): E[KL[π‖π0]] and the
//!   conditional mutual information I(x^G; a | x^D) it bounds.

pub mod default_policy;
pub mod error;
pub mod information;
pub mod linalg;
pub mod mdp;
pub mod occupancy;
pub mod report;
pub mod soft_vi;
pub mod spec;

pub use error::OracleError;
pub use mdp::TabularMdp;
pub use spec::OracleSpec;
