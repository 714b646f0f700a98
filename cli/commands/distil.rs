//! `infoasym distil`: a default distilled from a finished run's policy.

use crate::flags::DistilArgs;
use infoasym::distillation::{DistilRequest, distil_run};
use infoasym::spec::InfoSet;
use std::process::ExitCode;

/// Runs `distil`, printing the KL curve and where the folder went.
pub fn run(args: DistilArgs) -> anyhow::Result<ExitCode> {
    let req = DistilRequest {
        info: InfoSet::parse(&args.info)?,
        episodes: args.episodes,
        episode_seed: args.episode_seed,
        updates: args.updates,
        batch_size: args.batch_size,
        lr: args.lr,
        seed: args.seed,
    };
    let report = distil_run(&args.run_dir, &args.out, &req)?;
    println!("distilled {} from {} states of {}'s policy", req.info, report.states, args.run_dir.display());
    for (update, kl) in &report.curve {
        println!("  update {update:>6}: mean KL[pi || pi0] = {kl:.4} nats/step");
    }
    println!(
        "wrote {}/{{run.json,default.safetensors,policy.safetensors,distil.csv}}; publish with `infoasym zoo publish {} --name NAME --version X.Y.Z`",
        args.out.display(),
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
