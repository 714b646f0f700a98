//! The vocabulary every other infoasym crate shares: named observation groups, information sets
//! (which groups a network reads), actions, time steps and the environment trait.
//!
//! Information asymmetry (Galashov et al., 2019, §3) is nothing more than *which observation
//! groups a network reads*. That decision lives in exactly one place, [`info_set`], and is checked
//! there against what an environment provides.

pub mod action;
pub mod arch;
pub mod atomic;
pub mod categorical;
pub mod env;
pub mod error;
pub mod info_set;
pub mod names;
pub mod normalization;
pub mod obs;
pub mod timestep;
pub mod tls;

pub use action::ActionSpec;
pub use arch::{ImageEncoderArch, PolicyArchitecture};
pub use categorical::{CategoricalArchitecture, CategoricalKind};
pub use env::{DiscreteEnv, Env};
pub use error::SpecError;
pub use info_set::{InfoLayout, InfoSet, Selector};
pub use normalization::Affine;
pub use obs::{GroupLayout, ImageShape, ObsGroup, ObservationSpec};
pub use timestep::{EpisodeEnd, StepResult};

/// Names of the walkers this build simulates: what a manifest's `walker.name` may say
/// (`infoasym-envs`'s `WalkerKind::name`; a test there keeps the two in step).
pub const WALKER_NAMES: &[&str] = &["jumping_ball", "quadruped", "humanoid"];
