//! Oracle errors: bad specs, solver failures, non-convergence — each says what to change.

use std::path::PathBuf;
use thiserror::Error;

/// Why the oracle could not produce a solution.
#[derive(Debug, Error)]
pub enum OracleError {
    /// The spec file could not be read.
    #[error("cannot read oracle spec {path}: {cause}")]
    Read {
        /// File.
        path: PathBuf,
        /// Cause.
        cause: std::io::Error,
    },
    /// The spec is malformed or out of range.
    #[error("invalid oracle spec{}: {message}", .path.as_ref().map(|p| format!(" {}", p.display())).unwrap_or_default())]
    Spec {
        /// File, when the spec came from one.
        path: Option<PathBuf>,
        /// What is wrong (names the field).
        message: String,
    },
    /// The MDP arrays are inconsistent.
    #[error("invalid MDP: {0}")]
    Mdp(String),
    /// The conic solver did not return an optimal solution.
    #[error("clarabel returned {status} after {iterations} iterations: {hint}")]
    Solver {
        /// clarabel's status.
        status: String,
        /// Iterations used.
        iterations: u32,
        /// What it means for this problem.
        hint: String,
    },
    /// clarabel rejected the problem data.
    #[error("clarabel could not set up the problem: {0}")]
    SolverSetup(String),
    /// An iterative method hit its iteration cap.
    #[error(
        "{method} did not converge in {iterations} iterations (last change {residual:e}); raise the cap or lower gamma"
    )]
    NotConverged {
        /// Which method.
        method: &'static str,
        /// Iterations used.
        iterations: usize,
        /// Last change.
        residual: f64,
    },
    /// A linear system was singular.
    #[error("singular linear system in {0} (is gamma < 1 and are transitions stochastic?)")]
    Singular(&'static str),
}
