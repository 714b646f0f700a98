//! The tabular V-trace learner with a learned default reaches the exact oracle's optimum of the
//! paper's section-4 objective: the same objective, π and π0 within 1e-3, on the shipped oracle
//! specs (the gridworld whose goal the `position` default cannot see, and the random MDP), and
//! with the default seeing nothing (`none`).

use infoasym::oracle::OracleSpec;
use infoasym::oracle::default_policy::learn_default;
use infoasym::oracle::mdp::GridInfo;
use infoasym::oracle::soft_vi::objective;
use std::path::Path;

fn check(spec_file: &str, info: GridInfo) {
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
        "{spec_file} {info:?}: objective {ours:.6} vs oracle {best:.6}; max |Δπ| {dpi:.2e}, max |Δπ0| {dpi0:.2e}"
    );
    assert!((ours - best).abs() < 1e-3, "objective {ours} vs the oracle's {best}");
    assert!(dpi < 1e-3, "π differs from the oracle's by {dpi}");
    assert!(dpi0 < 1e-3, "π0 differs from the oracle's by {dpi0}");
    assert!(got.last_change < 1e-9, "the learner has not settled: last |Δπ| {}", got.last_change);
}

#[test]
fn gridworld_position_default_matches_the_oracle() {
    check("gridworld.toml", GridInfo::Position);
}

#[test]
fn gridworld_blind_default_matches_the_oracle() {
    check("gridworld.toml", GridInfo::None);
}

#[test]
fn random_mdp_default_matches_the_oracle() {
    check("random.toml", GridInfo::Position);
}
