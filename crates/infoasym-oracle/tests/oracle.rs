//! The oracle against itself: two independent solutions of objective (1), eq. 4 against brute
//! force, monotone alternation, the information bound, the paper's qualitative point, failures.

#![allow(clippy::unwrap_used)]

use infoasym_oracle::default_policy::{learn_default, optimal_default};
use infoasym_oracle::information::{conditional_mutual_information, expected_kl};
use infoasym_oracle::mdp::GridInfo;
use infoasym_oracle::occupancy::{ConicSettings, solve_occupancy};
use infoasym_oracle::soft_vi::{objective, soft_value_iteration, state_occupancy};
use infoasym_oracle::{OracleError, OracleSpec, TabularMdp};
use rand::{Rng, SeedableRng};

fn random_default(mdp: &TabularMdp, seed: u64) -> Vec<f64> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let m = mdp.n_actions;
    let mut p: Vec<f64> = (0..mdp.n_states * m).map(|_| 0.05 + rng.random::<f64>()).collect();
    for row in p.chunks_mut(m) {
        let t: f64 = row.iter().sum();
        row.iter_mut().for_each(|x| *x /= t);
    }
    p
}

fn grid(info: GridInfo, slip: f64) -> TabularMdp {
    TabularMdp::gridworld(5, 5, (2, 0), &[(0, 4), (4, 4)], slip, 0.9, info).unwrap()
}

#[test]
fn soft_vi_and_conic_program_agree() {
    let mut cases: Vec<(TabularMdp, Vec<f64>, f64)> = Vec::new();
    for seed in 1..=4 {
        let mdp = TabularMdp::random(7, 3, 3, 0.9, seed).unwrap();
        let pi0 = random_default(&mdp, seed + 100);
        cases.push((mdp, pi0, 0.3));
    }
    let g = grid(GridInfo::Position, 0.1);
    let u = g.uniform_policy();
    cases.push((g, u, 0.2));
    let g = grid(GridInfo::Full, 0.0);
    let p = random_default(&g, 9);
    cases.push((g, p, 0.5));
    for (mdp, pi0, alpha) in cases {
        let vi = soft_value_iteration(&mdp, &pi0, alpha, 1e-13, 100_000).unwrap();
        let conic = solve_occupancy(&mdp, &pi0, alpha, ConicSettings::default()).unwrap();
        assert!((vi.objective - conic.objective).abs() < 1e-6, "VI {} vs conic {}", vi.objective, conic.objective);
        // The VI policy evaluated exactly gives the same objective (VI's fixed point is consistent).
        let evaluated = objective(&mdp, &vi.policy, &pi0, alpha).unwrap();
        assert!((evaluated - vi.objective).abs() < 1e-8);
        let d = state_occupancy(&mdp, &vi.policy).unwrap();
        let m = mdp.n_actions;
        for s in (0..mdp.n_states).filter(|&s| d[s] > 1e-3) {
            for a in 0..m {
                let (x, y) = (vi.policy[s * m + a], conic.policy[s * m + a]);
                assert!((x - y).abs() < 1e-6, "state {s} action {a}: {x} vs {y}");
            }
        }
    }
}

/// Brute force: minimise Σ_s d(s) KL[π(·|s) ‖ softmax(z_c)] over logits by finite-difference
/// gradient descent, without using the closed form.
fn brute_force_default(mdp: &TabularMdp, pi: &[f64], d: &[f64]) -> Vec<f64> {
    let m = mdp.n_actions;
    let softmax = |z: &[f64]| {
        let mx = z.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let e: Vec<f64> = z.iter().map(|x| (x - mx).exp()).collect();
        let t: f64 = e.iter().sum();
        e.into_iter().map(|x| x / t).collect::<Vec<_>>()
    };
    let loss = |c: usize, z: &[f64]| {
        let q = softmax(z);
        (0..mdp.n_states)
            .filter(|&s| mdp.classes[s] == c)
            .map(|s| d[s] * (0..m).map(|a| pi[s * m + a] * (pi[s * m + a] / q[a]).ln()).sum::<f64>())
            .sum::<f64>()
    };
    let mut out = Vec::new();
    for c in 0..mdp.n_classes {
        let mut z = vec![0.0; m];
        let weight: f64 = (0..mdp.n_states).filter(|&s| mdp.classes[s] == c).map(|s| d[s]).sum();
        let lr = 0.5 / weight.max(1e-9);
        for _ in 0..4000 {
            let base = loss(c, &z);
            let grad: Vec<f64> = (0..m)
                .map(|a| {
                    let mut z2 = z.clone();
                    z2[a] += 1e-7;
                    (loss(c, &z2) - base) / 1e-7
                })
                .collect();
            z.iter_mut().zip(&grad).for_each(|(x, g)| *x -= lr * g);
        }
        out.extend(softmax(&z));
    }
    out
}

#[test]
fn eq4_closed_form_matches_brute_force() {
    let mdp = TabularMdp::random(6, 3, 2, 0.8, 5).unwrap();
    let pi = random_default(&mdp, 1);
    let d = state_occupancy(&mdp, &pi).unwrap();
    let closed = optimal_default(&mdp, &pi, &d);
    let brute = brute_force_default(&mdp, &pi, &d);
    for (a, b) in closed.iter().zip(&brute) {
        assert!((a - b).abs() < 1e-4, "closed form {a} vs brute force {b}");
    }
    // And it is a minimum: perturbing it raises the expected KL.
    let best = expected_kl(&mdp, &pi, &mdp.expand_default(&closed), &d);
    let other =
        expected_kl(&mdp, &pi, &mdp.expand_default(&brute.iter().map(|x| x * 0.9 + 0.1 / 3.0).collect::<Vec<_>>()), &d);
    assert!(best < other);
}

