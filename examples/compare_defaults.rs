//! The design card's third use, from Rust: compare learning from scratch with learning towards a
//! transferred default — the variants × seeds of a comparison spec, trained with the same
//! pipeline as `infoasym train`, then summarised (final return, success, transitions to the
//! threshold). `cargo run --release --example compare_defaults` runs
//! `tasks/experiments/compare_ball_transfer.toml` at a tiny budget (about a minute) into a
//! temporary folder; `infoasym compare` on the same file is the full experiment.

use infoasym::comparison::{ComparisonSpec, summarise};

fn main() -> anyhow::Result<()> {
    let root = env!("CARGO_MANIFEST_DIR");
    let spec = ComparisonSpec::load(format!("{root}/tasks/experiments/compare_ball_transfer.toml").as_ref())?;
    let out = tempfile::tempdir()?;
    for job in spec.plan(out.path(), Some(1500), &format!("{root}/zoo"))? {
        job.prepare()?.train(None)?;
    }
    println!("| variant | final return (mean ± sd over seeds {:?}) | success |", spec.seeds);
    println!("|---|---|---|");
    for s in summarise(&spec, out.path())? {
        println!("| {} | {:.2} ± {:.2} | {:.2} |", s.name, s.final_mean, s.final_sd, s.success);
    }
    Ok(())
}
