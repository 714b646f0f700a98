//! Behavioural tests of walkers and tasks: no learning, just physics and task semantics
//! (teleport the walker or the box, expect the reward), as dm_control's task tests.

#![allow(clippy::unwrap_used)]

use infoasym_envs::task_spec::*;
use infoasym_envs::{PhysicsEnv, VecEnv};
use infoasym_spec::{Env, EpisodeEnd, ObsGroup, SpecError};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn env(walker: WalkerKind, task: TaskConfig) -> PhysicsEnv {
    PhysicsEnv::new(&TaskSpec::new(walker, task)).expect("valid spec")
}

fn group<'a>(env: &PhysicsEnv, obs: &'a [f32], g: ObsGroup) -> &'a [f32] {
    env.observation_spec().slice(obs, g).expect("group present")
}

fn zeros(env: &PhysicsEnv) -> Vec<f32> {
    vec![0.0; env.action_spec().dim()]
}

/// Index of the 1 in a one-hot slice.
fn hot(v: &[f32]) -> usize {
    v.iter().position(|&x| x == 1.0).expect("one-hot")
}

#[test]
fn ball_rests_under_zero_action() {
    let mut e = env(WalkerKind::JumpingBall, TaskConfig::GoToMovingTarget(GoToMovingTarget::default()));
    e.reset(3);
    let start = e.position();
    for _ in 0..200 {
        let r = e.step(&zeros(&e)).unwrap();
        assert_eq!(r.end, EpisodeEnd::Running);
    }
    let end = e.position();
    let drift = ((end[0] - start[0]).powi(2) + (end[1] - start[1]).powi(2)).sqrt();
    assert!(drift < 0.05, "ball drifted {drift} m");
    assert!((end[2] - start[2]).abs() < 0.05, "ball height {} -> {}", start[2], end[2]);
}

#[test]
fn quadruped_stands_for_five_seconds() {
    let mut e = env(WalkerKind::Quadruped, TaskConfig::GoToKTargets(GoToKTargets::default()));
    e.reset(1);
    for _ in 0..100 {
        let r = e.step(&zeros(&e)).unwrap();
        assert_eq!(r.end, EpisodeEnd::Running, "fell or ended under zero action");
    }
    let z = e.position()[2];
    assert!(z > 0.25, "torso sank to {z} m");
}

/// Random actions keep every limited joint within `overshoot` of its range. Limits are soft as
/// MuJoCo's (see `WalkerDef::limit_time_constant`), so the bound is what dm_control's walkers
/// reach under uniform random actions (2000 steps, measured with the anchor venv): the ant
/// 0.104 rad, the suite humanoid 0.54 rad; the ball's limits are stiff.
fn random_rollout_keeps_limits(walker: WalkerKind, steps: usize, overshoot: f32) {
    let mut e = env(walker, TaskConfig::GoToTargetShaped(GoToTargetShaped::default()));
    let def = e.walker_def().clone();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    e.reset(11);
    for _ in 0..steps {
        let a: Vec<f32> = (0..e.action_spec().dim()).map(|_| rng.random_range(-1.0..1.0)).collect();
        let r = e.step(&a).unwrap();
        assert!(r.obs.iter().all(|v| v.is_finite()), "non-finite observation");
        assert_ne!(r.end, EpisodeEnd::Failed, "physics blew up under random actions");
        for (k, link) in def.links.iter().enumerate() {
            let range = match link.joint {
                infoasym_envs::walkers::body_tree::JointDef::Hinge { range, .. }
                | infoasym_envs::walkers::body_tree::JointDef::Slide { range, .. } => range,
                _ => None,
            };
            if let Some([lo, hi]) = range {
                let (q, _) = e.walker().joint_state(e.world(), k);
                assert!(
                    q >= lo - overshoot && q <= hi + overshoot,
                    "{} at {q} outside [{lo}, {hi}] by more than {overshoot}",
                    link.name
                );
            }
        }
        if r.end.is_end() {
            e.reset(rng.random());
        }
    }
}

#[test]
fn random_actions_keep_joints_in_limits_quadruped() {
    random_rollout_keeps_limits(WalkerKind::Quadruped, 1000, 0.15);
}

#[test]
fn random_actions_keep_joints_in_limits_ball() {
    random_rollout_keeps_limits(WalkerKind::JumpingBall, 1000, 0.02);
}

