//! infoasym: learned default policies with information asymmetry (Galashov et al., ICLR 2019).
//!
//! The facade crate: it re-exports the workspace crates and holds the pipeline a user runs —
//! the same functions the `infoasym` binary (`cli/`) calls, so the CLI is flags plus
//! calls:
//!
//! | use | entry point |
//! |---|---|
//! | describe an experiment (task, agent, run, seeds, default) | [`experiment::ExperimentSpec`] |
//! | train one seed of it, with overrides and a pretrained default | [`pipeline::TrainJob`] |
//! | load a published default for a task, with every compatibility check | [`defaults::load_default`] |
//! | evaluate a policy or a default (the one episode loop) | [`evaluation::evaluate`] |
//! | publish a run's default: manifest, provenance, evaluation protocol | [`release::gaussian::manifest_for_run`] (SVG(0)), [`release::categorical::manifest_for_vtrace_run`] (V-trace) |
//! | compare variants × seeds (learned vs transferred defaults) | [`comparison::ComparisonSpec`] |
//! | interquartile means, bootstrap intervals, the U test of a comparison | [`statistics`] |
//! | a comparison's report text and what it keeps under `results/`, either learner | [`report`] |
//! | re-run a release's recorded evaluation, write its card, whichever its family | [`release::replay_evaluation`], [`release::render_card`], [`release::Family`] |
//! | a Gaussian release's default as an actor | [`release::gaussian::default_actor`] |
//!
//! `examples/` has the design card's three uses as short programs: `pretrain_and_publish`,
//! `transfer_a_default`, `compare_defaults`.

pub mod comparison;
pub mod defaults;
pub mod distillation;
pub mod evaluation;
pub mod experiment;
pub mod frames;
pub mod pipeline;
pub mod provenance;
pub mod release;
pub mod report;
pub mod statistics;
pub mod tabular_check;
pub mod viewer;
pub mod vtrace_experiment;

pub use infoasym_envs as envs;
pub use infoasym_learn as learn;
pub use infoasym_oracle as oracle;
pub use infoasym_remote as remote;
pub use infoasym_spec as spec;
pub use infoasym_zoo as zoo;
