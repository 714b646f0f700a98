//! The design card's first use, from Rust: pretrain a default policy (the paper's method: a
//! policy KL-regularised towards a proprio-only default learned alongside it), publish the
//! default to a zoo with its manifest and evaluation protocol, and load it back with every
//! compatibility check, as a new task's training would. `cargo run --release --example
//! pretrain_and_publish` (about half a minute: a short budget on the jumping ball, into a
//! temporary zoo; `tasks/experiments/ball_shaped_small.toml` without `steps` is the full recipe).

use infoasym::defaults::load_default;
use infoasym::envs::TaskSpec;
use infoasym::pipeline::TrainJob;
use infoasym::release::gaussian::{ReleaseRequest, manifest_for_run};
use infoasym::zoo::LocalZoo;

fn main() -> anyhow::Result<()> {
    let root = env!("CARGO_MANIFEST_DIR");
    let scratch = tempfile::tempdir()?;
    let run_dir = scratch.path().join("run");
    let job = TrainJob {
        out: Some(run_dir.clone()),
        steps: Some(3000),
        ..TrainJob::new(format!("{root}/tasks/experiments/ball_shaped_small.toml"))
    };
    let info = job.prepare()?.train(None)?;
    println!("trained {} env steps, {} learner steps", info.env_steps, info.learner_steps);

    let request = ReleaseRequest {
        name: "my-ball-default",
        version: "0.1.0",
        description: "example: jumping-ball proprio default, 3k env steps",
        evaluation_episodes: 3,
    };
    let (manifest, weights) = manifest_for_run(&run_dir, &request)?;
    let zoo_dir = scratch.path().join("zoo");
    let outcome = LocalZoo::open(&zoo_dir).publish(&manifest, &weights)?;
    println!(
        "{outcome:?}: {}@{} (sha256 {}, eval return {:.2} over {} episodes from seed {})",
        manifest.name,
        manifest.version,
        manifest.weights.sha256,
        manifest.evaluation.mean_return,
        manifest.evaluation.episodes,
        manifest.evaluation.seed
    );

    // Loading it for a new task re-hashes the weights and checks walker and observation groups.
    let task = TaskSpec::load(format!("{root}/tasks/jumping_ball/go_to_target_far.toml").as_ref())?;
    let (release, _default) = load_default(&zoo_dir.display().to_string(), &None, "my-ball-default@^0.1", &task)?;
    println!("loaded {}@{} for the far go-to-target task", release.release.name, release.release.version);
    Ok(())
}
