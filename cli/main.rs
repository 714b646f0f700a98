//! The `infoasym` binary: parse flags, run the command, map errors to exit codes.

mod commands;
mod flags;
mod plot;

use clap::Parser;
use std::process::ExitCode;

/// mimalloc instead of glibc's malloc. burn allocates and frees every op's output (~60 tensors of
/// up to a few hundred KiB per update); glibc hands the freed top of each thread's heap back to
/// the kernel (`madvise`) and faults it in again on the next update. With the learner's two
/// threads and the actors' that was 1.27 M page faults and 4 s of system time in a 6000-step
/// two-core run (1-core: 90 k), and made two cores 1.39× one core instead of 1.7×; mimalloc keeps
/// the pages (3 k faults) and is also ~8 % faster on one core. Arithmetic is unaffected: runs are
/// bit for bit those of the system allocator.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// Exit status when stdout is closed under us (`infoasym env list | head -1`): 128 + SIGPIPE,
/// what a C tool killed by SIGPIPE reports to the shell. Nothing is printed.
const BROKEN_PIPE_EXIT: i32 = 141;

fn main() -> ExitCode {
    quiet_on_broken_pipe();
    let cli = flags::Cli::parse();
    match commands::run(cli) {
        Ok(code) => code,
        Err(err) if is_broken_pipe(&err) => ExitCode::from(BROKEN_PIPE_EXIT as u8),
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::from(2)
        }
    }
}

/// Rust ignores SIGPIPE, so `println!` to a closed pipe panics ("failed printing to stdout:
/// Broken pipe"). Turn exactly that panic into a quiet exit; every other panic is reported as
/// usual.
fn quiet_on_broken_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let message = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if message.contains("failed printing to stdout") && message.contains("Broken pipe") {
            std::process::exit(BROKEN_PIPE_EXIT);
        }
        default(info);
    }));
}

fn is_broken_pipe(err: &anyhow::Error) -> bool {
    err.chain()
        .any(|e| e.downcast_ref::<std::io::Error>().is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe))
}