#[test]
fn random_actions_keep_joints_in_limits_humanoid() {
    random_rollout_keeps_limits(WalkerKind::Humanoid, 1000, 0.6);
}

#[test]
fn observation_layouts() {
    let q = env(WalkerKind::Quadruped, TaskConfig::GoToKTargets(GoToKTargets::default()));
    let s = q.observation_spec();
    assert_eq!(s.group(ObsGroup::Proprio).unwrap().dim, 41, "acme's prior-key set for the ant is 41");
    assert_eq!(s.group(ObsGroup::Task).unwrap().dim, 12);
    assert!(s.group(ObsGroup::Box).is_none());
    assert_eq!(s.group(ObsGroup::Global).unwrap().dim, 7);
    let b = env(WalkerKind::Quadruped, TaskConfig::MoveBoxToKTargets(MoveBoxToKTargets::default()));
    assert_eq!(b.observation_spec().describe(), "proprio[0..41], task[41..53], box[53..62], global[62..69]");
    let h = env(WalkerKind::Humanoid, TaskConfig::Walking(Walking::default()));
    assert_eq!(h.action_spec().dim(), 21);
    assert_eq!(h.observation_spec().group(ObsGroup::Proprio).unwrap().dim, 21 * 2 + 1 + 12 + 12);
    let ball = env(WalkerKind::JumpingBall, TaskConfig::GoToKTargets(GoToKTargets::default()));
    assert_eq!(ball.action_spec().names, vec!["roll", "steer", "kick"]);
}

#[test]
fn go_to_k_targets_rewards_only_the_commanded_target() {
    let mut e = env(WalkerKind::JumpingBall, TaskConfig::GoToKTargets(GoToKTargets::default()));
    let obs = e.reset(5);
    let cmd = hot(&group(&e, &obs, ObsGroup::Task)[9..12]);
    let targets = e.targets();
    let other = (cmd + 1) % 3;
    e.place_walker(targets[other].x, targets[other].y);
    let r = e.step(&zeros(&e)).unwrap();
    assert_eq!((r.reward, r.end), (0.0, EpisodeEnd::Running));
    e.place_walker(targets[cmd].x, targets[cmd].y);
    let r = e.step(&zeros(&e)).unwrap();
    assert_eq!((r.reward, r.end, r.success), (60.0, EpisodeEnd::Terminated, true));
    assert_eq!(e.step(&zeros(&e)), Err(SpecError::EpisodeOver));
}

#[test]
fn egocentric_target_is_zero_when_standing_on_it() {
    let mut e = env(WalkerKind::JumpingBall, TaskConfig::GoToMovingTarget(GoToMovingTarget::default()));
    e.reset(2);
    let t = e.targets()[0];
    let obs = e.place_walker(t.x, t.y);
    let ego = group(&e, &obs, ObsGroup::Task);
    assert!(ego[0].abs() < 1e-3 && ego[1].abs() < 1e-3, "{ego:?}");
}

#[test]
fn moving_target_pays_per_step_and_respawns_after_ten() {
    let mut e = env(WalkerKind::JumpingBall, TaskConfig::GoToMovingTarget(GoToMovingTarget::default()));
    e.reset(9);
    let t = e.targets()[0];
    e.place_walker(t.x, t.y);
    let mut total = 0.0;
    for k in 0..10 {
        let r = e.step(&zeros(&e)).unwrap();
        total += r.reward;
        assert_eq!(r.success, k == 9);
    }
    assert_eq!(total, 10.0);
    assert_ne!(e.targets()[0], t, "target must respawn after 10 rewarded steps");
    let r = e.step(&zeros(&e)).unwrap();
    assert_eq!(r.reward, 0.0, "the new target is elsewhere");
}

#[test]
fn move_box_rewards_box_on_commanded_target() {
    let mut e = env(WalkerKind::JumpingBall, TaskConfig::MoveBoxToKTargets(MoveBoxToKTargets::default()));
    let obs = e.reset(4);
    let cmd = hot(&group(&e, &obs, ObsGroup::Task)[9..12]);
    let targets = e.targets();
    // The walker standing on the target is not enough: the box must be there.
    e.place_walker(targets[cmd].x, targets[cmd].y);
    assert_eq!(e.step(&zeros(&e)).unwrap().reward, 0.0);
    let other = (cmd + 1) % 3;
    e.place_walker(targets[other].x, targets[other].y);
    e.place_box(targets[cmd].x, targets[cmd].y);
    let r = e.step(&zeros(&e)).unwrap();
    assert_eq!((r.reward, r.end), (60.0, EpisodeEnd::Terminated));
}

