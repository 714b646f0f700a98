//! The learner: KL-regularised SVG(0) with Retrace and an information-asymmetric default policy
//! (Galashov et al., 2019, Algorithm 2 and appendix D), on burn.
//!
//! Layout follows acme's agent split: [`config`] (plain data), [`networks`], [`acting`] (behaviour
//! log-probs), [`adder`] (K-step sequences), [`replay`], [`learning`] (the update), and
//! [`trainer`] (actors + learner loop). The Retrace target is in `losses/retrace.rs`, the KL
//! terms in `losses/kl.rs`, the KL strength held to a target divergence in [`alpha_dual`]. What
//! a run leaves on disk — run folder, log tables, metrics, periodic evaluation, checkpoints — is
//! the run floor both learners share, [`run`].

pub mod acting;
pub mod activation;
pub mod adder;
pub mod alpha;
pub mod alpha_dual;
pub mod batch;
pub mod config;
pub mod distil;
pub mod distributions;
pub mod error;
pub mod fused_dense;
pub mod fused_torso;
pub mod image_encoder;
pub mod inference;
pub mod learning;
pub mod losses;
pub mod networks;
pub mod normalization;
pub mod packing;
pub mod replay;
pub mod run;
pub mod session;
mod targets;
mod tensors;
pub mod testing;
pub mod trainer;
pub mod vtrace;
pub mod weights;

pub use config::{AgentConfig, DefaultMode, Regularization, RunConfig};
pub use error::LearnError;
pub use learning::{DefaultRole, Learner, LearnerSetup, StepStats};
pub use weights::LoadedDefault;
