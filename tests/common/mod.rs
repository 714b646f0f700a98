//! Shared helpers of the workspace tests.

use std::process::Command;

/// Runs the `infoasym` binary from the repository root: (exit code, stdout, stderr).
#[allow(dead_code)] // not every test crate that includes `common` uses it
pub fn infoasym(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_infoasym"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run infoasym");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Runs `episodes` episodes of `spec` (episode seeds derived from `seed`) with the library's one
/// episode loop, acting with `act(observation) -> action`.
fn report(
    spec: &infoasym::envs::TaskSpec,
    episodes: u64,
    seed: u64,
    mut act: impl FnMut(&[f32]) -> Vec<f32>,
) -> infoasym::evaluation::EvalReport {
    infoasym::evaluation::run_episodes(spec, episodes as usize, seed, |o| Ok((act(o), f32::NAN)), None)
        .expect("valid task spec and actions")
}

/// Mean return of `episodes` episodes of `spec`, episode seeds derived from `seed`, acting with
/// `act(observation) -> action`.
#[allow(dead_code)] // not every test crate that includes `common` uses it
pub fn mean_return(
    spec: &infoasym::envs::TaskSpec,
    episodes: u64,
    seed: u64,
    act: impl FnMut(&[f32]) -> Vec<f32>,
) -> f32 {
    report(spec, episodes, seed, act).mean_return
}

/// Mean horizontal distance covered per episode (the path length of the walker's root), over
/// `episodes` episodes of `spec` with episode seeds derived from `seed`.
#[allow(dead_code)] // not every test crate that includes `common` uses it
pub fn mean_distance_covered(
    spec: &infoasym::envs::TaskSpec,
    episodes: u64,
    seed: u64,
    act: impl FnMut(&[f32]) -> Vec<f32>,
) -> f32 {
    report(spec, episodes, seed, act).mean_distance
}

/// Mean horizontal displacement of the box from its spawn to the end of the episode, over
/// `episodes` episodes of a box task `spec` with episode seeds derived from `seed`.
#[allow(dead_code)] // not every test crate that includes `common` uses it
pub fn mean_box_displacement(
    spec: &infoasym::envs::TaskSpec,
    episodes: u64,
    seed: u64,
    act: impl FnMut(&[f32]) -> Vec<f32>,
) -> f32 {
    report(spec, episodes, seed, act).mean_box_displacement.expect("a task with a box")
}

/// A small jumping-ball experiment of `total` env steps, written into `dir` (the remote-actor
/// tests' run: one seed, tiny networks, a checkpoint every 2 updates).
#[allow(dead_code)] // not every test crate that includes `common` uses it
pub fn ball_experiment(dir: &std::path::Path, total: u64) -> std::path::PathBuf {
    let exp = dir.join("exp.toml");
    let root = env!("CARGO_MANIFEST_DIR");
    std::fs::write(
        &exp,
        format!(
            "task = \"{root}/tasks/jumping_ball/go_to_target_small.toml\"\nseeds = [0]\n[agent]\ndefault_info = [\"proprio\"]\nactor_sizes = [16]\ncritic_sizes = [32]\ndefault_sizes = [16]\ntask_encoder = 4\nbatch_size = 8\nunroll = 5\n[run]\ntotal_env_steps = {total}\nenv_steps_per_update = 4\nmin_replay = 200\ncheckpoint_every = 2\n"
        ),
    )
    .expect("write the experiment file");
    exp
}