#[test]
fn progress_shaped_move_box_pays_the_bonus_on_target_and_nothing_for_standing_still() {
    let config = MoveBoxToKTargets {
        num_targets: 1,
        room_size: 4.0,
        reward: 20.0,
        progress_reward: Some(ProgressReward { box_weight: 10.0, walker_weight: 5.0, contact_distance: 0.6 }),
        ..MoveBoxToKTargets::default()
    };
    let mut e = env(WalkerKind::JumpingBall, TaskConfig::MoveBoxToKTargets(config));
    e.reset(4);
    // At rest, neither the walker nor the box moves: the progress terms pay (almost) nothing.
    let idle: f32 = (0..20).map(|_| e.step(&zeros(&e)).unwrap().reward).sum();
    assert!(idle.abs() < 0.05, "standing still earned {idle}");
    // The box put on the target: the first step of a rebuilt world pays no progress, so the
    // reward is the bonus alone, and the episode ends as in the sparse task.
    let t = e.targets()[0];
    e.place_box(t.x, t.y);
    let r = e.step(&zeros(&e)).unwrap();
    assert_eq!((r.reward, r.end, r.success), (20.0, EpisodeEnd::Terminated, true));
}

#[test]
fn move_box_then_go_pays_ten_per_subtask_and_fifty_for_both() {
    let mut e = env(WalkerKind::JumpingBall, TaskConfig::MoveBoxAndGoToAnother(MoveBoxAndGoToAnother::default()));
    let obs = e.reset(6);
    let task = group(&e, &obs, ObsGroup::Task);
    let (box_t, walker_t) = (hot(&task[6..8]), hot(&task[8..10]));
    assert_ne!(box_t, walker_t);
    let t = e.targets();
    e.place_box(t[box_t].x, t[box_t].y);
    let r = e.step(&zeros(&e)).unwrap();
    assert_eq!((r.reward, r.end), (10.0, EpisodeEnd::Running));
    let r = e.step(&zeros(&e)).unwrap();
    assert_eq!(r.reward, 0.0, "a sub-task pays once");
    e.place_walker(t[walker_t].x, t[walker_t].y);
    let r = e.step(&zeros(&e)).unwrap();
    assert_eq!((r.reward, r.end, r.success), (60.0, EpisodeEnd::Terminated, true));
}

#[test]
fn walking_reward_is_dense_and_small_at_rest() {
    let mut e = env(WalkerKind::JumpingBall, TaskConfig::Walking(Walking::default()));
    let obs = e.reset(1);
    assert_eq!(group(&e, &obs, ObsGroup::Task)[..4].iter().sum::<f32>(), 1.0);
    let r = e.step(&zeros(&e)).unwrap();
    assert!(r.reward > 0.0 && r.reward < 1e-3, "at rest the speed error is 3 m/s: {}", r.reward);
}

#[test]
fn shaped_reward_grows_towards_the_target() {
    let mut e = env(WalkerKind::JumpingBall, TaskConfig::GoToTargetShaped(GoToTargetShaped::default()));
    e.reset(8);
    let t = e.targets()[0];
    e.place_walker(t.x + 3.0, t.y);
    let far = e.step(&zeros(&e)).unwrap().reward;
    e.place_walker(t.x, t.y);
    let near = e.step(&zeros(&e)).unwrap().reward;
    assert!(near > 0.95 && far < near * 0.3, "near {near}, far {far}");
}

#[test]
fn time_limit_truncates_and_fall_terminates() {
    let mut spec = TaskSpec::new(WalkerKind::JumpingBall, TaskConfig::GoToMovingTarget(GoToMovingTarget::default()));
    spec.timing.time_limit = Some(0.25);
    let mut e = PhysicsEnv::new(&spec).unwrap();
    e.reset(0);
    let ends: Vec<_> = (0..10).map(|_| e.step(&[0.0; 3]).unwrap().end).collect();
    assert!(ends[..9].iter().all(|&x| x == EpisodeEnd::Running));
    assert_eq!(ends[9], EpisodeEnd::Truncated);
    assert_eq!(EpisodeEnd::Truncated.bootstrap(), 1.0);

    let mut h = env(WalkerKind::Humanoid, TaskConfig::Walking(Walking::default()));
    h.reset(0);
    let zero = zeros(&h);
    let end = (0..400).map(|_| h.step(&zero).unwrap().end).find(|e| e.is_end());
    assert_eq!(end, Some(EpisodeEnd::Terminated), "an unactuated humanoid falls (head below 0.9 m)");
    assert_eq!(EpisodeEnd::Terminated.bootstrap(), 0.0);
}

