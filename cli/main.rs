//! The `infoasym` binary: parse flags, run the command, map errors to exit codes.

mod commands;
mod experiment;
mod flags;
mod plot;
mod provenance;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = flags::Cli::parse();
    match commands::run(cli) {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::from(2)
        }
    }
}
