//! The tabular V-trace learner (`infoasym_learn::vtrace::tabular`) on an oracle MDP: the one
//! setting `infoasym oracle` prints and `tests/vtrace_oracle.rs` checks against the exact
//! optimum (K = 10-step expected V-trace, ηα = 0.5, η_d = 0.5, the default's target refreshed
//! every P_d = 20 iterations, 40 000 iterations; at P_d = 10 the two-goal gridworld settles on
//! another, worse fixed point of the objective).

use infoasym_learn::vtrace::losses::vtrace::VtraceParams;
use infoasym_learn::vtrace::tabular::{TabularConfig, TabularProblem, TabularSolution, learn};
use infoasym_oracle::TabularMdp;

/// The learner's settings for KL weight `alpha`.
pub fn config(alpha: f64) -> TabularConfig {
    TabularConfig {
        alpha,
        iterations: 40_000,
        unroll: 10,
        actor_step: 0.5 / alpha,
        default_step: 0.5,
        vtrace: VtraceParams::default(),
        default_target_period: 20,
    }
}

/// Runs the learner on `mdp` (with its default classes) and returns π, π0 per class, V.
pub fn learn_on(mdp: &TabularMdp, alpha: f64) -> TabularSolution {
    let problem = TabularProblem {
        n_states: mdp.n_states,
        n_actions: mdp.n_actions,
        transitions: &mdp.transitions,
        rewards: &mdp.rewards,
        initial: &mdp.initial,
        gamma: mdp.gamma,
        classes: &mdp.classes,
        n_classes: mdp.n_classes,
    };
    learn(&problem, &config(alpha))
}
