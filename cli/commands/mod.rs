//! One file per subcommand.

mod actor;
pub mod compare;
mod distil;
mod env;
pub mod eval;
mod oracle;
pub mod train;
mod vtrace;
mod vtrace_report;
pub mod zoo;

use crate::flags::{Cli, Command};
use std::process::ExitCode;

/// Runs the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    infoasym::learn::fused_torso::set_conv_fusion(!cli.burn_convolutions);
    infoasym::defaults::set_registry_options(infoasym::defaults::RegistryOptions {
        trust: cli.trust,
        allow_unsigned: cli.allow_unsigned,
        ca_cert: cli.ca_cert,
    })?;
    match cli.command {
        Command::Env(cmd) => env::run(cmd),
        Command::Oracle(args) => oracle::run(args),
        Command::Train(args) => train::run(args),
        Command::Eval(args) => eval::run(args),
        Command::Zoo(cmd) => zoo::run(cmd),
        Command::Distil(args) => distil::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Actor(args) => actor::run(args),
        Command::Vtrace(cmd) => vtrace::run(cmd),
    }
}