#[test]
fn bad_actions_are_errors_and_lose_nothing() {
    let mut e = env(WalkerKind::Quadruped, TaskConfig::GoToKTargets(GoToKTargets::default()));
    let first = e.reset(0);
    assert!(matches!(e.step(&[0.0; 3]), Err(SpecError::ActionLength { got: 3, expected: 8, .. })));
    let mut nan = vec![0.0; 8];
    nan[2] = f32::NAN;
    assert!(matches!(e.step(&nan), Err(SpecError::ActionNotFinite { index: 2, .. })));
    // Nothing moved: the next valid step starts from the reset state, like a fresh env.
    let mut fresh = env(WalkerKind::Quadruped, TaskConfig::GoToKTargets(GoToKTargets::default()));
    assert_eq!(fresh.reset(0), first);
    assert_eq!(e.step(&[0.5; 8]).unwrap(), fresh.step(&[0.5; 8]).unwrap());
    // Out-of-range actions are clipped, not rejected.
    assert_eq!(e.step(&[7.0; 8]).unwrap(), fresh.step(&[1.0; 8]).unwrap());
}

#[test]
fn physics_blow_up_ends_the_episode_as_failed_with_finite_obs() {
    let mut e = env(WalkerKind::Quadruped, TaskConfig::GoToKTargets(GoToKTargets::default()));
    for bad in [1.0e7, f32::NAN] {
        let obs = e.reset(0);
        let torso = e.walker().body(0);
        let world = e.world_mut();
        let link = world.physics.multibody_joints.rigid_body_link(torso).copied().expect("torso is a multibody root");
        let mb = world.physics.multibody_joints.get_multibody_mut(link.multibody).expect("multibody");
        mb.generalized_velocity_mut()[0] = bad;
        let r = e.step(&[0.0; 8]).unwrap();
        assert_eq!(r.end, EpisodeEnd::Failed, "injected {bad}");
        assert_eq!(r.obs, obs, "the last good observation is handed on");
        assert!(r.obs.iter().all(|v| v.is_finite()));
        assert_eq!(e.step(&[0.0; 8]), Err(SpecError::EpisodeOver));
    }
}

#[test]
fn same_seed_same_bits_across_threads() {
    let make = || {
        (0..4)
            .map(|_| env(WalkerKind::Quadruped, TaskConfig::GoToKTargets(GoToKTargets::default())))
            .collect::<Vec<_>>()
    };
    // 0 threads: on the caller's rayon pool (`VecEnv::sharing_pool`), here the global one.
    let run = |threads: usize| {
        let mut v = if threads == 0 { VecEnv::sharing_pool(make(), 42) } else { VecEnv::new(make(), 42, threads) };
        let mut obs = v.reset();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut rewards = Vec::new();
        for _ in 0..150 {
            let acts: Vec<Vec<f32>> = (0..4).map(|_| (0..8).map(|_| rng.random_range(-1.0..1.0)).collect()).collect();
            let s = v.step(&acts).unwrap();
            rewards.extend(s.results.iter().map(|r| r.reward.to_bits()));
            obs = s.next_obs;
        }
        (obs.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>(), rewards)
    };
    let one = run(1);
    assert_eq!(one, run(1), "same seed, same thread count");
    assert_eq!(one, run(2), "thread count must not change trajectories");
    assert_eq!(one, run(0), "neither must stepping on a shared pool");
    let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
    assert_eq!(one, pool.install(|| run(0)), "nor the pool's size");
}

