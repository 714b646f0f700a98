//! The oracle's full report: fixed-π0 optimum both ways, the alternation, and the paper's point
//! (full information collapses π0 onto π; hiding the goal gives a goal-agnostic π0).

use crate::default_policy::{AlternationStep, learn_default};
use crate::information::{conditional_mutual_information, expected_kl};
use crate::mdp::GridInfo;
use crate::occupancy::{ConicSettings, solve_occupancy};
use crate::soft_vi::soft_value_iteration;
use crate::{OracleError, OracleSpec, TabularMdp};
use serde::Serialize;

/// The check of soft VI against the conic program, with π0 uniform.
#[derive(Debug, Clone, Serialize)]
pub struct FixedDefaultCheck {
    /// Soft VI objective.
    pub soft_vi_objective: f64,
    /// Conic (clarabel) objective.
    pub conic_objective: f64,
    /// |difference|.
    pub objective_gap: f64,
    /// Max |π_VI − π_conic| over states with occupancy > 1e-6.
    pub max_policy_gap: f64,
    /// clarabel iterations.
    pub conic_iterations: u32,
}

/// The outcome of learning π0 on one information set.
#[derive(Debug, Clone, Serialize)]
pub struct LearnedDefault {
    /// `full`, `position` or `none`.
    pub info: String,
    /// Per-iteration objectives (non-decreasing).
    pub history: Vec<AlternationStep>,
    /// Final E[KL[π‖π0]] per step.
    pub expected_kl: f64,
    /// Final I(x^G; a | x^D) per step.
    pub conditional_mi: f64,
    /// E[KL[π‖uniform]] per step: a default that ignores the data pays at least the MI.
    pub expected_kl_to_uniform: f64,
    /// True when every objective in `history` is ≥ the previous one (up to 1e-9).
    pub monotone: bool,
}

/// The whole report.
#[derive(Debug, Clone, Serialize)]
pub struct OracleReport {
    /// States × actions.
    pub size: (usize, usize),
    /// Soft VI vs conic.
    pub fixed_default: FixedDefaultCheck,
    /// Learned defaults for the spec's information set and for the full set.
    pub learned: Vec<LearnedDefault>,
}

/// An MDP with its learned policy and default (`[state][action]` tables), for plotting.
pub type Solved = (TabularMdp, Vec<f64>, Vec<f64>);

/// Runs everything for `spec`; also returns the MDPs, policies and defaults for plotting.
pub fn run(spec: &OracleSpec) -> Result<(OracleReport, Vec<Solved>), OracleError> {
    let mdp = spec.build()?;
    let pi0 = mdp.uniform_policy();
    let vi = soft_value_iteration(&mdp, &pi0, spec.alpha, 1e-12, 200_000)?;
    let conic = solve_occupancy(&mdp, &pi0, spec.alpha, ConicSettings::default())?;
    let d = crate::soft_vi::state_occupancy(&mdp, &vi.policy)?;
    let m = mdp.n_actions;
    let max_policy_gap = (0..mdp.n_states)
        .filter(|&s| d[s] > 1e-6)
        .flat_map(|s| (0..m).map(move |a| s * m + a))
        .map(|i| (vi.policy[i] - conic.policy[i]).abs())
        .fold(0.0, f64::max);
    let fixed_default = FixedDefaultCheck {
        soft_vi_objective: vi.objective,
        conic_objective: conic.objective,
        objective_gap: (vi.objective - conic.objective).abs(),
        max_policy_gap,
        conic_iterations: conic.iterations,
    };
    let mut learned = Vec::new();
    let mut solved = Vec::new();
    let mut infos = vec![spec.default_info.clone()];
    if spec.default_info != "full" {
        infos.push("full".into());
    }
    for info in infos {
        let kind = match info.as_str() {
            "full" => GridInfo::Full,
            "none" => GridInfo::None,
            _ => GridInfo::Position,
        };
        let mdp_i = spec.build_with(kind)?;
        let alt = learn_default(&mdp_i, spec.alpha, spec.iterations)?;
        let monotone =
            alt.history.windows(2).all(|w| w[1].objective_after_policy >= w[0].objective_after_default - 1e-9)
                && alt.history.iter().all(|h| h.objective_after_default >= h.objective_after_policy - 1e-9);
        let uniform = mdp_i.uniform_policy();
        learned.push(LearnedDefault {
            info: info.clone(),
            expected_kl: expected_kl(&mdp_i, &alt.policy, &alt.default, &alt.occupancy),
            conditional_mi: conditional_mutual_information(&mdp_i, &alt.policy, &alt.occupancy),
            expected_kl_to_uniform: expected_kl(&mdp_i, &alt.policy, &uniform, &alt.occupancy),
            history: alt.history,
            monotone,
        });
        solved.push((mdp_i, alt.policy, alt.default));
    }
    Ok((OracleReport { size: (mdp.n_states, mdp.n_actions), fixed_default, learned }, solved))
}
