//! `infoasym oracle <spec.toml>`: the exact tabular solution, printed and drawn.

use crate::flags::OracleArgs;
use crate::plot;
use anyhow::Context;
use infoasym_oracle::{OracleSpec, TabularMdp, report};
use std::process::ExitCode;

/// Runs the oracle.
pub fn run(args: OracleArgs) -> anyhow::Result<ExitCode> {
    let spec = OracleSpec::load(&args.spec)?;
    let (rep, solved) = report::run(&spec)?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let json = serde_json::to_string_pretty(&rep)?;
    infoasym::spec::atomic::atomic_write(&args.out.join("report.json"), json.as_bytes())?;
    if args.json {
        println!("{json}");
    } else {
        let f = &rep.fixed_default;
        println!("MDP: {} states x {} actions, gamma {}, alpha {}", rep.size.0, rep.size.1, spec.gamma, spec.alpha);
        println!("fixed uniform pi0: soft VI objective {:.10}", f.soft_vi_objective);
        println!("                   conic (clarabel)  {:.10}  ({} iterations)", f.conic_objective, f.conic_iterations);
        println!("                   |gap| {:.2e}, max policy gap {:.2e}", f.objective_gap, f.max_policy_gap);
        for l in &rep.learned {
            let last = l.history.last();
            println!(
                "learned pi0 on x^D = {:<8}: objective {:.6} -> {:.6} in {} rounds (monotone: {}); E[KL pi||pi0] {:.4}, I(x^G;a|x^D) {:.4}, E[KL pi||uniform] {:.4}, KL before last pi0 step {:.2e}",
                l.info,
                l.history.first().map_or(f64::NAN, |h| h.objective_after_policy),
                last.map_or(f64::NAN, |h| h.objective_after_default),
                l.history.len(),
                l.monotone,
                l.expected_kl,
                l.conditional_mi,
                l.expected_kl_to_uniform,
                last.map_or(f64::NAN, |h| h.kl_before_default_step),
            );
        }
    }
    for ((mdp, pi, pi0), learned) in solved.iter().zip(&rep.learned) {
        if !args.json {
            vtrace_line(mdp, pi, pi0, &learned.info, spec.alpha, learned.history.len())?;
        }
        if let Some(path) = draw(mdp, pi, pi0, &learned.info, &args.out)? {
            println!("wrote {}", path.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Heatmaps of π0(a | cell) and π(a | cell, goal), one panel per action.
fn draw(
    mdp: &TabularMdp,
    pi: &[f64],
    pi0: &[f64],
    info: &str,
    out: &std::path::Path,
) -> anyhow::Result<Option<std::path::PathBuf>> {
    let Some(grid) = &mdp.grid else { return Ok(None) };
    let (w, h, m) = (grid.width, grid.height, mdp.n_actions);
    let cells = w * h;
    let table = |p: &[f64], goal: usize, a: usize| -> Vec<Vec<f64>> {
        (0..h).map(|y| (0..w).map(|x| p[(goal * cells + y * w + x) * m + a]).collect()).collect()
    };
    let mut rows = vec![format!("pi0 ({info})")];
    let mut panels: Vec<Vec<Vec<f64>>> = (0..m).map(|a| table(pi0, 0, a)).collect();
    for (g, goal) in grid.goals.iter().enumerate() {
        rows.push(format!("pi, goal {:?}", goal));
        panels.extend((0..m).map(|a| table(pi, g, a)));
    }
    let path = out.join(format!("policies_{info}.png"));
    plot::heatmaps(
        &path,
        &format!("action probabilities per cell, default sees {info}"),
        &rows,
        &mdp.action_names,
        &panels,
    )?;
    Ok(Some(path))
}

/// The tabular V-trace learner (`infoasym_learn::vtrace::tabular`) on the same MDP and
/// information set, beside the oracle's alternation: its objective and how far its π and π0 are
/// from the oracle's.
fn vtrace_line(mdp: &TabularMdp, pi: &[f64], pi0: &[f64], info: &str, alpha: f64, rounds: usize) -> anyhow::Result<()> {
    let got = infoasym::tabular_check::learn_on(mdp, alpha);
    let got_pi0 = mdp.expand_default(&got.default_per_class);
    let objective = infoasym_oracle::soft_vi::objective(mdp, &got.policy, &got_pi0, alpha)?;
    let worst = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    println!(
        "  tabular V-trace learner (K = 10, P_d = 20, 40k iterations): objective {objective:.6}; max |pi - oracle| {:.2e}, max |pi0 - oracle| {:.2e} (oracle after {rounds} rounds; `{info}`)",
        worst(&got.policy, pi),
        worst(&got_pi0, pi0)
    );
    Ok(())
}