#[test]
fn alternation_never_decreases_the_objective() {
    for mdp in [grid(GridInfo::Position, 0.1), TabularMdp::random(8, 3, 2, 0.9, 3).unwrap()] {
        let alt = learn_default(&mdp, 0.3, 15).unwrap();
        let mut last = f64::NEG_INFINITY;
        for h in &alt.history {
            assert!(
                h.objective_after_policy >= last - 1e-9,
                "π step decreased: {last} -> {}",
                h.objective_after_policy
            );
            assert!(h.objective_after_default >= h.objective_after_policy - 1e-9, "π0 step decreased");
            last = h.objective_after_default;
        }
        assert!(last > alt.history[0].objective_after_policy + 1e-6, "learning π0 must improve on the uniform default");
    }
}

#[test]
fn expected_kl_bounds_the_conditional_mutual_information() {
    let mdp = grid(GridInfo::Position, 0.1);
    let alt = learn_default(&mdp, 0.3, 10).unwrap();
    let d = &alt.occupancy;
    let mi = conditional_mutual_information(&mdp, &alt.policy, d);
    assert!(mi > 1e-3, "the goal carries information about the action: {mi}");
    for pi0 in [alt.default.clone(), mdp.uniform_policy(), random_default(&mdp, 4)] {
        assert!(expected_kl(&mdp, &alt.policy, &pi0, d) >= mi - 1e-12);
    }
    // Equality holds for the eq. 4 default.
    assert!((expected_kl(&mdp, &alt.policy, &alt.default, d) - mi).abs() < 1e-10);
}

#[test]
fn full_information_collapses_the_default_and_hiding_the_goal_shares_it() {
    let full = learn_default(&grid(GridInfo::Full, 0.0), 0.3, 40).unwrap();
    let first = full.history[0].kl_before_default_step;
    let last = full.history.last().unwrap().kl_before_default_step;
    assert!(last < first * 0.05, "with full information π0 tracks π: KL {first} -> {last}");
    assert!(full.history.iter().all(|h| h.expected_kl < 1e-12), "π0 = π after every π0 step");

    let mdp = grid(GridInfo::Position, 0.0);
    let hidden = learn_default(&mdp, 0.3, 40).unwrap();
    let kl = hidden.history.last().unwrap().kl_before_default_step;
    assert!(kl > 0.01, "with the goal hidden π must keep deviating from π0: {kl}");
    // Goal-agnostic behaviour: at the start cell, both goals need "up"; π0 prefers it to each
    // goal-specific sideways move, while the policies for the two goals disagree sideways.
    let m = mdp.n_actions;
    let start = 2; // cell (2, 0) of goal 0; goal 1's copy is start + 25
    let (up, left, right) = (1, 3, 4);
    let p0 = &hidden.default[start * m..(start + 1) * m];
    assert!(p0[up] > p0[left] && p0[up] > p0[right], "π0 at start: {p0:?}");
    let pi_g0 = &hidden.policy[start * m..(start + 1) * m];
    let pi_g1 = &hidden.policy[(start + 25) * m..(start + 26) * m];
    assert!(pi_g0[left] > pi_g0[right] && pi_g1[right] > pi_g1[left], "{pi_g0:?} {pi_g1:?}");
    assert_eq!(&hidden.default[start * m..(start + 1) * m], &hidden.default[(start + 25) * m..(start + 26) * m]);
}

#[test]
fn solver_failures_are_clear_errors() {
    let mut mdp = TabularMdp::random(4, 2, 2, 0.9, 1).unwrap();
    mdp.transitions.iter_mut().for_each(|p| *p *= 2.0); // super-stochastic: no occupancy exists
    assert!(mdp.validate(true).is_err());
    let err = solve_occupancy(&mdp, &mdp.uniform_policy(), 0.5, ConicSettings::default()).unwrap_err();
    assert!(matches!(&err, OracleError::Solver { status, .. } if status.contains("Infeasible")), "{err}");
    assert!(err.to_string().contains("not stochastic"), "{err}");

    let ok = TabularMdp::random(4, 2, 2, 0.9, 1).unwrap();
    let err =
        solve_occupancy(&ok, &ok.uniform_policy(), 0.5, ConicSettings { tolerance: 1e-10, max_iter: 1 }).unwrap_err();
    assert!(matches!(&err, OracleError::Solver { status, .. } if status.contains("MaxIterations")), "{err}");
    let err = soft_value_iteration(&ok, &ok.uniform_policy(), 0.5, 1e-12, 3).unwrap_err();
    assert!(matches!(err, OracleError::NotConverged { iterations: 3, .. }), "{err}");
    assert!(soft_value_iteration(&ok, &ok.uniform_policy(), 0.0, 1e-12, 100).is_err());
}

#[test]
fn bad_specs_name_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(
        &path,
        "gamma = 1.0\nalpha = 0.2\n[mdp]\nkind = \"random\"\nstates = 3\nactions = 2\nclasses = 1\nseed = 0\n",
    )
    .unwrap();
    let e = OracleSpec::load(&path).unwrap_err().to_string();
    assert!(e.contains("gamma") && e.contains("bad.toml"), "{e}");
    std::fs::write(&path, "gamma = 0.9\nalpha = 0.2\n[mdp]\nkind = \"maze\"\n").unwrap();
    assert!(OracleSpec::load(&path).unwrap_err().to_string().contains("maze"));
    std::fs::write(&path, "gamma = 0.9\nalpha = 0.2\ndefault_info = \"goal\"\n[mdp]\nkind = \"random\"\nstates = 3\nactions = 2\nclasses = 1\nseed = 0\n").unwrap();
    assert!(OracleSpec::load(&path).unwrap_err().to_string().contains("default_info"));
}
