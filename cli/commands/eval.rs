//! `infoasym eval <run-dir>`: deterministic (mean-action) evaluation, optional per-step record of
//! position and KL[π‖π0] (the paper's Figure 4: KL spikes near targets), and plots.

use crate::flags::EvalArgs;
use crate::plot::{self, Series};
use anyhow::Context;
use infoasym::evaluation::{StepRecord, evaluate, run_task_spec};
use infoasym_envs::PhysicsEnv;
use infoasym_learn::run::folder::load_run;
use infoasym_learn::run::metrics::MetricsLog;
use infoasym_spec::Env;
use std::io::Write;
use std::path::Path;
use std::process::ExitCode;

/// |a| above which a mean-action component counts as saturated (tanh(μ) with |μ| > 3.8).
const SATURATED: f32 = 0.999;

/// Runs `eval`.
pub fn run(args: EvalArgs) -> anyhow::Result<ExitCode> {
    let info = infoasym_learn::run::folder::read_run_info(&args.run_dir)?;
    let spec = run_task_spec(&info)?;
    let env = PhysicsEnv::new(&spec)?;
    let (_, policy, default) = load_run(&args.run_dir, env.observation_spec())?;
    let mut rec = Vec::new();
    let recording = args.record.is_some() || args.html.is_some();
    let report = evaluate(&spec, &policy, default.as_ref(), args.episodes, args.seed, recording.then_some(&mut rec))?;
    println!("{}", serde_json::to_string_pretty(&report)?);
    if let Some(page) = &args.html {
        let title = format!("{} — mean actions, episodes from seed {}", args.run_dir.display(), args.seed);
        infoasym::viewer::write_replay(page, &spec, &rec, &title)?;
        eprintln!("wrote {}", page.display());
    }
    if let Some(path) = &args.record {
        let mut f = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
        // One column per action component after the fixed ones (a0, a1, …: the walker's actuators
        // in its action order).
        let dims = rec.first().map_or(0, |r| r.action.len());
        let action_names: String = (0..dims).map(|i| format!(",a{i}")).collect();
        writeln!(f, "episode,t,x,y,z,reward,kl,box_x,box_y{action_names}")?;
        for r in &rec {
            let (p, b) = (r.position, r.box_position);
            let (bx, by) = b.map_or((String::new(), String::new()), |b| (b[0].to_string(), b[1].to_string()));
            let actions: String = r.action.iter().map(|a| format!(",{a}")).collect();
            writeln!(
                f,
                "{},{},{},{},{},{},{},{bx},{by}{actions}",
                r.episode, r.step, p[0], p[1], p[2], r.reward, r.kl
            )?;
        }
        // A saturated mean (|tanh μ| ≈ 1) no longer moves with small weight changes: say how much
        // of the recorded behaviour is at the bound, the first thing to look at when a policy's
        // evaluations stop changing.
        let components = rec.iter().map(|r| r.action.len()).sum::<usize>();
        if components > 0 {
            let saturated = rec.iter().flat_map(|r| &r.action).filter(|a| a.abs() > SATURATED).count();
            println!(
                "mean action at the bound (|a| > {SATURATED}) in {saturated} of {components} components ({:.1} %)",
                100.0 * saturated as f64 / components as f64
            );
        }
        let png = path.with_extension("png");
        plot_record(&png, &rec)?;
        println!("wrote {} and {}", path.display(), png.display());
        if spec.camera.is_some() {
            let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            let strip = path.with_file_name(format!("{stem}_camera.png"));
            let n = infoasym::evaluation::write_camera_strip(&strip, &spec, &rec, 10)?;
            println!("wrote {} ({n} camera frames of episode 0)", strip.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Trajectory of the first episode (with its targets) and KL[π‖π0] over time (Figure 4).
fn plot_record(path: &Path, rec: &[StepRecord]) -> anyhow::Result<()> {
    let first: Vec<&StepRecord> = rec.iter().filter(|r| r.episode == 0).collect();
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
    let pts = |f: &dyn Fn(&infoasym_learn::run::metrics::MetricsRow) -> f32| -> Vec<(f64, f64)> {
        rows.iter().map(|r| (r.transitions_processed as f64, f(r) as f64)).collect()
    };
    plot::line_chart(
        &dir.join("curves.png"),
        "episode return vs transitions processed by the learner",
        "transitions processed",
        "return",
        &[Series { label: "episode return".into(), points: pts(&|r| r.episode_return), band: None }],
    )?;
    plot_evaluations(dir)
}

/// `evaluation.png` beside `eval.csv` when the run evaluated periodically: success, return and
/// KL[π‖π0] of the mean-action episodes over env steps.
fn plot_evaluations(dir: &Path) -> anyhow::Result<()> {
    if !dir.join("eval.csv").exists() {
        return Ok(());
    }
    let rows = infoasym_learn::run::evaluation::EvalLog::read(dir)?;
    let line = |f: &dyn Fn(&infoasym_learn::run::evaluation::EvalOutcome) -> f32| -> Vec<(f64, f64)> {
        rows.iter().map(|r| (r.env_steps as f64, f(&r.outcome) as f64)).collect()
    };
    let panel = |y_label: &str, points: Vec<(f64, f64)>| plot::Panel {
        y_label: y_label.into(),
        arms: vec![plot::ArmLines { label: "this run".into(), seeds: vec![], summary: points, dashed: false }],
    };
    plot::panel_figure(
        &dir.join("evaluation.png"),
        "Evaluation (mean actions, a fixed list of episodes)",
        &[
            panel("success rate", line(&|o| o.success_rate)),
            panel("return", line(&|o| o.mean_return)),
            panel("KL[π‖π0] (nats/step)", line(&|o| o.mean_kl)),
        ],
    )
}
