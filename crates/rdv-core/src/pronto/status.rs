//! What a solve reports: its [`Status`] (what an onboard caller acts on)
//! and its [`Outcome`]; the trajectory itself stays in the workspace.

/// Where a numerical failure happened.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FailureSite {
    /// Evaluating the initial trajectory.
    Initial,
    /// Linearising the dynamics or computing the regulator.
    Linearisation,
    /// Computing the search direction.
    Direction,
    /// The line search.
    LineSearch,
    /// Evaluating the trajectory a converged continuation returned.
    Result,
}

/// Solver status: what an onboard caller acts on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Status {
    /// The last barrier stage met its tolerance.
    Converged,
    /// The iteration budget ran out; the best trajectory so far is returned.
    IterationLimit,
    /// The wall-clock budget ran out; the best trajectory so far is returned.
    TimeLimit,
    /// The line search found no decrease before the tolerance was met (the
    /// trajectory is the last accepted one).
    Stalled,
    /// The last barrier stage met its tolerance, but a constraint is
    /// violated beyond what the initial state forces: no feasible
    /// trajectory was found, and the one returned is the least violating
    /// the continuation reached (the solution's constraint report says
    /// which, where and by how much).
    Infeasible,
    /// The workspace is too small or a setting is out of range (named; see
    /// [`Settings::validate`](super::Settings::validate)): nothing was computed.
    InvalidSetup(&'static str),
    /// A non-finite number or a failed factorisation at `knot` in `site`.
    NumericalFailure {
        /// Where.
        site: FailureSite,
        /// Knot index.
        knot: usize,
    },
}

impl Status {
    /// Short lowercase name (`converged`, `iteration_limit`, ...).
    pub fn name(&self) -> &'static str {
        match self {
            Status::Converged => "converged",
            Status::IterationLimit => "iteration_limit",
            Status::TimeLimit => "time_limit",
            Status::Stalled => "stalled",
            Status::Infeasible => "infeasible",
            Status::InvalidSetup(_) => "invalid_setup",
            Status::NumericalFailure { .. } => "numerical_failure",
        }
    }

    /// Whether the workspace then holds a trajectory of the discretised
    /// dynamics from the initial state, every number finite: true of every
    /// status but [`Status::InvalidSetup`] and [`Status::NumericalFailure`].
    pub fn has_trajectory(&self) -> bool {
        !matches!(
            self,
            Status::InvalidSetup(_) | Status::NumericalFailure { .. }
        )
    }
}

/// Where a solve spent its time \[s\] (measured with the caller's clock; zero without one).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Timing {
    /// The search directions: the dynamics' Jacobians, the cost (and RK4)
    /// second derivatives, the regulator's and the direction's Riccati
    /// sweeps (run behind the per-knot work, so not timed apart) and the
    /// forward passes.
    pub direction: f64,
    /// The line search (projections and cost evaluations).
    pub line_search: f64,
}

/// The result of a solve (the trajectory is in the workspace).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    /// Status.
    pub status: Status,
    /// Newton iterations taken (both phases).
    pub iterations: usize,
    /// Of which in the feasibility phase.
    pub feasibility_iterations: usize,
    /// Barrier stages entered.
    pub stages: usize,
    /// Objective of model.md §6 of the returned trajectory (barrier excluded).
    pub cost: f64,
    /// Barrier terms of the returned trajectory, in its last stage.
    pub barrier: f64,
    /// Smallest scaled margin of the returned trajectory over the
    /// constraints not in elastic mode, from their bounds as moved by what
    /// the start forces (negative: one is violated; solver.md §2, §4).
    pub smallest_margin: f64,
    /// Last Newton decrement computed.
    pub decrement: f64,
    /// Final barrier weight.
    pub eps: f64,
    /// Final relaxation.
    pub delta: f64,
    /// Seconds the solve took (0 without a clock).
    pub elapsed: f64,
    /// Where the time went.
    pub timing: Timing,
}

impl Outcome {
    /// An outcome with `status` and nothing computed: no iterations, the
    /// values NaN.
    pub fn nothing(status: Status) -> Self {
        Self {
            status,
            iterations: 0,
            feasibility_iterations: 0,
            stages: 0,
            cost: f64::NAN,
            barrier: f64::NAN,
            smallest_margin: f64::NAN,
            decrement: f64::NAN,
            eps: f64::NAN,
            delta: f64::NAN,
            elapsed: 0.0,
            timing: Timing::default(),
        }
    }
}
