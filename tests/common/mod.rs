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

/// Runs `episodes` episodes of `spec` (episode seeds derived from `seed`), acting with
/// `act(observation) -> action`; calls `on_event(env, None)` after every reset and
/// `on_event(env, Some(reward))` after every step.
#[allow(dead_code)] // not every test crate that includes `common` uses it
pub fn run_episodes(
    spec: &infoasym::envs::TaskSpec,
    episodes: u64,
    seed: u64,
    mut act: impl FnMut(&[f32]) -> Vec<f32>,
    mut on_event: impl FnMut(&infoasym::envs::PhysicsEnv, Option<f32>),
) {
    use infoasym::spec::Env;
    let mut env = infoasym::envs::PhysicsEnv::new(spec).expect("valid task spec");
    for ep in 0..episodes {
        let mut obs = env.reset(infoasym::envs::vec_env::episode_seed(seed, 0, ep));
        on_event(&env, None);
        loop {
            let r = env.step(&act(&obs)).expect("valid action");
            on_event(&env, Some(r.reward));
            obs = r.obs;
            if r.end.is_end() {
                break;
            }
        }
    }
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
    let mut total = 0.0;
    run_episodes(spec, episodes, seed, act, |_, r| total += r.unwrap_or(0.0));
    total / episodes as f32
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
    use infoasym::spec::Env;
    let (mut total, mut at) = (0.0f32, [0.0f32; 3]);
    run_episodes(spec, episodes, seed, act, |env, stepped| {
        let p = env.position();
        if stepped.is_some() {
            total += ((p[0] - at[0]).powi(2) + (p[1] - at[1]).powi(2)).sqrt();
        }
        at = p;
    });
    total / episodes as f32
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
    let (mut total, mut start, mut last) = (0.0f32, [0.0f32; 3], [0.0f32; 3]);
    run_episodes(spec, episodes, seed, act, |env, stepped| {
        let p = env.box_position().expect("a task with a box");
        match stepped {
            None => {
                total += ((last[0] - start[0]).powi(2) + (last[1] - start[1]).powi(2)).sqrt();
                (start, last) = (p, p);
            }
            Some(_) => last = p,
        }
    });
    // The loop above adds each episode when the next one starts; add the last one here.
    total += ((last[0] - start[0]).powi(2) + (last[1] - start[1]).powi(2)).sqrt();
    total / episodes as f32
}
