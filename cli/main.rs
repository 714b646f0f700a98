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

/// The mimalloc option that decides how long freed memory stays committed before it is handed
/// back to the kernel, and the value this binary runs with: never (`-1`).
const PURGE_DELAY: (&str, &str) = ("MIMALLOC_PURGE_DELAY", "-1");

/// Runs this binary again, once, with [`PURGE_DELAY`] in its environment, unless it is already
/// set (so a user's own choice stands). mimalloc purges freed memory after 10 ms by default, and
/// a vision SVG(0) update frees and allocates tens of MiB of activations and im2col buffers each
/// time, so the kernel zeroes and faults them in again every update: a 1800-step vision run
/// (`runs/vision_v1_corridor_32/baseline.toml`) took 357–379 k page faults and 5.2–6.0 s of
/// system time, 92–97 s of CPU in all, against 854–865 faults, 0.5 s and 81–82 s with purging off
/// (2026-12-24, two pairs, bit for bit the same metrics and evaluations). mimalloc reads its
/// options from the environment before `main`, and setting them in-process needs `unsafe`, so
/// the binary re-executes itself; if that fails it carries on as it is.
fn keep_freed_pages() {
    if std::env::var_os(PURGE_DELAY.0).is_some() {
        return;
    }
    let Ok(exe) = std::env::current_exe() else { return };
    let mut args = std::env::args_os();
    let arg0 = args.next().unwrap_or_else(|| exe.clone().into_os_string());
    use std::os::unix::process::CommandExt as _;
    // `exec` only returns on failure.
    let _ = std::process::Command::new(&exe).arg0(arg0).args(args).env(PURGE_DELAY.0, PURGE_DELAY.1).exec();
}

/// Exit status when stdout is closed under us (`infoasym env list | head -1`): 128 + SIGPIPE,
/// what a C tool killed by SIGPIPE reports to the shell. Nothing is printed.
const BROKEN_PIPE_EXIT: i32 = 141;

fn main() -> ExitCode {
    keep_freed_pages();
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
