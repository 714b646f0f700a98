//! The run floor both learners stand on (SVG(0) in `trainer.rs` / `session.rs`, V-trace in
//! `vtrace/trainer.rs`): the budget and schedule ([`budget`]), the run folder and its `run.json` ([`folder`]), the typed log tables
//! ([`log`]) with SVG(0)'s metrics rows ([`metrics`]) and the periodic evaluation's
//! ([`evaluation`]), and sealed, atomic checkpoints ([`checkpoint`]).

pub mod budget;
pub mod checkpoint;
pub mod evaluation;
pub mod folder;
pub mod log;
pub mod metrics;
