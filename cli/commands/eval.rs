//! `infoasym eval <run-dir>`: deterministic (mean-action) evaluation, optional per-step record of
//! position and KL[π‖π0] (the paper's Figure 4: KL spikes near targets), and plots.

use crate::flags::EvalArgs;
use crate::plot::{self, Series};
use anyhow::Context;
use infoasym_envs::{PhysicsEnv, TaskSpec};
use infoasym_learn::acting::Actor;
use infoasym_learn::distributions::kl_slice;
use infoasym_learn::metrics::MetricsLog;
use infoasym_learn::trainer::load_run;
use infoasym_spec::Env;
use serde::Serialize;
use std::io::Write;
use std::path::Path;
use std::process::ExitCode;

/// Evaluation protocol and result.
#[derive(Debug, Clone, Serialize, serde::Deserialize, PartialEq)]
pub struct EvalReport {
    /// Episodes.
    pub episodes: usize,
    /// Base seed of the evaluation episodes.
    pub seed: u64,
    /// Mean return.
    pub mean_return: f32,
    /// Success rate.
    pub success_rate: f32,
    /// Per-episode returns.
    pub returns: Vec<f32>,
    /// Mean horizontal path length of the walker's root per episode, metres (does it walk?).
    #[serde(default)]
    pub mean_distance: f32,
    /// Mean horizontal displacement of the box from its spawn to the episode's end, metres, on
    /// tasks with a box (does it move the box?).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean_box_displacement: Option<f32>,
}

/// Evaluates `policy` (mean actions) on `spec`, recording steps when asked. `default` gives the
/// per-step KL[π‖π0].
pub fn evaluate(
    spec: &TaskSpec,
    policy: &Actor,
    default: Option<&Actor>,
    episodes: usize,
    seed: u64,
    record: Option<&mut Vec<Rec>>,
) -> anyhow::Result<EvalReport> {
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
    let act = |obs: &[f32]| -> anyhow::Result<(Vec<f32>, f32)> {
        let acted = policy.act(&[obs], &mut rng, true)?.remove(0);
        let kl = match default {
            Some(d) => {
                let (m0, s0) = d.distribution(&[obs])?;
                kl_slice(&acted.mean, &acted.std, &m0[0], &s0[0])
            }
            None => f32::NAN,
        };
        Ok((acted.action, kl))
    };
    run_episodes(spec, episodes, seed, act, record)
}

/// The same protocol with uniformly random actions in [-1, 1] (the baseline that "does the
/// default do something?" is measured against).
pub fn evaluate_random(spec: &TaskSpec, action_dim: usize, episodes: usize, seed: u64) -> anyhow::Result<EvalReport> {
    use rand::Rng;
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed ^ 0xA11CE);
    let act = |_: &[f32]| Ok(((0..action_dim).map(|_| rng.random_range(-1.0f32..=1.0)).collect(), f32::NAN));
    run_episodes(spec, episodes, seed, act, None)
}

/// The one episode loop of `eval`, `zoo verify --eval`, `zoo behaviour` and publishing:
/// `act(observation) -> (action, KL[π‖π0])`.
fn run_episodes(
    spec: &TaskSpec,
    episodes: usize,
    seed: u64,
    mut act: impl FnMut(&[f32]) -> anyhow::Result<(Vec<f32>, f32)>,
    mut record: Option<&mut Vec<Rec>>,
) -> anyhow::Result<EvalReport> {
    let mut env = PhysicsEnv::new(spec)?;
    let (mut returns, mut successes) = (Vec::new(), 0usize);
    let (mut distance, mut box_moved) = (0.0f32, None::<f32>);
    let xy = |a: [f32; 3], b: [f32; 3]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    for ep in 0..episodes {
        let mut obs = env.reset(infoasym_envs::vec_env::episode_seed(seed, 0, ep as u64));
        let (box_start, mut at) = (env.box_position(), env.position());
        let (mut ret, mut success, mut t) = (0.0f32, false, 0usize);
        loop {
            let (action, kl) = act(&obs)?;
            let r = env.step(&action)?;
            ret += r.reward;
            success |= r.success;
            distance += xy(env.position(), at);
            at = env.position();
            if let Some(rec) = record.as_deref_mut() {
                let targets = env.targets().iter().map(|p| [p.x, p.y, p.z]).collect();
                rec.push(Rec {
                    episode: ep,
                    step: t,
                    position: env.position(),
                    reward: r.reward,
                    kl,
                    targets,
                    box_position: env.box_position(),
                });
            }
            t += 1;
            obs = r.obs;
            if r.end.is_end() {
                break;
            }
        }
        if let (Some(start), Some(end)) = (box_start, env.box_position()) {
            *box_moved.get_or_insert(0.0) += xy(end, start);
        }
        returns.push(ret);
        successes += usize::from(success);
    }
    let n = episodes.max(1) as f32;
    Ok(EvalReport {
        episodes,
        seed,
        mean_return: returns.iter().sum::<f32>() / n,
        success_rate: successes as f32 / n,
        returns,
        mean_distance: distance / n,
        mean_box_displacement: box_moved.map(|d| d / n),
    })
}

