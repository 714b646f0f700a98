//! The tabular V-trace learner with a learned default reaches the exact oracle's optimum of the
//! paper's section-4 objective on the shipped oracle specs: the gridworld whose goal the
//! `position` default cannot see, the same gridworld with a default that sees nothing (`none`),
//! and the random MDP with its `position` default. Each case asserts the agreement it measures,
//! with a stated margin (see `check`'s callers).

use infoasym::oracle::OracleSpec;
use infoasym::oracle::default_policy::learn_default;
use infoasym::oracle::mdp::GridInfo;
use infoasym::oracle::soft_vi::objective;
use std::path::Path;

/// Asserts the objective within `objective_tol` and π, π0 within `policy_tol` of the oracle's.
fn check(spec_file: &str, info: GridInfo, objective_tol: f64, policy_tol: f64) {
    let spec =
        OracleSpec::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tasks/oracle").join(spec_file)).expect("spec");
    let mdp = spec.build_with(info).expect("mdp");
    // The oracle's alternation, run to convergence: it has long plateaus (the gridworld's
    // objective is 4.5985 after 40 rounds, 4.6037 after 200, 4.6062245 from about 1000 on).
    let oracle = learn_default(&mdp, spec.alpha, 1000).expect("oracle");
    let got = infoasym::tabular_check::learn_on(&mdp, spec.alpha);
    let pi0 = mdp.expand_default(&got.default_per_class);
    let ours = objective(&mdp, &got.policy, &pi0, spec.alpha).expect("objective");
    let best = oracle.history.last().expect("iterations").objective_after_default;
    let worst = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let (dpi, dpi0) = (worst(&got.policy, &oracle.policy), worst(&pi0, &oracle.default));
    eprintln!(
        "{spec_file} {info:?}: objective {ours:.6} vs oracle {best:.6} (|Δ| {:.2e}); max |Δπ| {dpi:.2e}, max |Δπ0| {dpi0:.2e}",
        (ours - best).abs()
    );
    assert!(
        (ours - best).abs() < objective_tol,
        "objective {ours} vs the oracle's {best} (tolerance {objective_tol:e})"
    );
    assert!(dpi < policy_tol, "π differs from the oracle's by {dpi:e} (tolerance {policy_tol:e})");
    assert!(dpi0 < policy_tol, "π0 differs from the oracle's by {dpi0:e} (tolerance {policy_tol:e})");
    assert!(got.last_change < 1e-9, "the learner has not settled: last |Δπ| {}", got.last_change);
}

#[test]
fn gridworld_position_default_matches_the_oracle() {
    // Measured 2026-12-18: |Δobjective| 1.2e-8, max |Δπ| 5.2e-5, max |Δπ0| 3.4e-5 (the position
    // default is an average over the cells it cannot tell apart: the fixed point is reached
    // slowly); asserted at about twice that.
    check("gridworld.toml", GridInfo::Position, 3e-8, 1e-4);
}

#[test]
fn gridworld_blind_default_matches_the_oracle() {
    // Measured: |Δobjective| 4e-16, max |Δπ| 1.7e-15, |Δπ0| 1.1e-16 (rounding); asserted at 1e-12, room for other
    // platforms' summation order.
    check("gridworld.toml", GridInfo::None, 1e-12, 1e-12);
}

#[test]
fn random_mdp_default_matches_the_oracle() {
    // Measured: |Δobjective| 1.8e-15, max |Δπ| 4.3e-15, |Δπ0| 2.9e-15; asserted at 1e-12.
    check("random.toml", GridInfo::Position, 1e-12, 1e-12);
}
