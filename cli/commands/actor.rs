//! `infoasym actor --redis URL --run NAME --id ID`: one actor process of a remote run.

use crate::flags::ActorArgs;
use infoasym_remote::actor::{ActorOptions, run_actor};
use std::process::ExitCode;
use std::time::Duration;

/// Runs `actor` until the learner finishes the run (or `--max-episodes`); prints its report.
pub fn run(args: ActorArgs) -> anyhow::Result<ExitCode> {
    let opts = ActorOptions {
        redis: infoasym_remote::RedisEndpoint {
            url: args.redis,
            ca_cert: infoasym::defaults::registry_options().ca_cert,
        },
        run: args.run,
        id: args.id,
        max_episodes: args.max_episodes,
        wait_for_run: Duration::from_secs(args.wait),
    };
    eprintln!("actor {} acting for run `{}` at {}", opts.id, opts.run, opts.redis.shown());
    let report = run_actor(&opts)?;
    println!("{}", serde_json::to_string(&report)?);
    Ok(ExitCode::SUCCESS)
}