/// The task spec embedded in a run's provenance.
pub fn run_task_spec(info: &infoasym_learn::trainer::RunInfo) -> anyhow::Result<TaskSpec> {
    let v = info.provenance.get("task_spec").context("run.json has no embedded task_spec")?;
    let spec: TaskSpec = serde_json::from_value(v.clone()).context("decoding the embedded task spec")?;
    spec.validate(None)?;
    Ok(spec)
}

/// Runs `eval`.
pub fn run(args: EvalArgs) -> anyhow::Result<ExitCode> {
    let info = infoasym_learn::trainer::read_run_info(&args.run_dir)?;
    let spec = run_task_spec(&info)?;
    let env = PhysicsEnv::new(&spec)?;
    let (_, policy, default) = load_run(&args.run_dir, env.observation_spec())?;
    let mut rec = Vec::new();
    let report =
        evaluate(&spec, &policy, default.as_ref(), args.episodes, args.seed, args.record.as_ref().map(|_| &mut rec))?;
    println!("{}", serde_json::to_string_pretty(&report)?);
    if let Some(path) = &args.record {
        let mut f = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
        writeln!(f, "episode,t,x,y,z,reward,kl,box_x,box_y")?;
        for r in &rec {
            let (p, b) = (r.position, r.box_position);
            let (bx, by) = b.map_or((String::new(), String::new()), |b| (b[0].to_string(), b[1].to_string()));
            writeln!(f, "{},{},{},{},{},{},{},{bx},{by}", r.episode, r.step, p[0], p[1], p[2], r.reward, r.kl)?;
        }
        let png = path.with_extension("png");
        plot_record(&png, &rec)?;
        println!("wrote {} and {}", path.display(), png.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// One recorded step.
pub struct Rec {
    /// Episode index.
    pub episode: usize,
    /// Control step within the episode.
    pub step: usize,
    /// Walker root position.
    pub position: [f32; 3],
    /// Reward of the step.
    pub reward: f32,
    /// KL[π‖π0] at the step's observation (NaN without a default).
    pub kl: f32,
    /// Target positions.
    pub targets: Vec<[f32; 3]>,
    /// Box position, on tasks with a box.
    pub box_position: Option<[f32; 3]>,
}

/// Trajectory of the first episode (with its targets) and KL[π‖π0] over time (Figure 4).
fn plot_record(path: &Path, rec: &[Rec]) -> anyhow::Result<()> {
    let first: Vec<&Rec> = rec.iter().filter(|r| r.episode == 0).collect();
    let mut lines = vec![Series {
        label: "walker (x, y)".into(),
        points: first.iter().map(|r| (r.position[0] as f64, r.position[1] as f64)).collect(),
        band: None,
    }];
    let box_path: Vec<(f64, f64)> =
        first.iter().filter_map(|r| r.box_position.map(|b| (b[0] as f64, b[1] as f64))).collect();
    if !box_path.is_empty() {
        lines.push(Series { label: "box (x, y)".into(), points: box_path, band: None });
    }
    let mut targets = Vec::new();
    for r in &first {
        for t in &r.targets {
            let p = (t[0] as f64, t[1] as f64);
            if !targets.contains(&p) {
                targets.push(p);
            }
        }
    }
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let dir = path.parent().unwrap_or(Path::new("."));
    plot::scatter_and_line(
        &dir.join(format!("{stem}_trajectory.png")),
        if lines.len() > 1 {
            "episode 0: walker (blue), box (orange), targets"
        } else {
            "trajectory (episode 0) and targets"
        },
        &lines,
        &targets,
    )?;
    let kl = Series {
        label: "KL[pi || pi0]".into(),
        points: first.iter().map(|r| (r.step as f64, r.kl as f64)).collect(),
        band: None,
    };
    let reward = Series {
        label: "reward".into(),
        points: first.iter().map(|r| (r.step as f64, r.reward as f64)).collect(),
        band: None,
    };
    plot::line_chart(
        path,
        "KL to the default policy along the trajectory",
        "control step",
        "nats / reward",
        &[kl, reward],
    )
}

/// `curves.png` in a run folder: return and success vs transitions processed by the learner.
pub fn plot_curves(dir: &Path) -> anyhow::Result<()> {
    let rows = MetricsLog::read(dir)?;
    let pts = |f: &dyn Fn(&infoasym_learn::metrics::MetricsRow) -> f32| -> Vec<(f64, f64)> {
        rows.iter().map(|r| (r.transitions_processed as f64, f(r) as f64)).collect()
    };
    plot::line_chart(
        &dir.join("curves.png"),
        "episode return vs transitions processed by the learner",
        "transitions processed",
        "return",
        &[Series { label: "episode return".into(), points: pts(&|r| r.episode_return), band: None }],
    )
}
