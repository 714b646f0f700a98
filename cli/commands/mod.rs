//! One file per subcommand.

mod env;
mod oracle;

use crate::flags::{Cli, Command};
use std::process::ExitCode;

/// Runs the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Env(cmd) => env::run(cmd),
        Command::Oracle(args) => oracle::run(args),
    }
}
