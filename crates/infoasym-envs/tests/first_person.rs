//! Behaviour of the first-person maze: task files load, episodes are seeded, motion and
//! collisions follow the actions, the goal pays and respawns, apples pay once, bad input is
//! refused by name.

use infoasym_envs::first_person::{ActionSet, FirstPersonMaze, MazeTaskSpec};
use infoasym_spec::{DiscreteEnv, EpisodeEnd, ObsGroup, SpecError};
use std::path::Path;

fn spec(name: &str) -> MazeTaskSpec {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tasks/first_person");
    MazeTaskSpec::load(&root.join(name)).expect("task file loads")
}

/// The index of a Lab648 action with the given signed axes and no buttons.
fn lab(lr: i32, du: i32, strafe: i32, mv: i32) -> usize {
    (0..648)
        .find(|&i| {
            let a = ActionSet::Lab648.decode(i, 1);
            (a.look_left_right, a.look_down_up, a.strafe_left_right, a.move_back_forward, a.fire, a.jump, a.crouch)
                == (lr, du, strafe, mv, 0, 0, 0)
        })
        .expect("every combination exists")
}

#[test]
fn every_task_file_loads_and_emits_its_layout() {
    for entry in std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tasks/first_person")).expect("dir")
    {
        let path = entry.expect("entry").path();
        let spec = MazeTaskSpec::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut env = FirstPersonMaze::new(spec.clone()).expect("env");
        let obs = env.reset(3);
        let layout = env.observation_spec();
        assert_eq!(obs.len(), layout.dim());
        assert_eq!(layout.group(ObsGroup::PreviousAction).expect("group").dim, spec.action_set.len());
        assert!(obs.iter().all(|v| v.is_finite()));
    }
}

#[test]
fn episodes_follow_the_seed_and_differ_between_seeds() {
    let mut a = FirstPersonMaze::new(spec("explore_goal_locations_small.toml")).expect("env");
    let mut b = FirstPersonMaze::new(spec("explore_goal_locations_small.toml")).expect("env");
    let run = |env: &mut FirstPersonMaze, seed| {
        let mut obs = env.reset(seed);
        for t in 0..40 {
            obs = env.step((t * 37) % 648).expect("step").obs;
        }
        (env.maze().to_text(), obs)
    };
    assert_eq!(run(&mut a, 11), run(&mut b, 11));
    let layouts: std::collections::BTreeSet<String> = (0..8).map(|s| run(&mut a, s).0).collect();
    assert!(layouts.len() > 1, "the maze is redrawn per episode");
}

#[test]
fn forward_moves_along_the_view_and_walls_stop_it() {
    let mut env = FirstPersonMaze::new(spec("explore_goal_locations_small.toml")).expect("env");
    env.reset(5);
    // Face along +x from the first open cell whose right neighbour is open.
    let maze = env.maze().clone();
    let (r, c) = maze.open_cells().into_iter().find(|&(r, c)| maze.open[r][c + 1]).expect("an open pair");
    env.place(c as f64 + 0.5, r as f64 + 0.5, 0.0);
    env.step(lab(0, 0, 0, 1)).expect("step");
    let (x, y, _) = env.pose();
    assert!((x - (c as f64 + 0.5 + 0.21)).abs() < 1e-9 && (y - (r as f64 + 0.5)).abs() < 1e-9, "{x} {y}");
    // Walking on forever, the agent never enters a wall cell.
    for _ in 0..60 {
        env.step(lab(0, 0, 0, 1)).expect("step");
        let (x, y, _) = env.pose();
        assert!(maze.open[y.floor() as usize][x.floor() as usize]);
    }
    let stuck = env.pose();
    env.step(lab(0, 0, 0, 1)).expect("step");
    assert_eq!(env.pose().0, stuck.0, "a wall ahead stops forward motion");
    // The turn from DMLab's documented units, not from the environment's constant: look is in
    // mouse pixels per frame, rendered at 60 frames per second, and about 57 pixels per frame
    // turn the view 360° in one second; IMPALA repeats each action for 4 frames (Lab's
    // `step(action, num_steps = 4)`). IMPALA's look right is 20 pixels per frame.
    const FULL_TURN_PIXELS_PER_FRAME: f64 = 57.0;
    const FPS: f64 = 60.0;
    const FRAMES_PER_STEP: f64 = 4.0;
    let degrees_per_pixel_frame = 360.0 / (FULL_TURN_PIXELS_PER_FRAME * FPS);
    let expected = 20.0 * degrees_per_pixel_frame * FRAMES_PER_STEP;
    let yaw = env.pose().2;
    env.step(lab(1, 0, 0, 0)).expect("step");
    let turned = (env.pose().2 - yaw).rem_euclid(std::f64::consts::TAU).to_degrees();
    assert!((turned - expected).abs() < 1e-9, "turned {turned}°, DMLab's units give {expected}°");
    // 57 steps of 20 px per frame are 57 · 20 · 4 frames = 76 full-turn seconds' worth of
    // pixels over 57 · 60: 360° · 4 / 3 = 480°, i.e. 120° past a full turn.
    let yaw = env.pose().2;
    for _ in 0..57 {
        env.step(lab(1, 0, 0, 0)).expect("step");
    }
    let turned = (env.pose().2 - yaw).rem_euclid(std::f64::consts::TAU).to_degrees();
    let expected = (57.0 * expected).rem_euclid(360.0);
    assert!((turned - expected).abs() < 1e-6, "after 57 steps {turned}°, DMLab's units give {expected}°");
}

