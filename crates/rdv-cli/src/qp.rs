//! Convex QPs by clarabel: the one place rdv sets its tolerances and reads
//! its status (used by the multiplier fit and the SQP polish).
//!
//! clarabel solves `min 1/2 x^T P x + q^T x` subject to `A x + s = b`,
//! `s` in the cones, and returns the duals `z` with `P x + q + A^T z = 0`.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// Why a QP has no solution.
#[derive(Clone, Debug, PartialEq)]
pub enum QpError {
    /// clarabel refused the settings or the problem data.
    Setup(String),
    /// clarabel ended without a solution, with this status.
    Unsolved(SolverStatus),
}

impl std::fmt::Display for QpError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            QpError::Setup(e) => write!(f, "{e}"),
            QpError::Unsolved(status) => write!(f, "clarabel: {status:?}"),
        }
    }
}

impl std::error::Error for QpError {}

/// Solves a clarabel QP and returns its primal solution, or why not.
pub fn solve_qp(
    p: &CscMatrix<f64>,
    q: &[f64],
    a: &CscMatrix<f64>,
    b: &[f64],
    cones: &[SupportedConeT<f64>],
) -> Result<Vec<f64>, QpError> {
    solve_qp_full(p, q, a, b, cones, f64::INFINITY).map(|(x, _)| x)
}

/// Solves a clarabel QP within `time_limit_s` seconds of wall-clock time
/// (past it: [`QpError::Unsolved`] with `MaxTime`): primal solution and
/// the constraint duals `z`.
pub fn solve_qp_full(
    p: &CscMatrix<f64>,
    q: &[f64],
    a: &CscMatrix<f64>,
    b: &[f64],
    cones: &[SupportedConeT<f64>],
    time_limit_s: f64,
) -> Result<(Vec<f64>, Vec<f64>), QpError> {
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .time_limit(time_limit_s.max(0.0))
        .max_iter(200)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
        .map_err(|e| QpError::Setup(e.to_string()))?;
    let mut solver = DefaultSolver::new(p, q, a, b, cones, settings)
        .map_err(|e| QpError::Setup(e.to_string()))?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            Ok((solver.solution.x.clone(), solver.solution.z.clone()))
        }
        other => Err(QpError::Unsolved(other)),
    }
}