#[test]
fn vec_env_rejects_a_bad_action_before_stepping_any() {
    let envs = (0..2).map(|_| env(WalkerKind::JumpingBall, TaskConfig::Walking(Walking::default()))).collect();
    let mut v = VecEnv::new(envs, 0, 2);
    let first = v.reset();
    assert!(v.step(&[vec![0.0; 3], vec![f32::INFINITY, 0.0, 0.0]]).is_err());
    let positions: Vec<_> = v.envs().iter().map(|e| e.position()).collect();
    let mut fresh = VecEnv::new(
        (0..2).map(|_| env(WalkerKind::JumpingBall, TaskConfig::Walking(Walking::default()))).collect(),
        0,
        2,
    );
    assert_eq!(fresh.reset(), first);
    assert_eq!(positions, fresh.envs().iter().map(|e| e.position()).collect::<Vec<_>>());
}

/// The trainer's rounds: only the environments given an action move, an ended episode is not
/// reset, and a round starts every environment at episode r of its seed sequence.
#[test]
fn step_some_moves_only_the_given_environments_and_never_auto_resets() {
    let make = || -> Vec<PhysicsEnv> {
        (0..2).map(|_| env(WalkerKind::JumpingBall, TaskConfig::Walking(Walking::default()))).collect()
    };
    let mut v = VecEnv::new(make(), 7, 2);
    let start = v.reset_to_episode(3);
    let mut plain = make();
    let seed = infoasym_spec::atomic::episode_seed(7, 1, 3);
    assert_eq!(start[1], plain[1].reset(seed), "round 3 is episode 3 of each env");
    let still = v.envs()[1].position();
    let results = v.step_some(&[Some(&[1.0, 0.0, 0.0]), None]).unwrap();
    assert!(results[0].is_some() && results[1].is_none());
    assert_eq!(v.envs()[1].position(), still, "an environment given no action stays where it was");
    assert!(v.step_some(&[None, Some(&[f32::NAN, 0.0, 0.0])]).is_err(), "bad actions are still refused");
    // Run env 0 to its episode's end: the next step is refused, not silently a new episode.
    let mut ended = false;
    for _ in 0..10_000 {
        let r = v.step_some(&[Some(&[0.0, 0.0, 0.0]), None]).unwrap().remove(0).unwrap();
        if r.end.is_end() {
            ended = true;
            break;
        }
    }
    assert!(ended, "the episode has a time limit");
    assert_eq!(v.step_some(&[Some(&[0.0, 0.0, 0.0]), None]).unwrap_err(), SpecError::EpisodeOver);
}

fn with_camera(walker: WalkerKind, task: TaskConfig, side: usize) -> PhysicsEnv {
    let mut spec = TaskSpec::new(walker, task);
    spec.camera = Some(CameraConfig { width: side, height: side, ..CameraConfig::default() });
    PhysicsEnv::new(&spec).expect("valid spec")
}

#[test]
fn the_corridor_rewards_velocity_along_it_and_succeeds_past_its_end() {
    // No jutting walls, so a ball rolling straight ahead meets nothing.
    let open = RunThroughCorridor { wall_width: [0.0, 0.0], ..RunThroughCorridor::default() };
    let mut e = with_camera(WalkerKind::JumpingBall, TaskConfig::RunThroughCorridor(open.clone()), 8);
    let s = e.observation_spec().clone();
    assert_eq!(s.group(ObsGroup::Task).unwrap().dim, 0, "velocity is proprioception; the walls are in the image");
    assert_eq!(s.group(ObsGroup::EgocentricCamera).unwrap().dim, 8 * 8 * 3);
    assert_eq!(s.images().len(), 1);
    e.reset(0);
    let at_rest = e.step(&[0.0; 3]).unwrap().reward;
    assert!(at_rest < 0.01, "r = exp(-|0 - 3|^2) at rest: {at_rest}");
    let best = (0..80).map(|_| e.step(&[1.0, 0.0, 0.0]).unwrap().reward).fold(0.0f32, f32::max);
    assert!(best > 0.9, "rolling forward passes 3 m/s: best reward {best}");
    e.reset(0);
    assert!(!e.step(&[0.0; 3]).unwrap().success);
    e.place_walker(open.corridor_length + 0.5, 0.0);
    assert!(e.step(&[0.0; 3]).unwrap().success, "past the corridor's end");
    // dm_control's formula on request.
    let dm = RunThroughCorridor { reward: CorridorReward::DmControl, ..open };
    let mut e = env(WalkerKind::JumpingBall, TaskConfig::RunThroughCorridor(dm));
    e.reset(0);
    assert_eq!(e.step(&[0.0; 3]).unwrap().reward, 0.0, "max(0, 1 - |0 - 3| / 3) = 0 at rest");
}

