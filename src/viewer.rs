//! The replay viewer: one self-contained HTML page that replays recorded episodes in 3-D in a
//! browser — every collider as its shape with its pose per control step, the arena, the targets,
//! the box, and the per-step KL[π‖π0] (or reward) plotted under the scene with a marker that
//! follows playback; play, pause, scrub, speed, episode, a camera that follows the walker and
//! orbits. three.js (`vendor/three`, MIT) is embedded in the page, so it opens with no network.
//! Episodes come from the one evaluation loop (`evaluation::run_episode_range`'s records).

use crate::evaluation::StepRecord;
use anyhow::Context;
use infoasym_envs::{PhysicsEnv, TaskSpec};
use serde::Serialize;
use std::path::Path;

const TEMPLATE: &str = include_str!("viewer.html");
const THREE: &str = include_str!("../vendor/three/three.module.min.js");

/// One episode as the page replays it.
#[derive(Serialize)]
struct Episode {
    /// Return.
    #[serde(rename = "return")]
    total: f32,
    /// Walker root positions, 3 per step.
    root: Vec<f64>,
    /// Collider poses per step (7 per collider).
    poses: Vec<Vec<f64>>,
    /// Target positions per step (3 per target).
    targets: Vec<Vec<f64>>,
    /// The commanded target per step (`null` where the task has no command).
    command: Vec<Option<usize>>,
    /// KL[π‖π0] per step (`null` without a default).
    kl: Vec<Option<f64>>,
    /// Reward per step.
    reward: Vec<f64>,
    /// The episode's colliders, when its arena differs from the first episode's.
    #[serde(skip_serializing_if = "Option::is_none")]
    shapes: Option<Vec<infoasym_envs::scene::SceneShape>>,
}

#[derive(Serialize)]
struct Replay<'a> {
    title: &'a str,
    control_dt: f32,
    target_radius: f32,
    camera_distance: f32,
    shapes: Vec<infoasym_envs::scene::SceneShape>,
    episodes: Vec<Episode>,
}

/// Millimetres (and thousandths of a quaternion component) are what a viewer can show; rounding
/// keeps 10 quadruped episodes of 400 steps near 3 MB.
fn mm(v: f32) -> f64 {
    (f64::from(v) * 1000.0).round() / 1000.0
}

/// The template with each placeholder, in the order given (their order in it), replaced by its
/// text; inserted text is never searched for the placeholders that follow.
fn fill(template: &str, parts: &[(&str, &str)]) -> anyhow::Result<String> {
    let (mut out, mut rest) =
        (String::with_capacity(template.len() + parts.iter().map(|p| p.1.len()).sum::<usize>()), template);
    for (key, text) in parts {
        let (head, tail) = rest.split_once(key).with_context(|| format!("the viewer template lacks {key}"))?;
        out.push_str(head);
        out.push_str(text);
        rest = tail;
    }
    out.push_str(rest);
    Ok(out)
}

/// Writes the replay page for `records` (episodes of `spec`) to `path`.
pub fn write_replay(path: &Path, spec: &TaskSpec, records: &[StepRecord], title: &str) -> anyhow::Result<()> {
    let first = match records.first().and_then(|r| r.shapes.clone()) {
        Some(shapes) => shapes,
        None => {
            let mut env = PhysicsEnv::new(spec)?;
            let _ = infoasym_spec::Env::reset(&mut env, 0);
            infoasym_envs::scene::shapes(env.world())
        }
    };
    let mut shapes = first.clone();
    let mut episodes: Vec<Episode> = Vec::new();
    for r in records {
        if r.step == 0 || episodes.is_empty() {
            let own = r.shapes.clone().filter(|s| *s != first);
            shapes = own.clone().unwrap_or_else(|| first.clone());
            episodes.push(Episode {
                total: 0.0,
                root: vec![],
                poses: vec![],
                targets: vec![],
                command: vec![],
                kl: vec![],
                reward: vec![],
                shapes: own,
            });
        }
        let e = episodes.last_mut().context("no episode")?;
        if r.poses.len() != shapes.len() {
            anyhow::bail!(
                "step {} of episode {} has {} collider poses; the scene has {}",
                r.step,
                r.episode,
                r.poses.len(),
                shapes.len()
            );
        }
        e.total += r.reward;
        e.root.extend(r.position.iter().map(|&v| mm(v)));
        e.poses.push(r.poses.iter().flatten().map(|&v| mm(v)).collect());
        e.targets.push(r.targets.iter().flatten().map(|&v| mm(v)).collect());
        e.command.push(r.command);
        e.kl.push(r.kl.is_finite().then(|| f64::from(r.kl)));
        e.reward.push(f64::from(r.reward));
    }
    if episodes.is_empty() {
        anyhow::bail!("nothing to replay: no recorded steps");
    }
    let timing = spec.timing();
    let replay = Replay {
        title,
        control_dt: timing.control_dt,
        target_radius: 0.25,
        camera_distance: if spec.walker == infoasym_envs::WalkerKind::JumpingBall { 3.0 } else { 4.0 },
        shapes: first,
        episodes,
    };
    // Inside <script> elements nothing may read as a closing tag.
    let json = serde_json::to_string(&replay)?.replace("</", "<\\/");
    let title_html = title.replace('&', "&amp;").replace('<', "&lt;");
    let page = fill(TEMPLATE, &[("{{TITLE}}", &title_html), ("{{THREE}}", THREE), ("{{DATA}}", &json)])?;
    crate::learn::run::checkpoint::atomic_write(path, page.as_bytes())?;
    Ok(())
}