#[test]
fn the_goal_pays_ten_and_respawns_the_agent() {
    let mut env = FirstPersonMaze::new(spec("explore_goal_locations_small.toml")).expect("env");
    env.reset(9);
    let (gr, gc) = env.goal().expect("a goal task has a goal");
    // Stand just left of the goal cell's centre line... in it, facing +x, and step still.
    env.place(gc as f64 + 0.5, gr as f64 + 0.5, 0.0);
    let noop = lab(0, 0, 0, 0);
    let out = env.step(noop).expect("step");
    assert_eq!(out.reward, 10.0);
    assert!(out.success);
    let (x, y, _) = env.pose();
    assert_ne!((y.floor() as usize, x.floor() as usize), (gr, gc), "respawned away from the goal");
    assert_eq!(env.goals_reached(), 1);
    // The previous reward is observed clipped to 1, the previous action one-hot.
    let layout = env.observation_spec().clone();
    assert_eq!(layout.slice(&out.obs, ObsGroup::PreviousReward).expect("group"), &[1.0]);
    assert_eq!(layout.slice(&out.obs, ObsGroup::PreviousAction).expect("group")[noop], 1.0);
    assert_eq!(env.step(noop).expect("step").reward, 0.0);
}

#[test]
fn apples_pay_once_and_the_last_ends_the_episode() {
    let mut env = FirstPersonMaze::new(spec("collect_apples_small.toml")).expect("env");
    env.reset(2);
    let apples = env.apples().to_vec();
    assert!(!apples.is_empty());
    let noop = lab(0, 0, 0, 0);
    let mut total = 0.0;
    for (i, &(r, c)) in apples.iter().enumerate() {
        env.place(c as f64 + 0.5, r as f64 + 0.5, 0.0);
        let out = env.step(noop).expect("step");
        total += out.reward;
        assert_eq!(out.end == EpisodeEnd::Terminated, i + 1 == apples.len());
    }
    assert_eq!(total, apples.len() as f32);
    assert!(matches!(env.step(noop), Err(SpecError::EpisodeOver)));
}

#[test]
fn episodes_end_at_the_time_limit_and_bad_actions_are_refused() {
    let mut env = FirstPersonMaze::new(spec("explore_goal_locations_small_human9.toml")).expect("env");
    env.reset(1);
    assert!(matches!(env.step(9), Err(SpecError::DiscreteActionOutOfRange { index: 9, actions: 9 })));
    let mut ends = 0;
    for t in 0..300 {
        let out = env.step(t % 9).expect("step");
        if out.end.is_end() {
            assert_eq!(out.end, EpisodeEnd::Truncated);
            assert_eq!(t, 299);
            ends += 1;
        }
    }
    assert_eq!(ends, 1);
}

#[test]
fn malformed_files_name_the_field() {
    let good = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tasks/first_person/explore_goal_locations_small.toml"),
    )
    .expect("read");
    let err = MazeTaskSpec::parse(&good.replace("action_set = \"lab648\"", "action_set = \"lab999\"")).unwrap_err();
    assert!(err.contains("action_set"), "{err}");
    let err = MazeTaskSpec::parse(&good.replace("episode_steps = 300", "episode_steps = 300\nspeed = 2")).unwrap_err();
    assert!(err.contains("speed"), "{err}");
    let even = MazeTaskSpec::parse(&good.replace("width = 11", "width = 12")).expect("parses");
    let err = FirstPersonMaze::new(even).err().expect("refused").to_string();
    assert!(err.contains("maze.width"), "{err}");
}

#[test]
fn an_apple_trail_covers_corridors_and_never_the_spawn() {
    let mut env = FirstPersonMaze::new(spec("collect_apples_trail_small.toml")).expect("env");
    let mut in_corridor = 0;
    for seed in 0..10 {
        env.reset(seed);
        let maze = env.maze().clone();
        let (x, y, _) = env.pose();
        let spawn = (y.floor() as usize, x.floor() as usize);
        assert!(!env.apples().is_empty());
        for &(r, c) in env.apples() {
            assert!(maze.open[r][c], "apples lie on open cells");
            assert_ne!((r, c), spawn, "no apple under the agent at the start");
            in_corridor += usize::from(maze.room[r][c].is_none());
        }
    }
    assert!(in_corridor > 0, "a trail reaches into the corridors");
}