#[test]
fn corridors_and_mazes_are_redrawn_per_episode_and_follow_the_seed() {
    for task in [
        TaskConfig::RunThroughCorridor(RunThroughCorridor::default()),
        TaskConfig::ForageInMaze(ForageInMaze::default()),
    ] {
        let mut e = with_camera(WalkerKind::Quadruped, task.clone(), 16);
        let scene = |e: &mut PhysicsEnv, seed| {
            let obs = e.reset(seed);
            (infoasym_envs::scene::shapes(e.world()), group(e, &obs, ObsGroup::EgocentricCamera).to_vec())
        };
        let (a, image_a) = scene(&mut e, 1);
        let (b, _) = scene(&mut e, 2);
        let (a_again, image_again) = scene(&mut e, 1);
        assert_ne!(a, b, "{}: a new episode, a new arena", task.kind());
        assert_eq!(a, a_again, "{}: the seed decides the arena", task.kind());
        assert_eq!(image_a, image_again, "{}: and what the camera sees", task.kind());
    }
}

#[test]
fn foraging_pays_per_apple_and_ends_when_all_are_eaten() {
    let config = ForageInMaze { num_apples: 3, ..ForageInMaze::default() };
    let mut e = with_camera(WalkerKind::JumpingBall, TaskConfig::ForageInMaze(config), 8);
    assert_eq!(e.observation_spec().group(ObsGroup::Task).unwrap().dim, 0, "apples are seen, not told");
    e.reset(4);
    assert_eq!(e.targets().len(), 3);
    let first = e.step(&[0.0; 3]).unwrap();
    assert_eq!((first.reward, first.end), (0.0, EpisodeEnd::Running), "spawned on no apple");
    let mut total = 0.0;
    for k in 0..3 {
        let apple = e.targets()[0];
        e.place_walker(apple.x, apple.y);
        let r = e.step(&[0.0; 3]).unwrap();
        total += r.reward;
        assert!(r.success && r.reward >= 1.0, "apple {k}: {r:?}");
        assert_eq!(e.targets().len(), 2 - k, "an eaten apple is gone");
        let expected = if k == 2 { EpisodeEnd::Terminated } else { EpisodeEnd::Running };
        assert_eq!(r.end, expected, "apple {k}");
    }
    assert_eq!(total, 3.0, "r = 1 per apple, once each");
}

#[test]
fn foraging_counts_success_from_the_set_number_of_apples() {
    let config = ForageInMaze { num_apples: 3, success_apples: 2, ..ForageInMaze::default() };
    let mut e = with_camera(WalkerKind::JumpingBall, TaskConfig::ForageInMaze(config), 8);
    e.reset(4);
    let successes: Vec<bool> = (0..3)
        .map(|_| {
            let apple = e.targets()[0];
            e.place_walker(apple.x, apple.y);
            let r = e.step(&[0.0; 3]).unwrap();
            assert!(r.reward >= 1.0, "an apple is still paid for: {r:?}");
            r.success
        })
        .collect();
    assert_eq!(successes, [false, true, true], "success from the second apple on");
}

#[test]
fn camera_and_maze_settings_are_checked_and_name_their_field() {
    let p = std::path::Path::new("tasks/x.toml");
    let base = "walker = \"quadruped\"\n[task]\nkind = \"forage_in_maze\"\n";
    let bad = [
        (format!("{base}[camera]\nwidth = 0\n"), "camera.width"),
        (format!("{base}[camera]\nfov = 200.0\n"), "camera.fov"),
        (format!("{base}[camera]\nlens = 3\n"), "lens"),
        ("walker = \"quadruped\"\n[task]\nkind = \"forage_in_maze\"\nmaze_width = 10\n".to_string(), "task.maze_width"),
        (format!("{base}num_apples = 4\nsuccess_apples = 5\n"), "task.success_apples"),
        (
            "walker = \"quadruped\"\n[task]\nkind = \"run_through_corridor\"\nwall_width = [3.0, 5.0]\n".to_string(),
            "task.wall_width",
        ),
    ];
    for (text, field) in bad {
        let err = TaskSpec::parse(&text, Some(p)).unwrap_err().to_string();
        assert!(err.contains(field) && err.contains("tasks/x.toml"), "{field}: {err}");
    }
}
