//! The KL-regularised optimum as a convex program over discounted occupancy measures, solved by
//! clarabel — an independent check of soft value iteration.
//!
//! Variables: d(s,a) ≥ 0 and an epigraph t(s,a). With d(s) = Σ_a d(s,a),
//!
//!   maximise  Σ r(s,a) d(s,a) − α Σ t(s,a)
//!   s.t.      Σ_a d(s',a) − γ Σ_{s,a} P(s'|s,a) d(s,a) = initial(s')        (flow)
//!             t(s,a) ≥ d(s,a) log( d(s,a) / (π0(a|s) d(s)) )               (relative entropy)
//!
//! The relative-entropy constraint t ≥ x log(x/y) is the exponential-cone triple (−t, x, y) ∈ K_exp
//! with y = π0(a|s)·d(s) linear in the variables. Σ t is then Σ_s d(s) KL[π(·|s) ‖ π0(·|s)], so
//! the optimum equals objective (1); the policy is π(a|s) = d(s,a) / d(s).

use crate::{OracleError, TabularMdp};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus,
    SupportedConeT::{ExponentialConeT, ZeroConeT},
};

/// Solver settings.
#[derive(Debug, Clone, Copy)]
pub struct ConicSettings {
    /// Gap and feasibility tolerances.
    pub tolerance: f64,
    /// Iteration cap.
    pub max_iter: u32,
}

impl Default for ConicSettings {
    fn default() -> Self {
        ConicSettings { tolerance: 1e-12, max_iter: 200 }
    }
}

/// The conic solution.
#[derive(Debug, Clone)]
pub struct ConicSolution {
    /// Occupancy d(s,a).
    pub occupancy: Vec<f64>,
    /// π(a|s) = d(s,a)/d(s) (uniform where d(s) ≈ 0).
    pub policy: Vec<f64>,
    /// The optimal objective value.
    pub objective: f64,
    /// Interior-point iterations.
    pub iterations: u32,
}

/// Solves the occupancy program for a fixed π0. The MDP is taken as given (not re-validated),
/// so inconsistent data shows up as a solver status such as `PrimalInfeasible`.
pub fn solve_occupancy(
    mdp: &TabularMdp,
    pi0: &[f64],
    alpha: f64,
    settings: ConicSettings,
) -> Result<ConicSolution, OracleError> {
    let (n, m) = (mdp.n_states, mdp.n_actions);
    let k = n * m;
    // x = [d (k), t (k)]; minimise −rᵀd + α Σ t.
    let mut q = vec![0.0; 2 * k];
    for i in 0..k {
        q[i] = -mdp.rewards[i];
        q[k + i] = alpha;
    }
    let (mut rows, mut cols, mut vals) = (Vec::new(), Vec::new(), Vec::new());
    let mut b = Vec::with_capacity(n + 3 * k);
    // Flow constraints (zero cone): A x = initial.
    for s2 in 0..n {
        for s in 0..n {
            for a in 0..m {
                let mut coef = -mdp.gamma * mdp.next(s, a)[s2];
                if s == s2 {
                    coef += 1.0;
                }
                if coef != 0.0 {
                    rows.push(s2);
                    cols.push(s * m + a);
                    vals.push(coef);
                }
            }
        }
        b.push(mdp.initial[s2]);
    }
    // Exponential cones: s = b − A x = (−t, d, π0·d(s)).
    for s in 0..n {
        for a in 0..m {
            let i = s * m + a;
            let r0 = n + 3 * i;
            rows.push(r0);
            cols.push(k + i);
            vals.push(1.0);
            rows.push(r0 + 1);
            cols.push(i);
            vals.push(-1.0);
            for a2 in 0..m {
                let p0 = pi0[i];
                if p0 != 0.0 {
                    rows.push(r0 + 2);
                    cols.push(s * m + a2);
                    vals.push(-p0);
                }
            }
            b.extend_from_slice(&[0.0, 0.0, 0.0]);
        }
    }
    let a_mat = CscMatrix::new_from_triplets(n + 3 * k, 2 * k, rows, cols, vals);
    let p_mat = CscMatrix::zeros((2 * k, 2 * k));
    let mut cones = vec![ZeroConeT(n)];
    cones.extend(std::iter::repeat_n(ExponentialConeT(), k));
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(settings.tolerance)
        .tol_gap_rel(settings.tolerance)
        .tol_feas(settings.tolerance)
        .max_iter(settings.max_iter)
        .build()
        .map_err(|e| OracleError::SolverSetup(e.to_string()))?;
    let mut solver = DefaultSolver::new(&p_mat, &q, &a_mat, &b, &cones, settings)
        .map_err(|e| OracleError::SolverSetup(format!("{e:?}")))?;
    solver.solve();
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::Solved => {}
        status => {
            let hint = match status {
                SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                    "no occupancy satisfies the flow constraints: transitions or the initial distribution are not stochastic"
                }
                SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => "the objective is unbounded",
                SolverStatus::MaxIterations | SolverStatus::MaxTime => "raise max_iter or loosen the tolerance",
                _ => "numerical trouble; try a smaller gamma or a larger alpha",
            };
            return Err(OracleError::Solver {
                status: format!("{status:?}"),
                iterations: sol.iterations,
                hint: hint.into(),
            });
        }
    }
    let occupancy: Vec<f64> = sol.x[..k].iter().map(|&x| x.max(0.0)).collect();
    let mut policy = vec![1.0 / m as f64; k];
    for s in 0..n {
        let ds: f64 = occupancy[s * m..(s + 1) * m].iter().sum();
        if ds > 1e-12 {
            for a in 0..m {
                policy[s * m + a] = occupancy[s * m + a] / ds;
            }
        }
    }
    Ok(ConicSolution { occupancy, policy, objective: -sol.obj_val, iterations: sol.iterations })
}
