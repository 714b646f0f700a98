//! Walker dynamics parity with dm_control (MuJoCo): the same open-loop actions at the same
//! timesteps (control 0.025 s, physics 0.005 s) must move our walkers about as far as they move
//! dm_control's. The reference figures come from `../shared/anchors/walker_parity.py`
//! (dm_control 1.0.52, MuJoCo 4.0.1), which drives `Ant` and `JumpingBallWithHead` on a `Floor`:
//!
//! | test | dm_control |
//! |---|---|
//! | quadruped, mean speed over 48 open-loop sinusoidal gaits | 0.121 m/s |
//! | quadruped, best of the 48 (printed, not asserted) | 0.72 m/s |
//! | quadruped root height after 2 s of zero action | 0.518 m |
//! | jumping ball, constant roll = 1 for 10 s | 4.76 m/s |
//!
//! Speeds must land within ±25 % of those, the rest height within ±10 %. Run with
//! `--nocapture` to see every gait's speed beside the anchor's.
//!
//! Why the mean and not the best gait: each episode ends at the first non-foot contact, and the
//! fastest gaits are the ones that end early (dm_control's best, 0.72 m/s, lasts 142 of 400
//! steps). Their speed is chaotic in the parameters: moving our limit softness from 3.98 Hz to
//! 4.0 Hz moved our best gait from 1.09 to 0.56 m/s, while the mean over the 48 stayed at
//! 0.11–0.14 m/s.

#![allow(clippy::unwrap_used)]

use infoasym_envs::PhysicsEnv;
use infoasym_envs::task_spec::*;
use infoasym_spec::{Env, EpisodeEnd};
use std::f32::consts::PI;

const DMC_MEAN_GAIT: f32 = 0.121;
const DMC_BEST_GAIT: f32 = 0.72;
const DMC_REST_HEIGHT: f32 = 0.518;
const DMC_ROLL_SPEED: f32 = 4.76;
const CONTROL_DT: f32 = 0.025;

/// dm_control's timing on a plain floor: control 0.025 s, physics 0.005 s, 10 s episodes.
fn floor_env(walker: WalkerKind) -> PhysicsEnv {
    let mut spec = TaskSpec::new(walker, TaskConfig::GoToTargetShaped(GoToTargetShaped::default()));
    spec.timing = Timing { control_dt: Some(CONTROL_DT), physics_dt: Some(0.005), time_limit: Some(10.0) };
    PhysicsEnv::new(&spec).unwrap()
}

/// Horizontal start-to-end speed of `action(t)` over one 10 s episode, which ends early, as the
/// anchor's `GoToTarget` does, at the first contact of a non-foot link with the floor.
fn speed(env: &mut PhysicsEnv, mut action: impl FnMut(usize) -> Vec<f32>) -> f32 {
    env.reset(0);
    let p0 = env.position();
    let mut steps = 0;
    for t in 0..400 {
        let r = env.step(&action(t)).unwrap();
        steps += 1;
        assert_ne!(r.end, EpisodeEnd::Failed, "physics blew up at step {t}");
        if r.end.is_end() || env.walker().non_foot_ground_contact(env.world()) {
            break;
        }
    }
    let p1 = env.position();
    let v = ((p1[0] - p0[0]).powi(2) + (p1[1] - p0[1]).powi(2)).sqrt() / (steps as f32 * CONTROL_DT);
    eprint!("[{steps} steps] ");
    v
}

/// The anchor's gait family: `a[2 leg] = sin(w)`, `a[2 leg + 1] = sin(w + lag)`,
/// `w = 2π f t + phase(leg)`; phases diagonal (legs 0, 2 vs 1, 3 in antiphase) or a wave
/// (leg i at i·π/2). Actuator order front_left, front_right, back_right, back_left, as dm_control.
fn gait(f: f32, lag: f32, diagonal: bool) -> impl FnMut(usize) -> Vec<f32> {
    move |t| {
        let mut a = vec![0.0; 8];
        for leg in 0..4 {
            let phase = if diagonal { if leg % 2 == 0 { 0.0 } else { PI } } else { leg as f32 * PI / 2.0 };
            let w = 2.0 * PI * f * t as f32 * CONTROL_DT + phase;
            a[2 * leg] = w.sin();
            a[2 * leg + 1] = (w + lag).sin();
        }
        a
    }
}

fn within(ours: f32, theirs: f32, tolerance: f32) -> bool {
    (ours / theirs - 1.0).abs() <= tolerance
}

#[test]
fn quadruped_open_loop_gaits_match_dm_control() {
    let mut env = floor_env(WalkerKind::Quadruped);
    let mut speeds = Vec::new();
    let mut best = (0.0f32, String::new());
    for f in [0.5, 1.0, 1.5, 2.0, 3.0, 4.0] {
        for lag in [0.0, PI / 2.0, -PI / 2.0, PI] {
            for diagonal in [true, false] {
                let v = speed(&mut env, gait(f, lag, diagonal));
                let name = format!("f={f} lag={lag:.2} {}", if diagonal { "diagonal" } else { "wave" });
                eprintln!("quadruped gait {name}: {v:.3} m/s");
                if v > best.0 {
                    best = (v, name);
                }
                speeds.push(v);
            }
        }
    }
    let mean = speeds.iter().sum::<f32>() / speeds.len() as f32;
    eprintln!("quadruped best gait {:.3} m/s at {} (dm_control {DMC_BEST_GAIT})", best.0, best.1);
    eprintln!("quadruped mean over {} gaits {mean:.3} m/s (dm_control {DMC_MEAN_GAIT})", speeds.len());
    assert!(
        within(mean, DMC_MEAN_GAIT, 0.25),
        "mean open-loop gait speed {mean:.3} m/s, dm_control {DMC_MEAN_GAIT} m/s: outside ±25 %"
    );
}

#[test]
fn quadruped_rest_height_matches_dm_control() {
    let mut env = floor_env(WalkerKind::Quadruped);
    env.reset(0);
    for _ in 0..80 {
        env.step(&[0.0; 8]).unwrap();
    }
    let z = env.position()[2];
    eprintln!("quadruped rest height {z:.3} m (dm_control {DMC_REST_HEIGHT})");
    assert!(within(z, DMC_REST_HEIGHT, 0.10), "rest height {z:.3} m, dm_control {DMC_REST_HEIGHT} m: outside ±10 %");
}

#[test]
fn jumping_ball_constant_roll_matches_dm_control() {
    let mut env = floor_env(WalkerKind::JumpingBall);
    let v = speed(&mut env, |_| vec![1.0, 0.0, 0.0]);
    eprintln!("jumping ball constant roll {v:.3} m/s (dm_control {DMC_ROLL_SPEED})");
    assert!(
        within(v, DMC_ROLL_SPEED, 0.25),
        "constant roll {v:.3} m/s, dm_control {DMC_ROLL_SPEED} m/s: outside ±25 %"
    );
}

/// The spec-v2 attractor: a held kick must not stop the ball rolling (the shell stays on the
/// floor; only the head rises).
#[test]
fn jumping_ball_rolls_with_the_kick_held() {
    let mut env = floor_env(WalkerKind::JumpingBall);
    let rolling = speed(&mut env, |_| vec![1.0, 0.0, 0.0]);
    let kicked = speed(&mut env, |_| vec![1.0, 0.0, 1.0]);
    eprintln!("jumping ball roll {rolling:.3} m/s, roll with kick held {kicked:.3} m/s");
    assert!(kicked > 0.5 * rolling, "a held kick slowed rolling from {rolling:.3} to {kicked:.3} m/s");
}
